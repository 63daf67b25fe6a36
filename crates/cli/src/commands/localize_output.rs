//! `localize`'s output: the per-update record, the report, the trajectory CSV and the log the
//! filter ran on.

use std::io::Write;

use serde_json::json;

use sensor_models::core::Pose2;
use sensor_models::localization::motion_learn::MotionFit;
use sensor_models::localization::replay::UpdateRecord;
use sensor_models::localization::summary::{RunSummary, converged_at, median};
use sensor_models::localization::tuning::SelfTuned;
use sensor_models::localization::{ModelKind, ModelSpec};

use crate::error::CliError;

/// The trajectory: TUM by extension, else CSV (the truth and error columns empty without a
/// ground truth).
pub(super) fn write_trajectory(
    path: &std::path::Path,
    steps: &[UpdateRecord],
    has_truth: bool,
) -> Result<(), CliError> {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("tum"))
    {
        return write_tum(path, steps.iter().map(|s| (s.timestamp, s.estimate)));
    }
    let mut text = String::from(
        "update,scan,t,x,y,theta,true_x,true_y,true_theta,error_m,\
         reliability,agreement,spread_m,cluster_weight,relocalized\n",
    );
    // A figure the filter did not compute (no scan matcher) is an empty field.
    let figure = |v: f64, digits: usize| {
        if v.is_finite() {
            format!("{v:.digits$}")
        } else {
            String::new()
        }
    };
    for (k, s) in steps.iter().enumerate() {
        let truth = if has_truth {
            format!(
                "{:.4},{:.4},{:.5},{:.4}",
                s.truth.x, s.truth.y, s.truth.theta, s.error
            )
        } else {
            ",,,".to_string()
        };
        text.push_str(&format!(
            "{k},{},{},{:.4},{:.4},{:.5},{truth},{},{},{},{},{}\n",
            s.index,
            s.timestamp,
            s.estimate.x,
            s.estimate.y,
            s.estimate.theta,
            figure(s.reliability, 4),
            figure(s.agreement, 4),
            figure(s.spread, 4),
            figure(s.cluster_weight, 4),
            s.relocalized,
        ));
    }
    sensor_models::core::write_atomically(path, text.as_bytes()).map_err(|e| CliError::io(path, e))
}

/// The output flags: none may name an input, and the picture is a PNG or an SVG.
pub(super) fn check_outputs(args: &super::localize::LocalizeArgs) -> Result<(), CliError> {
    for out in [
        &args.trajectory,
        &args.truth_trajectory,
        &args.plot,
        &args.write_log,
    ]
    .into_iter()
    .flatten()
    {
        crate::commands::map::refuse_overwriting_inputs(&[&args.map, args.log.path()], out)?;
    }
    if let Some(p) = &args.plot
        && !p
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("png") || e.eq_ignore_ascii_case("svg"))
    {
        return Err(CliError::Argument {
            flag: "--plot".into(),
            message: format!(
                "{}: the picture is a PNG or an SVG (name it .png or .svg)",
                p.display()
            ),
        });
    }
    Ok(())
}

/// Stamped planar poses in TUM's trajectory format, one line each: `t x y z qx qy qz qw`
/// (z = 0, the heading as a rotation about z), written atomically.
pub(super) fn write_tum(
    path: &std::path::Path,
    poses: impl Iterator<Item = (f64, Pose2)>,
) -> Result<(), CliError> {
    let mut text = String::new();
    for (t, p) in poses {
        let (qz, qw) = (0.5 * p.theta).sin_cos();
        text.push_str(&format!(
            "{t:.6} {:.6} {:.6} 0 0 0 {qz:.9} {qw:.9}\n",
            p.x, p.y
        ));
    }
    sensor_models::core::write_atomically(path, text.as_bytes()).map_err(|e| CliError::io(path, e))
}

/// What a `localize` run was, for its report.
pub(super) struct RunFacts<'a> {
    pub(super) model: ModelKind,
    /// The beam model's caster.
    pub(super) method: Option<&'static str>,
    pub(super) exponent: f64,
    pub(super) laser_offset: f64,
    /// Where the logged poses turn (offset, standard error), when they turn.
    pub(super) offset_estimate: Option<(f64, f64)>,
    /// Beams scored of each scan (nav2's max_beams rule).
    pub(super) beams_per_scan: usize,
    /// The filter's alpha1..alpha4.
    pub(super) alphas: [f64; 4],
    /// The odometry scale taken out (`--motion-params`), translation and rotation.
    pub(super) motion_scale: Option<(f64, f64)>,
    /// What `--motion-noise learn` found.
    pub(super) learned: Option<&'a SelfTuned>,
    /// The models the self-tuning chose among, with their log evidence per update.
    pub(super) model_candidates: &'a [(ModelSpec, f64)],
    pub(super) global: bool,
    /// Whether the log has a ground truth (else no error figures).
    pub(super) has_truth: bool,
    pub(super) json: bool,
}

