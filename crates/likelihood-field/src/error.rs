//! The one error type of this crate.

use std::path::PathBuf;

/// What went wrong while building, learning or reading a likelihood field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LikelihoodFieldError {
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
    /// A parameter file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A parameter file is not valid JSON or lacks a field.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's explanation.
        message: String,
    },
    /// Learning found too few usable readings.
    #[error("learning needs at least {needed} endpoint distances, found {found}")]
    TooFewReadings {
        /// Readings needed.
        needed: usize,
        /// Readings found.
        found: usize,
    },
    /// A scan or log could not be read.
    #[error(transparent)]
    Scan(#[from] sensor_models_raycast::RaycastError),
}
