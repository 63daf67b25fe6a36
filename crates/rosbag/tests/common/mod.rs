//! What the bag tests share: the scans they write (the Intel log's first scans when the data is
//! at hand, else a synthetic drive), the Python `rosbags` writer and reader, a temporary folder.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::Command;

use sensor_models_core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
use sensor_models_raycast::{CarmenOptions, LoggedScan, read_carmen};
use serde_json::{Value, json};

/// A fresh folder under the target directory.
pub fn tmp(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The first `n` scans of the Intel log (`$SENSOR_MODELS_DATA_DIR/logs/intel-corrected.log.gz`),
/// or, without the data, `n` synthetic scans of 180 beams along a curving drive (ranges from a
/// seeded formula, every 17th a no-return at 81.83, a NaN and an inf among them).
pub fn source_scans(n: usize) -> Vec<LoggedScan> {
    if let Ok(dir) = std::env::var("SENSOR_MODELS_DATA_DIR") {
        let log = Path::new(&dir).join("logs/intel-corrected.log.gz");
        if log.exists() {
            let all = read_carmen(&log, CarmenOptions::default().with_range_max(81.83)).unwrap();
            return all.into_iter().take(n).collect();
        }
    }
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: std::f64::consts::PI / 180.0,
        beam_count: 180,
        range_min: 0.0,
        range_max: 81.83,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    (0..n)
        .map(|i| {
            let t = i as f64 * 0.2;
            let pose = Pose2::new(2.0 * (0.1 * t).sin(), 0.5 * t, 0.3 * (0.2 * t).cos());
            let ranges = (0..180)
                .map(|k| match (i * 180 + k) % 17 {
                    0 => 81.83,
                    5 if i == 3 => f32::NAN,
                    6 if i == 3 => f32::INFINITY,
                    _ => (1.0 + 0.01 * ((i * 31 + k * 7) % 400) as f64) as f32,
                })
                .collect();
            LoggedScan {
                line: i + 1,
                pose,
                scan: RangeScan::new(geometry.clone(), ranges).unwrap(),
                timestamp: 1000.0 + t,
                odometry: Some(pose),
            }
        })
        .collect()
}

/// The Python that has `rosbags`: `$SENSOR_MODELS_PYTHON`, else `python3`; `None` when it has
/// not, and then a panic if `SENSOR_MODELS_ROSBAGS=required` (`.ci/run` requires it).
pub fn rosbags_python() -> Option<String> {
    let python = std::env::var("SENSOR_MODELS_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Command::new(&python)
        .args(["-c", "import rosbags"])
        .output()
        .is_ok_and(|o| o.status.success());
    let required = std::env::var("SENSOR_MODELS_ROSBAGS").is_ok_and(|v| v == "required");
    assert!(
        ok || !required,
        "SENSOR_MODELS_ROSBAGS=required but `{python} -c 'import rosbags'` fails"
    );
    if !ok {
        eprintln!("skipped: {python} has no rosbags (pip install rosbags)");
    }
    ok.then_some(python)
}

/// Runs `rosbags_tool.py COMMAND A B`.
pub fn rosbags_tool(python: &str, command: &str, a: &Path, b: &Path) {
    // From the workspace's root, so that the CLI's tests (which include this file) find it too.
    let tool =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../crates/rosbag/tests/rosbags_tool.py");
    let out = Command::new(python)
        .arg(tool)
        .arg(command)
        .arg(a)
        .arg(b)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "rosbags_tool {command}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The robot the bag tests record: the laser 0.2 m ahead of the base and yawed 0.3 rad.
pub const MOUNT: Pose2 = Pose2 {
    x: 0.2,
    y: 0.0,
    theta: 0.3,
};

/// The base frame's poses under the laser's logged poses, for a laser at `mount`.
pub fn base_poses(records: &[LoggedScan], mount: Pose2) -> Vec<Pose2> {
    records
        .iter()
        .map(|r| (r.sensor_pose_in_world() * mount.inverse()).wrapped())
        .collect()
}

/// A stamp as `(sec, nanosec)`, to the microsecond.
pub fn stamp_of(t: f64) -> (i64, i64) {
    let us = (t * 1e6).round() as i64;
    (us / 1_000_000, (us % 1_000_000) * 1000)
}

/// The spec `rosbags_tool.py write` takes: the records' scans (angles and limits as `f32`),
/// the base frame's truth, the odometry equal to the truth (as in a corrected log), the laser
/// at `mount`.
pub fn bag_spec(records: &[LoggedScan], mount: Pose2, storage: &str) -> Value {
    let truth = base_poses(records, mount);
    let scans: Vec<Value> = records
        .iter()
        .map(|r| {
            let g = r.scan.geometry();
            let (sec, nanosec) = stamp_of(r.timestamp);
            let f = |v: f64| f64::from(v as f32);
            let n = g.beam_count() as f64;
            json!({
                "sec": sec, "nanosec": nanosec,
                "angle_min": f(g.angle_min()),
                "angle_max": f(g.angle_min() + (n - 1.0) * g.angle_increment()),
                "angle_increment": f(g.angle_increment()),
                "range_min": f(g.range_min()),
                "range_max": f(g.range_max()),
                // JSON has no NaN or inf: written as strings numpy reads.
                "ranges": r.scan.ranges().iter().map(|&z| {
                    if z.is_finite() { json!(f64::from(z)) } else { json!(z.to_string().to_lowercase()) }
                }).collect::<Vec<_>>(),
            })
        })
        .collect();
    let poses: Vec<[f64; 3]> = truth.iter().map(|p| [p.x, p.y, p.theta]).collect();
    json!({
        "storage": storage,
        "frames": {"odom": "odom", "base": "base_footprint", "laser": "laser", "map": "map"},
        "mount": [mount.x, mount.y, mount.theta],
        "scans": scans,
        "odometry": poses,
        "truth": poses,
    })
}
