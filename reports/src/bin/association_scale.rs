//! How long each association method takes as the problem grows: `cargo run --release -p
//! sensor-models-reports --bin association_scale`. One core, seeded.
//!
//! - `n x n`: n landmarks on a jittered grid (2 m spacing), every one measured once from the
//!   field's centre (range and bearing noise 0.05 m, 0.01 rad), the pose known to 0.1 m and 1
//!   degree (its covariance given to the methods).
//! - the cluster: 400 landmarks, 40 of them packed 0.2 m apart in one corner, all 40 measured:
//!   one cluster of 40 mutually gated measurements.
//! - the uniform field: n landmarks uniform over a square of 9.6 n m^2 (one per 9.6 m^2), all
//!   measured from its centre (0.1 m, 0.01 rad noise), the pose estimate drawn from its
//!   covariance (0.2 m, 0.2 m, 0.03 rad): far landmarks' bearing uncertainty spans several
//!   neighbours, so the candidate graph is one large cluster.

use std::time::Instant;

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, JointTest, LandmarkParams, Measurement,
    associate,
};
use sensor_models::maps::{Landmark, LandmarkMap, Pose2};

fn scene(
    positions: &[(f64, f64)],
    measured: &[usize],
    truth: Pose2,
    model: &FeatureModel,
    rng: &mut StdRng,
) -> (LandmarkMap, Vec<Measurement>) {
    let landmarks: Vec<Landmark> = positions
        .iter()
        .enumerate()
        .map(|(id, &(x, y))| Landmark {
            id: id as u32,
            x,
            y,
            signature: 0.0,
        })
        .collect();
    let p = model.params();
    let nr = Normal::new(0.0, p.sigma_range).expect("valid");
    let nb = Normal::new(0.0, p.sigma_bearing).expect("valid");
    let z = measured
        .iter()
        .map(|&j| {
            let e = model.expected(&truth, &landmarks[j]);
            Measurement {
                range: e.range + nr.sample(rng),
                bearing: e.bearing + nb.sample(rng),
                signature: 0.0,
            }
        })
        .collect();
    (LandmarkMap::new(landmarks).expect("unique ids"), z)
}

/// The columns: every method, JCBB with both joint tests.
const COLUMNS: [(AssociationMethod, JointTest); 5] = [
    (
        AssociationMethod::MaximumLikelihood,
        JointTest::Relinearized,
    ),
    (AssociationMethod::NearestNeighbor, JointTest::Relinearized),
    (
        AssociationMethod::GlobalNearestNeighbor,
        JointTest::Relinearized,
    ),
    (AssociationMethod::Jcbb, JointTest::Relinearized),
    (AssociationMethod::Jcbb, JointTest::Linear),
];

fn time(
    label: &str,
    model: &FeatureModel,
    map: &LandmarkMap,
    estimate: &Pose2,
    z: &[Measurement],
    cov: Matrix3<f64>,
    measured: &[usize],
) {
    let mut row = format!("| {label} |");
    for (method, test) in COLUMNS {
        let options = AssociationOptions::default()
            .with_method(method)
            .with_joint_test(test)
            .with_pose_covariance(cov);
        let started = Instant::now();
        let a = associate(model, map, estimate, z, &options);
        let ms = started.elapsed().as_secs_f64() * 1e3;
        let right = a
            .correspondences
            .iter()
            .enumerate()
            .filter(|(i, c)| **c == Some(measured[*i] as u32))
            .count();
        let paired = a.correspondences.iter().filter(|c| c.is_some()).count();
        let fell = if a.fell_back { ", fell back" } else { "" };
        row.push_str(&format!(" {ms:.1} ms ({right}/{paired} right{fell}) |"));
    }
    println!("{row}");
}

