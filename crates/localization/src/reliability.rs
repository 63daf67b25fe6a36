//! Whether the filter's estimate can be trusted: [`Reliability`], the probability that the
//! estimate is within 0.5 m of the truth, from what the filter sees at each update
//! ([`ReliabilityFeatures`]); and the measures it is judged by ([`roc_auc`],
//! [`calibration_table`]).
//!
//! The probability is a logistic regression on three features: the share of the scan's beams
//! that agree with the map at the estimate (as Akai's reliability estimation counts aligned
//! beams), the spread of the estimate's cluster, and the share of the cloud's weight in that
//! cluster. Its default coefficients were fitted ([`fit_reliability`]) to the updates of runs on
//! logs with ground truth, kidnapped and not: `sensor-models reliability fit` makes them from
//! trajectory files (docs/evaluation.md).

use sensor_models_core::InvalidValue;
use serde::{Deserialize, Serialize};

/// What the filter sees of its own state after an update.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityFeatures {
    /// The share of the scan's valid beams whose endpoint at the estimate lies near an obstacle
    /// ([`ScanMatcher::agreement`](crate::ScanMatcher::agreement)).
    pub agreement: f64,
    /// `sqrt(var x + var y)` of the estimate's cluster, metres.
    pub spread: f64,
    /// The share of the cloud's weight in the estimate's cluster.
    pub cluster_weight: f64,
}

impl ReliabilityFeatures {
    /// The regression's inputs: 1, agreement, ln(spread + 1 cm), cluster weight.
    fn inputs(&self) -> [f64; 4] {
        let spread = if self.spread.is_finite() {
            self.spread.max(0.0)
        } else {
            1e3
        };
        [
            1.0,
            self.agreement.clamp(0.0, 1.0),
            (spread + 0.01).ln(),
            self.cluster_weight.clamp(0.0, 1.0),
        ]
    }
}

/// The probability that an estimate is within 0.5 m of the truth:
/// `1 / (1 + exp(-(intercept + agreement a + log_spread ln(s + 0.01) + cluster_weight w)))`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reliability {
    /// The constant.
    pub intercept: f64,
    /// On the share of agreeing beams.
    pub agreement: f64,
    /// On ln of the cluster's spread (metres, plus 1 cm).
    pub log_spread: f64,
    /// On the cluster's share of the weight.
    pub cluster_weight: f64,
}

impl Default for Reliability {
    /// Fitted in two stages to runs on logs with ground truth (docs/evaluation.md, "Knowing when
    /// it is lost"). The direction (the features' relative weights) was fitted to ten runs
    /// without relocalization, where the filter stays lost long enough to show what being lost
    /// looks like; the scale and offset were then fitted (Platt scaling: a logistic regression
    /// on that one score) to 130 runs with relocalization on kidnapped and uncut logs, so that
    /// the number is the share of such updates within 0.5 m. A filter that relocalizes is
    /// rarely lost for long, so most updates it calls 0.9 are in fact fine: hence the high
    /// [`FLAGGED_BELOW`].
    fn default() -> Self {
        Self {
            intercept: -19.15,
            agreement: 8.202,
            log_spread: -0.6994,
            cluster_weight: 16.53,
        }
    }
}

/// An update whose reliability is below this is flagged as possibly lost: the relocalization
/// searches the map ([`Relocalization::below`](crate::Relocalization::below)'s default), the
/// self-tuning leaves it out of its fit, `localize --plot` marks it. On the default
/// [`Reliability`]'s scale, one update in 60 of those this low is over 0.5 m off; a search costs
/// a fraction of a second, staying lost costs the run.
pub const FLAGGED_BELOW: f64 = 0.984;

impl Reliability {
    fn coefficients(&self) -> [f64; 4] {
        [
            self.intercept,
            self.agreement,
            self.log_spread,
            self.cluster_weight,
        ]
    }

