//! ROS map_server maps: the YAML and its image (PGM, PNG, BMP), read and written the way
//! nav2_map_server and nav2_map_saver do.
//!
//! Reading (nav2_map_server `loadMapFromFile`): each pixel's occupancy probability is
//! `p = (max - mean of the colour channels) / max` (`mean / max` when `negate`), alpha excluded,
//! with `max` = 255 for 8-bit and 65535 for 16-bit images. Then, by `mode`:
//! - `trinary` (the default): `p > occupied_thresh` -> 100, `p < free_thresh` -> 0, else -1;
//! - `scale`: as trinary outside the thresholds, `rint(100 (p - free) / (occ - free))` between
//!   them, and -1 for any pixel that is not fully opaque;
//! - `raw`: the (mean) pixel value itself when in 0..=100, else -1.
//!
//! Image row 0 is the top of the picture; grid row 0 is the bottom, so rows flip.
//!
//! Writing (nav2_map_saver, trinary): occupied cells (>= 65) as 0, free cells as 254, unknown as
//! 205, in a binary PGM beside a YAML with `occupied_thresh 0.65` and `free_thresh 0.196`.
//! (nav2_map_saver writes `free_thresh 0.25`, under which its own unknown pixel 205, p = 0.196,
//! reads back as free; ROS 1's map_saver value 0.196 keeps unknown unknown.)

use std::path::{Path, PathBuf};

use image::{DynamicImage, GenericImageView, ImageReader};
use serde_json::Value;

use crate::error::MapError;
use crate::fields::{
    LoadOptions, as_mapping, finite_number, invalid, make_geometry, origin_of, required,
    resolution_of,
};
use crate::grid::check_cell_count;
use crate::occupancy::{CellState, OccupancyGrid};
use sensor_models_core::Pose2;

/// How map_server turns pixels into cell values.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MapMode {
    /// Occupied, free or unknown (100, 0, -1).
    #[default]
    Trinary,
    /// Occupied and free beyond the thresholds, a percentage between them.
    Scale,
    /// The pixel value is the cell value.
    Raw,
}

impl MapMode {
    /// The mode's name in a map YAML.
    pub fn as_str(&self) -> &'static str {
        match self {
            MapMode::Trinary => "trinary",
            MapMode::Scale => "scale",
            MapMode::Raw => "raw",
        }
    }
}

/// The contents of a map_server YAML.
#[derive(Clone, Debug, PartialEq)]
pub struct MapYaml {
    /// The image, resolved against the YAML's folder.
    pub image: PathBuf,
    /// Metres per cell.
    pub resolution: f64,
    /// World pose [x, y, yaw] of the lower-left corner of the map.
    pub origin: Pose2,
    /// Whether white means occupied.
    pub negate: bool,
    /// Probability above which a pixel is occupied, in [0, 1].
    pub occupied_thresh: f64,
    /// Probability below which a pixel is free, in [0, 1], below `occupied_thresh`.
    pub free_thresh: f64,
    /// How pixels become cell values.
    pub mode: MapMode,
}

