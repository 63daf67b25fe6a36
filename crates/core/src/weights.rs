//! Log-space weight arithmetic for particle filters: [`log_sum_exp`], [`normalize_log_weights`],
//! [`effective_sample_size`], [`add_log_likelihoods`].
//!
//! A NaN log-weight is read as `-inf` (zero weight) everywhere here: one bad particle must not
//! wipe out what the filter knows about the others.

/// `ln sum exp(x)`, stable for any inputs: `-inf` and NaN entries count as zero weight; `-inf`
/// for an empty slice or one with no positive weight; `+inf` if an entry is `+inf`.
///
/// ```
/// use sensor_models_core::log_sum_exp;
/// assert!((log_sum_exp(&[-1000.0, -1000.0]) - (-1000.0 + 2f64.ln())).abs() < 1e-9);
/// assert!((log_sum_exp(&[0.0, f64::NAN]) - 0.0).abs() < 1e-12);
/// ```
pub fn log_sum_exp(values: &[f64]) -> f64 {
    let max = values
        .iter()
        .copied()
        .filter(|v| !v.is_nan())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    let sum: f64 = values
        .iter()
        .filter(|v| !v.is_nan())
        .map(|v| (v - max).exp())
        .sum();
    max + sum.ln()
}

/// Normalizes log-weights in place so that `sum exp(w) = 1`; returns the log of the old total
/// (the scan's log evidence when the weights were normalized before the update).
///
/// NaN weights become `-inf` (zero weight) and the rest are normalized among themselves.
/// Log-likelihoods of -1e6 normalize as well as -1: nothing underflows, and no scan is dropped
/// (nav2 resets the weights to uniform when its linear weights underflow). Only when no weight
/// is positive (every entry `-inf` or NaN) do the weights fall back to uniform; the returned
/// `-inf` says so.
///
/// ```
/// use sensor_models_core::normalize_log_weights;
/// let mut w = vec![0.0, f64::NAN, 0.0];
/// normalize_log_weights(&mut w);
/// assert_eq!(w[1], f64::NEG_INFINITY);
/// assert!((w[0] - 0.5f64.ln()).abs() < 1e-12);
/// ```
pub fn normalize_log_weights(log_weights: &mut [f64]) -> f64 {
    for w in log_weights.iter_mut() {
        if w.is_nan() {
            *w = f64::NEG_INFINITY;
        }
    }
    let total = log_sum_exp(log_weights);
    if total.is_finite() {
        for w in log_weights.iter_mut() {
            *w -= total;
        }
    } else if total == f64::INFINITY {
        // Infinite weights share the mass; every finite one gets none.
        let count = log_weights.iter().filter(|w| **w == f64::INFINITY).count();
        let share = -(count as f64).ln();
        for w in log_weights.iter_mut() {
            *w = if *w == f64::INFINITY {
                share
            } else {
                f64::NEG_INFINITY
            };
        }
    } else if !log_weights.is_empty() {
        let uniform = -(log_weights.len() as f64).ln();
        log_weights.fill(uniform);
    }
    total
}

/// The effective sample size `1 / sum w_i^2` of (possibly unnormalized) log-weights; NaN
/// weights count as zero, and a cloud with no positive weight has size 0.
pub fn effective_sample_size(log_weights: &[f64]) -> f64 {
    let total = log_sum_exp(log_weights);
    if !total.is_finite() {
        return 0.0;
    }
    let sum_sq: f64 = log_weights
        .iter()
        .filter(|w| !w.is_nan())
        .map(|w| (2.0 * (w - total)).exp())
        .sum();
    1.0 / sum_sq
}

/// Adds a scan's log-likelihoods to the log-weights, tempered by `exponent` in (0, 1] (the MIT
/// racecar filter's "squash factor": beams are not independent, so a full product is
/// overconfident; `exponent = 1` is the plain Bayes update). A `-inf` log-likelihood gives a
/// `-inf` weight whatever the exponent.
///
/// # Panics
/// If the lengths differ.
pub fn add_log_likelihoods(log_weights: &mut [f64], log_likelihoods: &[f64], exponent: f64) {
    assert_eq!(
        log_weights.len(),
        log_likelihoods.len(),
        "add_log_likelihoods: {} weights but {} log-likelihoods",
        log_weights.len(),
        log_likelihoods.len()
    );
    for (w, &l) in log_weights.iter_mut().zip(log_likelihoods) {
        *w = if l == f64::NEG_INFINITY {
            f64::NEG_INFINITY
        } else {
            *w + exponent * l
        };
    }
}