    /// The probability for `features`.
    pub fn probability(&self, features: &ReliabilityFeatures) -> f64 {
        let x = features.inputs();
        let z: f64 = self.coefficients().iter().zip(&x).map(|(b, x)| b * x).sum();
        1.0 / (1.0 + (-z).exp())
    }
}

/// Fits the logistic regression to labelled updates (`true`: within 0.5 m) by Newton's method
/// (iteratively reweighted least squares) with a small ridge that keeps separable data finite.
///
/// # Errors
/// Fewer than 10 samples, or only one label among them.
pub fn fit_reliability(
    samples: &[(ReliabilityFeatures, bool)],
) -> Result<Reliability, InvalidValue> {
    check_labels(samples)?;
    let inputs: Vec<[f64; 4]> = samples.iter().map(|s| s.0.inputs()).collect();
    let labels: Vec<bool> = samples.iter().map(|s| s.1).collect();
    let beta = fit_logistic(&inputs, &labels);
    Ok(Reliability {
        intercept: beta[0],
        agreement: beta[1],
        log_spread: beta[2],
        cluster_weight: beta[3],
    })
}

/// `base` recalibrated to labelled updates (Platt scaling): the logistic regression of the
/// labels on `base`'s own score `z` (its log odds), `a z + b`, folded back into coefficients.
/// The order of the updates (and so the AUC) stays `base`'s; the probabilities become the
/// shares observed. How the default was made: the direction from runs where lost filters
/// stayed lost, the scale from runs with relocalization.
///
/// # Errors
/// As [`fit_reliability`].
pub fn recalibrate_reliability(
    base: &Reliability,
    samples: &[(ReliabilityFeatures, bool)],
) -> Result<Reliability, InvalidValue> {
    check_labels(samples)?;
    let b = base.coefficients();
    let inputs: Vec<[f64; 2]> = samples
        .iter()
        .map(|s| {
            let z: f64 = b.iter().zip(&s.0.inputs()).map(|(b, x)| b * x).sum();
            [1.0, z]
        })
        .collect();
    let labels: Vec<bool> = samples.iter().map(|s| s.1).collect();
    let [offset, scale] = fit_logistic(&inputs, &labels);
    Ok(Reliability {
        intercept: scale * base.intercept + offset,
        agreement: scale * base.agreement,
        log_spread: scale * base.log_spread,
        cluster_weight: scale * base.cluster_weight,
    })
}

fn check_labels(samples: &[(ReliabilityFeatures, bool)]) -> Result<(), InvalidValue> {
    let positives = samples.iter().filter(|s| s.1).count();
    if samples.len() < 10 || positives == 0 || positives == samples.len() {
        return Err(InvalidValue::new(
            "samples",
            format!("{} ({positives} within 0.5 m)", samples.len()),
            "need at least 10 updates, some within 0.5 m and some not",
        ));
    }
    Ok(())
}

/// The coefficients of `P(label) = 1 / (1 + exp(-beta . x))` by Newton's method with a small
/// ridge.
fn fit_logistic<const N: usize>(inputs: &[[f64; N]], labels: &[bool]) -> [f64; N] {
    let mut beta = [0.0; N];
    for _ in 0..50 {
        let mut hessian = [[0.0; N]; N];
        let mut gradient = [0.0; N];
        for (x, label) in inputs.iter().zip(labels) {
            let z: f64 = beta.iter().zip(x).map(|(b, x)| b * x).sum();
            let p = 1.0 / (1.0 + (-z).exp());
            let y = if *label { 1.0 } else { 0.0 };
            let w = (p * (1.0 - p)).max(1e-12);
            for i in 0..N {
                gradient[i] += (y - p) * x[i];
                for j in 0..N {
                    hessian[i][j] += w * x[i] * x[j];
                }
            }
        }
        let ridge = 1e-3 * inputs.len() as f64 * 1e-3;
        for i in 0..N {
            gradient[i] -= ridge * beta[i];
            hessian[i][i] += ridge;
        }
        let Some(step) = solve(hessian, gradient) else {
            break;
        };
        let size: f64 = step.iter().map(|s| s.abs()).sum();
        for i in 0..N {
            beta[i] += step[i];
        }
        if size < 1e-9 {
            break;
        }
    }
    beta
}

