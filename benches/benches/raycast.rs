//! W1 (rays on the basement) and W2 (a particle-filter update) of `benches/README.md`,
//! for every caster. Build outside the timed loop; one thread unless `--features parallel`.

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, UnknownCells, build_caster,
};
use sensor_models_benches::{
    SensorTable, basement, w1_grid_rays, w1_random_free_rays, w2_particles, w2_scan,
};

fn options(bins: usize) -> CasterOptions {
    CasterOptions::default()
        .with_unknown(UnknownCells::Free)
        .with_heading_bins(bins)
        .with_lut_budget(1 << 30)
}

fn w1(c: &mut Criterion) {
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found (set SENSOR_MODELS_DATA_DIR); skipping W1");
        return;
    };
    let grid_rays = w1_grid_rays(&grid);
    let random_rays = w1_random_free_rays(&grid, &white, 200_000, 1);
    for kind in CasterKind::ALL {
        let caster = build_caster(kind, &grid, 25.0, options(108)).expect("caster builds");
        for (name, rays) in [("grid", &grid_rays), ("random_free", &random_rays)] {
            let mut group = c.benchmark_group(format!("w1_{name}"));
            group.sample_size(10);
            group.warm_up_time(Duration::from_millis(500));
            group.measurement_time(Duration::from_secs(3));
            group.throughput(Throughput::Elements(rays.len() as u64));
            let mut out = vec![0.0f32; rays.len()];
            group.bench_function(kind.name(), |b| {
                b.iter(|| caster.cast_batch(rays, &mut out));
            });
            group.finish();
        }
    }
}

fn w2(c: &mut Criterion) {
    let Some((grid, white)) = basement() else {
        eprintln!("basement map not found; skipping W2");
        return;
    };
    let particles = w2_particles(&grid, &white, 4000, 2);
    let scan = w2_scan();
    let beams = BeamSelection::Every(18).indices(scan.beam_count());
    assert_eq!(beams.len(), 61);
    let table = SensorTable::new(10.0, 0.05);
    // The observation: the exact scan from the first particle.
    let exact = build_caster(CasterKind::Dda, &grid, 10.0, options(112)).expect("dda");
    let mut observed = vec![0.0f32; beams.len()];
    exact.expected_scan(&particles[0], &scan, &beams, &mut observed);
    let mut group = c.benchmark_group("w2_update");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements((particles.len() * beams.len()) as u64));
    for kind in CasterKind::ALL {
        let caster = build_caster(kind, &grid, 10.0, options(112)).expect("caster builds");
        let mut expected = vec![0.0f32; particles.len() * beams.len()];
        let mut weights = vec![0.0f64; particles.len()];
        group.bench_function(kind.name(), |b| {
            b.iter(|| {
                caster.expected_scans(&particles, &scan, &beams, &mut expected);
                for (w, row) in weights.iter_mut().zip(expected.chunks(beams.len())) {
                    *w = row
                        .iter()
                        .zip(&observed)
                        .map(|(&zs, &z)| f64::from(table.log_p(zs, z)))
                        .sum();
                }
            });
        });
    }
    group.finish();
}

criterion_group!(benches, w1, w2);
criterion_main!(benches);
