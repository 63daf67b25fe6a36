//! Landmark extraction on scans with known geometry: an analytic scene (exact), and the built-in
//! map's pillars in scans simulated with the exact ray caster.

use sensor_models_features::{ExtractOptions, ScanPoints, extract};
use sensor_models_maps::{Pose2, office};
use sensor_models_raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout,
};

/// Ranges from the origin to a circle (centre c, radius r) and a wall x = wall.
fn analytic_scan(n: usize, c: [f64; 2], r: f64, wall: f64) -> (Vec<f32>, f64, f64) {
    let angle_min = -1.2;
    let inc = 2.4 / n as f64;
    let ranges = (0..n)
        .map(|k| {
            let a = angle_min + k as f64 * inc;
            let (dx, dy) = (a.cos(), a.sin());
            // Circle: |t d - c|^2 = r^2.
            let b = dx * c[0] + dy * c[1];
            let disc = b * b - (c[0] * c[0] + c[1] * c[1] - r * r);
            let t_circle = if disc >= 0.0 {
                b - disc.sqrt()
            } else {
                f64::INFINITY
            };
            let t_wall = if dx > 0.0 { wall / dx } else { f64::INFINITY };
            t_circle.min(t_wall).min(30.0) as f32
        })
        .collect();
    (ranges, angle_min, inc)
}

#[test]
fn an_analytic_pole_and_wall_are_recovered() {
    let (ranges, angle_min, inc) = analytic_scan(2000, [3.0, 1.0], 0.15, 5.0);
    let scan = ScanPoints {
        ranges: &ranges,
        angle_min,
        angle_increment: inc,
        range_min: 0.05,
        range_max: 29.0,
    };
    let found = extract(&scan, &ExtractOptions::default().with_sigma_range(0.001));
    assert_eq!(found.landmarks.len(), 1, "{found:?}");
    let c = found.landmarks[0];
    let (x, y) = (c.range * c.bearing.cos(), c.range * c.bearing.sin());
    assert!((x - 3.0).abs() < 1e-3 && (y - 1.0).abs() < 1e-3, "{c:?}");
    assert!((c.signature - 0.3).abs() < 1e-3);
    assert!(c.covariance[0][0] > 0.0 && c.covariance[1][1] > 0.0 && c.covariance[2][2] > 0.0);
    // The wall: x cos 0 + y sin 0 = 5 (in pieces around the pole's shadow).
    assert!(!found.lines.is_empty());
    for l in &found.lines {
        assert!((l.rho - 5.0).abs() < 1e-3 && l.alpha.abs() < 1e-3, "{l:?}");
        assert!(l.covariance[0][0] > 0.0 && l.covariance[1][1] > 0.0);
    }
}

/// A pole too few beams wide for the circle's shape tests (six beams 1.15 degrees apart
/// on a 0.3 m pole 2.5 m away), exact ranges: found as a narrow arc, its centre within 2 cm of
/// the truth and its diameter within 2.5 beams' width (12 cm there) of 0.3 m; and again, as well,
/// at every phase of the beams across it.
#[test]
fn a_pole_a_few_beams_wide_is_found_from_its_silhouettes() {
    for shift in 0..8 {
        let y = 0.3 + f64::from(shift) * 0.005;
        let (ranges, angle_min, inc) = analytic_scan(120, [2.5, y], 0.15, 6.0);
        let scan = ScanPoints {
            ranges: &ranges,
            angle_min,
            angle_increment: inc,
            range_min: 0.05,
            range_max: 29.0,
        };
        let found = extract(&scan, &ExtractOptions::default().with_sigma_range(0.01));
        assert_eq!(found.landmarks.len(), 1, "{found:?}");
        let c = found.landmarks[0];
        assert!(c.points < 8, "{c:?}");
        let (x, yy) = (c.range * c.bearing.cos(), c.range * c.bearing.sin());
        // A beam's width there: inc times the range, 5 cm.
        let beam = inc * 2.5;
        assert!((x - 2.5).hypot(yy - y) < 0.5 * beam, "shift {shift}: {c:?}");
        assert!((c.signature - 0.3).abs() < beam, "shift {shift}: {c:?}");
        assert!(c.covariance[0][0] > 0.0 && c.covariance[1][1] > 0.0 && c.covariance[2][2] > 0.0);
    }
}

#[test]
fn the_office_pillars_are_found_in_simulated_scans() {
    let map = office();
    let caster = ExactCaster::new(&map.grid, 12.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 1440.0,
        beam_count: 1440,
        range_min: 0.05,
        range_max: 12.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let beams = BeamSelection::All.indices(1440);
    let mut checked = 0;
    for pose in [
        Pose2::new(6.5, 7.5, 0.0),
        Pose2::new(11.5, 7.6, 2.0),
        Pose2::new(3.0, 10.0, -0.5),
        Pose2::new(2.5, 5.0, 1.0),
    ] {
        let mut ranges = vec![0.0f32; 1440];
        caster.expected_scan(&pose, &geometry, &beams, &mut ranges);
        let scan = ScanPoints {
            ranges: &ranges,
            angle_min: geometry.angle_min(),
            angle_increment: geometry.angle_increment(),
            range_min: 0.05,
            range_max: 12.0,
        };
        // The pillars are rasterized at 5 cm: the fits err by up to about a cell (the analytic
        // test above shows the fit itself exact to 1 mm).
        let found = extract(
            &scan,
            &ExtractOptions::default()
                .with_sigma_range(0.01)
                .with_circle_rms(0.03),
        );
        for c in &found.landmarks {
            let [x, y] =
                pose.transform_point([c.range * c.bearing.cos(), c.range * c.bearing.sin()]);
            let nearest = map
                .pillars
                .iter()
                .min_by(|a, b| {
                    (a.x - x)
                        .hypot(a.y - y)
                        .total_cmp(&(b.x - x).hypot(b.y - y))
                })
                .unwrap();
            let miss = (nearest.x - x).hypot(nearest.y - y);
            assert!(
                miss < 0.08,
                "{pose:?}: circle at ({x:.3}, {y:.3}) is {miss:.3} m from pillar {}",
                nearest.id
            );
            assert!(
                (c.signature - nearest.signature).abs() < 0.1,
                "diameter {} vs {}",
                c.signature,
                nearest.signature
            );
            checked += 1;
        }
    }
    // From the corridor at (6.5, 7.5) the pillars at (4, 7.5) and (9, 7.5) are in plain view.
    let mut ranges = vec![0.0f32; 1440];
    caster.expected_scan(&Pose2::new(6.5, 7.5, 0.0), &geometry, &beams, &mut ranges);
    let scan = ScanPoints {
        ranges: &ranges,
        angle_min: geometry.angle_min(),
        angle_increment: geometry.angle_increment(),
        range_min: 0.05,
        range_max: 12.0,
    };
    let found = extract(
        &scan,
        &ExtractOptions::default()
            .with_sigma_range(0.01)
            .with_circle_rms(0.03),
    );
    for (px, py) in [(4.0, 7.5), (9.0, 7.5)] {
        assert!(
            found.landmarks.iter().any(|c| {
                let [x, y] = Pose2::new(6.5, 7.5, 0.0)
                    .transform_point([c.range * c.bearing.cos(), c.range * c.bearing.sin()]);
                (x - px).hypot(y - py) < 0.08
            }),
            "pillar at ({px}, {py}) not found: {:?}",
            found.landmarks
        );
    }
    assert!(checked >= 4);
}
