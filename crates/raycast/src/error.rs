//! The one error type of this crate.

use std::path::PathBuf;

use sensor_models_core::{FileError, InvalidValue};

/// What went wrong while reading a scan or building a caster.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RaycastError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A scan file could not be read or is not a valid scan.
    #[error(transparent)]
    File(#[from] FileError),
    /// A value given to a caster, a scan or the map builder is out of range (no file: the caller
    /// adds the file or flag it came from).
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A line of a CARMEN log is malformed.
    #[error("{path}:{line}: {message}")]
    LogLine {
        /// The log file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// A lookup table would need more memory than the budget allows; nothing was allocated.
    #[error(
        "a lookup table of {width} x {height} cells x {bins} heading bins needs {bytes} bytes, over the budget of {budget} bytes"
    )]
    OverBudget {
        /// Grid width.
        width: usize,
        /// Grid height.
        height: usize,
        /// Heading bins.
        bins: usize,
        /// Bytes the table would need.
        bytes: u64,
        /// The caller's budget.
        budget: u64,
    },
    /// Reading this file needs a cargo feature this build was compiled without.
    #[error("{path}: reading this file needs the crate feature `{feature}`")]
    FeatureDisabled {
        /// The file.
        path: PathBuf,
        /// The feature to turn on.
        feature: &'static str,
    },
}

pub(crate) fn invalid(field: &str, value: impl ToString, reason: &str) -> RaycastError {
    RaycastError::Invalid(InvalidValue::new(field, value, reason))
}