/// Parses map_server YAML text; `yaml_path` names the file (for errors) and the folder that
/// the image path is relative to.
///
/// # Errors
/// Text that is not a mapping, a missing or out-of-range field, or an unknown mode.
pub fn parse_map_yaml(text: &str, yaml_path: &Path) -> Result<MapYaml, MapError> {
    let doc: Value = serde_saphyr::from_str(text).map_err(|e| MapError::Syntax {
        path: yaml_path.to_path_buf(),
        format: "YAML",
        message: e.to_string().lines().next().unwrap_or_default().to_string(),
    })?;
    let map = as_mapping(yaml_path, &doc)?;
    let image = match required(yaml_path, map, "image")? {
        Value::String(s) if !s.trim().is_empty() => s.trim().to_string(),
        v => return Err(invalid(yaml_path, "image", v, "must be a file name")),
    };
    let folder = yaml_path.parent().unwrap_or(Path::new(""));
    let image_path = {
        let p = Path::new(&image);
        let p = p.strip_prefix("./").unwrap_or(p);
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            folder.join(p)
        }
    };
    let resolution = resolution_of(yaml_path, required(yaml_path, map, "resolution")?)?;
    let origin = origin_of(yaml_path, required(yaml_path, map, "origin")?)?;
    let negate = match required(yaml_path, map, "negate")? {
        Value::Bool(b) => *b,
        v => match finite_number(yaml_path, "negate", v) {
            Ok(0.0) => false,
            Ok(1.0) => true,
            _ => return Err(invalid(yaml_path, "negate", v, "must be 0 or 1")),
        },
    };
    let mut thresholds = [0.0; 2];
    for (slot, key) in thresholds
        .iter_mut()
        .zip(["occupied_thresh", "free_thresh"])
    {
        let v = required(yaml_path, map, key)?;
        let x = finite_number(yaml_path, key, v)?;
        if !(0.0..=1.0).contains(&x) {
            return Err(invalid(yaml_path, key, v, "must lie in [0, 1]"));
        }
        *slot = x;
    }
    let [occupied_thresh, free_thresh] = thresholds;
    if free_thresh >= occupied_thresh {
        return Err(MapError::InvalidField {
            path: yaml_path.to_path_buf(),
            field: "free_thresh".into(),
            value: free_thresh.to_string(),
            reason: format!("must be below occupied_thresh ({occupied_thresh})"),
        });
    }
    let mode = match map.get("mode") {
        None | Some(Value::Null) => MapMode::Trinary,
        Some(Value::String(s)) => match s.trim() {
            "trinary" => MapMode::Trinary,
            "scale" => MapMode::Scale,
            "raw" => MapMode::Raw,
            other => {
                return Err(MapError::UnknownMode {
                    path: yaml_path.to_path_buf(),
                    mode: other.to_string(),
                });
            }
        },
        Some(v) => {
            return Err(MapError::UnknownMode {
                path: yaml_path.to_path_buf(),
                mode: v.to_string(),
            });
        }
    };
    Ok(MapYaml {
        image: image_path,
        resolution,
        origin,
        negate,
        occupied_thresh,
        free_thresh,
        mode,
    })
}

