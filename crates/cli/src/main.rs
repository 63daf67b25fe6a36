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
        max_range: f64,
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
    /// The beam model (Table 6.1): density, score, sample, learn (Table 6.2).
    #[command(subcommand)]
    Beam(BeamCommand),
    /// Landmark models (Tables 6.4, 6.5): likelihood, data association, pose sampling.
    #[command(subcommand)]
    Features(FeaturesCommand),
    /// The likelihood field model (Table 6.3): score scans, learn parameters.
    #[command(subcommand)]
    LikelihoodField(LikelihoodFieldCommand),
    /// Every model scored on real scans: discrimination, localization, predictive fit, time.
    Evaluate {
        /// The map (built from other scans of the same log, e.g. `map build --scans even`).
        #[arg(long)]
        map: PathBuf,
        /// The CARMEN log with corrected poses.
        #[arg(long)]
        carmen: PathBuf,
        /// Which scans to evaluate; the others train the learned parameters.
        #[arg(long, value_enum, default_value = "odd")]
        scans: commands::shared::ScanSubset,
        /// Evaluate every K-th scan of that half.
        #[arg(long, default_value_t = 5)]
        every: usize,
        /// Use every K-th beam.
        #[arg(long, default_value_t = 4)]
        beam_step: usize,
        /// Readings at or beyond this (metres) are max range (default 81.6).
        #[arg(long)]
        max_range: Option<f64>,
        /// Random seed of the perturbed poses.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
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
    /// An occupancy grid from a CARMEN log's scans at their corrected poses, as a ROS map.
    Build {
        /// The CARMEN log (FLASER / ROBOTLASER1; .gz allowed).
        #[arg(long)]
        carmen: PathBuf,
        /// Cell side, metres.
        #[arg(long)]
        resolution: f64,
        /// Which scans to use.
        #[arg(long, value_enum, default_value = "all")]
        scans: commands::shared::ScanSubset,
        /// Readings at or beyond this (metres) are max range (default 81.6).
        #[arg(long)]
        max_range: Option<f64>,
        /// The map to write (.yaml + .pgm, or .json).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand, Debug)]
enum BeamCommand {
    /// The density p(z | z*) and its weighted components at readings z.
    Density {
        /// Parameters JSON {"z_hit", "z_short", "z_max", "z_rand", "sigma_hit", "lambda_short", "max_range"}.
        #[arg(long)]
        params: PathBuf,
        /// The expected range z*, metres.
        #[arg(long, allow_hyphen_values = true)]
        z_star: f64,
        /// Readings: comma-separated (1,2.5,3) or start:stop:count (0:10:101).
        #[arg(long)]
        z: String,
        /// Also draw the density and its components (SVG).
        #[arg(long)]
        plot: Option<PathBuf>,
    },
    /// Log-likelihood of a scan at each of a list of poses (z* from a ray caster).
    Score {
        /// The map: a map_server YAML or a map JSON.
        map: PathBuf,
        /// Parameters JSON.
        #[arg(long)]
        params: PathBuf,
        /// The scan JSON.
        #[arg(long)]
        scan: PathBuf,
        /// JSON poses [[x, y, theta], ...].
        #[arg(long)]
        poses: PathBuf,
        /// The caster for z*.
        #[arg(long, default_value = "dda", value_parser = parse_method)]
        method: CasterKind,
        /// Use every K-th beam.
        #[arg(long, default_value_t = 1)]
        beam_step: usize,
        /// Evaluate the exact density per beam instead of the (z*, z) table.
        #[arg(long)]
        exact: bool,
    },
    /// A scan sampled from the model at a pose (the scan JSON S gives the geometry).
    Sample {
        /// The map.
        map: PathBuf,
        /// Parameters JSON.
        #[arg(long)]
        params: PathBuf,
        /// A scan JSON whose geometry (angles, range limits, sensor pose) to use.
        #[arg(long)]
        scan: PathBuf,
        /// The robot pose x,y,theta.
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// The caster for z*.
        #[arg(long, default_value = "dda", value_parser = parse_method)]
        method: CasterKind,
    },
    /// Learn the parameters by EM from (z, z*) pairs, or from a map and a CARMEN log.
    Learn {
        /// JSON pairs [[z, z_star], ...].
        #[arg(long, conflicts_with_all = ["map", "carmen"], required_unless_present = "carmen")]
        pairs: Option<PathBuf>,
        /// The sensor's maximum range (required with --pairs; default 81.6 with --carmen).
        #[arg(long)]
        max_range: Option<f64>,
        /// The map the log's poses refer to.
        #[arg(long, requires = "carmen")]
        map: Option<PathBuf>,
        /// A CARMEN log with corrected poses.
        #[arg(long, requires = "map")]
        carmen: Option<PathBuf>,
        /// Which scans of the log.
        #[arg(long, value_enum, default_value = "all")]
        scans: commands::shared::ScanSubset,
        /// Draw the learned density over a histogram of the readings near --plot-z-star (SVG).
        #[arg(long)]
        plot: Option<PathBuf>,
        /// The expected range the plot shows (metres).
        #[arg(long, default_value_t = 3.0)]
        plot_z_star: f64,
    },
}

#[derive(Subcommand, Debug)]
enum FeaturesCommand {
    /// The likelihood of measurements of given landmarks from a pose (Table 6.4).
    Likelihood {
        /// Landmarks JSON {"landmarks": [{"id", "x", "y", "signature"}]}.
        #[arg(long)]
        landmarks: PathBuf,
        /// Measurements JSON [{"range", "bearing", "signature"}].
        #[arg(long)]
        measurements: PathBuf,
        /// The robot pose x,y,theta.
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Parameters JSON {"sigma_range", "sigma_bearing", "sigma_signature"}.
        #[arg(long)]
        params: PathBuf,
        /// The landmark id of each measurement: j1,j2,...
        #[arg(long)]
        correspondences: String,
    },
    /// Which landmark each measurement saw.
    Associate {
        /// Landmarks JSON.
        #[arg(long)]
        landmarks: PathBuf,
        /// Measurements JSON.
        #[arg(long)]
        measurements: PathBuf,
        /// The robot pose x,y,theta.
        #[arg(long, allow_hyphen_values = true)]
        pose: String,
        /// Parameters JSON.
        #[arg(long)]
        params: PathBuf,
        /// ml, nn, gnn or jcbb.
        #[arg(long, default_value = "jcbb")]
        method: sensor_models::features::AssociationMethod,
        /// The pose covariance, nine numbers row-major (default 0: a known pose).
        #[arg(long, allow_hyphen_values = true)]
        pose_cov: Option<String>,
    },
    /// Round landmarks (with their diameters) and line segments found in a scan.
    Extract {
        /// The scan JSON.
        #[arg(long)]
        scan: PathBuf,
        /// The sensor's range noise, metres (breakpoints and covariances).
        #[arg(long, default_value_t = 0.01)]
        sigma_range: f64,
    },
    /// Robot poses consistent with one measurement of a known landmark (Table 6.5).
    SamplePose {
        /// Landmarks JSON.
        #[arg(long)]
        landmarks: PathBuf,
        /// The measurement r,phi,s.
        #[arg(long, allow_hyphen_values = true)]
        measurement: String,
        /// The id of the landmark measured.
        #[arg(long)]
        landmark: u32,
        /// Parameters JSON.
        #[arg(long)]
        params: PathBuf,
        /// How many poses.
        #[arg(long, default_value_t = 100)]
        count: usize,
        /// Random seed.
        #[arg(long, default_value_t = 0)]
        seed: u64,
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
        max_range: Option<f64>,
        /// Which scans to learn from.
        #[arg(long, value_enum, default_value = "all")]
        scans: commands::shared::ScanSubset,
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
        Command::Beam(BeamCommand::Density {
            params,
            z_star,
            z,
            plot,
        }) => commands::beam::density(&params, z_star, &z, plot.as_deref(), json),
        Command::Beam(BeamCommand::Score {
            map,
            params,
            scan,
            poses,
            method,
            beam_step,
            exact,
        }) => commands::beam::score(
            &commands::beam::ScoreArgs {
                map: &map,
                params: &params,
                scan: &scan,
                poses: &poses,
                method,
                beam_step,
                exact,
            },
            json,
        ),
        Command::Beam(BeamCommand::Sample {
            map,
            params,
            scan,
            pose,
            seed,
            method,
        }) => commands::beam::sample(&map, &params, &scan, &pose, seed, method),
        Command::Beam(BeamCommand::Learn {
            pairs,
            max_range,
            map,
            carmen,
            scans,
            plot,
            plot_z_star,
        }) => {
            let source = match (&pairs, &map, &carmen) {
                (Some(p), _, _) => commands::beam::LearnSource::Pairs(p),
                (None, Some(m), Some(c)) => commands::beam::LearnSource::Log {
                    map: m,
                    carmen: c,
                    scans,
                },
                _ => {
                    return Err(CliError::Argument {
                        flag: "--pairs".into(),
                        message: "give --pairs F, or --map MAP with --carmen LOG".into(),
                    });
                }
            };
            let plot = plot.as_deref().map(|path| commands::beam::FitPlot {
                path,
                z_star: plot_z_star,
            });
            commands::beam::learn_params(source, max_range, plot, json)
        }
        Command::Features(FeaturesCommand::Likelihood {
            landmarks,
            measurements,
            pose,
            params,
            correspondences,
        }) => commands::features::likelihood(
            &landmarks,
            &measurements,
            &pose,
            &params,
            &correspondences,
            json,
        ),
        Command::Features(FeaturesCommand::Associate {
            landmarks,
            measurements,
            pose,
            params,
            method,
            pose_cov,
        }) => commands::features::associate_cmd(
            &landmarks,
            &measurements,
            &pose,
            &params,
            method,
            pose_cov.as_deref(),
            json,
        ),
        Command::Features(FeaturesCommand::Extract { scan, sigma_range }) => {
            commands::features::extract_cmd(&scan, sigma_range, json)
        }
        Command::Features(FeaturesCommand::SamplePose {
            landmarks,
            measurement,
            landmark,
            params,
            count,
            seed,
        }) => commands::features::sample_pose(
            &landmarks,
            &measurement,
            landmark,
            &params,
            count,
            seed,
        ),
        Command::Map(MapCommand::Build {
            carmen,
            resolution,
            scans,
            max_range,
            out,
        }) => commands::evaluate::map_build(&carmen, resolution, scans, max_range, &out, json),
        Command::Evaluate {
            map,
            carmen,
            scans,
            every,
            beam_step,
            max_range,
            seed,
        } => commands::evaluate::evaluate(
            &commands::evaluate::EvaluateArgs {
                map: &map,
                carmen: &carmen,
                subset: scans,
                every,
                beam_step,
                max_range,
                seed,
            },
            json,
        ),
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
