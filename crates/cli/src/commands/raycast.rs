//! `sensor-models raycast MAP --method M --max-range R --queries POSES`.

use std::path::PathBuf;
use std::time::Instant;

use serde_json::json;

use sensor_models::core::f32_as_f64;
use sensor_models::maps::{LoadOptions, Pose2, load_map};
use sensor_models::raycast::{CasterKind, CasterOptions, build_caster};

use crate::args::{self, JsonOutput, UnknownArg};

use crate::error::CliError;
use crate::input::read_poses;

/// `raycast MAP --method M --max-range R --queries POSES`.
#[derive(clap::Args, Debug)]
pub struct RaycastArgs {
    /// The map: a map_server YAML or a map JSON.
    map: PathBuf,
    /// The caster: bresenham, dda (exact), ray-marching, cddt, pcddt or lut.
    #[arg(long, default_value = "dda", value_parser = args::caster_kind)]
    method: CasterKind,
    /// Maximum range in metres.
    #[arg(long, value_parser = args::positive)]
    max_range: f64,
    /// JSON poses [[x, y, theta], ...] in world metres and radians.
    #[arg(long)]
    queries: PathBuf,
    /// How unknown cells treat rays: free (pass through) or occupied (stop).
    #[arg(long, value_enum, default_value = "free")]
    unknown: UnknownArg,
    /// Heading bins over the full circle (cddt, pcddt, lut).
    #[arg(long, default_value_t = sensor_models::raycast::DEFAULT_HEADING_BINS)]
    heading_bins: usize,
    /// Memory budget of the lookup table, MiB.
    #[arg(long, default_value_t = 1024)]
    lut_budget_mib: u64,
    #[command(flatten)]
    output: JsonOutput,
}

/// Runs `raycast`.
pub fn run(args: &RaycastArgs) -> Result<(), CliError> {
    let json = args.output.json;
    let grid = load_map(&args.map, LoadOptions::default())?;
    let poses: Vec<Pose2> = read_poses(&args.queries)?;
    let options = CasterOptions::default()
        .with_unknown(args.unknown.into())
        .with_heading_bins(args.heading_bins)
        .with_lut_budget(args.lut_budget_mib.saturating_mul(1 << 20));
    let started = Instant::now();
    let caster = build_caster(args.method, &grid, args.max_range, options)
        .map_err(crate::error::raycast_flags)?;
    let build = started.elapsed();
    let mut ranges = vec![0.0f32; poses.len()];
    let started = Instant::now();
    caster.cast_batch(&poses, &mut ranges);
    let cast = started.elapsed();
    if json {
        let ranges: Vec<f64> = ranges.iter().copied().map(f32_as_f64).collect();
        outln!("{}", json!({ "ranges": ranges }));
    } else {
        outln!(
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
            outln!("({:.3}, {:.3}, {:.4})  {r:.4} m", p.x, p.y, p.theta);
        }
        outln!("{} rays in {:.3} ms", poses.len(), cast.as_secs_f64() * 1e3);
    }
    Ok(())
}
