//! The landmark model: likelihood per measurement, and each association method for 20
//! measurements against 100 landmarks (seeded scene, pose uncertainty 0.3 m / 3 degrees).

use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, LandmarkParams, Measurement, associate,
};
use sensor_models::maps::{Landmark, LandmarkMap, Pose2};

fn scene() -> (FeatureModel, LandmarkMap, Pose2, Vec<Measurement>) {
    let mut rng = StdRng::seed_from_u64(9);
    let p = LandmarkParams {
        sigma_range: 0.1,
        sigma_bearing: 0.02,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(p, Pose2::IDENTITY).expect("valid");
    let landmarks: Vec<Landmark> = (0..100)
        .map(|id| Landmark {
            id,
            x: (id % 10) as f64 * 4.0 + rng.random_range(-0.5..0.5),
            y: (id / 10) as f64 * 4.0 + rng.random_range(-0.5..0.5),
            signature: 0.0,
        })
        .collect();
    let map = LandmarkMap::new(landmarks).expect("unique ids");
    let pose = Pose2::new(18.0, 18.0, 0.4);
    let mut seen = model.sample_measurements(&map, &pose, std::f64::consts::TAU, 12.0, &mut rng);
    seen.truncate(20);
    assert_eq!(seen.len(), 20);
    (model, map, pose, seen.into_iter().map(|(_, z)| z).collect())
}

fn bench(c: &mut Criterion) {
    let (model, map, pose, z) = scene();
    let mut group = c.benchmark_group("features");
    group.warm_up_time(Duration::from_millis(300));
    group.measurement_time(Duration::from_secs(2));
    let l = map.landmarks()[44];
    group.bench_function("log_likelihood", |b| {
        b.iter(|| model.log_likelihood(&z[0], &pose, &l))
    });
    let cov = Matrix3::from_diagonal(&Vector3::new(0.09, 0.09, 3f64.to_radians().powi(2)));
    for method in AssociationMethod::ALL {
        let options = AssociationOptions::default()
            .with_method(method)
            .with_pose_covariance(cov);
        group.bench_function(format!("associate_20x100_{method:?}"), |b| {
            b.iter(|| associate(&model, &map, &pose, &z, &options))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
