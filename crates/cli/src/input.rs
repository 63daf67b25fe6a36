//! Reading the CLI's JSON inputs (docs/architecture.md's formats).

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::CliError;

/// Reads and parses a JSON file into `T`, with file, line and column in the error.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<T, CliError> {
    let text = std::fs::read_to_string(path).map_err(|e| CliError::io(path, e))?;
    serde_json::from_str(&text).map_err(|e| CliError::Json {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Reads a points JSON `[[x, y], ...]`; every coordinate must be finite.
pub fn read_points(path: &Path) -> Result<Vec<[f64; 2]>, CliError> {
    let points: Vec<[f64; 2]> = read_json(path)?;
    if let Some(i) = points
        .iter()
        .position(|p| !(p[0].is_finite() && p[1].is_finite()))
    {
        return Err(CliError::Json {
            path: path.to_path_buf(),
            message: format!("point {i} is not finite"),
        });
    }
    Ok(points)
}

/// Writes text to a file atomically (a temporary file renamed into place), naming the file on
/// failure.
pub fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    sensor_models::core::write_atomically(path, text.as_bytes()).map_err(|e| CliError::io(path, e))
}

/// Reads a poses JSON `[[x, y, theta], ...]`.
pub fn read_poses(path: &Path) -> Result<Vec<sensor_models::maps::Pose2>, CliError> {
    let poses: Vec<[f64; 3]> = read_json(path)?;
    Ok(poses
        .into_iter()
        .map(sensor_models::maps::Pose2::from)
        .collect())
}
