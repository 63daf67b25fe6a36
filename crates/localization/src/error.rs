//! The localization crate's error.

use std::path::PathBuf;

use sensor_models_core::InvalidValue;

/// Everything that makes building a filter, reading nav2's parameters or replaying a log fail.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum LocalizationError {
    /// A setting is out of range; `context` names where it came from (a spec field, a nav2
    /// parameter, a flag).
    #[error("{context}: {source}")]
    Invalid {
        /// Where the value came from.
        context: String,
        /// What is wrong with it.
        #[source]
        source: InvalidValue,
    },
    /// A nav2 parameter has the wrong type or range.
    #[error("{path}: amcl.ros__parameters.{key}: {value} {reason}")]
    Nav2Parameter {
        /// The parameters file (empty when the parameters did not come from a file).
        path: PathBuf,
        /// nav2's name of the parameter.
        key: String,
        /// The value given, as text.
        value: String,
        /// Why it is refused.
        reason: String,
    },
    /// A nav2 parameters file is not what nav2 reads.
    #[error("{path}: {message}")]
    Nav2File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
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
    /// A log cannot be replayed as asked.
    #[error("{log}: {message}")]
    Replay {
        /// The log's name.
        log: String,
        /// What is wrong.
        message: String,
    },
    /// The beam model could not be built.
    #[error(transparent)]
    Beam(#[from] sensor_models_beam::BeamError),
    /// A likelihood field could not be built.
    #[error(transparent)]
    LikelihoodField(#[from] sensor_models_likelihood_field::LikelihoodFieldError),
    /// A caster could not be built (over the memory budget, a range too long for the map).
    #[error(transparent)]
    Raycast(#[from] sensor_models_raycast::RaycastError),
}

impl LocalizationError {
    /// An out-of-range value from `context`.
    pub fn invalid(context: impl Into<String>, source: InvalidValue) -> Self {
        LocalizationError::Invalid {
            context: context.into(),
            source,
        }
    }
}
