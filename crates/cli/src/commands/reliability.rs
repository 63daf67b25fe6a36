//! `sensor-models reliability fit`: the reliability's coefficients fitted to the updates of
//! trajectory files with ground truth (`localize --trajectory`), and how well it separates the
//! updates within 0.5 m from those over 1 m off (`localization::Reliability`).

use std::path::{Path, PathBuf};

use serde_json::json;

use sensor_models::core::InvalidValue;
use sensor_models::localization::{
    CalibrationBin, Reliability, ReliabilityFeatures, calibration_table, fit_reliability,
    recalibrate_reliability, roc_auc,
};

use crate::args::JsonOutput;
use crate::error::CliError;

/// `reliability ...`.
#[derive(clap::Subcommand, Debug)]
pub enum ReliabilityCommand {
    /// Fit the reliability to trajectory files and report its separation and calibration.
    Fit(ReliabilityFitArgs),
}

impl ReliabilityCommand {
    /// Runs the subcommand.
    ///
    /// # Errors
    /// As the subcommand.
    pub fn run(&self) -> Result<(), CliError> {
        match self {
            ReliabilityCommand::Fit(a) => fit(a),
        }
    }
}

/// `reliability fit --trajectory A.csv [B.csv ...]`.
#[derive(clap::Args, Debug)]
pub struct ReliabilityFitArgs {
    /// Trajectory files of `localize --trajectory` (their `error_m`, `agreement`, `spread_m`
    /// and `cluster_weight` columns; updates without features are skipped).
    #[arg(long, required = true, num_args = 1..)]
    trajectory: Vec<PathBuf>,
    /// The coefficients to judge and recalibrate, `INTERCEPT,AGREEMENT,LOG_SPREAD,
    /// CLUSTER_WEIGHT` (default: the library's, `Reliability::default`).
    #[arg(long, allow_hyphen_values = true)]
    base: Option<String>,
    #[command(flatten)]
    output: JsonOutput,
}

/// Each update's features and position error, metres.
fn read_updates(path: &Path) -> Result<Vec<(ReliabilityFeatures, f64)>, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or("").split(',').collect();
    let column = |name: &'static str| {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| CliError::Invalid {
                context: path.display().to_string(),
                source: InvalidValue::new(
                    "header",
                    header.join(","),
                    format!("has no `{name}` column (a trajectory of `localize --trajectory`?)"),
                ),
            })
    };
    let cols = [
        column("error_m")?,
        column("agreement")?,
        column("spread_m")?,
        column("cluster_weight")?,
    ];
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let fields: Vec<&str> = line.split(',').collect();
        let value = |c: usize| fields.get(c).copied().unwrap_or("");
        if cols[1..].iter().any(|&c| value(c).is_empty()) {
            continue;
        }
        let mut v = [0.0; 4];
        for (slot, &c) in v.iter_mut().zip(&cols) {
            *slot = value(c)
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| CliError::Invalid {
                    context: path.display().to_string(),
                    source: InvalidValue::new(
                        "row",
                        format!("{} ({})", k + 2, value(c)),
                        "is not a finite number",
                    ),
                })?;
        }
        let features = ReliabilityFeatures {
            agreement: v[1],
            spread: v[2],
            cluster_weight: v[3],
        };
        out.push((features, v[0]));
    }
    Ok(out)
}

/// The AUC over updates within 0.5 m against those over 1 m off, and the calibration table
/// over every update, of `reliability`.
fn judge(
    reliability: &Reliability,
    updates: &[(ReliabilityFeatures, f64)],
) -> (f64, Vec<CalibrationBin>) {
    let separated: Vec<&(ReliabilityFeatures, f64)> =
        updates.iter().filter(|u| u.1 < 0.5 || u.1 > 1.0).collect();
    let scores: Vec<f64> = separated
        .iter()
        .map(|u| reliability.probability(&u.0))
        .collect();
    let labels: Vec<bool> = separated.iter().map(|u| u.1 < 0.5).collect();
    let predicted: Vec<f64> = updates
        .iter()
        .map(|u| reliability.probability(&u.0))
        .collect();
    let within: Vec<bool> = updates.iter().map(|u| u.1 < 0.5).collect();
    (
        roc_auc(&scores, &labels),
        calibration_table(&predicted, &within, 10),
    )
}

fn fit(a: &ReliabilityFitArgs) -> Result<(), CliError> {
    let mut updates = Vec::new();
    for path in &a.trajectory {
        updates.extend(read_updates(path)?);
    }
    let samples: Vec<(ReliabilityFeatures, bool)> =
        updates.iter().map(|(f, e)| (*f, *e < 0.5)).collect();
    let fitted = fit_reliability(&samples).map_err(|source| CliError::Invalid {
        context: "--trajectory".into(),
        source,
    })?;
    let base = match &a.base {
        Some(text) => base_of(text)?,
        None => Reliability::default(),
    };
    let recalibrated =
        recalibrate_reliability(&base, &samples).map_err(|source| CliError::Invalid {
            context: "--trajectory".into(),
            source,
        })?;
    let (auc_fitted, table_fitted) = judge(&fitted, &updates);
    let (auc_base, table_base) = judge(&base, &updates);
    let (auc_recalibrated, table_recalibrated) = judge(&recalibrated, &updates);
    let within = samples.iter().filter(|s| s.1).count();
    let over = updates.iter().filter(|u| u.1 > 1.0).count();
    if a.output.json {
        outln!(
            "{}",
            json!({
                "updates": updates.len(), "within_0_5_m": within, "over_1_m": over,
                "fitted": fitted, "fitted_auc": auc_fitted, "fitted_calibration": table_fitted,
                "base": base, "base_auc": auc_base, "base_calibration": table_base,
                "recalibrated": recalibrated, "recalibrated_auc": auc_recalibrated,
                "recalibrated_calibration": table_recalibrated,
            })
        );
        return Ok(());
    }
    outln!(
        "{} updates: {within} within 0.5 m, {over} over 1 m off",
        updates.len()
    );
    for (name, r, auc, table) in [
        ("fitted", &fitted, auc_fitted, &table_fitted),
        (
            if a.base.is_some() {
                "base"
            } else {
                "base (the default)"
            },
            &base,
            auc_base,
            &table_base,
        ),
        (
            "base recalibrated",
            &recalibrated,
            auc_recalibrated,
            &table_recalibrated,
        ),
    ] {
        outln!(
            "{name}: intercept {:.3}, agreement {:.3}, log_spread {:.3}, cluster_weight {:.3}; AUC {:.4}",
            r.intercept,
            r.agreement,
            r.log_spread,
            r.cluster_weight,
            auc
        );
        for bin in table {
            outln!(
                "  predicted {:.1}-{:.1}: {} updates, mean {:.3}, observed within 0.5 m {:.3}",
                bin.from,
                bin.to,
                bin.updates,
                bin.predicted,
                bin.observed
            );
        }
    }
    Ok(())
}

/// `--base`: four finite coefficients.
fn base_of(text: &str) -> Result<Reliability, CliError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .ok()
        .filter(|v: &Vec<f64>| v.len() == 4 && v.iter().all(|x| x.is_finite()))
        .ok_or_else(|| CliError::Argument {
            flag: "--base".into(),
            message: format!(
                "`{text}` is not INTERCEPT,AGREEMENT,LOG_SPREAD,CLUSTER_WEIGHT (four finite numbers)"
            ),
        })?;
    Ok(Reliability {
        intercept: v[0],
        agreement: v[1],
        log_spread: v[2],
        cluster_weight: v[3],
    })
}
