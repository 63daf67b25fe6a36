//! Workload loaders shared by the benches (see `shared/bench/README.md`).
//!
//! The standard workloads live outside the repository, in `../shared/bench/`; set
//! `SENSOR_MODELS_BENCH_DIR` to point elsewhere. A bench whose workload is missing says so and
//! skips it, so that `cargo bench` still runs on a fresh clone.

use std::path::PathBuf;

use sensor_models::maps::{GridGeometry, OccupancyGrid, Pose2};

/// The folder that holds the standard workloads.
pub fn bench_dir() -> PathBuf {
    std::env::var_os("SENSOR_MODELS_BENCH_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/bench"))
        })
}

/// W3's map: `cluster-2000x60/map_int8.bin`, 1000 x 1000 cells at 0.05 m, row 0 at the bottom.
pub fn w3_map() -> Option<OccupancyGrid> {
    let bytes = std::fs::read(bench_dir().join("cluster-2000x60/map_int8.bin")).ok()?;
    if bytes.len() != 1_000_000 {
        return None;
    }
    let geometry = GridGeometry::new(1000, 1000, 0.05, Pose2::IDENTITY).ok()?;
    OccupancyGrid::new(geometry, bytes.into_iter().map(|b| b as i8).collect()).ok()
}
