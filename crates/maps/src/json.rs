//! The map JSON (docs/architecture.md): `{"resolution", "width", "height", "origin": [x, y, yaw], "data"}`,
//! `data` row-major with row 0 at the bottom.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::error::MapError;
use crate::fields::{LoadOptions, make_geometry, origin_of, resolution_of};
use crate::grid::DEFAULT_MAX_CELLS;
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

/// The map JSON as read: the small fields as JSON values (checked one by one below, with the
/// same messages as the YAML's), the cells straight into a byte array. No tree of the whole
/// document is built: a 200 MB file costs its text and one byte per cell.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapJsonIn {
    resolution: Value,
    width: Value,
    height: Value,
    origin: Value,
    data: Cells,
}

/// The `data` array, parsed element by element.
struct Cells {
    values: Vec<i8>,
    /// Elements seen (also those past the first bad one).
    len: usize,
    /// The first element that is not a whole number in -1..=100, and its index.
    first_bad: Option<(usize, Value)>,
}

impl<'de> Deserialize<'de> for Cells {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Visit;
        impl<'de> serde::de::Visitor<'de> for Visit {
            type Value = Cells;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a list of cell values")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<Cells, A::Error> {
                let mut cells = Cells {
                    values: Vec::new(),
                    len: 0,
                    first_bad: None,
                };
                while let Some(v) = seq.next_element::<Value>()? {
                    if cells.len as u64 >= DEFAULT_MAX_CELLS {
                        return Err(serde::de::Error::custom(format!(
                            "`data` has more than {DEFAULT_MAX_CELLS} cells"
                        )));
                    }
                    match v.as_i64() {
                        Some(x) if cells.first_bad.is_none() && (-1..=100).contains(&x) => {
                            cells.values.push(x as i8)
                        }
                        _ if cells.first_bad.is_some() => {}
                        _ => cells.first_bad = Some((cells.len, v)),
                    }
                    cells.len += 1;
                }
                Ok(cells)
            }
        }
        deserializer.deserialize_seq(Visit)
    }
}

/// Parses map JSON text; `path` names the source in errors.
///
/// # Errors
/// Text that is not a map JSON (unknown keys included), a field out of range, a data length
/// that is not width x height, or more cells than `options.max_cells`.
pub fn parse_map_json(
    text: &str,
    path: &Path,
    options: LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let first = text.trim_start().chars().next();
    if matches!(first, Some(c) if c != '{') {
        return Err(MapError::NotAMapping {
            path: path.to_path_buf(),
            found: match first {
                Some('[') => "a list".into(),
                _ => "a scalar".into(),
            },
        });
    }
    let doc: MapJsonIn = serde_json::from_str(text).map_err(|e| {
        let message = e.to_string();
        // serde names a missing key a "field"; the YAML reader calls it a key.
        let missing = message.strip_prefix("missing field `").and_then(|rest| {
            ["resolution", "width", "height", "origin", "data"]
                .into_iter()
                .find(|k| rest.starts_with(&format!("{k}`")))
        });
        match missing {
            Some(key) => MapError::MissingKey {
                path: path.to_path_buf(),
                key,
            },
            None => MapError::Syntax {
                path: path.to_path_buf(),
                format: "JSON",
                message,
            },
        }
    })?;
    let resolution = resolution_of(path, &doc.resolution)?;
    let width = whole_number(path, "width", &doc.width)?;
    let height = whole_number(path, "height", &doc.height)?;
    let origin = origin_of(path, &doc.origin)?;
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
    let cells = doc.data;
    if cells.len != geometry.len() {
        return Err(MapError::DataLength {
            path: path.to_path_buf(),
            expected: geometry.len(),
            actual: cells.len,
        });
    }
    if let Some((index, v)) = cells.first_bad {
        return Err(match v.as_i64() {
            Some(value) => MapError::CellValue {
                path: path.to_path_buf(),
                index,
                value,
            },
            None => MapError::InvalidField {
                path: path.to_path_buf(),
                field: format!("data[{index}]"),
                value: v.to_string(),
                reason: "must be a whole number in -1..=100".into(),
            },
        });
    }
    OccupancyGrid::new(geometry, cells.values)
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
