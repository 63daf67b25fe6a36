//! The ScanModel contract (sensor_models_core's docs) held against every model of the project:
//! the likelihood field in each of its modes, nav2's two likelihood fields, and the beam model
//! over each of the six casters with each evaluation. One list, one check.

use std::sync::Arc;

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sensor_models::core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, EndpointLookup, FieldOptions, LikelihoodField,
    LikelihoodFieldParams, UnknownSpace,
};
use sensor_models::maps::office;
use sensor_models::raycast::{CasterKind, CasterOptions, RangeCaster, build_caster};
use sensor_models::{ScanModel, check_scan_model, normalize_log_weights};

/// Every model of the project, by name.
fn every_model() -> Vec<(String, Box<dyn ScanModel>)> {
    let map = office();
    let lf = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range: 10.0,
        distance_cap: None,
    };
    let mut models: Vec<(String, Box<dyn ScanModel>)> = Vec::new();
    for unknown in [UnknownSpace::Book, UnknownSpace::Amcl] {
        for lookup in [EndpointLookup::Cell, EndpointLookup::Bilinear] {
            let field = LikelihoodField::new(
                &map.grid,
                lf,
                FieldOptions::default()
                    .with_unknown(unknown)
                    .with_lookup(lookup),
            )
            .unwrap();
            models.push((
                format!("likelihood field {unknown:?} {lookup:?}"),
                Box::new(field),
            ));
        }
    }
    for aggregation in [AmclAggregation::CubeSum, AmclAggregation::Product] {
        let amcl = AmclLikelihoodField::new(&map.grid, lf)
            .unwrap()
            .with_aggregation(aggregation);
        models.push((
            format!("nav2 likelihood field {aggregation:?}"),
            Box::new(amcl),
        ));
    }
    let beam = BeamModel::new(BeamParams::default()).unwrap();
    for kind in CasterKind::ALL {
        // One caster, shared by both scorers through an Arc.
        let caster: Arc<dyn RangeCaster> =
            build_caster(kind, &map.grid, 10.0, CasterOptions::default())
                .unwrap()
                .into();
        for evaluation in Evaluation::ALL {
            let scorer = BeamScorer::new(beam, evaluation);
            models.push((
                format!("beam {kind} {evaluation:?}"),
                Box::new(BeamScanModel::new(scorer, Arc::clone(&caster))),
            ));
        }
    }
    models
}

/// A scan with every kind of reading: valid, max range, +inf, NaN, below range_min, -inf.
fn mixed_scan() -> RangeScan {
    let geometry = ScanGeometry::new(ScanLayout {
        sensor_pose: Pose2::new(0.2, 0.05, 0.1),
        range_min: 0.1,
        ..ScanLayout::full_circle(90, 10.0)
    })
    .unwrap();
    let ranges = (0..90)
        .map(|k| match k % 9 {
            0 => 10.0,
            1 => f32::INFINITY,
            2 => f32::NAN,
            3 => 0.05,
            4 => f32::NEG_INFINITY,
            _ => 0.5 + 0.1 * k as f32,
        })
        .collect();
    RangeScan::new(geometry, ranges).unwrap()
}

#[test]
fn every_model_keeps_the_contract() {
    let scan = mixed_scan();
    let poses = [
        Pose2::new(6.5, 7.5, 0.3),   // the corridor
        Pose2::new(14.0, 3.0, -2.0), // a room
        Pose2::new(-5.0, 7.5, 0.0),  // off the map
        Pose2::new(1e300, -1e300, 1e300),
        Pose2::new(0.0, 0.0, 0.0), // the map's corner
    ];
    for (name, model) in every_model() {
        check_scan_model(model.as_ref(), &scan, &poses).unwrap_or_else(|e| panic!("{name}: {e}"));
        // Borrowed and boxed models forward to the same values.
        let borrowed: &dyn ScanModel = model.as_ref();
        let via_ref = (&borrowed).scan_log_likelihood(&scan, &[5, 6, 7], &poses[0]);
        let direct = model.scan_log_likelihood(&scan, &[5, 6, 7], &poses[0]);
        assert_eq!(via_ref, direct, "{name}");
    }
}