/// Solves `a x = b` by Gaussian elimination with partial pivoting (None when singular).
fn solve<const N: usize>(mut a: [[f64; N]; N], mut b: [f64; N]) -> Option<[f64; N]> {
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-300 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col];
        for row in col + 1..N {
            let f = a[row][col] / pivot_row[col];
            for (x, p) in a[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

/// The area under the ROC curve of `scores` for telling `true` labels from `false` ones: the
/// probability that a random positive scores above a random negative (ties count half). NaN
/// without both labels.
pub fn roc_auc(scores: &[f64], labels: &[bool]) -> f64 {
    let mut order: Vec<(f64, bool)> = scores.iter().copied().zip(labels.iter().copied()).collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0));
    let positives = order.iter().filter(|o| o.1).count() as f64;
    let negatives = order.len() as f64 - positives;
    if positives == 0.0 || negatives == 0.0 {
        return f64::NAN;
    }
    // The Mann-Whitney U over ranks, tied scores sharing their mean rank.
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j < order.len() && order[j].0 == order[i].0 {
            j += 1;
        }
        let mean_rank = (i + j + 1) as f64 / 2.0;
        rank_sum += mean_rank * order[i..j].iter().filter(|o| o.1).count() as f64;
        i = j;
    }
    (rank_sum - positives * (positives + 1.0) / 2.0) / (positives * negatives)
}

/// One bin of a calibration table: the updates whose predicted probability fell in
/// `[from, to)`, and the share of them that were within 0.5 m.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct CalibrationBin {
    /// The bin's lower edge.
    pub from: f64,
    /// Its upper edge (the last bin includes 1).
    pub to: f64,
    /// Updates in it.
    pub updates: usize,
    /// Their mean predicted probability.
    pub predicted: f64,
    /// The share of them within 0.5 m.
    pub observed: f64,
}

