//! The one error type of this crate.

use std::path::PathBuf;

use sensor_models_core::InvalidValue;

/// What went wrong reading or writing a bag. Each names the file and what is wrong in one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BagError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The storage is not readable: not rosbag2's metadata, an MCAP file truncated or whose
    /// chunk does not decompress, a database without rosbag2's tables.
    #[error("{path}: {message}")]
    Storage {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A message does not decode as its type.
    #[error("{path}: message {index} of {topic} ({type_name}): {message}")]
    Message {
        /// The bag.
        path: PathBuf,
        /// Its topic.
        topic: String,
        /// Its type.
        type_name: String,
        /// 1-based, among the topic's messages.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A topic the reader needs carries a type it does not read.
    #[error("{path}: topic {topic} carries {type_name}, not {expected}")]
    UnsupportedType {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The type it carries.
        type_name: String,
        /// The types that would do.
        expected: String,
    },
    /// A topic the reader needs is not in the bag.
    #[error("{path}: no topic {topic} in the bag (its topics: {available})")]
    MissingTopic {
        /// The bag.
        path: PathBuf,
        /// The topic.
        topic: String,
        /// The bag's topics, with their types.
        available: String,
    },
    /// A transform the reader needs is missing, or does not cover a scan.
    #[error("{path}: {message}")]
    Frames {
        /// The bag.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// The ground truth (a topic or a TUM file) is unreadable or covers no scan.
    #[error("{path}: {message}")]
    Truth {
        /// The bag, or the TUM file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The bag holds more message data than the reader was allowed.
    #[error("{path}: more than {limit} bytes of messages (raise BagOptions::max_bytes to read it)")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// The limit, bytes.
        limit: u64,
    },
    /// A value out of range (a scan's geometry, an option), with the bag it came from.
    #[error("{path}: {source}")]
    Invalid {
        /// The bag.
        path: PathBuf,
        /// The value.
        #[source]
        source: InvalidValue,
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
