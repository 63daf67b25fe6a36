//! Lines as landmarks against independent checks: the expected (rho, alpha) against the foot of
//! the perpendicular found by brute force, Jacobians against finite differences, the map JSON
//! round trip, and association of the segments extracted from a simulated corridor scan with
//! the office's corridor walls.

use nalgebra::Matrix3;
use sensor_models_features::{
    ExtractOptions, LineMeasurement, LineModel, ScanPoints, associate_lines, extract,
};
use sensor_models_maps::{LandmarkMap, LineLandmark, Pose2, office, wrap_angle};
use sensor_models_raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout,
};

#[test]
fn the_expected_line_is_the_perpendicular_foot_seen_from_the_sensor() {
    let model = LineModel::new(0.02, 0.01, Pose2::new(0.3, -0.1, 0.2)).unwrap();
    let wall = LineLandmark::through(7, [1.0, 5.0], [6.0, 2.0]).unwrap();
    for pose in [
        Pose2::new(0.0, 0.0, 0.0),
        Pose2::new(8.0, 6.0, 2.0),
        Pose2::new(3.0, 3.5, -1.0),
    ] {
        let s = pose.compose(&Pose2::new(0.3, -0.1, 0.2));
        // Brute force: the nearest of many points along the line.
        let (mut best, mut foot) = (f64::INFINITY, [0.0, 0.0]);
        for k in -200_000..200_000 {
            let t = k as f64 * 1e-4;
            let p = [1.0 + 5.0 * t, 5.0 - 3.0 * t];
            let d = (p[0] - s.x).hypot(p[1] - s.y);
            if d < best {
                best = d;
                foot = p;
            }
        }
        let (rho, alpha) = model.expected(&pose, &wall);
        assert!((rho - best).abs() < 1e-4, "{rho} vs {best}");
        let toward = (foot[1] - s.y).atan2(foot[0] - s.x) - s.theta;
        // The foot is found to 3e-4 m along the line: its direction to 2e-4 rad.
        assert!(
            wrap_angle(alpha - toward).abs() < 5e-4,
            "{alpha} vs {toward}"
        );
    }
}

#[test]
fn line_jacobians_match_finite_differences() {
    let model = LineModel::new(0.02, 0.01, Pose2::new(0.3, -0.1, 0.2)).unwrap();
    let wall = LineLandmark::through(7, [1.0, 5.0], [6.0, 2.0]).unwrap();
    let eps = 1e-6;
    // On either side of the line (the normal flips with the side).
    for pose in [Pose2::new(0.0, 0.0, 0.4), Pose2::new(8.0, 6.0, 2.0)] {
        let j = model.jacobian_pose(&pose, &wall);
        for k in 0..3 {
            let mut d = [0.0; 3];
            d[k] = eps;
            let p = Pose2::new(pose.x + d[0], pose.y + d[1], pose.theta + d[2]);
            let m = Pose2::new(pose.x - d[0], pose.y - d[1], pose.theta - d[2]);
            let (rp, ap) = model.expected(&p, &wall);
            let (rm, am) = model.expected(&m, &wall);
            assert!(((rp - rm) / (2.0 * eps) - j[(0, k)]).abs() < 1e-6);
            assert!((wrap_angle(ap - am) / (2.0 * eps) - j[(1, k)]).abs() < 1e-6);
        }
    }
}

#[test]
fn lines_round_trip_through_the_landmark_json_and_bad_ones_are_named() {
    let map = LandmarkMap::new(Vec::new())
        .unwrap()
        .with_lines(vec![LineLandmark {
            id: 1,
            rho: 6.55,
            alpha: std::f64::consts::FRAC_PI_2,
        }])
        .unwrap();
    let back = LandmarkMap::from_json_str(&map.to_json_string()).unwrap();
    assert_eq!(back, map);
    assert_eq!(back.line(1).unwrap().rho, 6.55);
    // Point-only files read as before.
    assert!(
        LandmarkMap::from_json_str(r#"{"landmarks": []}"#)
            .unwrap()
            .lines()
            .is_empty()
    );
    let e = LandmarkMap::from_json_str(
        r#"{"landmarks": [], "lines": [{"id": 1, "rho": -1, "alpha": 0}]}"#,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("lines[0].rho"), "{e}");
}

#[test]
fn corridor_walls_are_paired_with_the_segments_that_see_them() {
    let map = office();
    let walls = [
        LineLandmark::through(1, [0.0, 6.55], [20.0, 6.55]).unwrap(), // the corridor's south face
        LineLandmark::through(2, [0.0, 8.45], [20.0, 8.45]).unwrap(), // its north face
        LineLandmark::through(3, [19.85, 0.0], [19.85, 15.0]).unwrap(), // the east wall
        LineLandmark::through(4, [0.15, 0.0], [0.15, 15.0]).unwrap(), // the west wall
    ];
    let model = LineModel::new(0.03, 0.02, Pose2::IDENTITY).unwrap();
    let caster = ExactCaster::new(&map.grid, 12.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 720.0,
        beam_count: 720,
        range_min: 0.05,
        range_max: 12.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let mut paired = 0;
    for (truth, believed) in [
        (Pose2::new(6.0, 7.3, 0.2), Pose2::new(6.1, 7.25, 0.23)),
        (Pose2::new(12.0, 7.7, -0.3), Pose2::new(11.9, 7.8, -0.35)),
    ] {
        let mut ranges = vec![0.0f32; 720];
        caster.expected_scan(
            &truth,
            &geometry,
            &BeamSelection::All.indices(720),
            &mut ranges,
        );
        let found = extract(
            &ScanPoints {
                ranges: &ranges,
                angle_min: -std::f64::consts::PI,
                angle_increment: std::f64::consts::TAU / 720.0,
                range_min: 0.05,
                range_max: 12.0,
            },
            &ExtractOptions::default(),
        );
        let z: Vec<LineMeasurement> = found.lines.iter().map(LineMeasurement::from).collect();
        let cov = Matrix3::from_diagonal(&nalgebra::Vector3::new(0.02, 0.02, 0.005));
        let ids = associate_lines(&model, &walls, &believed, &cov, &z, 0.99);
        for (segment, id) in found.lines.iter().zip(&ids) {
            // Where the segment lies in the world, from the true pose.
            let mid = [
                0.5 * (segment.start[0] + segment.end[0]),
                0.5 * (segment.start[1] + segment.end[1]),
            ];
            let (s, c) = truth.theta.sin_cos();
            let wy = truth.y + s * mid[0] + c * mid[1];
            let long = (segment.end[0] - segment.start[0]).hypot(segment.end[1] - segment.start[1]);
            let along_corridor = wrap_angle(segment.alpha + truth.theta).sin().abs() > 0.99;
            let want = if along_corridor && (wy - 6.55).abs() < 0.05 {
                Some(1)
            } else if along_corridor && (wy - 8.45).abs() < 0.05 {
                Some(2)
            } else {
                None
            };
            if want.is_some() {
                assert_eq!(*id, want, "segment at y {wy:.2}, {long:.2} m long");
                paired += 1;
            } else {
                // Not a corridor face (a door's jamb, a room wall through a door): never a
                // corridor wall.
                assert!(
                    !matches!(id, Some(1) | Some(2)),
                    "segment at y {wy:.2} took {id:?}"
                );
            }
        }
    }
    assert!(paired >= 4, "{paired} corridor segments paired");
}
