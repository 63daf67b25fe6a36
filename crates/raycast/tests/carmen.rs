//! The CARMEN reader on logs the test writes itself.

use std::f64::consts::{FRAC_PI_2, PI};
use std::path::Path;

use sensor_models_maps::Pose2;
use sensor_models_raycast::{CarmenOptions, Reading, parse_carmen, read_carmen};

const LOG: &str = "\
# message formats defined: PARAM SYNC ODOM FLASER
PARAM robot_frontlaser_offset 0.1 nohost 0
ODOM 0 0 0 0 0 0 0.1 host 0.1
FLASER 4 1.0 2.0 81.83 3.5 1.5 -2.0 0.25 1.5 -2.0 0.25 12.5 pippo 12.6
FLASER 3 1.0 2.0 3.0 0 0 0 0 0 0 13.0 pippo 13.0
ROBOTLASER1 0 -1.5 3.0 1.0 50.0 0.01 0 4 1.0 2.0 3.0 60.0 0 1.2 0.5 0.3 1.0 0.5 0.3 0 0 0 0 0 14.0 host 14.0
";

#[test]
fn flaser_and_robotlaser1() {
    let scans = parse_carmen(LOG, Path::new("t.log"), CarmenOptions::default()).unwrap();
    assert_eq!(scans.len(), 3);
    let a = &scans[0];
    assert_eq!(a.line, 4);
    // The line's pose (1.5, -2.0, 0.25) is the laser's: the robot is 0.1 m behind it, and
    // robot ⊕ mount gives the line's pose back.
    let laser = a.pose * a.scan.geometry().sensor_pose();
    assert!((laser.x - 1.5).abs() < 1e-12 && (laser.y + 2.0).abs() < 1e-12);
    assert!((laser.theta - 0.25).abs() < 1e-12);
    assert!((a.pose.x - (1.5 - 0.1 * 0.25f64.cos())).abs() < 1e-12);
    let g = a.scan.geometry();
    assert_eq!(g.beam_count(), 4);
    assert!((g.angle_min() + FRAC_PI_2).abs() < 1e-12);
    assert!((g.angle_increment() - PI / 4.0).abs() < 1e-12);
    assert_eq!(g.sensor_pose(), Pose2::new(0.1, 0.0, 0.0));
    assert_eq!(a.scan.reading(2), Reading::MaxRange);
    assert_eq!(a.scan.reading(3), Reading::Valid(3.5));
    assert_eq!(a.timestamp, 12.6);
    // Odd counts span pi over n - 1 steps.
    assert!((scans[1].scan.geometry().angle_increment() - PI / 2.0).abs() < 1e-12);
    let r = &scans[2];
    let g = r.scan.geometry();
    assert_eq!(
        (g.angle_min(), g.angle_increment(), g.beam_count()),
        (-1.5, 1.0, 4)
    );
    assert_eq!(g.range_max(), 50.0);
    assert_eq!(r.pose, Pose2::new(1.0, 0.5, 0.3));
    // The laser at (1.2, 0.5, 0.3) on a robot at (1.0, 0.5, 0.3): robot ⊕ mount = laser, and
    // the mount is 0.2 m away from the robot, level with it.
    let mount = g.sensor_pose();
    let laser = r.pose * mount;
    assert!((laser.x - 1.2).abs() < 1e-12 && (laser.y - 0.5).abs() < 1e-12);
    assert!((laser.theta - 0.3).abs() < 1e-12 && mount.theta.abs() < 1e-12);
    assert!((mount.x.hypot(mount.y) - 0.2).abs() < 1e-12);
    assert_eq!(r.scan.reading(3), Reading::MaxRange);
}

#[test]
fn bad_lines_name_their_number() {
    let p = Path::new("bad.log");
    let cases = [
        ("FLASER 3 1.0 2.0\n", "bad.log:1:"),
        ("ODOM 0 0 0\nFLASER x 1 2 3\n", "bad.log:2:"),
        ("\n\nFLASER 2 1.0 oops 0 0 0 0 0 0 1 host 1\n", "bad.log:3:"),
        ("FLASER 2 1.0 1.0 nan 0 0 0 0 0 1 host 1\n", "bad.log:1: x"),
        (
            "ROBOTLASER1 0 -1.5 3.0 1.0 50.0 0.01 0 2 1.0\n",
            "bad.log:1:",
        ),
        ("PARAM robot_frontlaser_offset abc\n", "bad.log:1:"),
    ];
    for (text, needle) in cases {
        let e = parse_carmen(text, p, CarmenOptions::default())
            .unwrap_err()
            .to_string();
        assert!(e.starts_with(needle), "{needle}: {e}");
    }
}

