//! How cost grows with the work, as the markdown tables of docs/benchmarks.md:
//! `cargo run --release -p sensor-models-reports --bin scaling_report` (one thread; add
//! `--features parallel` for two). Three tables:
//! 1. map size (250^2 .. 4000^2 cells of seeded random boxes): the exact EDT and each caster's
//!    build (the lookup table up to 1000^2: beyond, its build takes minutes and 2000^2 x 108
//!    bins is 0.86 GB);
//! 2. heading bins and max range: CDDT, pruned CDDT (on W1's basement) and the lookup table (on
//!    the built-in office, 400 x 300) build time, memory and one W2-style update;
//! 3. particles (100 .. 100,000): one W2-style update (61 beams, 10 m) on the basement, per
//!    caster, ms per update and ns per beam.

use std::time::Instant;

use sensor_models::maps::{DistanceField, OccupancyGrid, office};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeCaster, ScanGeometry, UnknownCells, build_caster,
};
use sensor_models_benches::{basement, random_boxes_map, w2_particles, w2_scan};

fn options(bins: usize) -> CasterOptions {
    CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(bins)
        .with_lut_budget(1 << 30)
}

/// Seconds of the fastest of `reps` runs.
fn min_seconds(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn mib(bytes: usize) -> f64 {
    bytes as f64 / (1u64 << 20) as f64
}

/// The expected scans of `particles` (the update's cast part), fastest of `reps`, in seconds.
fn update_seconds(
    caster: &dyn RangeCaster,
    particles: &[sensor_models::maps::Pose2],
    scan: &ScanGeometry,
    beams: &[usize],
    reps: usize,
) -> f64 {
    let mut out = vec![0.0f32; particles.len() * beams.len()];
    min_seconds(reps, || {
        caster.expected_scans(particles, scan, beams, &mut out)
    })
}

fn map_sizes() {
    println!("| cells | EDT | ray-marching | cddt | pcddt | lut (108 bins) |");
    println!("|---|---|---|---|---|---|");
    for n in [250usize, 500, 1000, 2000, 4000] {
        let grid = random_boxes_map(n, 42);
        let reps = if n <= 1000 { 5 } else { 2 };
        let edt = min_seconds(reps, || {
            DistanceField::new(&grid);
        });
        let mut row = format!("| {n}^2 | {:.1} ms |", edt * 1e3);
        for kind in [
            CasterKind::RayMarching,
            CasterKind::Cddt,
            CasterKind::PrunedCddt,
            CasterKind::Lut,
        ] {
            if kind == CasterKind::Lut && n > 1000 {
                row.push_str(" - |");
                continue;
            }
            let reps = if kind == CasterKind::Lut { 1 } else { reps };
            let mut memory = 0;
            let t = min_seconds(reps, || {
                let c = build_caster(kind, &grid, 25.0, options(108)).expect("builds");
                memory = c.memory_bytes();
            });
            row.push_str(&format!(" {:.3} s, {:.1} MiB |", t, mib(memory)));
        }
        println!("{row}");
    }
}

fn bins_and_range(basement: &OccupancyGrid, office: &OccupancyGrid) {
    let scan = w2_scan();
    let beams = BeamSelection::Every(18).indices(scan.beam_count());
    println!("| caster (map) | bins | max range | build | memory | W2-style update |");
    println!("|---|---|---|---|---|---|");
    for (kind, grid, name) in [
        (CasterKind::Cddt, basement, "basement"),
        (CasterKind::PrunedCddt, basement, "basement"),
        (CasterKind::Lut, office, "office"),
    ] {
        let white: Vec<(usize, usize)> = (0..grid.height())
            .flat_map(|r| (0..grid.width()).map(move |c| (c, r)))
            .filter(|&(c, r)| grid.get(c, r) == 0)
            .collect();
        let particles = w2_particles(grid, &white, 4000, 2);
        for bins in [54usize, 108, 216, 432] {
            for range in [10.0f64, 25.0, 50.0] {
                if kind == CasterKind::Lut && range != 10.0 && bins != 108 {
                    continue;
                }
                let started = Instant::now();
                let c = build_caster(kind, grid, range, options(bins)).expect("builds");
                let build = started.elapsed().as_secs_f64();
                let update = update_seconds(c.as_ref(), &particles, &scan, &beams, 5);
                println!(
                    "| {} ({name}) | {bins} | {range} m | {build:.3} s | {:.2} MiB | {:.2} ms |",
                    kind.name(),
                    mib(c.memory_bytes()),
                    update * 1e3
                );
            }
        }
    }
}

fn particle_counts(grid: &OccupancyGrid, white: &[(usize, usize)]) {
    let scan = w2_scan();
    let beams = BeamSelection::Every(18).indices(scan.beam_count());
    let kinds = [
        CasterKind::RayMarching,
        CasterKind::Cddt,
        CasterKind::PrunedCddt,
        CasterKind::Lut,
    ];
    let casters: Vec<Box<dyn RangeCaster>> = kinds
        .iter()
        .map(|&k| build_caster(k, grid, 10.0, options(112)).expect("builds"))
        .collect();
    let mut header = String::from("| particles |");
    for k in kinds {
        header.push_str(&format!(" {} |", k.name()));
    }
    println!("{header}");
    println!("|---|---|---|---|---|");
    for n in [100usize, 1000, 10_000, 100_000] {
        let particles = w2_particles(grid, white, n, 2);
        let reps = if n >= 100_000 { 2 } else { 5 };
        let mut row = format!("| {n} |");
        for c in &casters {
            let t = update_seconds(c.as_ref(), &particles, &scan, &beams, reps);
            row.push_str(&format!(
                " {:.3} ms; {:.1} |",
                t * 1e3,
                t / (n * beams.len()) as f64 * 1e9
            ));
        }
        println!("{row}");
    }
}

fn main() {
    let Some((basement_map, white)) = basement() else {
        eprintln!("basement map not found: set SENSOR_MODELS_DATA_DIR to shared/data");
        std::process::exit(2);
    };
    println!("## Map size (seeded random boxes, 0.05 m cells, 25 m max range)\n");
    map_sizes();
    println!("\n## Heading bins and max range\n");
    bins_and_range(&basement_map, &office().grid);
    println!(
        "\n## Particles (W2-style update: 61 beams, 10 m, 112 bins, basement; ms, ns per beam)\n"
    );
    particle_counts(&basement_map, &white);
}
