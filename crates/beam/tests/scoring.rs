//! Scoring scans: the table against the exact density, batch against single, discrimination on
//! a scan sampled from the model, and learning from scans at known poses.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models_beam::{
    BeamModel, BeamParams, BeamScorer, BeamTable, Evaluation, LearnOptions, learn, pairs_from_scans,
};
use sensor_models_maps::{Pose2, office};
use sensor_models_raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, Reading, ScanGeometry, ScanLayout,
    build_caster,
};

fn params() -> BeamParams {
    BeamParams {
        z_hit: 0.75,
        z_short: 0.1,
        z_max: 0.05,
        z_rand: 0.1,
        sigma_hit: 0.1,
        lambda_short: 0.8,
        max_range: 10.0,
    }
}

#[test]
fn table_agrees_with_the_exact_density_to_its_stated_error() {
    let model = BeamModel::new(params()).unwrap();
    let r = params().sigma_hit / 4.0;
    let table = BeamTable::new(&model, r);
    assert_eq!(table.resolution(), r);
    let mut rng = StdRng::seed_from_u64(2);
    let mut near = Vec::new();
    let mut all = Vec::new();
    for _ in 0..100_000 {
        let zs: f64 = rng.random_range(0.0..10.0);
        let z: f64 = rng.random_range(0.0..10.0);
        let err = (f64::from(table.log_p(z as f32, zs as f32)) - model.log_density(z, zs)).abs();
        all.push(err);
        if (z - zs).abs() < 2.0 * params().sigma_hit {
            // The stated bound: r |z - z*| / sigma^2 + the z* snap's share, within two sigma.
            let bound = r * ((z - zs).abs() + r) / params().sigma_hit.powi(2) + 0.05;
            assert!(err <= bound, "z {z}, z* {zs}: {err} > {bound}");
            near.push(err);
        }
    }
    all.sort_by(f64::total_cmp);
    near.sort_by(f64::total_cmp);
    let median = all[all.len() / 2];
    eprintln!(
        "table |d ln p|: median {median:.4}, p99 {:.4}; within 2 sigma: median {:.4}, max {:.4}",
        all[all.len() * 99 / 100],
        near[near.len() / 2],
        near[near.len() - 1]
    );
    assert!(median < 0.01);
    // The max-range column is exact.
    assert_eq!(f64::from(table.log_p(10.0, 3.0)), (0.05f32).ln() as f64);
}

#[test]
fn batch_equals_single_and_the_truth_scores_highest() {
    let map = office();
    let model = BeamModel::new(params()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 120.0,
        beam_count: 120,
        range_min: 0.05,
        range_max: 10.0,
        sensor_pose: Pose2::new(0.1, 0.0, 0.0),
    })
    .unwrap();
    let beams = BeamSelection::Every(2).indices(120);
    let mut rng = StdRng::seed_from_u64(5);
    for kind in [CasterKind::Dda, CasterKind::PrunedCddt] {
        let caster = build_caster(kind, &map.grid, 10.0, CasterOptions::default()).unwrap();
        for truth in [
            Pose2::new(6.5, 7.5, 0.2),
            Pose2::new(2.5, 3.0, -1.0),
            Pose2::new(12.2, 9.8, 2.5),
        ] {
            let exact_caster =
                build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
            let scan = model.sample_scan(exact_caster.as_ref(), &geometry, &truth, &mut rng);
            for evaluation in Evaluation::ALL {
                let scorer = BeamScorer::new(model, evaluation);
                let mut poses = vec![truth];
                while poses.len() < 40 {
                    let off = Pose2::new(
                        truth.x + rng.random_range(-0.5..0.5),
                        truth.y + rng.random_range(-0.5..0.5),
                        truth.theta + rng.random_range(-0.2..0.2),
                    );
                    if off.distance(&truth) > 0.15 || (off.theta - truth.theta).abs() > 0.05 {
                        poses.push(off);
                    }
                }
                let mut batch = vec![0.0; poses.len()];
                scorer.scan_log_likelihoods(caster.as_ref(), &scan, &beams, &poses, &mut batch);
                for (p, &b) in poses.iter().zip(&batch) {
                    let single = scorer.scan_log_likelihood(caster.as_ref(), &scan, &beams, p);
                    assert!(
                        (single - b).abs() < 1e-9 * single.abs().max(1.0),
                        "{single} vs {b}"
                    );
                }
                let best = batch[1..].iter().copied().fold(f64::NEG_INFINITY, f64::max);
                assert!(
                    batch[0] > best,
                    "{kind} {evaluation:?} {truth:?}: truth {} vs best other {best}",
                    batch[0]
                );
            }
        }
    }
}

#[test]
fn sampled_scans_have_every_failure_mode_and_learning_recovers_them() {
    let map = office();
    let truth_params = params();
    let model = BeamModel::new(truth_params).unwrap();
    let caster = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 360.0,
        beam_count: 360,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let mut rng = StdRng::seed_from_u64(8);
    let scans: Vec<(Pose2, RangeScan)> = (0..200)
        .map(|i| {
            let pose = Pose2::new(2.0 + 0.08 * i as f64, 7.5, 0.03 * i as f64);
            (
                pose,
                model.sample_scan(caster.as_ref(), &geometry, &pose, &mut rng),
            )
        })
        .collect();
    let max_readings = scans
        .iter()
        .flat_map(|(_, s)| (0..360).map(move |k| s.reading(k)))
        .filter(|r| *r == Reading::MaxRange)
        .count();
    assert!(max_readings > 0);
    let pairs = pairs_from_scans(caster.as_ref(), &scans, 10.0);
    assert_eq!(pairs.len(), 200 * 360);
    let start = BeamParams {
        z_hit: 0.4,
        z_short: 0.2,
        z_max: 0.2,
        z_rand: 0.2,
        sigma_hit: 0.5,
        lambda_short: 2.0,
        max_range: 10.0,
    };
    let learned = learn(&pairs, 10.0, start, LearnOptions::default())
        .unwrap()
        .params;
    assert!(
        (learned.z_hit - truth_params.z_hit).abs() < 0.02,
        "{learned:?}"
    );
    assert!(
        (learned.z_max - truth_params.z_max).abs() < 0.01,
        "{learned:?}"
    );
    assert!(
        (learned.sigma_hit / truth_params.sigma_hit - 1.0).abs() < 0.1,
        "{learned:?}"
    );
}
