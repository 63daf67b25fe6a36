//! Reading and writing maps by file extension: `.yaml` / `.yml` (map_server) or `.json`.

use std::path::Path;

use crate::error::MapError;
use crate::fields::LoadOptions;
use crate::json::{map_json_string, parse_map_json};
use crate::occupancy::OccupancyGrid;
#[cfg(feature = "ros")]
use crate::ros::{read_ros_map, write_ros_map};

#[derive(Clone, Copy, PartialEq, Eq)]
enum Format {
    Yaml,
    Json,
}

fn format_of(path: &Path) -> Result<Format, MapError> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("yaml" | "yml") => Ok(Format::Yaml),
        Some("json") => Ok(Format::Json),
        _ => Err(MapError::UnknownFormat {
            path: path.to_path_buf(),
        }),
    }
}

/// Reads a map: a map_server YAML (with its image; feature `ros`) or a map JSON, by extension.
///
/// ```no_run
/// use sensor_models_maps::{load_map, LoadOptions};
/// let grid = load_map("maps/office.yaml", LoadOptions::default())?;
/// println!("{} x {} cells", grid.width(), grid.height());
/// # Ok::<(), sensor_models_maps::MapError>(())
/// ```
///
/// # Errors
/// An unknown extension, a file that cannot be read, or one that is not a valid map of its format ([`MapError`]); `.yaml` without the `ros` feature is [`MapError::FeatureDisabled`].
pub fn load_map(path: impl AsRef<Path>, options: LoadOptions) -> Result<OccupancyGrid, MapError> {
    let path = path.as_ref();
    match format_of(path)? {
        #[cfg(feature = "ros")]
        Format::Yaml => read_ros_map(path, options),
        #[cfg(not(feature = "ros"))]
        Format::Yaml => Err(MapError::FeatureDisabled {
            path: path.to_path_buf(),
            feature: "ros",
        }),
        Format::Json => {
            let text = std::fs::read_to_string(path).map_err(|source| MapError::Io {
                path: path.to_path_buf(),
                source,
            })?;
            parse_map_json(&text, path, options)
        }
    }
}

/// Writes a map by extension: `.yaml` writes the YAML and a trinary PGM beside it (map_saver's
/// format), `.json` the map JSON. Atomically: each file goes to a temporary file beside it and
/// is renamed into place once complete, the image before the YAML that names it; on failure
/// every existing file is as it was and no temporary file is left.
///
/// # Errors
/// An unknown extension, or a file that cannot be written; `.yaml` without the `ros` feature is [`MapError::FeatureDisabled`].
pub fn save_map(grid: &OccupancyGrid, path: impl AsRef<Path>) -> Result<(), MapError> {
    let path = path.as_ref();
    match format_of(path)? {
        #[cfg(feature = "ros")]
        Format::Yaml => write_ros_map(grid, path),
        #[cfg(not(feature = "ros"))]
        Format::Yaml => {
            let _ = grid;
            Err(MapError::FeatureDisabled {
                path: path.to_path_buf(),
                feature: "ros",
            })
        }
        Format::Json => {
            sensor_models_core::write_atomically(path, map_json_string(grid).as_bytes()).map_err(
                |source| MapError::Io {
                    path: path.to_path_buf(),
                    source,
                },
            )
        }
    }
}
