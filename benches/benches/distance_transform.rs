//! The exact distance transform on W3's 1000 x 1000 map and on a 4000 x 4000 map.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use sensor_models::maps::{DistanceField, office};
use sensor_models_benches::{random_boxes_map, w3_map};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("edt");
    group.sample_size(20);
    let mut maps = vec![("office_400x300", office().grid)];
    match w3_map() {
        Some(m) => maps.push(("w3_1000x1000", m)),
        None => eprintln!("W3 map not found (set SENSOR_MODELS_BENCH_DIR); skipping it"),
    }
    maps.push(("random_4000x4000", random_boxes_map(4000, 42)));
    for (name, grid) in &maps {
        group.throughput(Throughput::Elements(grid.geometry().len() as u64));
        group.bench_function(*name, |b| b.iter(|| DistanceField::new(grid)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
