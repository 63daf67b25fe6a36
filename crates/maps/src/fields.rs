//! The fields that the map JSON and the map_server YAML share (resolution, origin, sizes), read
//! from a parsed document the same way for both, and the options of reading a map.

use std::path::Path;

use serde_json::Value;

use crate::error::MapError;
use crate::grid::{DEFAULT_MAX_CELLS, GeometryError, GridGeometry};
use sensor_models_core::Pose2;

/// Options for reading maps.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct LoadOptions {
    /// Grids with more cells than this are refused before allocating.
    pub max_cells: u64,
}

impl Default for LoadOptions {
    fn default() -> Self {
        Self {
            max_cells: DEFAULT_MAX_CELLS,
        }
    }
}

pub(crate) fn invalid(path: &Path, field: &str, value: &Value, reason: &str) -> MapError {
    MapError::InvalidField {
        path: path.to_path_buf(),
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// A JSON/YAML value as a finite f64 (numbers, or strings holding one, as yaml-cpp reads them).
pub(crate) fn finite_number(path: &Path, field: &str, value: &Value) -> Result<f64, MapError> {
    let x = match value {
        Value::Number(n) => n.as_f64(),
        Value::String(s) => s.trim().parse::<f64>().ok(),
        _ => None,
    };
    match x {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(invalid(path, field, value, "must be a finite number")),
    }
}

#[cfg(feature = "ros")]
pub(crate) fn required<'a>(
    path: &Path,
    map: &'a serde_json::Map<String, Value>,
    key: &'static str,
) -> Result<&'a Value, MapError> {
    map.get(key).ok_or_else(|| MapError::MissingKey {
        path: path.to_path_buf(),
        key,
    })
}

pub(crate) fn origin_of(path: &Path, value: &Value) -> Result<Pose2, MapError> {
    let items = match value {
        Value::Array(items) if items.len() == 3 => items,
        _ => return Err(invalid(path, "origin", value, "must be a list [x, y, yaw]")),
    };
    let mut o = [0.0; 3];
    for (i, item) in items.iter().enumerate() {
        o[i] = finite_number(path, &format!("origin[{i}]"), item)?;
        let limit = if i == 2 {
            sensor_models_core::MAX_ANGLE
        } else {
            sensor_models_core::MAX_DISTANCE
        };
        if o[i].abs() > limit {
            return Err(invalid(
                path,
                &format!("origin[{i}]"),
                item,
                &format!("must be within {limit} of 0"),
            ));
        }
    }
    Ok(Pose2::from(o))
}

pub(crate) fn resolution_of(path: &Path, value: &Value) -> Result<f64, MapError> {
    let r = finite_number(path, "resolution", value)?;
    if !(crate::grid::MIN_RESOLUTION..=crate::grid::MAX_RESOLUTION).contains(&r) {
        return Err(invalid(
            path,
            "resolution",
            value,
            &format!(
                "must be from {} to {} metres per cell",
                crate::grid::MIN_RESOLUTION,
                crate::grid::MAX_RESOLUTION
            ),
        ));
    }
    Ok(r)
}

#[cfg(feature = "ros")]
pub(crate) fn as_mapping<'a>(
    path: &Path,
    doc: &'a Value,
) -> Result<&'a serde_json::Map<String, Value>, MapError> {
    match doc {
        Value::Object(map) => Ok(map),
        other => Err(MapError::NotAMapping {
            path: path.to_path_buf(),
            found: match other {
                Value::Null => "an empty document".into(),
                Value::Array(_) => "a list".into(),
                v => format!("the scalar {v}"),
            },
        }),
    }
}

fn geometry_error(path: &Path, e: GeometryError, width: usize, height: usize) -> MapError {
    match e {
        GeometryError::TooLarge { limit, .. } => MapError::TooLarge {
            path: path.to_path_buf(),
            width: width as u64,
            height: height as u64,
            limit,
        },
        GeometryError::Empty => MapError::Empty {
            path: path.to_path_buf(),
            width,
            height,
        },
        GeometryError::Resolution(r) => MapError::InvalidField {
            path: path.to_path_buf(),
            field: "resolution".into(),
            value: r.to_string(),
            reason: "must be a finite positive number".into(),
        },
        GeometryError::Origin(o) => MapError::InvalidField {
            path: path.to_path_buf(),
            field: "origin".into(),
            value: format!("[{}, {}, {}]", o.x, o.y, o.theta),
            reason: "must be finite".into(),
        },
    }
}

pub(crate) fn make_geometry(
    path: &Path,
    width: usize,
    height: usize,
    resolution: f64,
    origin: Pose2,
    options: LoadOptions,
) -> Result<GridGeometry, MapError> {
    GridGeometry::with_limit(width, height, resolution, origin, options.max_cells)
        .map_err(|e| geometry_error(path, e, width, height))
}

sensor_models_core::option_setters!(LoadOptions {
    with_max_cells => max_cells: u64,
});
