//! `sensor-models raycast MAP --method M --max-range R --queries POSES`.

use std::path::Path;
use std::time::Instant;

use serde_json::json;

use sensor_models::maps::{LoadOptions, Pose2, load_map};
use sensor_models::raycast::{CasterKind, CasterOptions, UnknownCells, build_caster};

use crate::error::CliError;
use crate::input::read_poses;

/// What `raycast` is asked to do.
pub struct RaycastArgs<'a> {
    /// The map file.
    pub map: &'a Path,
    /// The caster.
    pub method: CasterKind,
    /// Maximum range in metres.
    pub max_range: f64,
    /// The poses JSON.
    pub queries: &'a Path,
    /// Unknown cells stop rays.
    pub unknown_occupied: bool,
    /// Heading bins (CDDT, pruned CDDT, LUT).
    pub heading_bins: usize,
    /// LUT memory budget in MiB.
    pub lut_budget_mib: u64,
}

/// Runs `raycast`.
pub fn run(args: &RaycastArgs<'_>, json: bool) -> Result<(), CliError> {
    let grid = load_map(args.map, LoadOptions::default())?;
    let poses: Vec<Pose2> = read_poses(args.queries)?;
    let options = CasterOptions::default()
        .with_unknown(if args.unknown_occupied {
            UnknownCells::Occupied
        } else {
            UnknownCells::Free
        })
        .with_heading_bins(args.heading_bins)
        .with_lut_budget(args.lut_budget_mib.saturating_mul(1 << 20));
    let started = Instant::now();
    let caster = build_caster(args.method, &grid, args.max_range, options)?;
    let build = started.elapsed();
    let mut ranges = vec![0.0f32; poses.len()];
    let started = Instant::now();
    caster.cast_batch(&poses, &mut ranges);
    let cast = started.elapsed();
    if json {
        println!("{}", json!({ "ranges": ranges }));
    } else {
        println!(
            "{} on {} ({} x {} cells), max range {} m: built in {:.1} ms, {} KiB",
            caster.name(),
            args.map.display(),
            grid.width(),
            grid.height(),
            args.max_range,
            build.as_secs_f64() * 1e3,
            caster.memory_bytes() / 1024
        );
        for (p, r) in poses.iter().zip(&ranges) {
            println!("({:.3}, {:.3}, {:.4})  {r:.4} m", p.x, p.y, p.theta);
        }
        println!("{} rays in {:.3} ms", poses.len(), cast.as_secs_f64() * 1e3);
    }
    Ok(())
}
