//! Wrong-pairing rates of the association methods on simulated landmark fields, as the tables
//! of docs/models.md: `cargo run --release -p sensor-models-reports --bin association_report`.
//!
//! 1. Fields of 10 x 10 landmarks at 4 m and 6 m spacing (jittered 0.5 m), a 360-degree sensor
//!    of 8 m range (sigma 0.1 m, 0.02 rad; no signatures), pose estimates drawn from the
//!    covariance the filter reports, 95% gates, 60 scenes per setting, seeded.
//! 2. The sharp sensor: a 4 m lattice seen to 9 m, sigma 0.05 m and 0.01 rad, a pose prior of
//!    0.7 m and 0.1 rad, ten scenes (JCBB's linearised joint test against the relinearized one).
//!
//! JCBB runs with both joint tests: `jcbb` (relinearized, the default) and `jcbb-lin`.

use nalgebra::{Matrix3, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::features::{
    AssociationMethod, AssociationOptions, FeatureModel, JointTest, LandmarkParams, Measurement,
    associate,
};
use sensor_models::maps::{Landmark, LandmarkMap, Pose2};

/// Name, method, joint test, and whether JCBB's joint gate is the individual gates' probability
/// (Neira & Tardos) instead of the default 99.9%.
const METHODS: [(&str, AssociationMethod, JointTest, bool); 6] = [
    (
        "ml",
        AssociationMethod::MaximumLikelihood,
        JointTest::Linear,
        false,
    ),
    (
        "nn",
        AssociationMethod::NearestNeighbor,
        JointTest::Linear,
        false,
    ),
    (
        "gnn",
        AssociationMethod::GlobalNearestNeighbor,
        JointTest::Linear,
        false,
    ),
    (
        "jcbb",
        AssociationMethod::Jcbb,
        JointTest::Relinearized,
        false,
    ),
    (
        "jcbb-lin",
        AssociationMethod::Jcbb,
        JointTest::Linear,
        false,
    ),
    (
        "jcbb, one gate",
        AssociationMethod::Jcbb,
        JointTest::Relinearized,
        true,
    ),
];

/// Counts over the scenes of one setting, per method.
#[derive(Default)]
struct Tally {
    total: usize,
    right: [usize; 6],
    wrong: [usize; 6],
    missed: [usize; 6],
    nodes: [usize; 3],
    max_nodes: [usize; 3],
    fallbacks: [usize; 3],
}

struct Setting {
    spacing: f64,
    jitter: f64,
    range: f64,
    sxy: f64,
    st: f64,
    scenes: usize,
    seed: u64,
    /// The gates' probability (individual and joint).
    gate: f64,
}

fn run(model: &FeatureModel, s: &Setting) -> Tally {
    let cov = Matrix3::from_diagonal(&Vector3::new(s.sxy * s.sxy, s.sxy * s.sxy, s.st * s.st));
    let normal = Normal::new(0.0, 1.0).expect("valid");
    let mut rng = StdRng::seed_from_u64(s.seed);
    let mut t = Tally::default();
    for _ in 0..s.scenes {
        let landmarks: Vec<Landmark> = (0..100)
            .map(|id| Landmark {
                id,
                x: (id % 10) as f64 * s.spacing + s.jitter * rng.random_range(-1.0..1.0),
                y: (id / 10) as f64 * s.spacing + s.jitter * rng.random_range(-1.0..1.0),
                signature: 0.0,
            })
            .collect();
        let map = LandmarkMap::new(landmarks).expect("unique ids");
        let extent = 9.0 * s.spacing;
        let truth = Pose2::new(
            rng.random_range(0.3 * extent..0.7 * extent),
            rng.random_range(0.3 * extent..0.7 * extent),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        let seen =
            model.sample_measurements(&map, &truth, std::f64::consts::TAU, s.range, &mut rng);
        let estimate = Pose2::new(
            truth.x + s.sxy * normal.sample(&mut rng),
            truth.y + s.sxy * normal.sample(&mut rng),
            truth.theta + s.st * normal.sample(&mut rng),
        );
        let z: Vec<Measurement> = seen.iter().map(|(_, z)| *z).collect();
        t.total += z.len();
        for (k, (_, method, test, joint)) in METHODS.iter().enumerate() {
            let options = AssociationOptions::default()
                .with_method(*method)
                .with_pose_covariance(cov)
                .with_work_budget(200_000)
                .with_gate_probability(s.gate)
                .with_joint_gate_probability(joint.then_some(s.gate))
                .with_joint_test(*test);
            let a = associate(model, &map, &estimate, &z, &options);
            for ((id, _), got) in seen.iter().zip(&a.correspondences) {
                match got {
                    Some(g) if g == id => t.right[k] += 1,
                    Some(_) => t.wrong[k] += 1,
                    None => t.missed[k] += 1,
                }
            }
            if k >= 3 {
                t.nodes[k - 3] += a.nodes;
                t.max_nodes[k - 3] = t.max_nodes[k - 3].max(a.nodes);
                t.fallbacks[k - 3] += usize::from(a.fell_back);
            }
        }
    }
    t
}

fn main() {
    let broad = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.1,
            sigma_bearing: 0.02,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .expect("valid");
    println!(
        "| spacing | pose sigma | measurements | wrong: ml | nn | gnn | jcbb | jcbb-lin | left out: nn | gnn | jcbb | jcbb-lin | JCBB nodes mean / max (lin) | fallbacks |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut joint_rows = Vec::new();
    for spacing in [4.0, 6.0] {
        for (sxy, deg) in [(0.3, 2.0), (0.6, 5.0), (1.0, 10.0)] {
            let s = Setting {
                spacing,
                jitter: 0.5,
                range: 8.0,
                sxy,
                st: f64::to_radians(deg),
                scenes: 60,
                seed: 17,
                gate: 0.95,
            };
            let t = run(&broad, &s);
            let pct = |c: usize| 100.0 * c as f64 / t.total.max(1) as f64;
            println!(
                "| {spacing} m | {sxy} m, {deg} deg | {} | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {:.1}% | {} / {} ({} / {}) | {} ({}) of {} |",
                t.total,
                pct(t.wrong[0]),
                pct(t.wrong[1]),
                pct(t.wrong[2]),
                pct(t.wrong[3]),
                pct(t.wrong[4]),
                pct(t.missed[1]),
                pct(t.missed[2]),
                pct(t.missed[3]),
                pct(t.missed[4]),
                t.nodes[0] / s.scenes,
                t.max_nodes[0],
                t.nodes[1] / s.scenes,
                t.max_nodes[1],
                t.fallbacks[0],
                t.fallbacks[1],
                s.scenes
            );
            joint_rows.push(format!(
                "| {spacing} m | {sxy} m, {deg} deg | {:.1}% | {:.1}% | {:.1}% | {:.1}% |",
                pct(t.wrong[3]),
                pct(t.wrong[5]),
                pct(t.missed[3]),
                pct(t.missed[5])
            ));
        }
    }
    println!();
    println!(
        "| spacing | pose sigma | wrong: jcbb | jcbb, one gate | left out: jcbb | jcbb, one gate |"
    );
    println!("|---|---|---|---|---|---|");
    for row in joint_rows {
        println!("{row}");
    }
    let sharp = FeatureModel::new(
        LandmarkParams {
            sigma_range: 0.05,
            sigma_bearing: 0.01,
            sigma_signature: 1.0,
        },
        Pose2::IDENTITY,
    )
    .expect("valid");
    for gate in [0.95, 0.99] {
        for seed in [5, 11] {
            println!();
            println!(
                "| sharp sensor (0.05 m, 0.01 rad), 4 m lattice to 9 m, pose 0.7 m / 0.1 rad, 10 scenes, seed {seed}, gates {gate} | pairings | right | wrong | left out |"
            );
            println!("|---|---|---|---|---|");
            let s = Setting {
                spacing: 4.0,
                jitter: 0.0,
                range: 9.0,
                sxy: 0.7,
                st: 0.1,
                scenes: 10,
                seed,
                gate,
            };
            let t = run(&sharp, &s);
            for (k, (name, _, _, _)) in METHODS.iter().enumerate() {
                println!(
                    "| {name} | {} | {} | {} | {} |",
                    t.total, t.right[k], t.wrong[k], t.missed[k]
                );
            }
        }
    }
}
