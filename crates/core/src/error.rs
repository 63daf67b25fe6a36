//! The errors of this crate, shared by every crate above it: [`InvalidValue`] (a field with a
//! bad value, no file attached), [`JsonError`] (text that is not the expected JSON), and
//! [`FileError`] (either of those, or the operating system's error, with the file's path added
//! once at the boundary).

use std::path::{Path, PathBuf};

/// A field has a value outside its documented range.
///
/// Carries no file path: a value given in code has none, and a value read from a file gets its
/// path once, where the file was read ([`FileError`]), or its flag where the CLI parsed it.
///
/// ```
/// use sensor_models_core::InvalidValue;
/// let e = InvalidValue::new("range_max", -1.0, "must be finite and > range_min");
/// assert_eq!(e.to_string(), "`range_max` = -1: must be finite and > range_min");
/// ```
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{field}` = {value}: {reason}")]
pub struct InvalidValue {
    /// The field, e.g. `range_max` or `ranges[3]`.
    pub field: String,
    /// The value, as text.
    pub value: String,
    /// What a valid value looks like.
    pub reason: String,
}

impl InvalidValue {
    /// `Ok` when `value` is finite and in `lo..=hi`, else the error saying so.
    ///
    /// ```
    /// use sensor_models_core::InvalidValue;
    /// assert!(InvalidValue::check_range("sigma_hit", 0.1, 1e-6, 1e6).is_ok());
    /// let e = InvalidValue::check_range("sigma_hit", 1e-300, 1e-6, 1e6).unwrap_err();
    /// assert_eq!(e.to_string(), "`sigma_hit` = 1e-300: must be finite, from 0.000001 to 1000000");
    /// ```
    ///
    /// # Errors
    /// The value outside the range (or NaN).
    pub fn check_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<(), InvalidValue> {
        if (lo..=hi).contains(&value) {
            Ok(())
        } else {
            Err(InvalidValue::new(
                field,
                DisplayG(value),
                format!("must be finite, from {} to {}", DisplayG(lo), DisplayG(hi)),
            ))
        }
    }

    /// An invalid value of `field`.
    pub fn new(field: impl Into<String>, value: impl ToString, reason: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// JSON text that does not describe a valid value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JsonError {
    /// Not JSON, a missing or unknown field, or a value of the wrong type (serde_json's message,
    /// with line and column).
    #[error(transparent)]
    Syntax(#[from] serde_json::Error),
    /// Well-formed, but a field's value is out of range.
    #[error(transparent)]
    Invalid(#[from] InvalidValue),
}

/// What went wrong reading a file: the path, and the cause.
///
/// ```
/// use sensor_models_core::RangeScan;
/// let e = RangeScan::read("no/such/scan.json").unwrap_err();
/// assert!(e.to_string().starts_with("no/such/scan.json: "));
/// ```
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct FileError {
    /// The file.
    pub path: PathBuf,
    /// What was wrong with it.
    #[source]
    pub kind: FileErrorKind,
}

/// The cause of a [`FileError`].
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FileErrorKind {
    /// The operating system's error.
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// The file is not a valid document of its kind.
    #[error(transparent)]
    Json(#[from] JsonError),
}

impl FileError {
    /// The error `kind` about file `path`.
    pub fn new(path: impl AsRef<Path>, kind: impl Into<FileErrorKind>) -> Self {
        Self {
            path: path.as_ref().to_path_buf(),
            kind: kind.into(),
        }
    }
}

impl From<serde_json::Error> for FileErrorKind {
    fn from(e: serde_json::Error) -> Self {
        FileErrorKind::Json(JsonError::Syntax(e))
    }
}

impl From<InvalidValue> for FileErrorKind {
    fn from(e: InvalidValue) -> Self {
        FileErrorKind::Json(JsonError::Invalid(e))
    }
}

/// A number as a person writes it: plain decimals for ordinary magnitudes, exponent form for
/// the very large and the very small (so that 1e-300 is not 301 digits).
struct DisplayG(f64);

impl std::fmt::Display for DisplayG {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let v = self.0;
        if v != 0.0 && v.is_finite() && !(1e-6..1e15).contains(&v.abs()) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}
