//! `sensor-models`: the command line of the sensor-models workspace.
//!
//! `sensor-models <group> <command> ... [--json]`: with `--json` a command prints one JSON object
//! on stdout, without it a summary for a person. Bad input exits with status 2 and one line on
//! stderr naming the file or the flag and what is wrong. docs/cli.md documents every command.
//!
//! Each command's flags are a `clap::Args` struct next to its code in `commands/`; this file
//! only names the groups and reports errors.

#[macro_use]
mod output;
mod args;
mod commands;
mod error;
mod input;
mod render;

use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

use crate::error::{CliError, one_line};

/// Probabilistic robot measurement models (Probabilistic Robotics, ch. 6).
#[derive(Parser, Debug)]
#[command(name = "sensor-models", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Maps: inspect, convert, query the distance field, build from a log.
    #[command(subcommand)]
    Map(commands::map::MapCommand),
    /// Expected ranges from poses: the distance along each heading to the first obstacle.
    Raycast(commands::raycast::RaycastArgs),
    /// The beam model (Table 6.1): density, score, sample, learn (Table 6.2).
    #[command(subcommand)]
    Beam(commands::beam::BeamCommand),
    /// Landmark models (Tables 6.4, 6.5): likelihood, data association, pose sampling.
    #[command(subcommand)]
    Features(commands::features::FeaturesCommand),
    /// The likelihood field model (Table 6.3): score scans, learn parameters.
    #[command(subcommand)]
    LikelihoodField(commands::likelihood_field::LikelihoodFieldCommand),
    /// The odometry motion model (Tables 5.5, 5.6): learn alpha1..alpha4 and a scale.
    #[command(subcommand)]
    Motion(commands::motion::MotionCommand),
    /// Logs: cut scans out of a CARMEN log (a kidnapped robot).
    #[command(subcommand)]
    Log(commands::log::LogCommand),
    /// The filter's reliability (the probability that its estimate is within 0.5 m): fit it to
    /// trajectories with ground truth, and see how well it separates and how calibrated it is.
    #[command(subcommand)]
    Reliability(commands::reliability::ReliabilityCommand),
    /// Every model scored on real scans: discrimination, localization, predictive fit, time.
    Evaluate(commands::evaluate::EvaluateArgs),
    /// Monte Carlo localization over a CARMEN log with any model, against its corrected poses.
    Localize(Box<commands::localize::LocalizeArgs>),
    /// The exponent on a scan's likelihood for `localize`, learned from a log at its corrected
    /// poses (how far the beams are from independent).
    LikelihoodExponent(Box<commands::exponent::ExponentArgs>),
    /// The main job on the built-in office map: writes pictures and prints a summary.
    Demo(commands::demo::DemoArgs),
    /// The interactive simulation: a local web page over every model (Ctrl-C stops).
    Serve(commands::serve::ServeArgs),
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Map(c) => c.run(),
        Command::Raycast(a) => commands::raycast::run(&a),
        Command::Beam(c) => c.run(),
        Command::Features(c) => c.run(),
        Command::LikelihoodField(c) => c.run(),
        Command::Motion(c) => c.run(),
        Command::Log(c) => c.run(),
        Command::Reliability(c) => c.run(),
        Command::Evaluate(a) => commands::evaluate::evaluate(&a),
        Command::Localize(a) => commands::localize::localize(&a),
        Command::LikelihoodExponent(a) => commands::exponent::run(&a),
        Command::Demo(a) => commands::demo::run(&a),
        Command::Serve(a) => commands::serve::run(&a),
    }
}

/// The command line's grammar, with negative numbers accepted as values of every flag
/// (`--z-star -1`, `--pose -2,1,0`) in every subcommand.
fn grammar() -> clap::Command {
    fn negatives(command: clap::Command) -> clap::Command {
        command
            .allow_negative_numbers(true)
            .mut_subcommands(negatives)
    }
    negatives(Cli::command())
}

fn main() -> ExitCode {
    let cli = match grammar()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m))
    {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version: print them, succeed.
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            // clap says what is wrong and names the flag before its usage lines, which are one
            // `--help` away: one line of that.
            let text = e.render().to_string();
            let what: Vec<&str> = text
                .lines()
                .take_while(|l| !l.starts_with("Usage:"))
                .map(str::trim)
                .filter(|l| {
                    !l.is_empty()
                        && !l.starts_with("tip:")
                        && !l.starts_with("For more information")
                })
                .collect();
            let line = what.join(" ");
            let line = line.strip_prefix("error: ").unwrap_or(&line);
            eprintln!("sensor-models: {line} (see --help)");
            return ExitCode::from(2);
        }
    };
    let result = run(cli);
    let written = output::finish();
    match (result, written) {
        (Err(e), _) => {
            eprintln!("sensor-models: {}", one_line(&e));
            ExitCode::from(2)
        }
        // A reader that stopped early (`| head -1`) is not an error.
        (Ok(()), Err(e)) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
        (Ok(()), Err(e)) => {
            eprintln!("sensor-models: stdout: {e}");
            ExitCode::from(2)
        }
        (Ok(()), Ok(())) => ExitCode::SUCCESS,
    }
}