/// The report on stdout: one JSON object with `--json`, else three lines.
pub(super) fn report(facts: &RunFacts<'_>, runs: &[Vec<UpdateRecord>]) {
    let RunFacts {
        model,
        method,
        exponent,
        laser_offset,
        offset_estimate,
        beams_per_scan,
        alphas,
        motion_scale,
        learned,
        model_candidates,
        global,
        has_truth,
        json: as_json,
    } = *facts;
    let s = RunSummary::of(&runs[0], exponent);
    let parts = s.ms_parts;
    let ms = s.ms_per_update();
    let mut out = json!({
        "model": model.name(),
        "method": method,
        "updates": s.updates,
        "beams_per_scan": beams_per_scan,
        "alphas": alphas,
        "odometry_scale_removed": motion_scale.map(|(t, r)| [t, r]),
        "motion_noise_learned": learned.map(|t| t.fits.iter().map(MotionFit::to_json).collect::<Vec<_>>()),
        "model_candidates": (!model_candidates.is_empty()).then(|| model_candidates.iter().map(|(spec, e)| json!({
            "ray_unknown": spec.ray_unknown.name(), "log_evidence_per_update": e,
        })).collect::<Vec<_>>()),
        "motion_noise_starts": learned.map(|t| t.evidence.iter().enumerate().map(|(k, (start, e))| json!({
            "alphas": start, "log_evidence_per_update": e, "kept": k == t.kept,
        })).collect::<Vec<_>>()),
        "position_rmse_m": s.position_rmse_m,
        "position_median_m": s.position_median_m,
        "heading_rmse_deg": s.heading_rmse_deg,
        "share_within_0_2_m": s.share_within_0_2_m,
        "divergences": s.divergences,
        "ms_per_update": ms,
        "ms_per_update_parts": {"motion": parts[0], "sensor": parts[1], "resampling": parts[2]},
        "particles_mean": s.particles_mean,
        "annealed_updates": s.annealed_updates,
        "likelihood_exponent": exponent,
        "laser_offset_m": laser_offset,
        "laser_offset_estimate": offset_estimate
            .map(|(m, se)| json!({"offset_m": m, "standard_error_m": se})),
    });
    if global {
        let ok: Vec<(usize, f64)> = runs
            .iter()
            .filter_map(|r| converged_at(r).map(|k| (k + 1, r[k].travelled)))
            .collect();
        out["global"] = json!({
            "converged_runs": ok.len(),
            "runs": runs.len(),
            "median_updates_to_converge": median(ok.iter().map(|c| c.0 as f64).collect()),
            "median_metres_to_converge": median(ok.iter().map(|c| c.1).collect()),
            "updates_to_converge": runs.iter().map(|r| converged_at(r).map(|k| k + 1)).collect::<Vec<_>>(),
        });
    }
    if !has_truth {
        // Nothing to score against: the trajectory and the reliability are the run's report.
        for key in [
            "position_rmse_m",
            "position_median_m",
            "heading_rmse_deg",
            "share_within_0_2_m",
            "divergences",
            "global",
        ] {
            out[key] = serde_json::Value::Null;
        }
        let flagged = runs[0]
            .iter()
            .filter(|s| s.reliability < sensor_models::localization::FLAGGED_BELOW)
            .count();
        out["flagged_updates"] = json!(flagged);
        out["ground_truth"] = json!(false);
    }
    if as_json {
        outln!("{out}");
        return;
    }
    if has_truth {
        outln!(
            "{} over {} updates: position RMSE {:.3} m (median {:.3} m), heading RMSE {:.2} deg, {:.1}% within 0.2 m, {} updates over 1 m off",
            model.name(),
            s.updates,
            s.position_rmse_m,
            s.position_median_m,
            s.heading_rmse_deg,
            100.0 * s.share_within_0_2_m,
            s.divergences
        );
    } else {
        outln!(
            "{} over {} updates, no ground truth: {} updates flagged (reliability below {})",
            model.name(),
            s.updates,
            out["flagged_updates"],
            sensor_models::localization::FLAGGED_BELOW
        );
    }
    outln!(
        "{ms:.2} ms per update (motion {:.2}, sensor {:.2}, resampling {:.2}), {:.0} particles on average",
        parts[0],
        parts[1],
        parts[2],
        s.particles_mean
    );
    if let Some(t) = learned {
        let fit = t.fit();
        let a = fit.alphas();
        outln!(
            "motion noise learned from the log: alphas {:.4}, {:.4}, {:.4}, {:.4}, odometry scale {:.4}, {:.4} (from alphas {}; --nav2 runs nav2's 0.2)",
            a[0],
            a[1],
            a[2],
            a[3],
            fit.scale.0,
            fit.scale.1,
            t.evidence[t.kept].0
        );
    }
    if let Some(g) = out.get("global") {
        outln!(
            "global: {} of {} runs converged (within 0.5 m for good), median {} updates, {:.1} m travelled",
            g["converged_runs"],
            g["runs"],
            g["median_updates_to_converge"],
            g["median_metres_to_converge"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let _ = std::io::stdout().flush();
}
