//! One caster on one workload, repeated, for a profiler or for comparing two builds:
//! `cargo run --release -p sensor-models-benches --bin raycast_profile -- ray-marching w1-grid 30`
//! (workloads `w1-grid`, `w1-random`, `w2`; the last argument is the repetitions). Prints the
//! minimum and the median per ray (W1) or per update (W2); run it under `perf record` or
//! `valgrind --tool=callgrind` to see where one workload's time goes. W2 here is the casting
//! alone (the sensor model's lookups are `raycast_min`'s). It also counts the rays whose range
//! differs from the exact traversal's (`dda`) by more than 1e-4 m, and the largest difference.

use std::time::Instant;

use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeCaster, UnknownCells, build_caster,
};
use sensor_models_benches::{basement, w1_grid_rays, w1_random_free_rays, w2_particles, w2_scan};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let usage = "usage: raycast_profile CASTER (w1-grid | w1-random | w2) [REPS]";
    let (Some(kind), Some(workload)) = (args.first(), args.get(1)) else {
        eprintln!("{usage}");
        std::process::exit(2);
    };
    let kind: CasterKind = kind.parse().unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2);
    });
    let reps: usize = args
        .get(2)
        .map_or(Ok(20), |r| r.parse())
        .unwrap_or_else(|_| {
            eprintln!("{usage}");
            std::process::exit(2);
        });
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found: set SENSOR_MODELS_DATA_DIR to shared/data");
        std::process::exit(2);
    };
    let options = |bins| {
        CasterOptions::default()
            .with_unknown(UnknownCells::Free)
            .with_heading_bins(bins)
            .with_lut_budget(1 << 30)
    };
    // Each workload as a function that casts with a caster into its output.
    type Work = Box<dyn Fn(&dyn RangeCaster, &mut [f32])>;
    let (work, max_range, bins, outputs, per): (Work, f64, usize, usize, f64) =
        match workload.as_str() {
            "w1-grid" | "w1-random" => {
                let rays = if workload == "w1-grid" {
                    w1_grid_rays(&grid)
                } else {
                    w1_random_free_rays(&grid, &white, 200_000, 1)
                };
                let n = rays.len();
                let work: Work = Box::new(move |c, out| c.cast_batch(&rays, out));
                (work, 25.0, 108, n, n as f64)
            }
            "w2" => {
                let particles = w2_particles(&grid, &white, 4000, 2);
                let scan = w2_scan();
                let beams = BeamSelection::Every(18).indices(scan.beam_count());
                let n = particles.len() * beams.len();
                let work: Work =
                    Box::new(move |c, out| c.expected_scans(&particles, &scan, &beams, out));
                (work, 10.0, 112, n, 1e-6)
            }
            _ => {
                eprintln!("{usage}");
                std::process::exit(2);
            }
        };
    let caster = build_caster(kind, &grid, max_range, options(bins)).expect("caster builds");
    let mut out = vec![0.0f32; outputs];
    let mut times: Vec<f64> = (0..reps.max(1))
        .map(|_| {
            let t = Instant::now();
            work(caster.as_ref(), &mut out);
            t.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    let unit = if per < 1.0 { "ms/update" } else { "ns/ray" };
    let scale = if per < 1.0 { 1e3 } else { 1e9 / per };
    println!(
        "{} {workload}: min {:.2} median {:.2} {unit}",
        kind.name(),
        times[0] * scale,
        times[times.len() / 2] * scale
    );
    let exact = build_caster(CasterKind::Dda, &grid, max_range, options(bins)).expect("dda");
    let mut want = vec![0.0f32; outputs];
    work(exact.as_ref(), &mut want);
    let differences: Vec<f32> = out.iter().zip(&want).map(|(a, b)| (a - b).abs()).collect();
    let off = differences.iter().filter(|&&d| d > 1e-4).count();
    let largest = differences.iter().copied().fold(0.0f32, f32::max);
    println!("  against dda: {off} of {outputs} differ by more than 1e-4 m; largest {largest} m");
}
