//! The motion model learned without ground truth: a drive through the built-in office, scans
//! sampled from the beam model at the true poses, odometry made from them with known noise and
//! drift; `learn_motion_from_filter` sees only the scans and the odometry.

mod common;

use common::{drive_scans, laps};
use sensor_models_core::BeamSelection;
use sensor_models_localization::replay::{
    LogRun, OdometryNoise, replay_odometry, unscale_odometry,
};
use sensor_models_localization::summary::RunSummary;
use sensor_models_localization::tuning::tune_model_and_motion;
use sensor_models_localization::tuning::{SelfTuning, learn_motion_from_filter};
use sensor_models_localization::{FilterConfig, ModelKind, ModelSpec, ParticleFilter};
use sensor_models_maps::office;

#[test]
fn the_filter_learns_its_motion_noise_from_scans_and_odometry_alone() {
    let map = office();
    let truth = laps();
    let records = drive_scans(&map.grid, &truth);
    let made = OdometryNoise::default();
    let (odometry, _) = replay_odometry(&truth, None, &made, 9);
    let beams = BeamSelection::MaxBeams(60).indices(180);
    let model = ModelSpec::new(ModelKind::LikelihoodField, 10.0)
        .build(&map.grid)
        .unwrap();
    let log = LogRun {
        records: &records,
        odometry: &odometry,
        beams: &beams,
    };
    let config = FilterConfig::default().with_particles(400);
    let cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]];
    let make = |motion| ParticleFilter::gaussian(config.with_motion(motion), truth[0], cov, 3);
    let tuned = learn_motion_from_filter(&log, &model, &make, &SelfTuning::default()).unwrap();
    assert_eq!(tuned.fits.len(), 2);
    assert_eq!(tuned.evidence.len(), 2);
    // The kept start is the one whose fit explains the scans best.
    let kept = tuned.evidence[tuned.kept].1;
    assert!(tuned.evidence.iter().all(|(_, e)| *e <= kept), "{tuned:?}");
    let fit = *tuned.fit();
    // The estimates' own errors widen the alphas, but they come out near the odometry's noise,
    // far below nav2's 0.2, and the drift shows.
    for (k, a) in fit.alphas().iter().enumerate() {
        assert!(*a > 0.0 && *a < 0.1, "alpha{}: {a} ({fit:?})", k + 1);
    }
    assert!((fit.scale.0 - made.drift.0).abs() < 0.02, "{fit:?}");
    // The filter with what it learned tracks the drive.
    let unscaled = unscale_odometry(&odometry, fit.scale);
    let tuned = LogRun {
        odometry: &unscaled,
        ..log
    };
    let mut filter = make(fit.motion).unwrap();
    let steps = tuned.run(&mut filter, &model, &mut |_, _, _| {});
    let summary = RunSummary::of(&steps, 1.0);
    assert_eq!(summary.divergences, 0);
    assert!(summary.position_rmse_m < 0.15, "{summary:?}");
}

#[test]
fn the_model_whose_tuned_filter_explains_the_scans_best_is_kept() {
    let map = office();
    let truth = laps();
    let records = drive_scans(&map.grid, &truth);
    let (odometry, _) = replay_odometry(&truth, None, &OdometryNoise::default(), 9);
    let beams = BeamSelection::MaxBeams(60).indices(180);
    let log = LogRun {
        records: &records,
        odometry: &odometry,
        beams: &beams,
    };
    // The field the scans fit, and one that hardly looks at them (z_hit 0.02).
    let sharp = ModelSpec::new(ModelKind::LikelihoodField, 10.0);
    let mut vague = sharp.clone();
    vague.field.z_hit = 0.02;
    vague.field.z_rand = 0.98;
    let config = FilterConfig::default().with_particles(300);
    let cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]];
    let make = |motion| ParticleFilter::gaussian(config.with_motion(motion), truth[0], cov, 3);
    for candidates in [
        [vague.clone(), sharp.clone()],
        [sharp.clone(), vague.clone()],
    ] {
        let tuned =
            tune_model_and_motion(&map.grid, &candidates, &log, &make, &SelfTuning::default())
                .unwrap();
        assert_eq!(tuned.spec, sharp, "{tuned:?}");
        assert_eq!(tuned.candidates.len(), 2);
        let (kept, other) = if tuned.candidates[0].0 == sharp {
            (tuned.candidates[0].1, tuned.candidates[1].1)
        } else {
            (tuned.candidates[1].1, tuned.candidates[0].1)
        };
        assert!(kept > other, "{tuned:?}");
        assert_eq!(tuned.model.kind(), ModelKind::LikelihoodField);
    }
    let none = tune_model_and_motion(&map.grid, &[], &log, &make, &SelfTuning::default());
    assert!(none.is_err());
}
