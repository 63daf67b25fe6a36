//! `--bag`: a bag the Python `rosbags` library wrote localizes as the CARMEN log holding the same
//! numbers does, in both storages; `log to-bag` writes bags rosbags reads and every command
//! takes; evo's RMSE on a bag-made run is the run's own; bad bags and flags are refused in one
//! line. The rosbags checks skip without it unless `SENSOR_MODELS_ROSBAGS=required`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use sensor_models::maps::{Pose2, office, save_map};
use sensor_models::raycast::{CarmenOptions, LoggedScan, find_no_return, read_carmen};

mod common;
use common::{assert_bad_input, drive, evo_ape_rmse, json_of, run, simulated_log_along, tmp};

#[path = "../../rosbag/tests/common/mod.rs"]
mod bag_common;
use bag_common::{MOUNT, bag_spec, base_poses, rosbags_python, rosbags_tool, stamp_of};

/// The map and the log the test drives: the Intel map and the first 300 scans of its log when
/// the shared data is at hand, else the built-in office and a simulated drive through it.
fn map_and_scans(dir: &Path) -> (PathBuf, Vec<LoggedScan>) {
    if let Ok(data) = std::env::var("SENSOR_MODELS_DATA_DIR") {
        let data = Path::new(&data);
        let (map, log) = (
            data.join("maps/intel_derived/intel_corrected_0.05.yaml"),
            data.join("logs/intel-corrected.log.gz"),
        );
        if map.exists() && log.exists() {
            let all = read_carmen(&log, CarmenOptions::default().with_range_max(1e7)).unwrap();
            return (map, all.into_iter().take(300).collect());
        }
    }
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log_along(&drive())).unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    let scans = read_carmen(&log, CarmenOptions::default().with_range_max(1e7)).unwrap();
    (map, scans)
}

/// The records as ROBOTLASER1 lines carrying exactly the numbers the bag carries: the laser at
/// [`MOUNT`] on the base, the angles and range limits as `f32`, the stamps as the bag's.
fn robotlaser_log(records: &[LoggedScan], range_max: f32) -> String {
    let truth = base_poses(records, MOUNT);
    let mut text = String::from("# the bag's numbers as CARMEN\n");
    for (r, base) in records.iter().zip(&truth) {
        let g = r.scan.geometry();
        let (amin, inc) = (
            f64::from(g.angle_min() as f32),
            f64::from(g.angle_increment() as f32),
        );
        // The heading a quaternion written from it reads back as (2 atan2(qz, qw)).
        let (qz, qw) = (base.theta / 2.0).sin_cos();
        let base = Pose2::new(base.x, base.y, 2.0 * qz.atan2(qw));
        let laser = base * MOUNT;
        let (sec, ns) = stamp_of(r.timestamp);
        let t = sec as f64 + ns as f64 * 1e-9;
        let n = g.beam_count();
        let _ = write!(
            text,
            "ROBOTLASER1 0 {amin} {} {inc} {} 0.01 0 {n}",
            inc * (n - 1) as f64,
            f64::from(range_max)
        );
        for z in r.scan.ranges() {
            let _ = write!(text, " {z}");
        }
        let _ = writeln!(
            text,
            " 0 {} {} {} {} {} {} 0 0 0 0 0 {t} host {t}",
            laser.x, laser.y, laser.theta, base.x, base.y, base.theta
        );
    }
    text
}

/// `localize ... --trajectory CSV --json` on a log; the report and the CSV's rows.
fn localize(map: &Path, log: &[&str], csv: &Path, extra: &[&str]) -> (serde_json::Value, String) {
    let mut args = vec!["localize", "--map", map.to_str().unwrap()];
    args.extend_from_slice(log);
    args.extend_from_slice(&["--trajectory", csv.to_str().unwrap(), "--json"]);
    args.extend_from_slice(extra);
    let report = json_of(&run(&args));
    (report, std::fs::read_to_string(csv).unwrap())
}

