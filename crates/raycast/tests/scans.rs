//! Scan geometry, REP 117 classification, the scan JSON, and beam selection.

use sensor_models_maps::Pose2;
use sensor_models_raycast::{BeamSelection, RangeScan, Reading, ScanGeometry, ScanLayout};

#[test]
fn rep117_classes() {
    let g = ScanGeometry::new(ScanLayout {
        angle_min: -1.0,
        angle_increment: 0.5,
        beam_count: 5,
        range_min: 0.1,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    assert_eq!(g.classify(f32::NAN), Reading::Invalid);
    assert_eq!(g.classify(0.05), Reading::Invalid);
    assert_eq!(g.classify(f32::NEG_INFINITY), Reading::Invalid);
    assert_eq!(g.classify(0.1), Reading::Valid(0.1));
    assert_eq!(g.classify(9.99), Reading::Valid(9.99));
    assert_eq!(g.classify(10.0), Reading::MaxRange);
    assert_eq!(g.classify(81.83), Reading::MaxRange);
    assert_eq!(g.classify(f32::INFINITY), Reading::MaxRange);
}

#[test]
fn json_round_trip_with_null_and_mount() {
    let text = r#"{"angle_min": -1.5, "angle_increment": 0.75, "range_min": 0.1,
        "range_max": 8.0, "ranges": [1.0, null, 8.0, 0.05, 3.25], "sensor_pose": [0.2, 0.0, 0.1]}"#;
    let scan = RangeScan::from_json_str(text).unwrap();
    assert_eq!(scan.geometry().beam_count(), 5);
    assert!(scan.ranges()[1].is_nan());
    assert_eq!(scan.reading(1), Reading::Invalid);
    assert_eq!(scan.reading(2), Reading::MaxRange);
    assert_eq!(scan.reading(3), Reading::Invalid);
    assert_eq!(scan.geometry().sensor_pose(), Pose2::new(0.2, 0.0, 0.1));
    let back = RangeScan::from_json_str(&scan.to_json_string()).unwrap();
    assert_eq!(back.geometry(), scan.geometry());
    for (a, b) in back.ranges().iter().zip(scan.ranges()) {
        assert!(a == b || (a.is_nan() && b.is_nan()));
    }
    // +inf is written as range_max (still a max-range reading).
    let inf = RangeScan::new(scan.geometry().clone(), vec![f32::INFINITY; 5]).unwrap();
    let back = RangeScan::from_json_str(&inf.to_json_string()).unwrap();
    assert!(back.ranges().iter().all(|&r| r == 8.0));
}

#[test]
fn bad_scans_name_the_field() {
    let dir = std::env::temp_dir().join(format!("sm-scans-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = [
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 0.05, "ranges": [1]}"#,
            "range_max",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": -1, "range_max": 5, "ranges": [1]}"#,
            "range_min",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": []}"#,
            "ranges",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5}"#,
            "missing field `ranges`",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": ["x"]}"#,
            "line 1",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": [1], "intensity": []}"#,
            "unknown field `intensity`",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0, "range_min": 0.1, "range_max": 5, "ranges": [1, 2]}"#,
            "angle_increment",
        ),
        (
            r#"{"angle_min": 1e300, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": [1]}"#,
            "angle_min",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": [1], "sensor_pose": [1e308, 0, 0]}"#,
            "sensor_pose",
        ),
        (
            r#"{"angle_min": 0, "angle_increment": 0.1, "range_min": 0.1, "range_max": 5, "ranges": [1e300]}"#,
            "ranges[0]",
        ),
    ];
    for (text, needle) in bad {
        let e = RangeScan::from_json_str(text).unwrap_err().to_string();
        assert!(e.contains(needle), "{needle}: {e}");
        // From a file, the same error names the file once.
        let path = dir.join("scan.json");
        std::fs::write(&path, text).unwrap();
        let e = RangeScan::read(&path).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!("{}: ", path.display())) && e.contains(needle),
            "{needle}: {e}"
        );
        assert_eq!(e.matches("scan.json").count(), 1, "{e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn beam_angles_and_endpoints() {
    let mount = Pose2::new(0.3, 0.1, 0.5);
    let g = ScanGeometry::new(ScanLayout {
        angle_min: -0.5,
        angle_increment: 0.25,
        beam_count: 5,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: mount,
    })
    .unwrap();
    let robot = Pose2::new(2.0, -1.0, 1.2);
    for k in 0..5 {
        let angle = -0.5 + 0.25 * k as f64;
        assert!((g.beam_angle(k) - angle).abs() < 1e-12);
        // Endpoint = robot ⊕ mount ⊕ (r cos a, r sin a).
        let want = (robot * mount).transform_point([2.0 * angle.cos(), 2.0 * angle.sin()]);
        let got = g.endpoint(&robot, k, 2.0);
        assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
        let ray = g.beam_ray(&robot, k);
        let along = [ray.x + 2.0 * ray.theta.cos(), ray.y + 2.0 * ray.theta.sin()];
        assert!((along[0] - want[0]).abs() < 1e-12 && (along[1] - want[1]).abs() < 1e-12);
    }
}

#[test]
fn beam_selection() {
    assert_eq!(BeamSelection::All.indices(3), vec![0, 1, 2]);
    assert_eq!(BeamSelection::Every(0).indices(3), vec![0, 1, 2]);
    assert_eq!(BeamSelection::Every(18).indices(1081).len(), 61);
    // nav2: step = (1081 - 1) / (61 - 1) = 18.
    assert_eq!(
        BeamSelection::MaxBeams(61).indices(1081),
        BeamSelection::Every(18).indices(1081)
    );
    assert_eq!(BeamSelection::MaxBeams(1).indices(10), vec![0]);
    assert!(BeamSelection::MaxBeams(0).indices(10).is_empty());
    assert_eq!(BeamSelection::MaxBeams(100).indices(7).len(), 7);
}
