//! The map as a PNG for the page.

use sensor_models::maps::{OccupancyGrid, map_picture};

/// The map as map_saver shades it (`maps::map_picture`), PNG-encoded.
pub fn map_png(grid: &OccupancyGrid) -> Vec<u8> {
    let mut out = Vec::new();
    // A PNG of an in-memory image cannot fail to encode into a Vec.
    let _ =
        map_picture(grid).write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png);
    out
}
