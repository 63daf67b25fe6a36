//! W1 (both ray sets) and W2 (one particle-filter update) of `shared/bench/README.md` timed as
//! the minimum over repetitions in this process, one thread:
//! `cargo run --release -p sensor-models-benches --bin raycast_min -- pcddt lut` (casters by
//! name; default every caster). The criterion benches (`--bench raycast`) measure the same
//! work; on this shared VM the minimum is the steadier figure (docs/benchmarks.md).

use std::time::Instant;

use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeCaster, UnknownCells, build_caster,
};
use sensor_models_benches::{
    SensorTable, basement, w1_grid_rays, w1_random_free_rays, w2_particles, w2_scan,
};

/// The minimum wall time of `reps` runs of `f`, in seconds.
fn min_time(reps: usize, mut f: impl FnMut()) -> f64 {
    (0..reps)
        .map(|_| {
            let t = Instant::now();
            f();
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

fn main() {
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found: set SENSOR_MODELS_DATA_DIR to shared/data");
        std::process::exit(2);
    };
    let mut kinds: Vec<CasterKind> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("a caster name"))
        .collect();
    if kinds.is_empty() {
        kinds = CasterKind::ALL.to_vec();
    }
    let options = |bins| {
        CasterOptions::default()
            .with_unknown(UnknownCells::Free)
            .with_heading_bins(bins)
            .with_lut_budget(1 << 30)
    };
    let grid_rays = w1_grid_rays(&grid);
    let random_rays = w1_random_free_rays(&grid, &white, 200_000, 1);
    let particles = w2_particles(&grid, &white, 4000, 2);
    let scan = w2_scan();
    let beams = BeamSelection::Every(18).indices(scan.beam_count());
    let table = SensorTable::new(10.0, 0.05);
    let exact = build_caster(CasterKind::Dda, &grid, 10.0, options(112)).expect("dda");
    let mut observed = vec![0.0f32; beams.len()];
    exact.expected_scan(&particles[0], &scan, &beams, &mut observed);
    println!("| method | W1 grid ns/ray | W1 random_free ns/ray | W2 ms/update |");
    println!("|---|---|---|---|");
    for kind in kinds {
        let w1 = build_caster(kind, &grid, 25.0, options(108)).expect("caster builds");
        let mut per_ray = [0.0; 2];
        for (slot, rays) in per_ray.iter_mut().zip([&grid_rays, &random_rays]) {
            let mut out = vec![0.0f32; rays.len()];
            let reps = if kind.name().contains("bresenham") || kind.name() == "dda" {
                3
            } else {
                10
            };
            *slot = min_time(reps, || w1.cast_batch(rays, &mut out)) / rays.len() as f64 * 1e9;
        }
        drop(w1);
        let w2: Box<dyn RangeCaster> =
            build_caster(kind, &grid, 10.0, options(112)).expect("caster builds");
        let mut expected = vec![0.0f32; particles.len() * beams.len()];
        let mut weights = vec![0.0f64; particles.len()];
        let update = min_time(10, || {
            w2.expected_scans(&particles, &scan, &beams, &mut expected);
            for (w, row) in weights.iter_mut().zip(expected.chunks(beams.len())) {
                *w = row
                    .iter()
                    .zip(&observed)
                    .map(|(&zs, &z)| f64::from(table.log_p(zs, z)))
                    .sum();
            }
        });
        println!(
            "| {} | {:.1} | {:.1} | {:.2} |",
            kind.name(),
            per_ray[0],
            per_ray[1],
            update * 1e3
        );
    }
}
