//! Helpers shared by the CLI tests: run the binary, temporary folders, the bad-input contract.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use sensor_models::maps::{Pose2, office};
use sensor_models::raycast::{
    BeamSelection, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout,
};
use serde_json::Value;

/// Runs `sensor-models` with these arguments.
pub fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sensor-models"))
        .args(args)
        .output()
        .expect("the binary runs")
}

/// The repository's root.
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A fresh temporary folder for this test process.
pub fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("sm-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The one JSON object a successful command printed.
pub fn json_of(out: &Output) -> Value {
    assert!(
        out.status.success(),
        "status {:?}, stderr {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is one JSON object")
}

/// Exit status 2, one line on stderr that contains `needle`, no panic.
pub fn assert_bad_input(out: &Output, needle: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(stderr.contains(needle), "{needle:?} in {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !stderr.contains("<input>"),
        "every message names its file or flag: {stderr}"
    );
}

/// FLASER lines of 180 beams (CARMEN's -pi/2 + i pi/180) along a path through the corridor and
/// two rooms, ranges from the exact caster plus 1 cm noise, no-returns as 81.83.
pub fn simulated_log() -> String {
    let mut path = Vec::new();
    for i in 0..60 {
        path.push(Pose2::new(1.0 + 0.3 * i as f64, 7.5, 0.1 * i as f64));
    }
    for i in 0..20 {
        path.push(Pose2::new(
            10.0 + 0.05 * i as f64,
            9.0 + 0.2 * i as f64,
            1.0 + 0.3 * i as f64,
        ));
    }
    simulated_log_along(&path)
}

/// [`simulated_log`]'s lines along any path.
pub fn simulated_log_along(path: &[Pose2]) -> String {
    simulated_log_with_beams(path, 180)
}

/// [`simulated_log_along`] with `beams` FLASER beams over 180 degrees (an odd count spans its
/// ends, as CARMEN's 361-beam logs do).
pub fn simulated_log_with_beams(path: &[Pose2], beams: usize) -> String {
    let span = if beams % 2 == 1 { beams - 1 } else { beams };
    let map = office();
    let caster = ExactCaster::new(&map.grid, 30.0, CasterOptions::default()).unwrap();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: std::f64::consts::PI / span as f64,
        beam_count: beams,
        range_min: 0.0,
        range_max: 30.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(6);
    let noise = Normal::new(0.0, 0.01).unwrap();
    let mut log = String::from("# simulated\nPARAM robot_frontlaser_offset 0.0 nohost 0\n");
    for (i, p) in path.iter().enumerate() {
        let mut ranges = vec![0.0f32; beams];
        caster.expected_scan(
            p,
            &geometry,
            &BeamSelection::All.indices(beams),
            &mut ranges,
        );
        let text: Vec<String> = ranges
            .iter()
            .map(|&r| {
                if r >= 30.0 {
                    "81.83".to_string()
                } else {
                    format!("{:.3}", f64::from(r) + noise.sample(&mut rng))
                }
            })
            .collect();
        log.push_str(&format!(
            "FLASER {beams} {} {} {} {} {} {} {} {} host {}\n",
            text.join(" "),
            p.x,
            p.y,
            p.theta,
            p.x,
            p.y,
            p.theta,
            i,
            i
        ));
    }
    log
}

/// evo_ape's RMSE between two TUM files (`evo_ape tum TRUTH EST`, no alignment), or `None`
/// where evo is not installed.
pub fn evo_ape_rmse(truth: &Path, est: &Path) -> Option<f64> {
    let out = std::process::Command::new("evo_ape")
        .args(["tum", truth.to_str()?, est.to_str()?])
        .output()
        .ok()?;
    assert!(
        out.status.success(),
        "evo_ape: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    let line = text.lines().find(|l| l.trim_start().starts_with("rmse"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// East along the corridor south of the pillars, then north through the meeting room's door,
/// facing the way it drives: 0.15 m steps.
pub fn drive() -> Vec<Pose2> {
    let mut path = Vec::new();
    for i in 0..55 {
        path.push(Pose2::new(1.5 + 0.15 * i as f64, 7.0, 0.0));
    }
    let corner = *path.last().unwrap();
    for i in 1..=8 {
        let t = i as f64 / 8.0 * std::f64::consts::FRAC_PI_2;
        path.push(Pose2::new(
            corner.x + 0.6 * t.sin(),
            corner.y + 0.6 * (1.0 - t.cos()),
            t,
        ));
    }
    let turn = *path.last().unwrap();
    for i in 1..=20 {
        path.push(Pose2::new(turn.x, turn.y + 0.15 * i as f64, turn.theta));
    }
    path
}