/// A bag rosbags wrote (both storages) from the log's scans with the laser 0.2 m ahead and
/// yawed, and the CARMEN log of the same numbers: `localize`, same seed, the same trajectory.
#[test]
fn a_bag_rosbags_wrote_localizes_as_its_carmen_log() {
    let Some(python) = rosbags_python() else {
        return;
    };
    let dir = tmp("bag_localize");
    let (map, records) = map_and_scans(&dir);
    // The no-return readings as the CARMEN reader finds them, so that both runs use one range.
    let range_max = find_no_return(&records).map_or(81.6, |f| f.max_range()) as f32;
    let carmen = dir.join("same.log");
    std::fs::write(&carmen, robotlaser_log(&records, range_max)).unwrap();
    let extra = ["--model", "likelihood-field", "--seed", "3"];
    let (want, want_csv) = localize(
        &map,
        &["--carmen", carmen.to_str().unwrap()],
        &dir.join("carmen.csv"),
        &extra,
    );
    for storage in ["mcap", "sqlite3"] {
        let mut spec = bag_spec(&records, MOUNT, storage);
        for s in spec["scans"].as_array_mut().unwrap() {
            s["range_max"] = f64::from(range_max).into();
        }
        let spec_path = dir.join(format!("{storage}.json"));
        std::fs::write(&spec_path, spec.to_string()).unwrap();
        let bag = dir.join(format!("bag_{storage}"));
        rosbags_tool(&python, "write", &spec_path, &bag);
        let bag_flags = [
            "--bag",
            bag.to_str().unwrap(),
            "--truth-topic",
            "/ground_truth",
        ];
        let (got, got_csv) = localize(&map, &bag_flags, &dir.join("bag.csv"), &extra);
        assert_eq!(got["updates"], want["updates"], "{storage}");
        let (a, b) = (
            got["position_rmse_m"].as_f64().unwrap(),
            want["position_rmse_m"].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-9, "{storage}: rmse {a} against {b}");
        assert_eq!(got["alphas"], want["alphas"], "{storage}");
        // Every row of the trajectory: the same numbers as printed.
        assert_eq!(got_csv.lines().count(), want_csv.lines().count());
        for (g, w) in got_csv.lines().zip(want_csv.lines()) {
            assert_eq!(g, w, "{storage}");
        }
    }
}

/// `log to-bag`: a bag rosbags reads with every scan, transform and truth; `localize` on it
/// tracks as on the log, and its TUM trajectories give evo the run's own RMSE.
#[test]
fn tum_trajectories_of_a_to_bag_run_give_evo_the_run_s_rmse() {
    let dir = tmp("bag_to_bag");
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log_along(&drive())).unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    let bag = dir.join("sim_bag");
    let out = run(&[
        "log",
        "to-bag",
        "--carmen",
        log.to_str().unwrap(),
        "--out",
        bag.to_str().unwrap(),
        "--json",
    ]);
    let written = json_of(&out);
    let scans = written["scans"].as_u64().unwrap() as usize;
    assert_eq!(
        written["messages"].as_u64().unwrap() as usize,
        3 * scans + 1
    );
    assert!(bag.join("metadata.yaml").exists());
    // Never over an existing bag.
    assert_bad_input(
        &run(&[
            "log",
            "to-bag",
            "--carmen",
            log.to_str().unwrap(),
            "--out",
            bag.to_str().unwrap(),
        ]),
        "exists",
    );
    if let Some(python) = rosbags_python() {
        let read = dir.join("read.json");
        rosbags_tool(&python, "read", &bag, &read);
        let read: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&read).unwrap()).unwrap();
        assert_eq!(read["scans"].as_array().unwrap().len(), scans);
        assert_eq!(read["tf"].as_array().unwrap().len(), scans);
        assert_eq!(read["poses"].as_array().unwrap().len(), scans);
        assert_eq!(read["tf_static"][0]["child"], "laser");
    }
    let (est, truth) = (dir.join("est.tum"), dir.join("truth.tum"));
    let base = ["--model", "likelihood-field", "--nav2", "--seed", "4"];
    let (carmen, _) = localize(
        &map,
        &["--carmen", log.to_str().unwrap()],
        &dir.join("c.csv"),
        &base,
    );
    let bag_flags = [
        "--bag",
        bag.to_str().unwrap(),
        "--truth-topic",
        "/ground_truth",
    ];
    let tum = ["--truth-trajectory", truth.to_str().unwrap()];
    let (report, _) = localize(&map, &bag_flags, &est, &[&base[..], &tum[..]].concat());
    let rmse = report["position_rmse_m"].as_f64().unwrap();
    assert!(rmse < 0.15, "tracks: {rmse}");
    // The bag's angles are f32 (LaserScan's): the runs agree as tracking runs, not bit for bit.
    let c = carmen["position_rmse_m"].as_f64().unwrap();
    assert!((rmse - c).abs() < 0.05, "{rmse} against {c}");
    let required = std::env::var("SENSOR_MODELS_EVO").is_ok_and(|v| v == "required");
    match evo_ape_rmse(&truth, &est) {
        Some(evo) => assert!((evo - rmse).abs() < 1e-3, "evo_ape {evo} against {rmse}"),
        None => assert!(
            !required,
            "SENSOR_MODELS_EVO=required but evo_ape is not on PATH"
        ),
    }
    // Without the truth: the trajectory and the reliability, no error figures.
    let start = common::drive()[0];
    let init = format!("{},{},{}", start.x, start.y, start.theta);
    let (blind, csv) = localize(
        &map,
        &["--bag", bag.to_str().unwrap(), "--init", &init],
        &dir.join("blind.csv"),
        &base,
    );
    assert_eq!(blind["ground_truth"], false);
    assert!(blind["position_rmse_m"].is_null());
    // The bag's odometry is the robot's path exactly (a corrected log's): the filter ends
    // near where the robot does (within half a metre: the last room is short on features).
    let last: Vec<f64> = csv
        .lines()
        .last()
        .unwrap()
        .split(',')
        .take(5)
        .map(|v| v.parse().unwrap())
        .collect();
    let end = *common::drive().last().unwrap();
    assert!(
        (last[3] - end.x).hypot(last[4] - end.y) < 0.5,
        "ends at {last:?}, the robot at {end:?}"
    );
    assert!(blind["flagged_updates"].as_u64().unwrap() < 5, "{blind}");
    let row: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
    assert_eq!(&row[6..10], &["", "", "", ""], "no truth columns: {row:?}");
    assert!(!row[10].is_empty(), "the reliability is there: {row:?}");
    // The commands that learn from true poses refuse a bag without them.
    let x = dir.join("x.json");
    assert_bad_input(
        &run(&[
            "map",
            "build",
            "--bag",
            bag.to_str().unwrap(),
            "--resolution",
            "0.1",
            "--out",
            x.to_str().unwrap(),
        ]),
        "no ground truth: give --truth-topic",
    );
    // Every command that reads a log takes the bag.
    let even = dir.join("even.json");
    let built = json_of(&run(&[
        &["map", "build"][..],
        &bag_flags[..],
        &[
            "--resolution",
            "0.1",
            "--scans",
            "even",
            "--out",
            even.to_str().unwrap(),
            "--json",
        ][..],
    ]
    .concat()));
    assert!(built["occupied"].as_u64().unwrap() > 100, "{built}");
    for command in [
        &["likelihood-field", "learn", "--map", map.to_str().unwrap()][..],
        &["beam", "learn", "--map", map.to_str().unwrap()][..],
        &["motion", "learn"][..],
    ] {
        let out = run(&[command, &bag_flags[..], &["--json"][..]].concat());
        json_of(&out);
    }
}

