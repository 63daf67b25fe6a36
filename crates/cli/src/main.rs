//! `sensor-models`: the command line of the sensor-models workspace.
//!
//! `sensor-models <group> <command> ... [--json]`: with `--json` a command prints one JSON object
//! on stdout, without it a summary for a person. Bad input exits with status 2 and one line on
//! stderr naming the file and what is wrong. docs/cli.md documents every command.

mod commands;
mod error;
mod input;
mod render;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use sensor_models::raycast::CasterKind;

use crate::error::{CliError, one_line};

fn parse_method(s: &str) -> Result<CasterKind, String> {
    s.parse()
        .map_err(|e: sensor_models::raycast::RaycastError| e.to_string())
}

/// Probabilistic robot measurement models (Probabilistic Robotics, ch. 6).
#[derive(Parser, Debug)]
#[command(name = "sensor-models", version, about, propagate_version = true)]
struct Cli {
    /// Print one JSON object on stdout instead of a summary for a person.
    #[arg(long, global = true)]
    json: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Maps: inspect, convert, query the distance field.
    #[command(subcommand)]
    Map(MapCommand),
    /// Expected ranges from poses: the distance along each heading to the first obstacle.
    Raycast {
        /// The map: a map_server YAML or a map JSON.
        map: PathBuf,
        /// The caster: bresenham, dda (exact), ray-marching, cddt, pcddt or lut.
        #[arg(long, default_value = "dda", value_parser = parse_method)]
        method: CasterKind,
        /// Maximum range in metres.
        #[arg(long, allow_hyphen_values = true)]
        max_range: f32,
        /// JSON poses [[x, y, theta], ...] in world metres and radians.
        #[arg(long)]
        queries: PathBuf,
        /// How unknown cells treat rays: free (pass through) or occupied (stop).
        #[arg(long, default_value = "free", value_parser = ["free", "occupied"])]
        unknown: String,
        /// Heading bins over the full circle (cddt, pcddt, lut).
        #[arg(long, default_value_t = sensor_models::raycast::DEFAULT_HEADING_BINS)]
        heading_bins: usize,
        /// Memory budget of the lookup table, MiB.
        #[arg(long, default_value_t = 1024)]
        lut_budget_mib: u64,
    },
    /// The likelihood field model (Table 6.3): score scans, learn parameters.
    #[command(subcommand)]
    LikelihoodField(LikelihoodFieldCommand),
    /// The main job on the built-in office map: writes pictures and prints a summary.
    Demo {
        /// Folder to write into (created if missing).
        #[arg(long, default_value = "sensor-models-demo")]
        out: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum MapCommand {
    /// Size, resolution, origin and cell counts of a map (ROS YAML or map JSON).
    Info {
        /// The map: a map_server YAML (image relative to it) or a map JSON.
        map: PathBuf,
    },
    /// Converts between map_server YAML + image and map JSON, by OUT's extension.
    Convert {
        /// The map to read (.yaml, .yml or .json).
        input: PathBuf,
        /// The map to write: .yaml writes the YAML and a trinary PGM beside it; .json the map JSON.
        output: PathBuf,
    },
    /// Distance in metres from points to the nearest occupied cell (the exact EDT).
    Distance {
        /// The map.
        map: PathBuf,
        /// JSON points [[x, y], ...] in world metres.
        #[arg(long)]
        points: PathBuf,
        /// Count unknown cells as obstacles.
        #[arg(long)]
        unknown_occupied: bool,
    },
}

#[derive(Subcommand, Debug)]
enum LikelihoodFieldCommand {
    /// Log-likelihood of a scan at each of a list of poses.
    Score {
        /// The map: a map_server YAML or a map JSON.
        map: PathBuf,
        /// Parameters JSON {"z_hit", "z_rand", "sigma_hit", "max_range"[, "distance_cap"]}.
        #[arg(long)]
        params: PathBuf,
        /// The scan JSON.
        #[arg(long)]
        scan: PathBuf,
        /// JSON poses [[x, y, theta], ...].
        #[arg(long)]
        poses: PathBuf,
        /// Use every K-th beam.
        #[arg(long, default_value_t = 1)]
        beam_step: usize,
        /// The scoring rule.
        #[arg(long, value_enum, default_value = "book")]
        mode: commands::likelihood_field::ScoreMode,
        /// Interpolate the distance bilinearly between cell centres.
        #[arg(long)]
        bilinear: bool,
    },
    /// Learn z_hit, z_rand, sigma_hit by EM from a CARMEN log with corrected poses.
    Learn {
        /// The map the log's poses refer to.
        #[arg(long)]
        map: PathBuf,
        /// The CARMEN log (FLASER / ROBOTLASER1; .gz allowed).
        #[arg(long)]
        carmen: PathBuf,
        /// Readings at or beyond this (metres) are max range; default 81.6 (the SICK's
        /// no-return sentinel is 81.83).
        #[arg(long)]
        max_range: Option<f32>,
        /// Which scans to learn from.
        #[arg(long, value_enum, default_value = "all")]
        scans: commands::likelihood_field::ScanSubset,
    },
}

fn run(cli: Cli) -> Result<(), CliError> {
    let json = cli.json;
    match cli.command {
        Command::Map(MapCommand::Info { map }) => commands::map::info(&map, json),
        Command::Map(MapCommand::Convert { input, output }) => {
            commands::map::convert(&input, &output, json)
        }
        Command::Map(MapCommand::Distance {
            map,
            points,
            unknown_occupied,
        }) => commands::map::distance(&map, &points, unknown_occupied, json),
        Command::Raycast {
            map,
            method,
            max_range,
            queries,
            unknown,
            heading_bins,
            lut_budget_mib,
        } => commands::raycast::run(
            &commands::raycast::RaycastArgs {
                map: &map,
                method,
                max_range,
                queries: &queries,
                unknown_occupied: unknown == "occupied",
                heading_bins,
                lut_budget_mib,
            },
            json,
        ),
        Command::LikelihoodField(LikelihoodFieldCommand::Score {
            map,
            params,
            scan,
            poses,
            beam_step,
            mode,
            bilinear,
        }) => commands::likelihood_field::score(
            &map, &params, &scan, &poses, beam_step, mode, bilinear, json,
        ),
        Command::LikelihoodField(LikelihoodFieldCommand::Learn {
            map,
            carmen,
            max_range,
            scans,
        }) => commands::likelihood_field::learn(&map, &carmen, max_range, scans, json),
        Command::Demo { out } => commands::demo::run(&out, json),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("sensor-models: {}", one_line(&e));
            ExitCode::from(2)
        }
    }
}
