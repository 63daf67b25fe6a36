//! The log the player plays when `serve` is given none: laps of the built-in office's corridor
//! (east, a half turn on the spot, west, a half turn; 0.2 m steps), each scan sampled from a
//! sharp beam model at the true pose, seeded. Its odometry is derived from the true poses like
//! any log without raw odometry.

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models::beam::{BeamModel, BeamParams};
use sensor_models::core::{Pose2, ScanGeometry, ScanLayout};
use sensor_models::localization::OdometryDelta;
use sensor_models::maps::OccupancyGrid;
use sensor_models::raycast::{CasterOptions, ExactCaster, LoggedScan};

/// The name the page shows for it.
pub const OFFICE_LOG_NAME: &str = "the built-in office: six laps of the corridor (simulated)";

/// Six laps of the corridor from (2, 7) facing east.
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
            let step = OdometryDelta {
                rot1: 0.0,
                trans: 0.2,
                rot2: 0.0,
            };
            path.push(step.apply(&Pose2::new(p.x, p.y, heading)));
        }
        for k in 1..=6 {
            let p = path[path.len() - 1];
            let theta = heading + k as f64 * std::f64::consts::PI / 6.0;
            path.push(Pose2::new(p.x, p.y, theta));
        }
    }
    path
}

/// The laps' records on `grid` (the office): 180 beams over the full circle, 10 m.
pub fn office_log(grid: &OccupancyGrid) -> Vec<LoggedScan> {
    let sensor = BeamModel::new(BeamParams {
        z_hit: 0.9,
        z_short: 0.04,
        z_max: 0.03,
        z_rand: 0.03,
        sigma_hit: 0.05,
        lambda_short: 0.5,
        max_range: 10.0,
    })
    .expect("the simulated sensor's parameters are valid");
    let exact = ExactCaster::new(grid, 10.0, CasterOptions::default())
        .expect("a 10 m caster on the office");
    let geometry =
        ScanGeometry::new(ScanLayout::full_circle(180, 10.0)).expect("a full circle of 180 beams");
    let mut rng = StdRng::seed_from_u64(4);
    laps()
        .iter()
        .enumerate()
        .map(|(i, p)| LoggedScan {
            line: i + 1,
            pose: *p,
            scan: sensor.sample_scan(&exact, &geometry, p, &mut rng),
            timestamp: i as f64 * 0.5,
            odometry: None,
        })
        .collect()
}
