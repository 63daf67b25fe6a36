//! The reader against bags an independent writer made (the Python `rosbags` library: real CDR,
//! real `metadata.yaml`), in both storages, and the writer against the same library's reader.
//! Skipped without `rosbags` unless `SENSOR_MODELS_ROSBAGS=required`.

use approx::assert_abs_diff_eq;
use sensor_models_core::Pose2;
use sensor_models_rosbag::{BagOptions, Truth, WriteOptions, read_bag, write_bag};
use serde_json::Value;

mod common;
use common::{MOUNT, bag_spec, base_poses, rosbags_python, rosbags_tool, source_scans, tmp};

fn assert_pose_eq(a: Pose2, b: Pose2, what: &str) {
    let dt = sensor_models_core::wrap_angle(a.theta - b.theta);
    assert!(
        a.distance(&b) < 1e-9 && dt.abs() < 1e-9,
        "{what}: {a:?} against {b:?}"
    );
}

fn storages() -> Vec<&'static str> {
    let mut s = vec!["mcap"];
    if cfg!(feature = "sqlite") {
        s.push("sqlite3");
    }
    s
}

/// Written by rosbags with the laser 0.2 m ahead and yawed 0.3 rad (through a `base_link`
/// between), read back: the same scans (every reading, bit for bit, NaN and inf included), the
/// mount, the odometry and the truth at every scan, the stamps.
#[test]
fn bags_rosbags_wrote_read_back_as_written() {
    let Some(python) = rosbags_python() else {
        return;
    };
    let records = source_scans(120);
    let truth = base_poses(&records, MOUNT);
    for storage in storages() {
        for upside_down in [false, true] {
            let dir = tmp(&format!("rosbags_{storage}_{upside_down}"));
            let mut spec = bag_spec(&records, MOUNT, storage);
            spec["upside_down"] = Value::Bool(upside_down);
            let spec_path = dir.join("spec.json");
            std::fs::write(&spec_path, spec.to_string()).unwrap();
            let bag = dir.join("bag");
            rosbags_tool(&python, "write", &spec_path, &bag);
            let options = BagOptions::default().with_truth(Truth::Topic("/ground_truth".into()));
            let log = read_bag(&bag, &options).unwrap();
            assert!(log.has_truth);
            assert_eq!(log.scans.len(), records.len(), "{storage}");
            assert_eq!(
                log.notes.iter().any(|n| n.contains("upside down")),
                upside_down
            );
            for (i, (got, want)) in log.scans.iter().zip(&records).enumerate() {
                let (g, w) = (got.scan.geometry(), want.scan.geometry());
                let sign = if upside_down { -1.0 } else { 1.0 };
                assert_eq!(g.angle_min(), sign * f64::from(w.angle_min() as f32));
                assert_eq!(
                    g.angle_increment(),
                    sign * f64::from(w.angle_increment() as f32)
                );
                let bits = |r: &[f32]| r.iter().map(|z| z.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(got.scan.ranges()),
                    bits(want.scan.ranges()),
                    "scan {i}"
                );
                assert_pose_eq(g.sensor_pose(), MOUNT, "mount");
                assert_pose_eq(got.pose, truth[i], "truth");
                assert_pose_eq(got.odometry.unwrap(), truth[i], "odometry");
                let (sec, ns) = common::stamp_of(want.timestamp);
                assert_eq!(got.timestamp, sec as f64 + ns as f64 * 1e-9);
                // Upright, the laser's beams land where the log's did (upside down they sweep
                // the other way: the angles' signs are checked above).
                if upside_down {
                    continue;
                }
                let k = 37;
                let (a, b) = (
                    g.endpoint(&got.pose, k, 3.0),
                    w.endpoint(&want.pose, k, 3.0),
                );
                assert_abs_diff_eq!(a[0], b[0], epsilon = 1e-6);
                assert_abs_diff_eq!(a[1], b[1], epsilon = 1e-6);
            }
        }
    }
}

/// Written by [`write_bag`], read by rosbags: the scans, the odometry on `/tf`, the mount on
/// `/tf_static`, the truth on `/ground_truth`, all as written.
#[test]
fn bags_written_here_are_read_by_rosbags_as_written() {
    let Some(python) = rosbags_python() else {
        return;
    };
    let mut records = source_scans(80);
    let mount = Pose2::new(-0.1, 0.05, 0.2);
    for r in &mut records {
        *r = r.remounted(mount).unwrap();
        r.odometry = Some(Pose2::new(r.pose.x + 1.0, r.pose.y - 2.0, r.pose.theta));
    }
    let dir = tmp("written_here");
    let bag = dir.join("bag");
    write_bag(&bag, &records, &WriteOptions::default()).unwrap();
    let out = dir.join("read.json");
    rosbags_tool(&python, "read", &bag, &out);
    let read: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let yaw = |q: &Value| {
        let q: Vec<f64> = q
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_abs_diff_eq!(q[0], 0.0);
        assert_abs_diff_eq!(q[1], 0.0);
        2.0 * q[2].atan2(q[3])
    };
    let pose = |m: &Value| {
        let t = &m["t"];
        Pose2::new(t[0].as_f64().unwrap(), t[1].as_f64().unwrap(), yaw(&m["q"]))
    };
    assert_eq!(read["topics"]["/scan"], "sensor_msgs/msg/LaserScan");
    assert_eq!(
        read["topics"]["/ground_truth"],
        "geometry_msgs/msg/PoseStamped"
    );
    let statics = read["tf_static"].as_array().unwrap();
    assert_eq!(statics.len(), 1);
    assert_eq!(statics[0]["parent"], "base_footprint");
    assert_eq!(statics[0]["child"], "laser");
    assert_pose_eq(pose(&statics[0]), mount, "mount");
    let (scans, tf, poses) = (
        read["scans"].as_array().unwrap(),
        read["tf"].as_array().unwrap(),
        read["poses"].as_array().unwrap(),
    );
    assert_eq!(scans.len(), records.len());
    assert_eq!(tf.len(), records.len());
    assert_eq!(poses.len(), records.len());
    for (i, r) in records.iter().enumerate() {
        let s = &scans[i];
        let ranges: Vec<f32> = s["ranges"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().map_or(f32::NAN, |x| x as f32))
            .collect();
        let finite = |r: &[f32]| {
            r.iter()
                .map(|z| if z.is_nan() { u32::MAX } else { z.to_bits() })
                .collect::<Vec<_>>()
        };
        // JSON's NaN and inf come back as null: compared as "not finite".
        let want: Vec<f32> = r
            .scan
            .ranges()
            .iter()
            .map(|z| if z.is_finite() { *z } else { f32::NAN })
            .collect();
        assert_eq!(finite(&ranges), finite(&want), "scan {i}");
        assert_eq!(s["frame"], "laser");
        assert_eq!(
            s["angle_min"].as_f64().unwrap(),
            f64::from(r.scan.geometry().angle_min() as f32)
        );
        let stamp = s["sec"].as_f64().unwrap() + s["nanosec"].as_f64().unwrap() * 1e-9;
        assert!(
            (stamp - r.timestamp).abs() < 1e-6,
            "{stamp} {}",
            r.timestamp
        );
        assert_eq!(tf[i]["parent"], "odom");
        assert_eq!(tf[i]["child"], "base_footprint");
        assert_pose_eq(pose(&tf[i]), r.odometry.unwrap(), "odometry");
        assert_eq!(poses[i]["frame"], "map");
        assert_pose_eq(pose(&poses[i]), r.pose, "truth");
    }
}
