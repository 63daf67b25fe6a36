//! The one error type of this crate.

use sensor_models_core::{FileError, InvalidValue};

/// What went wrong with landmark parameters or measurements.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FeatureError {
    /// A parameter has an invalid value (no file: the caller adds the file or flag).
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
    /// A parameter file could not be read or is not valid.
    #[error(transparent)]
    File(#[from] FileError),
    /// A covariance is not symmetric positive (semi-)definite where it must be.
    #[error("{what} is not positive definite")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
    },
}
