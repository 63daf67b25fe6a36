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

use image::{DynamicImage, ImageReader};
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

/// The keys a map_server YAML may hold: nav2's, and `map_type` (which nav2's own test maps carry
/// and its loader ignores; so does this one). Any other key is refused.
pub const YAML_KEYS: [&str; 8] = [
    "image",
    "mode",
    "resolution",
    "origin",
    "negate",
    "occupied_thresh",
    "free_thresh",
    "map_type",
];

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
    if let Some(key) = map.keys().find(|k| !YAML_KEYS.contains(&k.as_str())) {
        return Err(MapError::InvalidField {
            path: yaml_path.to_path_buf(),
            field: key.clone(),
            value: map[key].to_string(),
            reason: format!(
                "is not a map_server key (expected {})",
                YAML_KEYS.join(", ")
            ),
        });
    }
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
    let io = |source| MapError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::io::BufReader::new(std::fs::File::open(path).map_err(io)?);
    decode_from(ImageReader::new(file), path, options)
}

/// Decodes a map image held in memory (PGM, PNG or BMP, by its content); `path` names it in
/// errors. The size in the image's header is checked against `options.max_cells` before any
/// pixel is decoded.
///
/// # Errors
/// Data that is not an image of those formats, an image with no pixels, or one with more cells
/// than the limit.
pub fn decode_map_image(
    bytes: &[u8],
    path: &Path,
    options: LoadOptions,
) -> Result<DynamicImage, MapError> {
    decode_from(ImageReader::new(std::io::Cursor::new(bytes)), path, options)
}