/// Bad `--bag` input: one line on stderr naming the bag or the flag.
#[test]
fn bad_bags_and_flags_are_refused_in_one_line() {
    let dir = tmp("bag_bad");
    let log = dir.join("sim.log");
    std::fs::write(&log, simulated_log_along(&drive())).unwrap();
    let map = dir.join("office.json");
    save_map(&office().grid, &map).unwrap();
    let bag = dir.join("b");
    let (l, m, b) = (
        log.to_str().unwrap(),
        map.to_str().unwrap(),
        bag.to_str().unwrap(),
    );
    json_of(&run(&[
        "log", "to-bag", "--carmen", l, "--out", b, "--json",
    ]));
    let localize = |extra: &[&str]| {
        let base = ["localize", "--model", "likelihood-field", "--map", m];
        run(&[&base[..], extra].concat())
    };
    let none = dir.join("none.tum");
    let truth = ["--truth-topic", "/ground_truth"];
    for (extra, says) in [
        // No ground truth asked for; a truth topic, a TUM file, a scan topic not there.
        (
            vec!["--bag", b],
            "has no ground truth to start from: give --init",
        ),
        (
            vec![
                "--bag",
                b,
                "--init",
                "1.5,7,0",
                "--truth-trajectory",
                "t.tum",
            ],
            "give --truth-topic or --truth to write one",
        ),
        (
            vec!["--bag", b, "--truth-topic", "/mocap"],
            "no topic /mocap in the bag",
        ),
        (
            vec!["--bag", b, "--truth", none.to_str().unwrap()],
            "none.tum",
        ),
        (
            [&["--bag", b, "--scan-topic", "/base_scan"][..], &truth[..]].concat(),
            "no topic /base_scan",
        ),
        // A base frame the bag does not have.
        (
            [&["--bag", b, "--base-frame", "base_link"][..], &truth[..]].concat(),
            "no transform odom -> base_link on /tf",
        ),
        // Bag flags without a bag; both logs at once; not a bag at all.
        (vec!["--carmen", l, "--truth-topic", "/t"], "--bag"),
        (vec!["--carmen", l, "--bag", b], "cannot be used with"),
        (vec!["--bag", l, "--truth-topic", "/t"], "sim.log"),
    ] {
        assert_bad_input(&localize(&extra), says);
    }
}
