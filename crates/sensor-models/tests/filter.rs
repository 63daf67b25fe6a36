//! The filter-facing API: the trait's batch equals its per-pose result for each model, log-sum-exp
//! survives huge negative log-likelihoods, and the MCL example converges.

#[path = "../examples/mcl.rs"]
mod mcl;

use rand::SeedableRng;
use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::{Pose2, office};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, ScanGeometry, ScanLayout, build_caster,
};
use sensor_models::{
    BeamScanModel, ScanModel, effective_sample_size, log_sum_exp, normalize_log_weights,
};

#[test]
fn batch_equals_per_pose_for_each_model() {
    let map = office();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -3.0,
        angle_increment: 0.1,
        beam_count: 60,
        range_min: 0.05,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let exact = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let params = BeamParams::default();
    let mut rng = rand::rngs::StdRng::seed_from_u64(3);
    let scan = BeamModel::new(params).unwrap().sample_scan(
        exact.as_ref(),
        &geometry,
        &Pose2::new(6.5, 7.5, 0.1),
        &mut rng,
    );
    let beams = BeamSelection::Every(2).indices(60);
    let models: Vec<Box<dyn ScanModel>> = vec![
        Box::new(BeamScanModel {
            scorer: BeamScorer::new(BeamModel::new(params).unwrap(), Evaluation::Table),
            caster: build_caster(
                CasterKind::PrunedCddt,
                &map.grid,
                10.0,
                CasterOptions::default(),
            )
            .unwrap(),
        }),
        Box::new(
            LikelihoodField::new(
                &map.grid,
                LikelihoodFieldParams {
                    z_hit: 0.9,
                    z_rand: 0.1,
                    sigma_hit: 0.1,
                    max_range: 10.0,
                    distance_cap: None,
                },
                FieldOptions::default(),
            )
            .unwrap(),
        ),
    ];
    let poses: Vec<Pose2> = (0..300)
        .map(|i| Pose2::new(5.0 + 0.01 * i as f64, 7.4, 0.002 * i as f64))
        .collect();
    for m in &models {
        let mut batch = vec![0.0; poses.len()];
        m.scan_log_likelihoods(&scan, &beams, &poses, &mut batch);
        for (p, b) in poses.iter().zip(&batch) {
            let single = m.scan_log_likelihood(&scan, &beams, p);
            assert!((single - b).abs() <= 1e-9 * single.abs().max(1.0));
        }
    }
}

#[test]
fn log_sum_exp_survives_huge_negative_log_likelihoods() {
    let mut w = vec![-1e6, -1e6 - 1.0, -1e6 - 2.0, f64::NEG_INFINITY];
    let total = normalize_log_weights(&mut w);
    assert!((total - (-1e6 + (1.0 + (-1f64).exp() + (-2f64).exp()).ln())).abs() < 1e-6);
    let probabilities: Vec<f64> = w.iter().map(|v| v.exp()).collect();
    // Differences of numbers near 1e6 carry about 1e-10 of rounding.
    assert!((probabilities.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(probabilities[0] > probabilities[1] && probabilities[3] == 0.0);
    assert!(
        (effective_sample_size(&w) - 1.0 / probabilities.iter().map(|p| p * p).sum::<f64>()).abs()
            < 1e-9
    );
    assert_eq!(log_sum_exp(&[]), f64::NEG_INFINITY);
    // All weights zero: uniform, and the evidence says -inf.
    let mut dead = vec![f64::NEG_INFINITY; 4];
    assert_eq!(normalize_log_weights(&mut dead), f64::NEG_INFINITY);
    assert!(dead.iter().all(|&v| (v - 0.25f64.ln()).abs() < 1e-12));
    // Equal weights: ESS is the count.
    assert!((effective_sample_size(&[-5.0; 10]) - 10.0).abs() < 1e-9);
}

#[test]
fn monte_carlo_localization_converges() {
    for model in [mcl::Model::Beam, mcl::Model::LikelihoodField] {
        let errors = mcl::run(model, 300, 11);
        // From a guess 0.7 m off (the cloud's mean), the filter must settle near the truth.
        let tail = &errors[errors.len() - 10..];
        let worst = tail.iter().copied().fold(0.0, f64::max);
        assert!(worst < 0.25, "{model:?}: last errors {tail:?}");
    }
}
