//! The map as a PNG for the page.

use sensor_models::maps::{CellState, OccupancyGrid};

/// Free white, occupied black, unknown grey; the image's top row is the map's top (largest y).
pub fn map_png(grid: &OccupancyGrid) -> Vec<u8> {
    let g = grid.geometry();
    let (w, h) = (g.width(), g.height());
    let mut pixels = vec![0u8; w * h];
    for row in 0..h {
        for col in 0..w {
            let v = match grid.state(col, row) {
                CellState::Free => 255,
                CellState::Occupied => 0,
                CellState::Unknown => 190,
            };
            pixels[(h - 1 - row) * w + col] = v;
        }
    }
    let mut out = Vec::new();
    let image = image::GrayImage::from_raw(w as u32, h as u32, pixels)
        .unwrap_or_else(|| unreachable!("the buffer has width x height pixels"));
    // A PNG of an in-memory image cannot fail to encode into a Vec.
    let _ = image.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png);
    out
}
