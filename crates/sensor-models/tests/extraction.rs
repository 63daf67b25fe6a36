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

/// A sampled scan's readings, the invalid ones NaN (what `extract` takes for no point).
fn valid_ranges(scan: &sensor_models::raycast::RangeScan, beams: usize) -> Vec<f32> {
    (0..beams)
        .map(|k| match scan.reading(k) {
            sensor_models::raycast::Reading::Valid(z) => z,
            _ => f32::NAN,
        })
        .collect()
}

/// `ranges` in `geometry`'s layout as the extractor's input.
fn scan_points<'a>(ranges: &'a [f32], geometry: &ScanGeometry, range_max: f64) -> ScanPoints<'a> {
    ScanPoints {
        ranges,
        angle_min: geometry.angle_min(),
        angle_increment: geometry.angle_increment(),
        range_min: geometry.range_min(),
        range_max,
    }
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
        let ranges = valid_ranges(&scan, BEAMS);
        let points = scan_points(&ranges, &geometry, MAX_RANGE);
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

/// The demo's scan geometry: 360 beams, one degree apart, 10 m.
const DEMO_BEAMS: usize = 360;
const DEMO_RANGE: f64 = 10.0;

/// Recall by range and noise in the demo's geometry: for each pillar distance and range noise,
/// 16 poses at that distance from a pillar (cycling through the seven, the pose free, the
/// pillar's centre in line of sight, the heading random), a scan sampled from the beam model at
/// each, the target pillar found when a landmark lies within 0.15 m of its centre. Returns
/// (distance, sigma, found, reported, right) for each pair.
fn recall_table(
    distances: &[f64],
    sigmas: &[f64],
    seed: u64,
) -> Vec<(f64, f64, usize, usize, usize)> {
    let map = office();
    let caster = ExactCaster::new(&map.grid, DEMO_RANGE, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout::full_circle(DEMO_BEAMS, DEMO_RANGE)).unwrap();
    let pillars: Vec<_> = map.pillars.iter().copied().collect();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::new();
    for &distance in distances {
        // The poses first, shared by every noise level.
        let mut poses = Vec::new();
        let mut k = 0;
        while poses.len() < 16 {
            // The next pillar in turn (some have no free pose at some distances).
            k += 1;
            assert!(k < 100_000, "no free poses {distance} m from the pillars");
            let p = pillars[k % pillars.len()];
            let a = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
            let (x, y) = (p.x + distance * a.cos(), p.y + distance * a.sin());
            let clear = (0..16).all(|j| {
                let b = j as f64 * std::f64::consts::TAU / 16.0;
                map.grid
                    .state_at_world(x + 0.4 * b.cos(), y + 0.4 * b.sin())
                    == Some(CellState::Free)
            });
            let toward = Pose2::new(x, y, (p.y - y).atan2(p.x - x));
            if clear && f64::from(caster.cast(&toward)) >= distance - p.signature / 2.0 - 0.06 {
                poses.push((Pose2::new(x, y, rng.random_range(-3.1..3.1)), p));
            }
        }
        for &sigma in sigmas {
            let model = BeamModel::new(BeamParams {
                z_hit: 0.9,
                z_short: 0.04,
                z_max: 0.03,
                z_rand: 0.03,
                sigma_hit: sigma,
                lambda_short: 0.5,
                max_range: DEMO_RANGE,
            })
            .unwrap();
            let options = ExtractOptions::default()
                .with_sigma_range(sigma)
                .with_radius_range((0.075, 0.25));
            let (mut found, mut reported, mut right) = (0, 0, 0);
            for (pose, target) in &poses {
                let scan = model.sample_scan(&caster, &geometry, pose, &mut rng);
                let ranges = valid_ranges(&scan, DEMO_BEAMS);
                let points = scan_points(&ranges, &geometry, DEMO_RANGE);
                let landmarks = extract(&points, &options).landmarks;
                let centres: Vec<[f64; 2]> = landmarks
                    .iter()
                    .map(|c| {
                        pose.transform_point([c.range * c.bearing.cos(), c.range * c.bearing.sin()])
                    })
                    .collect();
                reported += centres.len();
                right += centres
                    .iter()
                    .filter(|[x, y]| map.pillars.iter().any(|p| (p.x - x).hypot(p.y - y) < 0.15))
                    .count();
                if centres
                    .iter()
                    .any(|[x, y]| (target.x - x).hypot(target.y - y) < 0.15)
                {
                    found += 1;
                }
            }
            out.push((distance, sigma, found, reported, right));
        }
    }
    out
}

/// The goals in the demo's geometry (360 beams, one degree apart): the pillar 2.5 m away found
/// in at least 12 of 16 scans at 2 cm of range noise, at 10 cm at least half as often, and at
/// every noise level at least 95% of the landmarks reported within 0.15 m of a pillar's
/// centre. Prints the recall table of docs/models.md (`-- --nocapture`).
#[test]
fn pillars_are_found_at_every_range_and_noise_in_the_demo_geometry() {
    let sigmas = [0.02, 0.05, 0.1];
    let table = recall_table(&[1.5, 2.5, 3.5, 5.0], &sigmas, 30);
    eprintln!("| distance | sigma_hit | the pillar found | reported on a pillar |");
    eprintln!("|---|---|---|---|");
    for (d, s, found, reported, right) in &table {
        eprintln!("| {d} m | {s} m | {found} of 16 | {right} of {reported} |");
    }
    let found_at = |d: f64, s: f64| {
        table
            .iter()
            .find(|t| t.0 == d && t.1 == s)
            .map(|t| t.2)
            .unwrap()
    };
    let sharp = found_at(2.5, 0.02);
    assert!(sharp >= 12, "2.5 m, 2 cm: {sharp} of 16");
    let noisy = found_at(2.5, 0.1);
    assert!(
        2 * noisy >= sharp,
        "2.5 m, 10 cm: {noisy} of 16 against {sharp}"
    );
    for s in sigmas {
        let (reported, right) = table
            .iter()
            .filter(|t| t.1 == s)
            .fold((0, 0), |(a, b), t| (a + t.3, b + t.4));
        assert!(
            right * 100 >= reported * 95,
            "sigma {s}: {right} of {reported} on a pillar"
        );
    }
}
