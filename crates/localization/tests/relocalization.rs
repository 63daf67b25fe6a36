//! The filter that knows when it is lost and finds the robot again: a drive through the
//! built-in office with scans sampled at the true poses, cut (`localization::cut`) so that the
//! robot jumps while its odometry goes on; the filter with a scan matcher reports each update's
//! reliability and, with `relocalize`, comes back within a few updates.

use std::sync::Arc;

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models_beam::{BeamModel, BeamParams};
use sensor_models_core::{BeamSelection, Pose2, ScanGeometry, ScanLayout};
use sensor_models_localization::cut::{Cut, cut_log};
use sensor_models_localization::replay::{LogRun, OdometryNoise, UpdateRecord, replay_odometry};
use sensor_models_localization::{
    FilterConfig, MatcherSettings, ModelKind, ModelSpec, OdometryDelta, ParticleFilter,
    Relocalization, ScanMatcher,
};
use sensor_models_maps::office;
use sensor_models_raycast::{CasterOptions, ExactCaster, LoggedScan};

/// Laps of the corridor: east, a half turn on the spot, west, a half turn, 0.2 m steps.
fn laps() -> Vec<Pose2> {
    let mut path = vec![Pose2::new(2.0, 7.0, 0.0)];
    for lap in 0..6 {
        let heading = if lap % 2 == 0 {
            0.0
        } else {
            std::f64::consts::PI
        };
        for _ in 0..60 {
            let p = path[path.len() - 1];
            path.push(
                OdometryDelta {
                    rot1: 0.0,
                    trans: 0.2,
                    rot2: 0.0,
                }
                .apply(&Pose2::new(p.x, p.y, heading)),
            );
        }
        for k in 1..=6 {
            let p = path[path.len() - 1];
            path.push(Pose2::new(
                p.x,
                p.y,
                heading + k as f64 * std::f64::consts::PI / 6.0,
            ));
        }
    }
    path
}

/// The drive's scans, sampled from a sharp beam model at the true poses on the office map.
fn drive_scans(grid: &sensor_models_maps::OccupancyGrid, truth: &[Pose2]) -> Vec<LoggedScan> {
    let sensor = BeamModel::new(BeamParams {
        z_hit: 0.9,
        z_short: 0.04,
        z_max: 0.03,
        z_rand: 0.03,
        sigma_hit: 0.05,
        lambda_short: 0.5,
        max_range: 10.0,
    })
    .unwrap();
    let exact = ExactCaster::new(grid, 10.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout::full_circle(180, 10.0)).unwrap();
    let mut rng = StdRng::seed_from_u64(4);
    truth
        .iter()
        .enumerate()
        .map(|(i, p)| LoggedScan {
            line: i + 1,
            pose: *p,
            scan: sensor.sample_scan(&exact, &geometry, p, &mut rng),
            timestamp: i as f64,
            odometry: None,
        })
        .collect()
}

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
            before[3..].iter().all(|s| s.reliability > 0.8),
            "and knew it"
        );
        // The jump is flagged at once.
        let first = steps.iter().find(|s| s.index >= at).unwrap();
        assert!(first.error > 0.5 && first.reliability < 0.5, "{first:?}");
    }
    let back = updates_to_recover(&with, at).expect("found again");
    assert!(back <= 5, "{back} updates to come back");
    assert!(with.iter().any(|s| s.relocalized > 0));
    let end = &with[with.len() - 20..];
    assert!(end.iter().all(|s| s.error < 0.3 && s.reliability > 0.8));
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
