//! The one error type of this crate.

use std::path::PathBuf;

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
    /// A scan JSON is not valid JSON or lacks a field.
    #[error("{path}: {message}")]
    Json {
        /// The file (`<input>` for text given in memory).
        path: PathBuf,
        /// The parser's explanation, with line and column.
        message: String,
    },
    /// A field of a scan or of a caster's configuration has an invalid value.
    #[error("{path}: `{field}` = {value}: {reason}")]
    InvalidField {
        /// The file (`<input>` for values given in code).
        path: PathBuf,
        /// The field, e.g. `range_max` or `ranges[3]`.
        field: String,
        /// The value, as text.
        value: String,
        /// What a valid value looks like.
        reason: String,
    },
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
}

pub(crate) fn memory_path() -> PathBuf {
    PathBuf::from("<input>")
}

pub(crate) fn invalid(field: &str, value: impl ToString, reason: &str) -> RaycastError {
    RaycastError::InvalidField {
        path: memory_path(),
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}
