//! The map JSON (docs/architecture.md): `{"resolution", "width", "height", "origin": [x, y, yaw], "data"}`,
//! `data` row-major with row 0 at the bottom.

use std::path::Path;

use serde::Serialize;
use serde_json::Value;

use crate::error::MapError;
use crate::fields::{LoadOptions, as_mapping, make_geometry, origin_of, required, resolution_of};
use crate::occupancy::OccupancyGrid;

#[derive(Serialize)]
struct MapJsonOut<'a> {
    resolution: f64,
    width: usize,
    height: usize,
    origin: [f64; 3],
    data: &'a [i8],
}

fn whole_number(path: &Path, key: &str, v: &Value) -> Result<u64, MapError> {
    v.as_u64().ok_or_else(|| MapError::InvalidField {
        path: path.to_path_buf(),
        field: key.to_string(),
        value: v.to_string(),
        reason: "must be a whole number >= 0".into(),
    })
}

/// Parses map JSON text; `path` names the source in errors.
///
/// # Errors
/// Text that is not a map JSON, a field out of range, a data length that is not width x height, or more cells than `options.max_cells`.
pub fn parse_map_json(
    text: &str,
    path: &Path,
    options: LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let syntax = |e: serde_json::Error| MapError::Syntax {
        path: path.to_path_buf(),
        format: "JSON",
        message: e.to_string(),
    };
    let doc: Value = serde_json::from_str(text).map_err(syntax)?;
    let map = as_mapping(path, &doc)?;
    let resolution = resolution_of(path, required(path, map, "resolution")?)?;
    let width = whole_number(path, "width", required(path, map, "width")?)?;
    let height = whole_number(path, "height", required(path, map, "height")?)?;
    let origin = origin_of(path, required(path, map, "origin")?)?;
    let data = match required(path, map, "data")? {
        Value::Array(items) => items,
        v => {
            return Err(MapError::InvalidField {
                path: path.to_path_buf(),
                field: "data".into(),
                value: crate::error::abbreviate(v),
                reason: "must be a list of cell values".into(),
            });
        }
    };
    if width == 0 || height == 0 {
        return Err(MapError::Empty {
            path: path.to_path_buf(),
            width: width as usize,
            height: height as usize,
        });
    }
    if width.saturating_mul(height) > options.max_cells {
        return Err(MapError::TooLarge {
            path: path.to_path_buf(),
            width,
            height,
            limit: options.max_cells,
        });
    }
    let geometry = make_geometry(
        path,
        width as usize,
        height as usize,
        resolution,
        origin,
        options,
    )?;
    if data.len() != geometry.len() {
        return Err(MapError::DataLength {
            path: path.to_path_buf(),
            expected: geometry.len(),
            actual: data.len(),
        });
    }
    let mut cells = Vec::with_capacity(data.len());
    for (index, v) in data.iter().enumerate() {
        match v.as_i64() {
            Some(x) if (-1..=100).contains(&x) => cells.push(x as i8),
            Some(x) => {
                return Err(MapError::CellValue {
                    path: path.to_path_buf(),
                    index,
                    value: x,
                });
            }
            None => {
                return Err(MapError::InvalidField {
                    path: path.to_path_buf(),
                    field: format!("data[{index}]"),
                    value: v.to_string(),
                    reason: "must be a whole number in -1..=100".into(),
                });
            }
        }
    }
    OccupancyGrid::new(geometry, cells)
}

/// The map JSON text of a grid.
pub fn map_json_string(grid: &OccupancyGrid) -> String {
    let g = grid.geometry();
    let o = g.origin();
    let out = MapJsonOut {
        resolution: g.resolution(),
        width: g.width(),
        height: g.height(),
        origin: [o.x, o.y, o.theta],
        data: grid.data(),
    };
    serde_json::to_string(&out).unwrap_or_default()
}
