//! [`check_scan_model`]: the [`ScanModel`] contract as a check that any model can be run through.

use std::panic::{AssertUnwindSafe, catch_unwind};

use crate::model::ScanModel;
use crate::pose::Pose2;
use crate::scan::{RangeScan, Reading};

/// A way in which a model broke the [`ScanModel`] contract.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("scan model contract: {0}")]
pub struct ContractViolation(pub String);

fn agree(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0)
}

/// Runs a model through every clause of the [`ScanModel`] contract with `scan` at `poses`
/// (give it poses on the map, off the map, and anything else the model should survive).
///
/// Checks: finite poses never score NaN; batches agree with single poses, and the prepared
/// scan with the one-call methods; no beams and only-invalid beams score exactly 0; a pose with
/// a NaN or infinite coordinate scores `-inf` alone and in a batch; a beam index past the scan
/// panics in `prepare`; a batch whose output length differs from its poses panics.
///
/// Panics are caught, so the default panic hook prints their messages to stderr while this runs.
///
/// # Errors
/// The first clause broken, described.
pub fn check_scan_model<M: ScanModel + ?Sized>(
    model: &M,
    scan: &RangeScan,
    poses: &[Pose2],
) -> Result<(), ContractViolation> {
    let fail = |m: String| Err(ContractViolation(m));
    let n = scan.geometry().beam_count();
    let all: Vec<usize> = (0..n).collect();
    let prepared = model.prepare(scan, &all);
    let mut batch = vec![0.0; poses.len()];
    prepared.log_likelihoods(poses, &mut batch);
    let mut direct = vec![0.0; poses.len()];
    model.scan_log_likelihoods(scan, &all, poses, &mut direct);
    for (i, pose) in poses.iter().enumerate() {
        let single = prepared.log_likelihood(pose);
        if pose.is_finite() && single.is_nan() {
            return fail(format!("NaN at the finite pose {pose:?}"));
        }
        if !pose.is_finite() && single != f64::NEG_INFINITY {
            return fail(format!(
                "{single} at the non-finite pose {pose:?}, not -inf"
            ));
        }
        if single == f64::INFINITY {
            return fail(format!("+inf at {pose:?}"));
        }
        if !agree(single, batch[i]) {
            return fail(format!(
                "batch gives {} at {pose:?}, single pose {single}",
                batch[i]
            ));
        }
        let once = model.scan_log_likelihood(scan, &all, pose);
        if !agree(single, once) || !agree(single, direct[i]) {
            return fail(format!(
                "prepared scan gives {single} at {pose:?}, scan_log_likelihood {once}, scan_log_likelihoods {}",
                direct[i]
            ));
        }
    }
    // No beams, and only invalid beams, give exactly zero.
    let invalid: Vec<usize> = (0..n)
        .filter(|&k| scan.reading(k) == Reading::Invalid)
        .collect();
    let empty = model.prepare(scan, &[]);
    let only_invalid = model.prepare(scan, &invalid);
    for pose in poses.iter().filter(|p| p.is_finite()) {
        for (what, p) in [("no beams", &empty), ("only invalid beams", &only_invalid)] {
            let v = p.log_likelihood(pose);
            if v != 0.0 {
                return fail(format!("{what} give {v} at {pose:?}, not 0"));
            }
        }
    }
    // Every non-finite coordinate scores -inf, alone and in a batch.
    let base = poses.first().copied().unwrap_or(Pose2::IDENTITY);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for coordinate in 0..3 {
            let mut pose = base;
            match coordinate {
                0 => pose.x = bad,
                1 => pose.y = bad,
                _ => pose.theta = bad,
            }
            let single = prepared.log_likelihood(&pose);
            let mut out = [0.0; 2];
            prepared.log_likelihoods(&[pose, base], &mut out);
            if single != f64::NEG_INFINITY || out[0] != f64::NEG_INFINITY {
                return fail(format!(
                    "the pose {pose:?} scores {single} (in a batch {}), not -inf",
                    out[0]
                ));
            }
        }
    }
    // Programming errors panic.
    if catch_unwind(AssertUnwindSafe(|| drop(model.prepare(scan, &[n])))).is_ok() {
        return fail(format!(
            "prepare accepted beam index {n} of a {n}-beam scan"
        ));
    }
    let mut short = [0.0; 1];
    if catch_unwind(AssertUnwindSafe(|| {
        prepared.log_likelihoods(&[base, base], &mut short)
    }))
    .is_ok()
    {
        return fail("log_likelihoods accepted 2 poses with 1 output".to_string());
    }
    Ok(())
}
