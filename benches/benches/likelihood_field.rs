//! W3 of `benches/README.md`: a tracking cloud of 2000 particles x 60 beams on a
//! 1000 x 1000 map, with the likelihood field (table build included as its own bench).

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::raycast::BeamSelection;
use sensor_models_benches::{w3_cloud, w3_map, w3_scan};

fn bench(c: &mut Criterion) {
    let (Some(grid), Some((particles, angles, ranges))) = (w3_map(), w3_cloud()) else {
        eprintln!("W3 files not found (set SENSOR_MODELS_BENCH_DIR); skipping");
        return;
    };
    let n = ranges.len();
    let scan = w3_scan(&angles, ranges);
    let beams = BeamSelection::All.indices(n);
    let params = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 0.2,
        max_range: 30.0,
        distance_cap: None,
    };
    let mut group = c.benchmark_group("w3_likelihood_field");
    group.sample_size(20);
    group.warm_up_time(Duration::from_millis(500));
    group.measurement_time(Duration::from_secs(3));
    group.throughput(Throughput::Elements(grid.geometry().len() as u64));
    group.bench_function("build_1000x1000", |b| {
        b.iter(|| LikelihoodField::new(&grid, params, FieldOptions::default()).expect("builds"))
    });
    let field = LikelihoodField::new(&grid, params, FieldOptions::default()).expect("builds");
    let mut out = vec![0.0f64; particles.len()];
    group.throughput(Throughput::Elements((particles.len() * n) as u64));
    group.bench_function("score_2000x60", |b| {
        b.iter(|| field.scan_log_likelihoods(&scan, &beams, &particles, &mut out))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
