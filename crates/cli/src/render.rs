//! Pictures of maps and fields (PNG), with row 0 of the grid at the bottom of the picture.

use std::path::Path;

use image::{Rgb, RgbImage};
use sensor_models::maps::{CellState, DistanceField, OccupancyGrid};

use crate::error::CliError;

fn save(img: &RgbImage, path: &Path) -> Result<(), CliError> {
    img.save(path).map_err(|e| CliError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// The map as map_saver shades it: occupied black, free white, unknown grey.
pub fn map_image(grid: &OccupancyGrid) -> RgbImage {
    let (w, h) = (grid.width(), grid.height());
    RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let row = h - 1 - y as usize;
        match grid.state(x as usize, row) {
            CellState::Occupied => Rgb([0, 0, 0]),
            CellState::Free => Rgb([254, 254, 254]),
            CellState::Unknown => Rgb([205, 205, 205]),
        }
    })
}

/// Writes the map picture.
pub fn save_map_png(grid: &OccupancyGrid, path: &Path) -> Result<(), CliError> {
    save(&map_image(grid), path)
}

/// A perceptually ordered colour ramp (dark blue -> teal -> yellow), t in [0, 1].
pub fn ramp(t: f64) -> Rgb<u8> {
    const STOPS: [[f64; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let s = t * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let c = |k: usize| (STOPS[i][k] + f * (STOPS[i + 1][k] - STOPS[i][k])).round() as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Writes the distance field picture: obstacles black, distance on the colour ramp.
pub fn save_distance_png(field: &DistanceField, path: &Path) -> Result<(), CliError> {
    let g = field.geometry();
    let (w, h) = (g.width(), g.height());
    let max = f64::from(field.max_finite()).max(1e-9);
    let img = RgbImage::from_fn(w as u32, h as u32, |x, y| {
        let d = f64::from(field.get(x as usize, h - 1 - y as usize));
        if d == 0.0 {
            Rgb([0, 0, 0])
        } else {
            ramp(d / max)
        }
    });
    save(&img, path)
}
