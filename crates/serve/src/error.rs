//! The API's errors: a status and one line, sent as `{"error": "..."}`.

use axum::Json;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};

/// A refused request.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ApiError {
    /// A malformed body or a value out of range (400).
    #[error("{0}")]
    Bad(String),
    /// More work than [`crate::limits`] allow (413).
    #[error("{0}")]
    TooLarge(String),
    /// No such route (404).
    #[error("{0}")]
    NotFound(String),
}

impl ApiError {
    /// A 400 with `message`.
    pub fn bad(message: impl Into<String>) -> Self {
        Self::Bad(message.into())
    }

    /// A 413 with `message`.
    pub fn too_large(message: impl Into<String>) -> Self {
        Self::TooLarge(message.into())
    }

    /// The HTTP status.
    pub fn status(&self) -> StatusCode {
        match self {
            Self::Bad(_) => StatusCode::BAD_REQUEST,
            Self::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            Self::NotFound(_) => StatusCode::NOT_FOUND,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let line = self.to_string().replace('\n', " ");
        (self.status(), Json(serde_json::json!({ "error": line }))).into_response()
    }
}

/// A value that must lie in `[lo, hi]` (and be finite), or a 400 naming `field`.
pub fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ApiError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(ApiError::bad(format!(
            "{field} = {v}: expected a number from {lo} to {hi}"
        )))
    }
}

/// A count that must not exceed `max`, or a 413 naming `field`.
pub fn check_count(field: &str, n: usize, min: usize, max: usize) -> Result<usize, ApiError> {
    if n < min {
        Err(ApiError::bad(format!("{field} = {n}: at least {min}")))
    } else if n > max {
        Err(ApiError::too_large(format!(
            "{field} = {n}: at most {max} per request"
        )))
    } else {
        Ok(n)
    }
}