/// The uniform field of `n` landmarks, every one measured from the centre.
fn uniform_field(n: usize, model: &FeatureModel) {
    let mut rng = StdRng::seed_from_u64(1000 + n as u64);
    let side = (9.6 * n as f64).sqrt();
    let positions: Vec<(f64, f64)> = (0..n)
        .map(|_| (rng.random_range(0.0..side), rng.random_range(0.0..side)))
        .collect();
    let truth = Pose2::new(side / 2.0, side / 2.0, 0.3);
    let all: Vec<usize> = (0..n).collect();
    let (map, z) = scene(&positions, &all, truth, model, &mut rng);
    let sigma = Vector3::new(0.2, 0.2, 0.03);
    let unit = Normal::new(0.0, 1.0).expect("valid");
    let estimate = Pose2::new(
        truth.x + sigma[0] * unit.sample(&mut rng),
        truth.y + sigma[1] * unit.sample(&mut rng),
        truth.theta + sigma[2] * unit.sample(&mut rng),
    );
    let cov = Matrix3::from_diagonal(&sigma.component_mul(&sigma));
    time(
        &format!("{n} x {n} uniform | 0.2 m, 0.03 rad"),
        model,
        &map,
        &estimate,
        &z,
        cov,
        &all,
    );
}

fn main() {
    let params = LandmarkParams {
        sigma_range: 0.05,
        sigma_bearing: 0.01,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(params, Pose2::IDENTITY).expect("valid");
    println!("| problem | pose sigma | ml | nn | gnn | jcbb | jcbb, linear test |");
    println!("|---|---|---|---|---|---|---|");
    for (sxy, deg) in [(0.1, 1.0), (0.3, 3.0)] {
        let cov = Matrix3::from_diagonal(&Vector3::new(
            sxy * sxy,
            sxy * sxy,
            f64::to_radians(deg).powi(2),
        ));
        let sigma = format!("{sxy} m, {deg} deg");
        for n in [100usize, 400, 2000] {
            let mut rng = StdRng::seed_from_u64(n as u64);
            let side = (n as f64).sqrt().ceil() as usize;
            let positions: Vec<(f64, f64)> = (0..n)
                .map(|i| {
                    (
                        (i % side) as f64 * 2.0 + rng.random_range(-0.3..0.3),
                        (i / side) as f64 * 2.0 + rng.random_range(-0.3..0.3),
                    )
                })
                .collect();
            let c = side as f64;
            let truth = Pose2::new(c, c, 0.3);
            let all: Vec<usize> = (0..n).collect();
            let (map, z) = scene(&positions, &all, truth, &model, &mut rng);
            let estimate = Pose2::new(truth.x + 0.05, truth.y - 0.05, truth.theta + 0.005);
            time(
                &format!("{n} x {n} | {sigma}"),
                &model,
                &map,
                &estimate,
                &z,
                cov,
                &all,
            );
        }
        // One dense cluster of 40 among 400.
        let mut rng = StdRng::seed_from_u64(40);
        let mut positions: Vec<(f64, f64)> = (0..360)
            .map(|i| (20.0 + (i % 19) as f64 * 2.0, 20.0 + (i / 19) as f64 * 2.0))
            .collect();
        positions.extend((0..40).map(|i| {
            (
                2.0 + (i % 8) as f64 * 0.2 + rng.random_range(-0.02..0.02),
                2.0 + (i / 8) as f64 * 0.2 + rng.random_range(-0.02..0.02),
            )
        }));
        let truth = Pose2::new(0.0, 0.0, 0.7);
        let measured: Vec<usize> = (360..400).collect();
        let (map, z) = scene(&positions, &measured, truth, &model, &mut rng);
        let estimate = Pose2::new(0.05, -0.05, 0.705);
        time(
            &format!("40 in one cluster of 400 | {sigma}"),
            &model,
            &map,
            &estimate,
            &z,
            cov,
            &measured,
        );
    }
    let sharp = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.1,
            sigma_bearing: 0.01,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .expect("valid");
    for n in [250usize, 500, 1000, 1500, 2000] {
        uniform_field(n, &sharp);
    }
}
