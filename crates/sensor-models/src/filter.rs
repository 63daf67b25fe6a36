//! What a particle filter calls: [`ScanModel`], and the log-space weight arithmetic that keeps it
//! healthy ([`log_sum_exp`], [`normalize_log_weights`], [`effective_sample_size`],
//! [`add_log_likelihoods`]).

#[cfg(any(feature = "beam", feature = "likelihood-field"))]
use sensor_models_maps::Pose2;
#[cfg(any(feature = "beam", feature = "likelihood-field"))]
use sensor_models_raycast::RangeScan;

/// A range-scan measurement model: the log-likelihood `ln p(z | x, m)` of a scan at a pose (the
/// map is the model's), and of a batch of particles in one call.
///
/// Implemented by the likelihood field and by the beam model over any ray caster
/// ([`BeamScanModel`]).
#[cfg(any(feature = "beam", feature = "likelihood-field"))]
pub trait ScanModel: Send + Sync {
    /// The log-likelihood of beams `beams` of `scan` from robot pose `pose`.
    fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64;

    /// The log-likelihood for every pose, into `out` (same length).
    fn scan_log_likelihoods(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        for (o, p) in out.iter_mut().zip(poses) {
            *o = self.scan_log_likelihood(scan, beams, p);
        }
    }
}

#[cfg(feature = "likelihood-field")]
impl ScanModel for sensor_models_likelihood_field::LikelihoodField {
    fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        sensor_models_likelihood_field::LikelihoodField::scan_log_likelihood(
            self, scan, beams, pose,
        )
    }

    fn scan_log_likelihoods(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        sensor_models_likelihood_field::LikelihoodField::scan_log_likelihoods(
            self, scan, beams, poses, out,
        )
    }
}

/// The beam model over a ray caster of the map, as one [`ScanModel`].
#[cfg(feature = "beam")]
pub struct BeamScanModel {
    /// The beam model and its evaluation.
    pub scorer: sensor_models_beam::BeamScorer,
    /// The caster that gives z*.
    pub caster: Box<dyn sensor_models_raycast::RangeCaster>,
}

#[cfg(feature = "beam")]
impl ScanModel for BeamScanModel {
    fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        self.scorer
            .scan_log_likelihood(self.caster.as_ref(), scan, beams, pose)
    }

    fn scan_log_likelihoods(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        self.scorer
            .scan_log_likelihoods(self.caster.as_ref(), scan, beams, poses, out)
    }
}

/// `ln sum exp(x)`, stable for any finite inputs (-inf entries count as 0 weight); -inf for an
/// empty or all -inf slice.
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    max + values.iter().map(|v| (v - max).exp()).sum::<f64>().ln()
}

/// Normalizes log-weights in place so that `sum exp(w) = 1`; returns the log of the old total
/// (the scan's log evidence when the weights were normalized before the update). Log-likelihoods
/// of -1e6 normalize as well as -1: nothing underflows, and no scan is dropped (nav2 resets the
/// weights to uniform when its linear weights underflow).
pub fn normalize_log_weights(log_weights: &mut [f64]) -> f64 {
    let total = log_sum_exp(log_weights);
    if total.is_finite() {
        for w in log_weights.iter_mut() {
            *w -= total;
        }
    } else if !log_weights.is_empty() {
        // Every weight was 0 (or NaN): fall back to uniform, and say so through the result.
        let uniform = -(log_weights.len() as f64).ln();
        log_weights.fill(uniform);
    }
    total
}

/// The effective sample size `1 / sum w_i^2` of (possibly unnormalized) log-weights.
pub fn effective_sample_size(log_weights: &[f64]) -> f64 {
    let total = log_sum_exp(log_weights);
    if !total.is_finite() {
        return 0.0;
    }
    let sum_sq: f64 = log_weights.iter().map(|w| (2.0 * (w - total)).exp()).sum();
    1.0 / sum_sq
}

/// Adds a scan's log-likelihoods to the log-weights, tempered by `exponent` in (0, 1] (the MIT
/// racecar filter's "squash factor": beams are not independent, so a full product is
/// overconfident; `exponent = 1` is the plain Bayes update).
///
/// # Panics
/// If the lengths differ.
pub fn add_log_likelihoods(log_weights: &mut [f64], log_likelihoods: &[f64], exponent: f64) {
    assert_eq!(
        log_weights.len(),
        log_likelihoods.len(),
        "one log-likelihood per weight"
    );
    for (w, l) in log_weights.iter_mut().zip(log_likelihoods) {
        *w += exponent * l;
    }
}
