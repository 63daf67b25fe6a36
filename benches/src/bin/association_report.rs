//! Wrong-pairing rates of the four association methods on simulated landmark fields, as the
//! table of docs/models.md: `cargo run --release -p sensor-models-benches --bin association_report`.
//!
//! Fields of 10 x 10 landmarks at 4 m and 6 m spacing (jittered 0.5 m), a 360-degree sensor of
//! 8 m range (sigma 0.1 m, 0.02 rad; no signatures), pose estimates drawn from the covariance the
//! filter reports, 95% gates, 60 scenes per setting, seeded.

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, LandmarkParams, Measurement, associate,
};
use sensor_models::maps::{Landmark, LandmarkMap, Pose2};

fn main() {
    let p = LandmarkParams {
        sigma_range: 0.1,
        sigma_bearing: 0.02,
        sigma_signature: 1.0,
    };
    let model = FeatureModel::new(p, Pose2::IDENTITY).expect("valid");
    let methods = [
        ("ml", AssociationMethod::MaximumLikelihood),
        ("nn", AssociationMethod::NearestNeighbor),
        ("gnn", AssociationMethod::GlobalNearestNeighbor),
        ("jcbb", AssociationMethod::Jcbb),
    ];
    println!(
        "| spacing | pose sigma | measurements | wrong: ml | nn | gnn | jcbb | left out: nn | gnn | jcbb | JCBB nodes mean / max | fallbacks |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let normal = Normal::new(0.0, 1.0).expect("valid");
    for spacing in [4.0, 6.0] {
        for (sxy, deg) in [(0.3, 2.0), (0.6, 5.0), (1.0, 10.0)] {
            let st = f64::to_radians(deg);
            let cov = Matrix3::from_diagonal(&Vector3::new(sxy * sxy, sxy * sxy, st * st));
            let mut rng = StdRng::seed_from_u64(17);
            let (mut wrong, mut missed, mut total) = ([0usize; 4], [0usize; 4], 0usize);
            let (mut nodes, mut max_nodes, mut fallbacks) = (0usize, 0usize, 0usize);
            let scenes = 60;
            for _ in 0..scenes {
                let landmarks: Vec<Landmark> = (0..100)
                    .map(|id| Landmark {
                        id,
                        x: (id % 10) as f64 * spacing + rng.random_range(-0.5..0.5),
                        y: (id / 10) as f64 * spacing + rng.random_range(-0.5..0.5),
                        signature: 0.0,
                    })
                    .collect();
                let map = LandmarkMap::new(landmarks).expect("unique ids");
                let extent = 9.0 * spacing;
                let truth = Pose2::new(
                    rng.random_range(0.3 * extent..0.7 * extent),
                    rng.random_range(0.3 * extent..0.7 * extent),
                    rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
                );
                let seen =
                    model.sample_measurements(&map, &truth, std::f64::consts::TAU, 8.0, &mut rng);
                let estimate = Pose2::new(
                    truth.x + sxy * normal.sample(&mut rng),
                    truth.y + sxy * normal.sample(&mut rng),
                    truth.theta + st * normal.sample(&mut rng),
                );
                let z: Vec<Measurement> = seen.iter().map(|(_, z)| *z).collect();
                total += z.len();
                for (k, (_, method)) in methods.iter().enumerate() {
                    let options = AssociationOptions::default()
                        .with_method(*method)
                        .with_pose_covariance(cov)
                        .with_node_budget(20_000);
                    let a = associate(&model, &map, &estimate, &z, &options);
                    for ((id, _), got) in seen.iter().zip(&a.correspondences) {
                        match got {
                            Some(g) if g != id => wrong[k] += 1,
                            None => missed[k] += 1,
                            _ => {}
                        }
                    }
                    if *method == AssociationMethod::Jcbb {
                        nodes += a.nodes;
                        max_nodes = max_nodes.max(a.nodes);
                        fallbacks += usize::from(a.fell_back);
                    }
                }
            }
            let pct = |c: usize| 100.0 * c as f64 / total.max(1) as f64;
            println!(
                "| {spacing} m | {sxy} m, {deg} deg | {total} | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {} / {} | {fallbacks} of {scenes} |",
                pct(wrong[0]),
                pct(wrong[1]),
                pct(wrong[2]),
                pct(wrong[3]),
                pct(missed[1]),
                pct(missed[2]),
                pct(missed[3]),
                nodes / scenes,
                max_nodes
            );
        }
    }
}
