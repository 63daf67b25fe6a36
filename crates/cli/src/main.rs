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

use crate::error::{CliError, one_line};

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
