//! The drive both integration tests run: laps of the built-in office's corridor, scans sampled
//! from a sharp beam model at the true poses.

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models_beam::{BeamModel, BeamParams};
use sensor_models_core::{Pose2, ScanGeometry, ScanLayout};
use sensor_models_localization::OdometryDelta;
use sensor_models_raycast::{CasterOptions, ExactCaster, LoggedScan};

/// Laps of the corridor: east, a half turn on the spot, west, a half turn, 0.2 m steps.
pub fn laps() -> Vec<Pose2> {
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
pub fn drive_scans(grid: &sensor_models_maps::OccupancyGrid, truth: &[Pose2]) -> Vec<LoggedScan> {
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
