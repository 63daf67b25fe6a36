//! A map image is decoded with a few bytes of transient memory per cell (the decoded buffer and
//! the cells), and a map JSON without a document tree: checked with an allocator that records
//! the peak of live heap bytes.
#![allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only counts bytes.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};

use sensor_models_maps::{
    LoadOptions, MapMode, MapYaml, Pose2, decode_map_image, grid_from_image, parse_map_json,
};

struct Peak;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Peak {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
        PEAK.fetch_max(live, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static ALLOCATOR: Peak = Peak;

fn peak_during<T>(f: impl FnOnce() -> T) -> (T, usize) {
    let before = LIVE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let out = f();
    (out, PEAK.load(Ordering::Relaxed).saturating_sub(before))
}

#[test]
fn images_and_json_maps_decode_in_a_few_bytes_per_cell() {
    let (w, h) = (2000u32, 1500u32);
    let cells = (w * h) as usize;
    let img = image::GrayImage::from_fn(w, h, |x, y| {
        image::Luma([if (x / 7 + y / 5) % 9 == 0 { 0 } else { 254 }])
    });
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let png = png.into_inner();
    drop(img);
    let meta = MapYaml {
        image: "m.png".into(),
        resolution: 0.05,
        origin: Pose2::IDENTITY,
        negate: false,
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode: MapMode::Trinary,
    };
    let path = Path::new("m.png");
    let (grid, extra) = peak_during(|| {
        let image = decode_map_image(&png, path, LoadOptions::default()).unwrap();
        grid_from_image(&image, &meta, path, LoadOptions::default()).unwrap()
    });
    assert_eq!(grid.data().len(), cells);
    // The grey buffer (1 byte a cell) and the cells (1 byte): well under 4 bytes a cell.
    assert!(
        extra < 4 * cells,
        "decoding took {extra} bytes for {cells} cells"
    );
    // The map JSON: the text is the caller's; parsing adds the cells, not a tree (a tree of
    // serde_json values is tens of bytes a cell).
    let text = sensor_models_maps::map_json_string(&grid);
    drop(grid);
    let (grid, extra) =
        peak_during(|| parse_map_json(&text, Path::new("m.json"), LoadOptions::default()).unwrap());
    assert_eq!(grid.data().len(), cells);
    assert!(
        extra < 4 * cells,
        "parsing took {extra} bytes for {cells} cells"
    );
}
