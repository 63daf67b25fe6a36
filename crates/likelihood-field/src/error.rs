//! The one error type of this crate.

use sensor_models_core::{FileError, InvalidValue, JsonError};

/// What went wrong while building, learning or reading a likelihood field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LikelihoodFieldError {
    /// A parameter has an invalid value (no file: the caller adds the file or flag).
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A parameter file could not be read or is not valid.
    #[error(transparent)]
    File(#[from] FileError),
    /// Parameter text is not valid.
    #[error(transparent)]
    Json(#[from] JsonError),
    /// Learning found too few usable readings.
    #[error("learning needs at least {needed} endpoint distances, found {found}")]
    TooFewReadings {
        /// Readings needed.
        needed: usize,
        /// Readings found.
        found: usize,
    },
}
