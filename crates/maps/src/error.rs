//! The one error type of this crate.

use std::path::PathBuf;

/// What went wrong while building, reading or writing a map.
///
/// Every variant names where the problem is: the file (or `<input>` for data given in memory),
/// and the key, field or value at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MapError {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A map YAML names an image file that does not exist.
    #[error("{yaml}: image file {image} does not exist")]
    ImageMissing {
        /// The YAML file.
        yaml: PathBuf,
        /// The image path it names, resolved against the YAML's folder.
        image: PathBuf,
    },
    /// An image file could not be decoded (unknown format, corrupt or truncated data).
    #[error("{path}: cannot decode image: {message}")]
    ImageDecode {
        /// The image file.
        path: PathBuf,
        /// The decoder's explanation.
        message: String,
    },
    /// An image could not be encoded or written.
    #[error("{path}: cannot write image: {message}")]
    ImageEncode {
        /// The image file.
        path: PathBuf,
        /// The encoder's explanation.
        message: String,
    },
    /// An image or grid has no cells.
    #[error("{path}: the map is empty ({width} x {height} cells)")]
    Empty {
        /// The file.
        path: PathBuf,
        /// Width in cells.
        width: usize,
        /// Height in cells.
        height: usize,
    },
    /// A file is not valid YAML or JSON.
    #[error("{path}: {format} syntax error: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// "YAML" or "JSON".
        format: &'static str,
        /// The parser's explanation, with its line and column.
        message: String,
    },
    /// A map YAML or JSON document is not a mapping (object) at its top level.
    #[error("{path}: expected a mapping of keys at the top level, found {found}")]
    NotAMapping {
        /// The file.
        path: PathBuf,
        /// What was found instead.
        found: String,
    },
    /// A required key is absent.
    #[error("{path}: missing key `{key}`")]
    MissingKey {
        /// The file.
        path: PathBuf,
        /// The key.
        key: &'static str,
    },
    /// A key holds a value of the wrong type or outside its valid range.
    #[error("{path}: `{field}` = {value}: {reason}")]
    InvalidField {
        /// The file.
        path: PathBuf,
        /// The key or field, e.g. `origin[2]` or `landmarks[3].x`.
        field: String,
        /// The offending value, as text.
        value: String,
        /// What a valid value looks like.
        reason: String,
    },
    /// The `mode` key names no map_server mode.
    #[error("{path}: unknown mode `{mode}` (expected trinary, scale or raw)")]
    UnknownMode {
        /// The YAML file.
        path: PathBuf,
        /// The mode given.
        mode: String,
    },
    /// A map's `data` array does not hold width x height cells.
    #[error("{path}: `data` holds {actual} cells, but width x height = {expected}")]
    DataLength {
        /// The file.
        path: PathBuf,
        /// width x height.
        expected: usize,
        /// The length found.
        actual: usize,
    },
    /// A cell value lies outside -1..=100.
    #[error("{path}: cell {index} has value {value}, outside -1..=100")]
    CellValue {
        /// The file.
        path: PathBuf,
        /// Row-major cell index.
        index: usize,
        /// The value found.
        value: i64,
    },
    /// A grid exceeds the cell limit; refused before allocating.
    #[error("{path}: a {width} x {height} grid exceeds the limit of {limit} cells")]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Width in cells.
        width: u64,
        /// Height in cells.
        height: u64,
        /// The limit in force.
        limit: u64,
    },
    /// A file extension names no map format this crate reads or writes.
    #[error("{path}: unknown map format (expected .yaml, .yml or .json)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The file's format needs a cargo feature this build of the crate was compiled without.
    #[error("{path}: reading or writing this format needs the crate feature `{feature}`")]
    FeatureDisabled {
        /// The file.
        path: PathBuf,
        /// The feature to turn on.
        feature: &'static str,
    },
}

/// The path used in errors about data given in memory rather than read from a file.
pub(crate) fn memory_path() -> PathBuf {
    PathBuf::from("<input>")
}
