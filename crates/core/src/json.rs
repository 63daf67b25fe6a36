//! The one JSON reader every crate shares: parse, validate, and name the file once.
//!
//! A document type implements [`Validate`] (the checks that serde's types cannot express), and
//! gets [`parse_json`] (text in memory) and [`read_json`] (a file) for free: every params,
//! scan and landmark file of the project is read this way, so that each error says the same
//! thing the same way.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{FileError, InvalidValue, JsonError};

/// The checks a value makes of itself after deserialization.
pub trait Validate {
    /// `Ok` when every field is in its documented range.
    ///
    /// # Errors
    /// The first field found out of range.
    fn validate(&self) -> Result<(), InvalidValue>;
}

/// Parses JSON text into a `T` and validates it.
///
/// # Errors
/// [`JsonError::Syntax`] for text that is not a `T` (unknown keys included, where `T` denies
/// them), [`JsonError::Invalid`] for a value out of range.
pub fn parse_json<T: DeserializeOwned + Validate>(text: &str) -> Result<T, JsonError> {
    let value: T = serde_json::from_str(text)?;
    value.validate()?;
    Ok(value)
}

/// Reads a JSON file into a `T` and validates it; errors name the file.
///
/// # Errors
/// A [`FileError`] with the path and the cause: the operating system's error, or the
/// [`parse_json`] error.
pub fn read_json<T: DeserializeOwned + Validate>(path: impl AsRef<Path>) -> Result<T, FileError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, e))?;
    parse_json(&text).map_err(|e| FileError::new(path, e))
}

/// Serializes to JSON text (two-space indented when `pretty`).
///
/// The project's document types hold only numbers, strings and sequences, which serde_json
/// always serializes; should a custom `Serialize` fail, the error's text is returned in a JSON
/// string rather than a panic.
pub fn to_json_string<T: serde::Serialize + ?Sized>(value: &T, pretty: bool) -> String {
    let out = if pretty {
        serde_json::to_string_pretty(value)
    } else {
        serde_json::to_string(value)
    };
    out.unwrap_or_else(|e| serde_json::Value::String(e.to_string()).to_string())
}

/// A JSON document type of the project: parameters files and the like. Every type that is
/// `Validate` and serde-(de)serializable gets the three verbs, the same way in every crate.
///
/// ```
/// use sensor_models_core::{InvalidValue, JsonDocument, Validate};
/// #[derive(Debug, serde::Serialize, serde::Deserialize)]
/// #[serde(deny_unknown_fields)]
/// struct Gain { k: f64 }
/// impl Validate for Gain {
///     fn validate(&self) -> Result<(), InvalidValue> {
///         if self.k > 0.0 { Ok(()) } else { Err(InvalidValue::new("k", self.k, "must be > 0")) }
///     }
/// }
/// assert!(Gain::from_json_str(r#"{"k": 2.0}"#).is_ok());
/// assert!(Gain::from_json_str(r#"{"k": -1}"#).unwrap_err().to_string().contains("`k` = -1"));
/// assert!(Gain::from_json_str(r#"{"k": 1, "j": 2}"#).is_err());
/// ```
pub trait JsonDocument: Sized {
    /// Parses and validates the document.
    ///
    /// # Errors
    /// As [`parse_json`].
    fn from_json_str(text: &str) -> Result<Self, JsonError>;

    /// Reads and validates a document file.
    ///
    /// # Errors
    /// As [`read_json`].
    fn read(path: impl AsRef<Path>) -> Result<Self, FileError>;

    /// The document as (pretty-printed) JSON.
    fn to_json_string(&self) -> String;
}

impl<T: DeserializeOwned + serde::Serialize + Validate> JsonDocument for T {
    fn from_json_str(text: &str) -> Result<Self, JsonError> {
        parse_json(text)
    }

    fn read(path: impl AsRef<Path>) -> Result<Self, FileError> {
        read_json(path)
    }

    fn to_json_string(&self) -> String {
        to_json_string(self, true)
    }
}
