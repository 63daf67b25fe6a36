//! Log-space weight helpers on numpy arrays: `log_sum_exp`, `normalize_log_weights`,
//! `effective_sample_size`, `low_variance_resample` (Table 4.4), the same functions the Rust
//! filter uses (NaN is zero weight; nothing underflows).

use numpy::{PyArray1, PyReadonlyArray1, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::SeedableRng;

use crate::arrays;

/// The most indices one call draws (the filter's own particle limit).
const MAX_COUNT: usize = 10_000_000;

/// `ln sum exp(log_weights)`, stable for any inputs (NaN and -inf count as zero weight).
#[pyfunction]
pub fn log_sum_exp(log_weights: PyReadonlyArray1<'_, f64>) -> PyResult<f64> {
    Ok(sm::core::log_sum_exp(arrays::slice1(
        &log_weights,
        "log_weights",
    )?))
}

/// Normalises `log_weights` (float64, writable, C-contiguous) in place so that their
/// exponentials sum to 1, and returns the log of the old total (the scan's evidence when the
/// weights were normalised before the update). NaN becomes -inf; with no positive weight at
/// all the weights become uniform and the return is -inf.
#[pyfunction]
pub fn normalize_log_weights(mut log_weights: PyReadwriteArray1<'_, f64>) -> PyResult<f64> {
    let n = log_weights.len();
    let w = arrays::slice1_mut(&mut log_weights, "log_weights", n)?;
    Ok(sm::core::normalize_log_weights(w))
}

/// `1 / sum w_i^2` of (possibly unnormalised) log-weights.
#[pyfunction]
pub fn effective_sample_size(log_weights: PyReadonlyArray1<'_, f64>) -> PyResult<f64> {
    Ok(sm::core::effective_sample_size(arrays::slice1(
        &log_weights,
        "log_weights",
    )?))
}

/// Table 4.4's low-variance sampler: `count` indices into `log_weights` (default: as many as
/// there are weights), each drawn `floor` or `ceil` of `count * w` times; seeded.
#[pyfunction]
#[pyo3(signature = (log_weights, count = None, seed = 0))]
pub fn low_variance_resample<'py>(
    py: Python<'py>,
    log_weights: PyReadonlyArray1<'py, f64>,
    count: Option<usize>,
    seed: u64,
) -> PyResult<Bound<'py, PyArray1<u64>>> {
    let w = arrays::slice1(&log_weights, "log_weights")?;
    if w.is_empty() {
        return Err(PyValueError::new_err("log_weights is empty"));
    }
    let count = count.unwrap_or(w.len());
    if count == 0 || count > MAX_COUNT {
        return Err(PyValueError::new_err(format!(
            "count must be from 1 to {MAX_COUNT}, got {count}"
        )));
    }
    let total = sm::core::log_sum_exp(w);
    if !total.is_finite() {
        return Err(PyValueError::new_err(format!(
            "log_weights: no finite positive total to resample by (ln total {total})"
        )));
    }
    let linear: Vec<f64> = w
        .iter()
        .map(|&v| if v.is_nan() { 0.0 } else { (v - total).exp() })
        .collect();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let picks = py.detach(|| sm::localization::low_variance_indices(&linear, count, &mut rng));
    Ok(PyArray1::from_vec(
        py,
        picks.into_iter().map(|i| i as u64).collect(),
    ))
}
