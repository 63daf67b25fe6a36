//! `sensor-models log cut`: a kidnapped-robot log made from a log (`localization::cut`); `log
//! to-bag` is in `to_bag`.

use std::path::PathBuf;

use serde_json::json;

use sensor_models::localization::cut::{Cut, cut_log};
use sensor_models::maps::Pose2;

use crate::args::JsonOutput;
use crate::commands::shared::{LogInput, ScanSubset, log_records_noted, write_carmen_log};
use crate::error::CliError;

/// `log ...`.
#[derive(clap::Subcommand, Debug)]
pub enum LogCommand {
    /// Cut scans out of a log, its odometry continuing across each cut: a kidnapped robot.
    Cut(LogCutArgs),
    /// Write a CARMEN log as a ROS 2 bag (MCAP): scans, /tf odometry, the laser's mount on
    /// /tf_static and the corrected poses as a ground-truth topic.
    ToBag(crate::commands::to_bag::ToBagArgs),
}

impl LogCommand {
    /// Runs the subcommand.
    ///
    /// # Errors
    /// As the subcommand.
    pub fn run(&self) -> Result<(), CliError> {
        match self {
            LogCommand::Cut(a) => cut(a),
            LogCommand::ToBag(a) => crate::commands::to_bag::to_bag(a),
        }
    }
}

/// `log cut --carmen LOG --from A --to B [--from A --to B ...] --out OUT`.
#[derive(clap::Args, Debug)]
pub struct LogCutArgs {
    /// The log (its true poses stay the truth; its odometry, or the true poses where it has
    /// none, are the odometry): CARMEN, or a bag with its ground truth.
    #[command(flatten)]
    log: LogInput,
    /// The first scan of a cut (0-based, in the log's order); one per `--to`, in order.
    #[arg(long, required = true)]
    from: Vec<usize>,
    /// The first scan kept after that cut.
    #[arg(long, required = true)]
    to: Vec<usize>,
    /// The log written (CARMEN FLASER lines, `.gz` compressed by name).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    output: JsonOutput,
}

fn cut(a: &LogCutArgs) -> Result<(), CliError> {
    if a.from.len() != a.to.len() {
        return Err(CliError::Argument {
            flag: "--to".into(),
            message: format!(
                "{} --from and {} --to: one --to for each --from",
                a.from.len(),
                a.to.len()
            ),
        });
    }
    crate::commands::map::refuse_overwriting_inputs(&[a.log.path()], &a.out)?;
    let (records, _, notes) = log_records_noted(&a.log.source()?, None, ScanSubset::All)?;
    let odometry: Vec<Pose2> = records
        .iter()
        .map(|r| r.odometry.unwrap_or(r.pose))
        .collect();
    let cuts: Vec<Cut> = a
        .from
        .iter()
        .zip(&a.to)
        .map(|(&from, &to)| Cut { from, to })
        .collect();
    let out = cut_log(&records, &odometry, &cuts).map_err(|e| CliError::Argument {
        flag: "--from/--to".into(),
        message: crate::error::one_line(&e),
    })?;
    for note in notes {
        eprintln!("{note}");
    }
    write_carmen_log(
        &a.out,
        &out.records,
        &out.odometry,
        "log cut: scans cut out, the odometry continuing across each cut, corrected poses kept",
        "--carmen",
    )?;
    let jumps: Vec<_> = out
        .jumps
        .iter()
        .map(|j| {
            json!({
                "from": j.cut.from, "to": j.cut.to, "at": j.at,
                "jump_m": j.jump_m, "travel_m": j.travel_m,
            })
        })
        .collect();
    if a.output.json {
        outln!(
            "{}",
            json!({"scans_in": records.len(), "scans_out": out.records.len(), "cuts": jumps})
        );
        return Ok(());
    }
    outln!(
        "{}: {} of {} scans kept, written to {}",
        a.log.path().display(),
        out.records.len(),
        records.len(),
        a.out.display()
    );
    for j in &out.jumps {
        outln!(
            "cut {}..{}: the robot jumps {:.2} m ({:.2} m of travel cut) before scan {} of the new log",
            j.cut.from,
            j.cut.to,
            j.jump_m,
            j.travel_m,
            j.at
        );
    }
    Ok(())
}