/// Decodes an image file, refusing empty or over-limit images before decoding the pixels.
fn decode_image(path: &Path, options: LoadOptions) -> Result<DynamicImage, MapError> {
    let open = || -> Result<ImageReader<std::io::BufReader<std::fs::File>>, MapError> {
        ImageReader::open(path)
            .map_err(|source| MapError::Io {
                path: path.to_path_buf(),
                source,
            })?
            .with_guessed_format()
            .map_err(|source| MapError::Io {
                path: path.to_path_buf(),
                source,
            })
    };
    let decode_err = |e: image::ImageError| MapError::ImageDecode {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let (w, h) = open()?.into_dimensions().map_err(decode_err)?;
    if w == 0 || h == 0 {
        return Err(MapError::Empty {
            path: path.to_path_buf(),
            width: w as usize,
            height: h as usize,
        });
    }
    check_cell_count(w.into(), h.into(), options.max_cells).map_err(|_| MapError::TooLarge {
        path: path.to_path_buf(),
        width: w.into(),
        height: h.into(),
        limit: options.max_cells,
    })?;
    open()?.decode().map_err(decode_err)
}

/// One pixel reduced to what map_server looks at.
struct Pixel {
    /// Mean of the colour channels in [0, max].
    mean: f64,
    /// Fully opaque (or no alpha channel).
    opaque: bool,
}

fn pixels(image: &DynamicImage) -> (Vec<Pixel>, f64) {
    let has_alpha = image.color().has_alpha();
    let colour = image.color().channel_count() as usize - usize::from(has_alpha);
    let wide =
        image.color().bytes_per_pixel() as usize / image.color().channel_count() as usize > 1;
    let reduce = |c: &[f64], max: f64| Pixel {
        mean: c[..colour].iter().sum::<f64>() / colour as f64,
        opaque: !has_alpha || c[colour] >= max,
    };
    if wide {
        let max = f64::from(u16::MAX);
        let (w, h) = image.dimensions();
        let mut out = Vec::with_capacity((w * h) as usize);
        match image {
            DynamicImage::ImageLuma16(b) => {
                out.extend(b.pixels().map(|p| reduce(&[f64::from(p.0[0])], max)))
            }
            DynamicImage::ImageLumaA16(b) => {
                out.extend(b.pixels().map(|p| reduce(&p.0.map(f64::from), max)))
            }
            DynamicImage::ImageRgb16(b) => {
                out.extend(b.pixels().map(|p| reduce(&p.0.map(f64::from), max)))
            }
            _ => out.extend(
                image
                    .to_rgba16()
                    .pixels()
                    .map(|p| reduce(&p.0.map(f64::from), max)),
            ),
        }
        (out, max)
    } else {
        let max = 255.0;
        let out = match image {
            DynamicImage::ImageLuma8(b) => b
                .pixels()
                .map(|p| reduce(&[f64::from(p.0[0])], max))
                .collect(),
            DynamicImage::ImageLumaA8(b) => b
                .pixels()
                .map(|p| reduce(&p.0.map(f64::from), max))
                .collect(),
            DynamicImage::ImageRgb8(b) => b
                .pixels()
                .map(|p| reduce(&p.0.map(f64::from), max))
                .collect(),
            _ => image
                .to_rgba8()
                .pixels()
                .map(|p| reduce(&p.0.map(f64::from), max))
                .collect(),
        };
        (out, max)
    }
}

/// Applies map_server's pixel rules to a decoded image (row 0 at the top), giving a grid with
/// row 0 at the bottom. `path` names the image in errors.
///
/// # Errors
/// An image with no pixels, or more cells than `options.max_cells`.
pub fn grid_from_image(
    image: &DynamicImage,
    meta: &MapYaml,
    path: &Path,
    options: LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let (w, h) = (image.width() as usize, image.height() as usize);
    let geometry = make_geometry(path, w, h, meta.resolution, meta.origin, options)?;
    let (px, max) = pixels(image);
    let mut data = vec![-1i8; w * h];
    for (img_row, chunk) in px.chunks(w).enumerate() {
        let row = h - 1 - img_row;
        for (col, p) in chunk.iter().enumerate() {
            let occ = if meta.negate {
                p.mean / max
            } else {
                (max - p.mean) / max
            };
            let value = match meta.mode {
                MapMode::Raw => {
                    let v = p.mean.round();
                    if (0.0..=100.0).contains(&v) {
                        v as i8
                    } else {
                        -1
                    }
                }
                _ if occ > meta.occupied_thresh => 100,
                _ if occ < meta.free_thresh => 0,
                MapMode::Trinary => -1,
                MapMode::Scale if !p.opaque => -1,
                MapMode::Scale => {
                    let r = (occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
                    (r * 100.0).round_ties_even().clamp(0.0, 100.0) as i8
                }
            };
            data[row * w + col] = value;
        }
    }
    OccupancyGrid::new(geometry, data)
}

/// Reads a map_server YAML and its image.
///
/// # Errors
/// The YAML or its image cannot be read, or either is not valid (each error names its file).
pub fn read_ros_map(
    yaml_path: impl AsRef<Path>,
    options: LoadOptions,
) -> Result<OccupancyGrid, MapError> {
    let yaml_path = yaml_path.as_ref();
    let text = std::fs::read_to_string(yaml_path).map_err(|source| MapError::Io {
        path: yaml_path.to_path_buf(),
        source,
    })?;
    let meta = parse_map_yaml(&text, yaml_path)?;
    if !meta.image.is_file() {
        return Err(MapError::ImageMissing {
            yaml: yaml_path.to_path_buf(),
            image: meta.image.clone(),
        });
    }
    let image = decode_image(&meta.image, options)?;
    grid_from_image(&image, &meta, &meta.image, options)
}

/// The map_saver trinary pixel of a cell value.
fn saver_pixel(value: i8) -> u8 {
    match CellState::of(value) {
        CellState::Occupied => 0,
        CellState::Free => 254,
        CellState::Unknown => 205,
    }
}

/// Writes a grid as map_saver does: `<stem>.pgm` (binary, trinary 0 / 254 / 205) beside the
/// YAML at `yaml_path`.
///
/// # Errors
/// Either file cannot be written (the error names it).
pub fn write_ros_map(grid: &OccupancyGrid, yaml_path: impl AsRef<Path>) -> Result<(), MapError> {
    let yaml_path = yaml_path.as_ref();
    let stem = yaml_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "map".into());
    let image_name = format!("{stem}.pgm");
    let image_path = yaml_path.with_file_name(&image_name);
    let (w, h) = (grid.width(), grid.height());
    let mut pixels = Vec::with_capacity(w * h);
    for img_row in 0..h {
        let row = h - 1 - img_row;
        pixels.extend(
            grid.data()[row * w..(row + 1) * w]
                .iter()
                .map(|&v| saver_pixel(v)),
        );
    }
    let mut pgm = format!(
        "P5\n# CREATOR: sensor-models {:.3} m/pix\n{w} {h}\n255\n",
        grid.geometry().resolution()
    )
    .into_bytes();
    pgm.extend_from_slice(&pixels);
    std::fs::write(&image_path, pgm).map_err(|source| MapError::Io {
        path: image_path.clone(),
        source,
    })?;
    let o = grid.geometry().origin();
    let yaml = format!(
        "image: {image_name}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        grid.geometry().resolution(),
        o.x,
        o.y,
        o.theta
    );
    std::fs::write(yaml_path, yaml).map_err(|source| MapError::Io {
        path: yaml_path.to_path_buf(),
        source,
    })
}
