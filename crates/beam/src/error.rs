//! The one error type of this crate.

use sensor_models_core::{FileError, InvalidValue, JsonError};

/// What went wrong with beam model parameters, data or learning.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BeamError {
    /// A parameter has an invalid value (no file: the caller adds the file or flag).
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A parameter file could not be read or is not valid.
    #[error(transparent)]
    File(#[from] FileError),
    /// Parameter text is not valid.
    #[error(transparent)]
    Json(#[from] JsonError),
    /// Learning got too few usable pairs.
    #[error("learning needs at least {needed} (z, z*) pairs, found {found}")]
    TooFewPairs {
        /// Pairs needed.
        needed: usize,
        /// Pairs found.
        found: usize,
    },
}
