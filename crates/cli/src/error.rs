//! The CLI's error: one line on stderr, exit status 2.

use std::path::PathBuf;

/// Everything that makes a command fail.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum CliError {
    /// A map could not be read or written.
    #[error(transparent)]
    Map(#[from] sensor_models::maps::MapError),
    /// A landmark model could not be built.
    #[error(transparent)]
    Features(#[from] sensor_models::features::FeatureError),
    /// A beam model could not be built or learned.
    #[error(transparent)]
    Beam(#[from] sensor_models::beam::BeamError),
    /// An argument's value is wrong.
    #[error("{flag}: {message}")]
    Argument {
        /// The flag, e.g. `--pose`.
        flag: String,
        /// What is wrong.
        message: String,
    },
    /// A likelihood field could not be built or learned.
    #[error(transparent)]
    LikelihoodField(#[from] sensor_models::likelihood_field::LikelihoodFieldError),
    /// A scan or a caster could not be made.
    #[error(transparent)]
    Raycast(#[from] sensor_models::raycast::RaycastError),
    /// A ROS 2 bag could not be read or written.
    #[error(transparent)]
    Bag(#[from] sensor_models::rosbag::BagError),
    /// A filter, its model or a nav2 parameters file could not be made or read.
    #[error(transparent)]
    Localization(#[from] sensor_models::localization::LocalizationError),
    /// An input file could not be read or is not valid.
    #[error(transparent)]
    File(#[from] sensor_models::core::FileError),
    /// A value given on the command line (or built into a command) is out of range; `context`
    /// is the flag or the file it came from.
    #[error("{context}: {source}")]
    Invalid {
        /// The flag (e.g. `--max-range`) or file.
        context: String,
        /// What is wrong with the value.
        #[source]
        source: sensor_models::core::InvalidValue,
    },
    /// An input file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// An input JSON file is malformed.
    #[error("{path}: {message}")]
    Json {
        /// The file.
        path: PathBuf,
        /// What is wrong, with line and column.
        message: String,
    },
    /// An output picture could not be written.
    #[error("{path}: cannot write image: {message}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The encoder's explanation.
        message: String,
    },
}

impl CliError {
    /// Wraps an I/O error with its file.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        CliError::Io {
            path: path.into(),
            source,
        }
    }
}

/// Adds the flag or file an out-of-range value came from: `.map_err(invalid_in("--max-range"))`.
pub fn invalid_in(
    context: impl Into<String>,
) -> impl FnOnce(sensor_models::core::InvalidValue) -> CliError {
    let context = context.into();
    move |source| CliError::Invalid { context, source }
}

/// An out-of-range value that came from the flag of the same name (`max_range` from
/// `--max-range`).
pub fn from_flag(source: sensor_models::core::InvalidValue) -> CliError {
    CliError::Invalid {
        context: format!("--{}", source.field.replace('_', "-")),
        source,
    }
}

/// A caster error whose bad value came from a flag: the flag is named.
pub fn raycast_flags(e: sensor_models::raycast::RaycastError) -> CliError {
    match e {
        sensor_models::raycast::RaycastError::Invalid(source) => from_flag(source),
        other => other.into(),
    }
}

/// One line: the message, then each source not already contained in it.
pub fn one_line(err: &dyn std::error::Error) -> String {
    let mut line = err.to_string();
    let mut source = err.source();
    while let Some(s) = source {
        let text = s.to_string();
        if !line.contains(&text) {
            line.push_str(": ");
            line.push_str(&text);
        }
        source = s.source();
    }
    line.replace('\n', " ")
}