#[test]
fn random_finite_poses_never_score_nan() {
    // A property test with a seeded generator: any finite pose, near or far from the map.
    let scan = mixed_scan();
    let beams: Vec<usize> = (0..90).collect();
    let mut rng = StdRng::seed_from_u64(117);
    let poses: Vec<Pose2> = (0..400)
        .map(|i| {
            let scale = [1.0, 30.0, 1e6, 1e200][i % 4];
            Pose2::new(
                rng.random_range(-scale..scale),
                rng.random_range(-scale..scale),
                rng.random_range(-scale..scale),
            )
        })
        .collect();
    for (name, model) in every_model() {
        let prepared = model.prepare(&scan, &beams);
        let mut out = vec![0.0; poses.len()];
        prepared.log_likelihoods(&poses, &mut out);
        for (p, v) in poses.iter().zip(&out) {
            assert!(!v.is_nan() && *v != f64::INFINITY, "{name} at {p:?}: {v}");
        }
    }
}

#[test]
fn one_nan_weight_does_not_reset_the_cloud() {
    let mut w: Vec<f64> = (0..1000).map(|i| -(i as f64) * 0.01).collect();
    w[500] = f64::NAN;
    let before = w.clone();
    normalize_log_weights(&mut w);
    assert_eq!(w[500], f64::NEG_INFINITY);
    // The others keep their ratios (not a uniform reset).
    assert!((w[0] - w[1] - (before[0] - before[1])).abs() < 1e-12);
    let total: f64 = w.iter().map(|v| v.exp()).sum();
    assert!((total - 1.0).abs() < 1e-12);
}

/// Log-uniform in [lo, hi].
fn log_uniform(rng: &mut StdRng, lo: f64, hi: f64) -> f64 {
    (rng.random_range(lo.ln()..hi.ln())).exp()
}

#[test]
fn any_valid_parameters_and_finite_pose_give_no_nan() {
    // A property test per model: parameters drawn over their whole documented ranges (sigmas
    // and rates log-uniform from 1e-6 to 1e6, weights anywhere on the simplex), poses anywhere.
    let map = office();
    let scan = mixed_scan();
    let beams: Vec<usize> = (0..90).collect();
    let mut rng = StdRng::seed_from_u64(2026);
    let poses: Vec<Pose2> = (0..60)
        .map(|i| {
            let scale = [1.0, 30.0, 1e7][i % 3];
            Pose2::new(
                rng.random_range(-scale..scale),
                rng.random_range(-scale..scale),
                rng.random_range(-1e3..1e3),
            )
        })
        .collect();
    let exact = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let check = |name: &str, model: &dyn ScanModel| {
        let prepared = model.prepare(&scan, &beams);
        let mut out = vec![0.0; poses.len()];
        prepared.log_likelihoods(&poses, &mut out);
        for (p, v) in poses.iter().zip(&out) {
            assert!(!v.is_nan() && *v != f64::INFINITY, "{name} at {p:?}: {v}");
        }
    };
    for trial in 0..12 {
        let w: Vec<f64> = (0..4).map(|_| rng.random_range(0.0..1.0f64)).collect();
        let total: f64 = w.iter().sum();
        let beam = BeamParams {
            z_hit: w[0] / total,
            z_short: w[1] / total,
            z_max: w[2] / total,
            z_rand: 1.0 - (w[0] + w[1] + w[2]) / total,
            sigma_hit: log_uniform(&mut rng, 1e-6, 1e6),
            lambda_short: log_uniform(&mut rng, 1e-6, 1e6),
            max_range: log_uniform(&mut rng, 1e-3, 1e4),
        };
        let scorer = BeamScorer::new(BeamModel::new(beam).unwrap(), Evaluation::Exact);
        check(
            &format!("beam {beam:?}"),
            &BeamScanModel::new(scorer, exact.as_ref()),
        );
        let z_hit = rng.random_range(0.0..1.0);
        let lf = LikelihoodFieldParams {
            z_hit,
            z_rand: rng.random_range(0.0..=(1.0 - z_hit)),
            sigma_hit: log_uniform(&mut rng, 1e-6, 1e6),
            max_range: log_uniform(&mut rng, 1e-3, 1e4),
            distance_cap: (trial % 2 == 0).then(|| log_uniform(&mut rng, 1e-3, 1e3)),
        };
        if lf.z_hit + lf.z_rand <= 0.0 {
            continue;
        }
        for unknown in [UnknownSpace::Book, UnknownSpace::Amcl] {
            let options = FieldOptions::default().with_unknown(unknown);
            let field = LikelihoodField::new(&map.grid, lf, options).unwrap();
            check(&format!("likelihood field {lf:?} {unknown:?}"), &field);
        }
        for aggregation in [AmclAggregation::CubeSum, AmclAggregation::Product] {
            let amcl = AmclLikelihoodField::new(&map.grid, lf)
                .unwrap()
                .with_aggregation(aggregation);
            check(&format!("nav2 field {lf:?} {aggregation:?}"), &amcl);
        }
    }
}
