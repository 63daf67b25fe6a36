//! The one error type of this crate.

use std::path::PathBuf;

/// What went wrong with landmark parameters or measurements.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A parameter has an invalid value.
    #[error("{path}: `{field}` = {value}: {reason}")]
    InvalidParameter {
        /// The parameter file (`<input>` for values given in code).
        path: PathBuf,
        /// The parameter.
        field: &'static str,
        /// Its value, as text.
        value: String,
        /// What a valid value looks like.
        reason: String,
    },
    /// A file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file is malformed.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's explanation.
        message: String,
    },
    /// A covariance is not symmetric positive (semi-)definite where it must be.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
}
