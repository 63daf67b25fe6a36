//! The exact distance transform on W3's 1000 x 1000 map and on a 4000 x 4000 map.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::maps::{DistanceField, GridGeometry, OccupancyGrid, Pose2, office};
use sensor_models_benches::w3_map;

/// A 4000 x 4000 map at 0.05 m: border walls, 400 random boxes, seeded.
fn big_map() -> OccupancyGrid {
    let n = 4000;
    let geometry = GridGeometry::new(n, n, 0.05, Pose2::IDENTITY).expect("valid geometry");
    let mut grid = OccupancyGrid::filled(geometry, 0);
    grid.fill_rect(0, 0, n - 1, 1, 100);
    grid.fill_rect(0, n - 2, n - 1, n - 1, 100);
    grid.fill_rect(0, 0, 1, n - 1, 100);
    grid.fill_rect(n - 2, 0, n - 1, n - 1, 100);
    let mut rng = StdRng::seed_from_u64(42);
    for _ in 0..400 {
        let c = rng.random_range(0..n - 100);
        let r = rng.random_range(0..n - 100);
        let (w, h) = (rng.random_range(2..100), rng.random_range(2..100));
        grid.fill_rect(c, r, c + w, r + h, 100);
    }
    grid
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("edt");
    group.sample_size(20);
    let mut maps = vec![("office_400x300", office().grid)];
    match w3_map() {
        Some(m) => maps.push(("w3_1000x1000", m)),
        None => eprintln!("W3 map not found (set SENSOR_MODELS_BENCH_DIR); skipping it"),
    }
    maps.push(("random_4000x4000", big_map()));
    for (name, grid) in &maps {
        group.throughput(Throughput::Elements(grid.geometry().len() as u64));
        group.bench_function(*name, |b| b.iter(|| DistanceField::new(grid)));
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