fn decode_from<R: std::io::BufRead + std::io::Seek>(
    reader: ImageReader<R>,
    path: &Path,
    options: LoadOptions,
) -> Result<DynamicImage, MapError> {
    let mut reader = reader
        .with_guessed_format()
        .map_err(|source| MapError::Io {
            path: path.to_path_buf(),
            source,
        })?;
    let decode_err = |e: image::ImageError| MapError::ImageDecode {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    // Decoders allocate at most the decoded image (8 bytes a pixel for 16-bit RGBA) and their
    // own buffers: refuse anything bigger than that for the largest map allowed.
    let mut limits = image::Limits::default();
    limits.max_alloc = Some(options.max_cells.saturating_mul(8).saturating_add(64 << 20));
    reader.limits(limits);
    let decoder = reader.into_decoder().map_err(decode_err)?;
    let (w, h) = image::ImageDecoder::dimensions(&decoder);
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
    DynamicImage::from_decoder(decoder).map_err(decode_err)
}

/// Calls `f(index, mean, opaque)` for every pixel in image order, with `mean` the mean of the
/// colour channels in `[0, max]` and `opaque` false only for a pixel with alpha below full;
/// returns `max` (255, or 65535 for 16-bit images). Reads the decoded buffer in place: no copy
/// of the image for the formats PGM, PNG and BMP decode to.
fn for_each_pixel(image: &DynamicImage, mut f: impl FnMut(usize, f64, bool)) -> f64 {
    fn run<const N: usize, T: Copy + Into<f64>>(
        pixels: impl Iterator<Item = [T; N]>,
        colour: usize,
        max: f64,
        f: &mut impl FnMut(usize, f64, bool),
    ) {
        for (i, p) in pixels.enumerate() {
            let mean = p[..colour].iter().map(|&c| c.into()).sum::<f64>() / colour as f64;
            let opaque = colour == N || p[colour].into() >= max;
            f(i, mean, opaque);
        }
    }
    let (b8, b16) = (255.0, f64::from(u16::MAX));
    match image {
        DynamicImage::ImageLuma8(b) => run(b.pixels().map(|p| p.0), 1, b8, &mut f),
        DynamicImage::ImageLumaA8(b) => run(b.pixels().map(|p| p.0), 1, b8, &mut f),
        DynamicImage::ImageRgb8(b) => run(b.pixels().map(|p| p.0), 3, b8, &mut f),
        DynamicImage::ImageRgba8(b) => run(b.pixels().map(|p| p.0), 3, b8, &mut f),
        DynamicImage::ImageLuma16(b) => run(b.pixels().map(|p| p.0), 1, b16, &mut f),
        DynamicImage::ImageLumaA16(b) => run(b.pixels().map(|p| p.0), 1, b16, &mut f),
        DynamicImage::ImageRgb16(b) => run(b.pixels().map(|p| p.0), 3, b16, &mut f),
        DynamicImage::ImageRgba16(b) => run(b.pixels().map(|p| p.0), 3, b16, &mut f),
        other => {
            // Formats none of the map decoders produce (floating point): converted once.
            let has_alpha = other.color().has_alpha();
            let rgba = other.to_rgba16();
            let colour = 3;
            for (i, p) in rgba.pixels().enumerate() {
                let mean = p.0[..colour].iter().map(|&c| f64::from(c)).sum::<f64>() / 3.0;
                f(i, mean, !has_alpha || f64::from(p.0[3]) >= b16);
            }
            return b16;
        }
    }
    if image.color().bytes_per_pixel() / image.color().channel_count() > 1 {
        b16
    } else {
        b8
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
    let mut data = vec![-1i8; w * h];
    let max = if image.color().bytes_per_pixel() / image.color().channel_count() > 1 {
        f64::from(u16::MAX)
    } else {
        255.0
    };
    for_each_pixel(image, |i, mean, opaque| {
        let (img_row, col) = (i / w, i % w);
        let row = h - 1 - img_row;
        {
            let occ = if meta.negate {
                mean / max
            } else {
                (max - mean) / max
            };
            let value = match meta.mode {
                MapMode::Raw => {
                    let v = mean.round();
                    if (0.0..=100.0).contains(&v) {
                        v as i8
                    } else {
                        -1
                    }
                }
                _ if occ > meta.occupied_thresh => 100,
                _ if occ < meta.free_thresh => 0,
                MapMode::Trinary => -1,
                MapMode::Scale if !opaque => -1,
                MapMode::Scale => {
                    let r = (occ - meta.free_thresh) / (meta.occupied_thresh - meta.free_thresh);
                    (r * 100.0).round_ties_even().clamp(0.0, 100.0) as i8
                }
            };
            data[row * w + col] = value;
        }
    });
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
    if meta.image.is_dir() {
        return Err(MapError::Io {
            path: meta.image.clone(),
            source: std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                format!("is a folder, not the image {} names", yaml_path.display()),
            ),
        });
    }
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

/// The grid as map_saver shades it, one grey pixel a cell: occupied 0, free 254, unknown 205;
/// the image's top row is the map's top (largest y), as a map image is stored. What `map save`,
/// the CLI's pictures and the interactive page all draw.
pub fn map_picture(grid: &OccupancyGrid) -> image::GrayImage {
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
    image::GrayImage::from_raw(w as u32, h as u32, pixels)
        .unwrap_or_else(|| unreachable!("the buffer has width x height pixels"))
}

/// Writes a grid as map_saver does: `<stem>.pgm` (binary, trinary 0 / 254 / 205) beside the
/// YAML at `yaml_path`, both atomically (temporary files renamed into place only when both are
/// complete, the image first), the image name quoted so that any file name reads back.
///
/// # Errors
/// Either file cannot be written (the error names it).
pub fn write_ros_map(grid: &OccupancyGrid, yaml_path: impl AsRef<Path>) -> Result<(), MapError> {
    let yaml_path = yaml_path.as_ref();
    let image_path = ros_image_path(yaml_path);
    let image_name = image_path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let (w, h) = (grid.width(), grid.height());
    let pixels = map_picture(grid).into_raw();
    let mut pgm = format!(
        "P5\n# CREATOR: sensor-models {:.3} m/pix\n{w} {h}\n255\n",
        grid.geometry().resolution()
    )
    .into_bytes();
    pgm.extend_from_slice(&pixels);
    let o = grid.geometry().origin();
    // A JSON string is a YAML double-quoted scalar: any file name (`#`, `: `, `[`, quotes,
    // non-ASCII) reads back as itself.
    let quoted = serde_json::Value::String(image_name).to_string();
    let yaml = format!(
        "image: {quoted}\nmode: trinary\nresolution: {}\norigin: [{}, {}, {}]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n",
        grid.geometry().resolution(),
        o.x,
        o.y,
        o.theta
    );
    // Both files complete before either replaces anything; the YAML, which names the image,
    // goes last.
    sensor_models_core::write_all_atomically(&[(&image_path, &pgm), (yaml_path, yaml.as_bytes())])
        .map_err(|(path, source)| MapError::Io { path, source })
}

/// The image file [`write_ros_map`] writes beside `yaml_path`: `<stem>.pgm`.
pub fn ros_image_path(yaml_path: impl AsRef<Path>) -> PathBuf {
    let yaml_path = yaml_path.as_ref();
    let stem = yaml_path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "map".into());
    yaml_path.with_file_name(format!("{stem}.pgm"))
}
