//! Checks on numpy arguments: shape and contiguity, with errors that name the argument.

use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sm::core::Pose2;

/// A `ValueError` naming `name` unless the array is C-contiguous (row-major). numpy's
/// `as_slice` also hands out Fortran-ordered data, which read as rows would be transposed.
pub fn require_c_contiguous<'py>(
    array: &impl PyUntypedArrayMethods<'py>,
    name: &str,
) -> PyResult<()> {
    if array.is_c_contiguous() {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!(
            "{name} must be C-contiguous (row-major): use numpy.ascontiguousarray"
        )))
    }
}

/// A C-contiguous 1-D array's data, or a `ValueError` naming `name`.
pub fn slice1<'a, T: numpy::Element>(
    array: &'a PyReadonlyArray1<'_, T>,
    name: &str,
) -> PyResult<&'a [T]> {
    array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))
}

/// A writable C-contiguous 1-D array's data of exactly `len` entries.
pub fn slice1_mut<'a, T: numpy::Element>(
    array: &'a mut PyReadwriteArray1<'_, T>,
    name: &str,
    len: usize,
) -> PyResult<&'a mut [T]> {
    let got = array.len();
    let data = array
        .as_slice_mut()
        .map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))?;
    if got != len {
        return Err(PyValueError::new_err(format!(
            "{name} has {got} entries, expected {len}"
        )));
    }
    Ok(data)
}

/// The rows of an (N, K) C-contiguous array, each converted by `f`; `what` names the columns
/// for the error ("x, y, theta").
pub fn rows<T: numpy::Element + Copy, const K: usize, R>(
    array: &PyReadonlyArray2<'_, T>,
    name: &str,
    what: &str,
    f: impl Fn([T; K]) -> R,
) -> PyResult<Vec<R>> {
    let shape = array.shape();
    if shape[1] != K {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape (N, {K}) ({what} per row), got ({}, {})",
            shape[0], shape[1]
        )));
    }
    require_c_contiguous(&**array, name)?;
    let data = array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name} must be C-contiguous")))?;
    Ok(data
        .chunks_exact(K)
        .map(|r| f(std::array::from_fn(|k| r[k])))
        .collect())
}

/// The rows of an (N, 3) C-contiguous array as poses (x, y, theta), converted by `f`.
pub fn poses<T: numpy::Element + Copy>(
    array: &PyReadonlyArray2<'_, T>,
    name: &str,
    f: impl Fn([T; 3]) -> Pose2,
) -> PyResult<Vec<Pose2>> {
    rows(array, name, "x, y, theta", f)
}

/// A library error as a Python `ValueError`, its one line as the message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A finite pose `(x, y, theta)`, or a `ValueError` naming `name`.
pub fn pose_of(p: (f64, f64, f64), name: &str) -> PyResult<Pose2> {
    if p.0.is_finite() && p.1.is_finite() && p.2.is_finite() {
        Ok(Pose2::new(p.0, p.1, p.2))
    } else {
        Err(PyValueError::new_err(format!(
            "{name} is not finite: {p:?}"
        )))
    }
}

/// Two 1-D arrays of equal length (`z` and `z_star` of the beam model), or a `ValueError`.
pub fn paired<'a, T: numpy::Element>(
    a: &'a PyReadonlyArray1<'_, T>,
    a_name: &str,
    b: &'a PyReadonlyArray1<'_, T>,
    b_name: &str,
) -> PyResult<(&'a [T], &'a [T])> {
    let (x, y) = (slice1(a, a_name)?, slice1(b, b_name)?);
    if x.len() != y.len() {
        return Err(PyValueError::new_err(format!(
            "{a_name} has {} entries, {b_name} {}",
            x.len(),
            y.len()
        )));
    }
    Ok((x, y))
}
