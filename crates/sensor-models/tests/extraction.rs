//! Landmark extraction's precision and recall on scans sampled from the beam model (hits with
//! Gaussian noise, short readings, random readings, max-range failures) at many poses of the
//! built-in office, at range noise from 2 to 10 cm. A reported landmark is right when its centre
//! lies within 0.15 m of a pillar's; a pillar counts as in view at a pose when the exact caster's
//! ray toward its centre ends on it.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::beam::{BeamModel, BeamParams};
use sensor_models::features::{ExtractOptions, ScanPoints, extract};
use sensor_models::maps::{CellState, OfficeMap, Pose2, office};
use sensor_models::raycast::{CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout};

const MAX_RANGE: f64 = 12.0;
const BEAMS: usize = 720;

struct Tally {
    reported: usize,
    right: usize,
    /// Pillars in view 2 to 3 m away, and how many of them were found.
    near_in_view: usize,
    near_found: usize,
    false_positives: Vec<String>,
}

fn free_poses(map: &OfficeMap, n: usize, rng: &mut StdRng) -> Vec<Pose2> {
    let grid = &map.grid;
    let mut poses = Vec::new();
    while poses.len() < n {
        let (x, y) = (rng.random_range(0.5..19.5), rng.random_range(0.5..14.5));
        let clear = (0..16).all(|k| {
            let a = k as f64 * std::f64::consts::TAU / 16.0;
            grid.state_at_world(x + 0.4 * a.cos(), y + 0.4 * a.sin()) == Some(CellState::Free)
        });
        if clear {
            poses.push(Pose2::new(x, y, rng.random_range(-3.1..3.1)));
        }
    }
    poses
}

fn run(sigma: f64, poses: &[Pose2], seed: u64) -> Tally {
    let map = office();
    let caster = ExactCaster::new(&map.grid, MAX_RANGE, CasterOptions::default()).unwrap();
    let model = BeamModel::new(BeamParams {
        z_hit: 0.9,
        z_short: 0.04,
        z_max: 0.03,
        z_rand: 0.03,
        sigma_hit: sigma,
        lambda_short: 0.5,
        max_range: MAX_RANGE,
    })
    .unwrap();
    let geometry = ScanGeometry::new(ScanLayout::full_circle(BEAMS, MAX_RANGE)).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    // The office's pillars are 0.2 to 0.4 m across.
    let options = ExtractOptions::default()
        .with_sigma_range(sigma)
        .with_radius_range((0.075, 0.25));
    let mut tally = Tally {
        reported: 0,
        right: 0,
        near_in_view: 0,
        near_found: 0,
        false_positives: Vec::new(),
    };
    for pose in poses {
        let scan = model.sample_scan(&caster, &geometry, pose, &mut rng);
        let ranges: Vec<f32> = (0..BEAMS)
            .map(|k| match scan.reading(k) {
                sensor_models::raycast::Reading::Valid(z) => z,
                _ => f32::NAN,
            })
            .collect();
        let points = ScanPoints {
            ranges: &ranges,
            angle_min: geometry.angle_min(),
            angle_increment: geometry.angle_increment(),
            range_min: geometry.range_min(),
            range_max: MAX_RANGE,
        };
        let found = extract(&points, &options);
        let centres: Vec<[f64; 2]> = found
            .landmarks
            .iter()
            .map(|c| pose.transform_point([c.range * c.bearing.cos(), c.range * c.bearing.sin()]))
            .collect();
        for (c, [x, y]) in found.landmarks.iter().zip(&centres) {
            tally.reported += 1;
            let hit = map.pillars.iter().any(|p| (p.x - x).hypot(p.y - y) < 0.15);
            if hit {
                tally.right += 1;
            } else {
                tally.false_positives.push(format!(
                    "pose ({:.2}, {:.2}, {:.2}): ({x:.2}, {y:.2}) d {:.2} pts {} rms {:.3}",
                    pose.x, pose.y, pose.theta, c.signature, c.points, c.rms
                ));
            }
        }
        for p in map.pillars.iter() {
            let distance = (p.x - pose.x).hypot(p.y - pose.y);
            if !(2.0..=3.0).contains(&distance) {
                continue;
            }
            let toward = Pose2::new(pose.x, pose.y, (p.y - pose.y).atan2(p.x - pose.x));
            let one = ScanGeometry::new(ScanLayout {
                angle_min: 0.0,
                angle_increment: 1.0,
                beam_count: 1,
                range_min: 0.0,
                range_max: MAX_RANGE,
                sensor_pose: Pose2::IDENTITY,
            })
            .unwrap();
            let mut r = [0.0f32];
            caster.expected_scan(&toward, &one, &[0], &mut r);
            if f64::from(r[0]) < distance - p.signature / 2.0 - 0.06 {
                continue; // hidden
            }
            tally.near_in_view += 1;
            if centres.iter().any(|[x, y]| (p.x - x).hypot(p.y - y) < 0.15) {
                tally.near_found += 1;
            }
        }
    }
    tally
}

#[test]
fn extraction_is_precise_at_every_noise_level_and_finds_near_pillars_at_2_cm() {
    let map = office();
    let mut rng = StdRng::seed_from_u64(5);
    let poses = free_poses(&map, 300, &mut rng);
    let mut failures = Vec::new();
    for (i, sigma) in [0.02, 0.05, 0.1].into_iter().enumerate() {
        let t = run(sigma, &poses, 100 + i as u64);
        // Nothing reported is nothing wrong.
        let precision = if t.reported == 0 {
            1.0
        } else {
            t.right as f64 / t.reported as f64
        };
        let recall = t.near_found as f64 / t.near_in_view.max(1) as f64;
        eprintln!(
            "sigma {sigma}: precision {precision:.3} ({} of {}), recall of pillars at 2-3 m {recall:.3} ({} of {})",
            t.right, t.reported, t.near_found, t.near_in_view
        );
        for f in t.false_positives.iter().take(8) {
            eprintln!("  false: {f}");
        }
        if precision < 0.95 {
            failures.push(format!("sigma {sigma}: precision {precision:.3}"));
        }
        if sigma == 0.02 {
            assert!(t.near_in_view >= 30, "the poses should see pillars");
            if recall <= 0.5 {
                failures.push(format!("sigma {sigma}: recall {recall:.3}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:?}");
}
