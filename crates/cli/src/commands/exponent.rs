//! `likelihood-exponent`: the exponent on a scan's likelihood that a filter should use, learned
//! from a log's scans at their corrected poses (the composite likelihood's magnitude adjustment,
//! `sensor_models::localization::estimate_likelihood_exponent`).

use std::num::NonZeroUsize;
use std::path::PathBuf;

use serde_json::json;

use sensor_models::localization::nav2::{nav2_beams, read_nav2_params};
use sensor_models::localization::spec::defaults;
use sensor_models::localization::{ScoreSteps, estimate_likelihood_exponent};
use sensor_models::maps::{LoadOptions, load_map};

use crate::args::{self, JsonOutput};
use crate::commands::filter_model::ModelArgs;
use crate::commands::shared::{LogInput, ScanSubset, log_records};
use crate::error::CliError;

/// `likelihood-exponent --map MAP --carmen LOG|--bag BAG --model M [--scans even]`.
#[derive(clap::Args, Debug)]
pub struct ExponentArgs {
    /// The map the log's corrected poses refer to.
    #[arg(long)]
    map: PathBuf,
    /// The log with its true poses (a CARMEN log's corrected poses, or a bag's ground truth).
    #[command(flatten)]
    log: LogInput,
    /// Which scans of the log (default the even ones: learn on them, localize over the whole
    /// log, as docs/evaluation.md does).
    #[arg(long, value_enum, default_value = "even")]
    scans: ScanSubset,
    /// The measurement model and its parameters, as `localize` takes them.
    #[command(flatten)]
    model_args: ModelArgs,
    /// nav2's amcl parameters (the `amcl: ros__parameters:` block), as `localize` reads them:
    /// the laser model, its parameters and max_beams.
    #[arg(long, conflicts_with = "params")]
    nav2_params: Option<PathBuf>,
    /// Beams per scan, evenly spaced: the filter's (default nav2's max_beams, 60).
    #[arg(long)]
    max_beams: Option<NonZeroUsize>,
    /// The finite-difference steps `xy,theta` (metres, radians) of each beam's score.
    #[arg(long, default_value = "0.05,0.01")]
    steps: String,
    #[command(flatten)]
    output: JsonOutput,
}

/// `likelihood-exponent`.
pub fn run(a: &ExponentArgs) -> Result<(), CliError> {
    let v = args::finite_numbers(&a.steps, Some(2)).map_err(|message| CliError::Argument {
        flag: "--steps".into(),
        message,
    })?;
    if !(v[0] > 0.0 && v[1] > 0.0) {
        return Err(CliError::Argument {
            flag: "--steps".into(),
            message: format!("`{}`: steps.xy and steps.theta must be > 0", a.steps),
        });
    }
    let steps = ScoreSteps {
        xy: v[0],
        theta: v[1],
    };
    let nav2 = a.nav2_params.as_deref().map(read_nav2_params).transpose()?;
    let model = a.model_args.resolve(nav2.as_ref())?;
    for w in nav2.iter().flat_map(|n| &n.warnings) {
        eprintln!("sensor-models: warning: {w}");
    }
    let grid = load_map(&a.map, LoadOptions::default())?;
    let (records, max_range) = log_records(&a.log.source()?, None, a.scans)?;
    let Some(first) = records.first() else {
        return Err(CliError::Argument {
            flag: a.log.path().display().to_string(),
            message: "no scans in the subset asked for".into(),
        });
    };
    let spec = a.model_args.spec(
        model,
        nav2.as_ref().zip(a.nav2_params.as_deref()),
        &grid,
        max_range,
        nav2.is_some(),
    )?;
    let built = spec.build(&grid)?;
    let max_beams = a
        .max_beams
        .map(NonZeroUsize::get)
        .or(nav2.as_ref().and_then(|n| n.max_beams))
        .unwrap_or(defaults::MAX_BEAMS);
    let beams = nav2_beams(first.scan.geometry().beam_count(), max_beams);
    let estimate = estimate_likelihood_exponent(
        built.scan_model(),
        records.iter().map(|r| (&r.scan, r.pose)),
        &beams,
        steps,
    )
    .map_err(|source| CliError::Invalid {
        context: format!("{}: likelihood exponent", a.log.path().display()),
        source,
    })?;
    if a.output.json {
        outln!(
            "{}",
            json!({
                "model": model.name(),
                "likelihood_exponent": estimate.exponent,
                "unclamped": estimate.unclamped,
                "inflation": estimate.inflation,
                "scans": estimate.scans,
                "beams": estimate.beams,
                "beams_per_scan": beams.len(),
            })
        );
    } else {
        outln!(
            "likelihood exponent {:.3} for {} with {} beams a scan ({} scans, {} beams scored)",
            estimate.exponent,
            model.name(),
            beams.len(),
            estimate.scans,
            estimate.beams
        );
        outln!(
            "the scan's score varies {:.2}, {:.2} and {:.2} times as much as independent beams allow",
            estimate.inflation[0],
            estimate.inflation[1],
            estimate.inflation[2]
        );
        outln!(
            "use it: localize ... --likelihood-exponent {:.3}",
            estimate.exponent
        );
    }
    Ok(())
}
