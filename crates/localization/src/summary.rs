//! What a run's update records add up to: [`RunSummary`], the figures every report of this
//! project quotes (position RMSE, median, updates over 1 m off, time per update), and
//! [`converged_at`], where a global run found the robot for good.

use serde::Serialize;

use crate::replay::UpdateRecord;

/// An update more than this many metres off counts as a divergence.
pub const DIVERGED_M: f64 = 1.0;

/// A run has converged once every later update is within this many metres (nav2's
/// convergence distance).
pub const CONVERGED_M: f64 = crate::NAV2_CONVERGED_DISTANCE;

/// The figures of one run.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RunSummary {
    /// Sensor updates.
    pub updates: usize,
    /// Root mean square position error, metres.
    pub position_rmse_m: f64,
    /// Median position error, metres (the upper median).
    pub position_median_m: f64,
    /// Root mean square heading error, degrees.
    pub heading_rmse_deg: f64,
    /// Share of updates within 0.2 m.
    pub share_within_0_2_m: f64,
    /// Updates more than [`DIVERGED_M`] off (or with no estimate).
    pub divergences: usize,
    /// Milliseconds per update in the motion, sensor and resampling steps.
    pub ms_parts: [f64; 3],
    /// Mean particle count after an update.
    pub particles_mean: f64,
    /// Updates whose likelihood was tempered below `exponent` (annealing).
    pub annealed_updates: usize,
}

impl RunSummary {
    /// The summary of `steps`, the filter's likelihood exponent being `exponent`.
    pub fn of(steps: &[UpdateRecord], exponent: f64) -> Self {
        let n = steps.len().max(1) as f64;
        let errors: Vec<f64> = steps.iter().map(|s| s.error).collect();
        let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / n).sqrt();
        let heading = (steps.iter().map(|s| s.heading_error.powi(2)).sum::<f64>() / n).sqrt();
        Self {
            updates: steps.len(),
            position_rmse_m: rmse,
            position_median_m: median(errors.clone()),
            heading_rmse_deg: heading.to_degrees(),
            share_within_0_2_m: errors.iter().filter(|&&e| e <= 0.2).count() as f64 / n,
            divergences: errors
                .iter()
                .filter(|&&e| e.is_nan() || e > DIVERGED_M)
                .count(),
            ms_parts: std::array::from_fn(|k| {
                steps.iter().map(|s| s.seconds[k]).sum::<f64>() / n * 1e3
            }),
            particles_mean: steps.iter().map(|s| s.particles as f64).sum::<f64>() / n,
            annealed_updates: steps.iter().filter(|s| s.exponent < exponent).count(),
        }
    }

    /// Milliseconds per update, all steps.
    pub fn ms_per_update(&self) -> f64 {
        self.ms_parts.iter().sum()
    }
}

/// The upper median (NaN for none).
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Where a run comes within [`CONVERGED_M`] and stays: the first update (0-based) from which
/// every error is under it; None when the last update is not.
pub fn converged_at(steps: &[UpdateRecord]) -> Option<usize> {
    match steps
        .iter()
        .rposition(|s| s.error.is_nan() || s.error >= CONVERGED_M)
    {
        None if !steps.is_empty() => Some(0),
        None => None,
        Some(k) => (k + 1 < steps.len()).then_some(k + 1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sensor_models_core::Pose2;

    fn record(error: f64) -> UpdateRecord {
        UpdateRecord {
            index: 0,
            timestamp: 0.0,
            estimate: Pose2::new(error, 0.0, 0.0),
            truth: Pose2::IDENTITY,
            error,
            heading_error: 0.0,
            particles: 100,
            seconds: [1e-3, 2e-3, 0.0],
            travelled: 0.0,
            exponent: 1.0,
            log_evidence: 0.0,
            reliability: f64::NAN,
            agreement: f64::NAN,
            spread: f64::NAN,
            cluster_weight: f64::NAN,
            relocalized: 0,
        }
    }

    #[test]
    fn summary_figures_by_hand() {
        let steps: Vec<UpdateRecord> = [3.0, 0.1, 0.4, 0.0].map(record).to_vec();
        let s = RunSummary::of(&steps, 1.0);
        assert!((s.position_rmse_m - (9.17f64 / 4.0).sqrt()).abs() < 1e-12);
        assert_eq!(s.position_median_m, 0.4);
        assert_eq!(s.divergences, 1);
        assert_eq!(s.share_within_0_2_m, 0.5);
        assert!((s.ms_per_update() - 3.0).abs() < 1e-12);
        assert_eq!(converged_at(&steps), Some(1));
        assert_eq!(converged_at(&[record(0.7)]), None);
    }
}
