//! `sensor-models motion learn`: the odometry motion model (Table 5.6's alpha1..alpha4 and a
//! systematic scale) learned by maximum likelihood from a log's odometry against its corrected
//! poses (`localization::motion_learn`).

use serde_json::json;

use sensor_models::localization::motion_learn::{MotionLearnOptions, learn_motion};
use sensor_models::localization::replay::{
    LaserOffset, OdometrySource, mount_laser, replay_log_odometry,
};
use sensor_models::maps::Pose2;

use crate::args::JsonOutput;
use crate::commands::localize_settings::noise_from_text;
use crate::commands::shared::{LogInput, ScanSubset, log_records_noted};
use crate::error::CliError;

/// `motion ...`.
#[derive(clap::Subcommand, Debug)]
pub enum MotionCommand {
    /// Learn alpha1..alpha4 and the odometry's scale from a log with corrected poses.
    Learn(MotionLearnArgs),
}

impl MotionCommand {
    /// Runs the subcommand.
    ///
    /// # Errors
    /// As the subcommand.
    pub fn run(&self) -> Result<(), CliError> {
        match self {
            MotionCommand::Learn(a) => learn(a),
        }
    }
}

/// `motion learn --carmen LOG|--bag BAG`.
#[derive(clap::Args, Debug)]
pub struct MotionLearnArgs {
    /// The log: a CARMEN log (its corrected poses the truth, its odometry fields the odometry)
    /// or a bag (its ground truth, and its odometry from /tf or --odom-topic).
    #[command(flatten)]
    log: LogInput,
    /// When the log's odometry equals its corrected poses (corrected logs carry no raw
    /// odometry): the noise of the odometry derived from them, alpha1..alpha4, as `localize`
    /// derives it.
    #[arg(
        long,
        default_value = "0.01,0.005,0.01,0.005",
        allow_hyphen_values = true
    )]
    odometry_noise: String,
    /// With derived odometry: its translation and rotation scale.
    #[arg(long, default_value = "1.02,0.98", allow_hyphen_values = true)]
    odometry_drift: String,
    /// The derived odometry's seed (`localize`'s odometry uses its seed + 1).
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The laser's distance ahead of the robot's rotation centre (a number, or `auto`), as
    /// `localize --laser-offset` takes it: the motion is learned at the rotation centre.
    #[arg(long, allow_hyphen_values = true)]
    laser_offset: Option<String>,
    /// Keep the scales at 1 (learn the alphas alone).
    #[arg(long)]
    no_scale: bool,
    #[command(flatten)]
    output: JsonOutput,
}

fn learn(a: &MotionLearnArgs) -> Result<(), CliError> {
    let noise = noise_from_text(&a.odometry_noise, &a.odometry_drift)?;
    let offset = match a.laser_offset.as_deref() {
        None => LaserOffset::Logged,
        Some(text) => text.parse().map_err(|source| CliError::Invalid {
            context: "--laser-offset".into(),
            source,
        })?,
    };
    let (records, _, notes) = log_records_noted(&a.log.source()?, None, ScanSubset::All)?;
    let name = a.log.path().display().to_string();
    let mounted = mount_laser(records, offset, &name)?;
    let (odometry, source) = replay_log_odometry(&mounted.records, &noise, a.seed);
    let truth: Vec<Pose2> = mounted.records.iter().map(|r| r.pose).collect();
    let options = MotionLearnOptions {
        learn_scale: !a.no_scale,
        ..MotionLearnOptions::default()
    };
    let fit = learn_motion(&truth, &odometry, &options).map_err(|e| CliError::Argument {
        flag: name.clone(),
        message: crate::error::one_line(&e),
    })?;
    for note in notes.iter().chain(&mounted.notes) {
        eprintln!("{note}");
    }
    let made = match source {
        OdometrySource::Logged => serde_json::Value::Null,
        OdometrySource::Derived => {
            let m = noise.noise;
            json!({"alphas": [m.alpha1, m.alpha2, m.alpha3, m.alpha4], "scale": [noise.drift.0, noise.drift.1], "seed": a.seed})
        }
    };
    if a.output.json {
        let mut out = fit.to_json();
        out["odometry"] = json!(source);
        out["derived_with"] = made;
        out["laser_offset_m"] = json!(mounted.offset);
        outln!("{out}");
        return Ok(());
    }
    let [a1, a2, a3, a4] = fit.alphas();
    outln!(
        "alphas {a1:.4} {a2:.4} {a3:.4} {a4:.4}, scale {:.4} (translation) {:.4} (rotation), from {} steps ({:.3} nats a step)",
        fit.scale.0,
        fit.scale.1,
        fit.steps,
        fit.log_likelihood_per_step
    );
    if source == OdometrySource::Derived {
        outln!(
            "the log has no raw odometry: learned from odometry derived with noise {} and drift {}",
            a.odometry_noise,
            a.odometry_drift
        );
    }
    Ok(())
}