#[test]
fn gzipped_logs_read_too() {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("sm-carmen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("t.log.gz");
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(LOG.as_bytes()).unwrap();
    std::fs::write(&path, gz.finish().unwrap()).unwrap();
    let scans = read_carmen(&path, CarmenOptions::default()).unwrap();
    assert_eq!(scans.len(), 3);
    let e = read_carmen(dir.join("missing.log"), CarmenOptions::default()).unwrap_err();
    assert!(e.to_string().contains("missing.log"), "{e}");
}

fn gzip(text: &str) -> Vec<u8> {
    use std::io::Write;
    let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    gz.write_all(text.as_bytes()).unwrap();
    gz.finish().unwrap()
}

#[test]
fn every_gzip_member_is_read_and_trailing_garbage_is_an_error() {
    let dir = std::env::temp_dir().join(format!("sm-carmen-multi-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Two members, as bgzip, `pigz --independent` or `cat a.gz b.gz` write.
    let lines: Vec<String> = (0..40)
        .map(|i| format!("FLASER 3 1.0 2.0 3.0 {i} 0 0 0 0 0 {i}.0 host {i}.0"))
        .collect();
    let (a, b) = lines.split_at(17);
    let mut two = gzip(&(a.join("\n") + "\n"));
    two.extend(gzip(&(b.join("\n") + "\n")));
    let path = dir.join("two.log.gz");
    std::fs::write(&path, &two).unwrap();
    let scans = read_carmen(&path, CarmenOptions::default()).unwrap();
    assert_eq!(scans.len(), 40, "both members");
    assert_eq!(scans[39].pose.x, 39.0);
    // Bytes after the last member that are not a member: an error naming the file.
    two.extend_from_slice(b"this is not gzip");
    std::fs::write(&path, &two).unwrap();
    let e = read_carmen(&path, CarmenOptions::default()).unwrap_err();
    assert!(e.to_string().contains("two.log.gz"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn logs_past_the_size_limit_are_refused_while_streaming() {
    let dir = std::env::temp_dir().join(format!("sm-carmen-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // 2 MB of newlines compressed to a few KB: refused at a 1 MB limit, read at the default.
    let path = dir.join("newlines.log.gz");
    std::fs::write(&path, gzip(&"\n".repeat(2 << 20))).unwrap();
    let small = CarmenOptions::default().with_max_bytes(1 << 20);
    let e = read_carmen(&path, small).unwrap_err().to_string();
    assert!(
        e.contains("newlines.log.gz") && e.contains("longer than 1048576 bytes"),
        "{e}"
    );
    assert!(
        read_carmen(&path, CarmenOptions::default())
            .unwrap()
            .is_empty()
    );
    // A bad limit is the option's error, not a line's.
    let e = read_carmen(&path, CarmenOptions::default().with_range_max(1e31)).unwrap_err();
    assert!(e.to_string().starts_with("`max_range` = "), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_shared_logs_no_return_values_are_found_when_present() {
    // Runs where ../shared/data is beside the repository; skips on a bare clone.
    let base = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/logs");
    let open = CarmenOptions::default().with_range_max(sensor_models_core::MAX_DISTANCE);
    for (name, value) in [
        ("intel-corrected.log.gz", 81.83),
        ("aces-corrected.log.gz", 50.0),
        ("freiburg-079-corrected.log.gz", 81.91),
    ] {
        let path = base.join(name);
        if !path.exists() {
            eprintln!("skipping {name}: not found at {}", path.display());
            continue;
        }
        let scans = read_carmen(&path, open).unwrap();
        let found = sensor_models_raycast::find_no_return(&scans).unwrap();
        assert!((found.value - value).abs() < 0.005, "{name}: {found:?}");
    }
}

#[test]
fn remounting_keeps_the_laser_where_the_log_measured_it() {
    let scans = parse_carmen(LOG, Path::new("t.log"), CarmenOptions::default()).unwrap();
    for s in &scans {
        let moved = s.remounted(Pose2::new(-0.05, 0.02, 0.1)).unwrap();
        let (a, b) = (s.sensor_pose_in_world(), moved.sensor_pose_in_world());
        assert!(a.distance(&b) < 1e-12, "{a:?} {b:?}");
        assert!((a.theta - b.theta).abs() < 1e-12);
        assert_eq!(
            moved.scan.geometry().sensor_pose(),
            Pose2::new(-0.05, 0.02, 0.1)
        );
        assert_eq!(moved.scan.ranges(), s.scan.ranges());
        // The odometry moves with the robot: its laser pose is kept too.
        if let (Some(o), Some(m)) = (s.odometry, moved.odometry) {
            let (lo, lm) = (
                o * s.scan.geometry().sensor_pose(),
                m * moved.scan.geometry().sensor_pose(),
            );
            assert!(lo.distance(&lm) < 1e-12);
        }
    }
    // The robot of a laser 0.1 m ahead, remounted at 0.3 m ahead: 0.2 m farther back.
    let m = scans[0].remounted(Pose2::new(0.3, 0.0, 0.0)).unwrap();
    assert!((scans[0].pose.distance(&m.pose) - 0.2).abs() < 1e-12);
    assert!(scans[0].remounted(Pose2::new(f64::NAN, 0.0, 0.0)).is_err());
}