/// Predicted against observed in `bins` equal bins of [0, 1] (empty bins left out).
pub fn calibration_table(predicted: &[f64], labels: &[bool], bins: usize) -> Vec<CalibrationBin> {
    let bins = bins.max(1);
    let mut sums = vec![(0usize, 0.0, 0usize); bins];
    for (p, l) in predicted.iter().zip(labels) {
        let b = ((p * bins as f64) as usize).min(bins - 1);
        sums[b].0 += 1;
        sums[b].1 += p;
        sums[b].2 += usize::from(*l);
    }
    sums.iter()
        .enumerate()
        .filter(|(_, s)| s.0 > 0)
        .map(|(b, s)| CalibrationBin {
            from: b as f64 / bins as f64,
            to: (b + 1) as f64 / bins as f64,
            updates: s.0,
            predicted: s.1 / s.0 as f64,
            observed: s.2 as f64 / s.0 as f64,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    /// 20,000 random features, each labelled by a draw from `truth`'s probability.
    fn labelled_samples(truth: &Reliability, seed: u64) -> Vec<(ReliabilityFeatures, bool)> {
        let mut rng = StdRng::seed_from_u64(seed);
        (0..20_000)
            .map(|_| {
                let f = ReliabilityFeatures {
                    agreement: rng.random_range(0.0..1.0),
                    spread: (rng.random_range(-4.0..1.0f64)).exp(),
                    cluster_weight: rng.random_range(0.2..1.0),
                };
                (f, rng.random_range(0.0..1.0) < truth.probability(&f))
            })
            .collect()
    }

    #[test]
    fn the_fit_recovers_the_coefficients_that_made_the_labels() {
        let truth = Reliability {
            intercept: -3.0,
            agreement: 6.0,
            log_spread: -0.7,
            cluster_weight: 1.5,
        };
        let samples = labelled_samples(&truth, 3);
        let fit = fit_reliability(&samples).unwrap();
        for (a, b, tol) in [
            (fit.intercept, truth.intercept, 0.4),
            (fit.agreement, truth.agreement, 0.4),
            (fit.log_spread, truth.log_spread, 0.1),
            (fit.cluster_weight, truth.cluster_weight, 0.4),
        ] {
            assert!((a - b).abs() < tol, "{fit:?}");
        }
        // Calibrated: in each bin the observed share is near the predicted mean.
        let p: Vec<f64> = samples.iter().map(|s| fit.probability(&s.0)).collect();
        let y: Vec<bool> = samples.iter().map(|s| s.1).collect();
        for bin in calibration_table(&p, &y, 10) {
            if bin.updates > 500 {
                assert!((bin.predicted - bin.observed).abs() < 0.05, "{bin:?}");
            }
        }
    }

    #[test]
    fn recalibration_recovers_the_scale_and_offset_and_keeps_the_order() {
        // Labels drawn from 0.4 x the base's score + 2: recalibrated, the base becomes that.
        let base = Reliability {
            intercept: -10.0,
            agreement: 10.0,
            log_spread: -1.0,
            cluster_weight: 5.0,
        };
        let truth = Reliability {
            intercept: 0.4 * base.intercept + 2.0,
            agreement: 0.4 * base.agreement,
            log_spread: 0.4 * base.log_spread,
            cluster_weight: 0.4 * base.cluster_weight,
        };
        let samples = labelled_samples(&truth, 8);
        let r = recalibrate_reliability(&base, &samples).unwrap();
        let scale = r.agreement / base.agreement;
        assert!((scale - 0.4).abs() < 0.03, "{r:?}");
        assert!(
            (r.intercept - scale * base.intercept - 2.0).abs() < 0.3,
            "{r:?}"
        );
        assert!((r.log_spread / base.log_spread - scale).abs() < 1e-9);
        assert!((r.cluster_weight / base.cluster_weight - scale).abs() < 1e-9);
        let p: Vec<f64> = samples.iter().map(|s| r.probability(&s.0)).collect();
        let q: Vec<f64> = samples.iter().map(|s| base.probability(&s.0)).collect();
        let y: Vec<bool> = samples.iter().map(|s| s.1).collect();
        assert!((roc_auc(&p, &y) - roc_auc(&q, &y)).abs() < 1e-12);
    }

    #[test]
    fn auc_is_the_share_of_ordered_pairs() {
        // Brute force over all pairs against the rank formula.
        let mut rng = StdRng::seed_from_u64(5);
        let scores: Vec<f64> = (0..300)
            .map(|_| (rng.random_range(0..20) as f64) / 4.0)
            .collect();
        let labels: Vec<bool> = scores
            .iter()
            .map(|s| rng.random_range(0.0..5.0) < *s)
            .collect();
        let mut pairs = 0.0;
        let mut wins = 0.0;
        for (s, l) in scores.iter().zip(&labels) {
            for (t, m) in scores.iter().zip(&labels) {
                if *l && !*m {
                    pairs += 1.0;
                    wins += if s > t {
                        1.0
                    } else if s == t {
                        0.5
                    } else {
                        0.0
                    };
                }
            }
        }
        assert!((roc_auc(&scores, &labels) - wins / pairs).abs() < 1e-12);
        assert_eq!(roc_auc(&[0.0, 1.0], &[false, true]), 1.0);
        assert!(roc_auc(&[0.0, 1.0], &[true, true]).is_nan());
    }

    #[test]
    fn one_label_only_is_refused() {
        let f = ReliabilityFeatures {
            agreement: 0.9,
            spread: 0.1,
            cluster_weight: 1.0,
        };
        assert!(fit_reliability(&vec![(f, true); 50]).is_err());
        assert!(fit_reliability(&[(f, true), (f, false)]).is_err());
    }
}
