//! The filter that knows when it is lost and finds the robot again: a drive through the
//! built-in office with scans sampled at the true poses, cut (`localization::cut`) so that the
//! robot jumps while its odometry goes on; the filter with a scan matcher reports each update's
//! reliability and, with `relocalize`, comes back within a few updates.

mod common;

use std::sync::Arc;

use common::{drive_scans, laps};
use sensor_models_core::{BeamSelection, Pose2};
use sensor_models_localization::cut::{Cut, cut_log};
use sensor_models_localization::replay::{LogRun, OdometryNoise, UpdateRecord, replay_odometry};
use sensor_models_localization::{
    FLAGGED_BELOW, FilterConfig, MatcherSettings, ModelKind, ModelSpec, ParticleFilter,
    Relocalization, ScanMatcher,
};
use sensor_models_maps::office;
use sensor_models_raycast::LoggedScan;

/// The drive and its odometry, scans `from..to` cut out.
fn kidnapped_drive(from: usize, to: usize) -> (Vec<LoggedScan>, Vec<Pose2>, usize) {
    let map = office();
    let truth = laps();
    let records = drive_scans(&map.grid, &truth);
    let (odometry, _) = replay_odometry(&truth, None, &OdometryNoise::default(), 9);
    let cut = cut_log(&records, &odometry, &[Cut { from, to }]).unwrap();
    let at = cut.jumps[0].at;
    (cut.records, cut.odometry, at)
}

/// A run over `records` with the likelihood field, the office's scan matcher, and
/// `relocalize`.
fn run(
    records: &[LoggedScan],
    odometry: &[Pose2],
    relocalize: Option<Relocalization>,
) -> Vec<UpdateRecord> {
    let map = office();
    let beams = BeamSelection::MaxBeams(60).indices(180);
    let model = ModelSpec::new(ModelKind::LikelihoodField, 10.0)
        .build(&map.grid)
        .unwrap();
    let matcher = Arc::new(ScanMatcher::new(&map.grid, MatcherSettings::default()).unwrap());
    let config = FilterConfig::default()
        .with_particles(500)
        .with_relocalize(relocalize);
    let cov = [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]];
    let mut filter = ParticleFilter::gaussian(config, records[0].pose, cov, 3)
        .unwrap()
        .with_scan_matcher(matcher);
    LogRun {
        records,
        odometry,
        beams: &beams,
    }
    .run(&mut filter, &model, &mut |_, _, _| {})
}

/// Updates from the first at or after scan `at` until the first of ten in a row within 0.5 m.
fn updates_to_recover(steps: &[UpdateRecord], at: usize) -> Option<usize> {
    let after: Vec<&UpdateRecord> = steps.iter().filter(|s| s.index >= at).collect();
    let mut run = 0;
    for (k, s) in after.iter().enumerate() {
        run = if s.error < 0.5 { run + 1 } else { 0 };
        if run == 10 {
            return Some(k - 9);
        }
    }
    None
}

#[test]
fn a_kidnapped_robot_is_flagged_and_found_again_within_a_few_updates() {
    // Scan 20 heads east at x = 6, scan 100 west at x = 7.2: the odometry says east.
    let (records, odometry, at) = kidnapped_drive(20, 100);
    let with = run(&records, &odometry, Some(Relocalization::default()));
    let without = run(&records, &odometry, None);
    for steps in [&with, &without] {
        let before: Vec<&UpdateRecord> = steps.iter().filter(|s| s.index < at).collect();
        assert!(
            before.iter().all(|s| s.error < 0.3),
            "tracked before the jump"
        );
        assert!(
            before[3..].iter().all(|s| s.reliability >= FLAGGED_BELOW),
            "and knew it"
        );
        // The jump is flagged at once.
        let first = steps.iter().find(|s| s.index >= at).unwrap();
        assert!(
            first.error > 0.5 && first.reliability < FLAGGED_BELOW,
            "{first:?}"
        );
    }
    let back = updates_to_recover(&with, at).expect("found again");
    // Flagged at once, then a six-update trial.
    assert!(back <= 8, "{back} updates to come back");
    assert!(with.iter().any(|s| s.relocalized > 0));
    let end = &with[with.len() - 20..];
    assert!(
        end.iter()
            .all(|s| s.error < 0.3 && s.reliability >= FLAGGED_BELOW)
    );
    // Without relocalization the filter is still lost well after.
    let lost = updates_to_recover(&without, at);
    assert!(lost.is_none_or(|k| k > 20), "{lost:?}");
}

#[test]
fn where_no_challenger_wins_the_run_is_the_run_without_relocalization() {
    let map = office();
    let truth = laps();
    let records = drive_scans(&map.grid, &truth);
    let (odometry, _) = replay_odometry(&truth, None, &OdometryNoise::default(), 9);
    let with = run(&records, &odometry, Some(Relocalization::default()));
    let without = run(&records, &odometry, None);
    assert!(with.iter().all(|s| s.relocalized == 0));
    for (a, b) in with.iter().zip(&without) {
        assert_eq!(a.estimate, b.estimate);
        assert_eq!(a.reliability, b.reliability);
    }
}

#[test]
fn a_challenger_that_finds_where_the_cloud_is_changes_nothing() {
    // Searching at every update (below 1: every update flagged), the odds always for the
    // challenger (kidnap prior 1): the matches are where the tracking cloud already is and look
    // found, but each is dropped, and the run is the run without relocalization.
    let map = office();
    let truth = laps();
    let records = drive_scans(&map.grid, &truth);
    let (odometry, _) = replay_odometry(&truth, None, &OdometryNoise::default(), 9);
    let always = Relocalization::default()
        .with_below(1.0)
        .with_kidnap_prior(1.0);
    let with = run(&records, &odometry, Some(always));
    let without = run(&records, &odometry, None);
    assert!(with.iter().all(|s| s.relocalized == 0));
    for (a, b) in with.iter().zip(&without) {
        assert_eq!(a.estimate, b.estimate);
    }
}
