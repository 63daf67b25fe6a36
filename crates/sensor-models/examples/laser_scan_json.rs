//! Feed a `sensor_msgs/LaserScan`-shaped scan from JSON (as rosbridge or `ros2 topic echo`
//! exports one): `angle_min`, `angle_max`, `angle_increment`, `range_min`, `range_max`,
//! `ranges` (with `null` for NaN), plus `header`, `time_increment`, `scan_time` and
//! `intensities`, which are read and ignored. Then score it with the likelihood field of the
//! built-in office map at a few poses.
//!
//! `cargo run --release -p sensor-models --example laser_scan_json -- SCAN.json` reads your scan;
//! without an argument the example uses the message below.

use sensor_models::core::{BeamSelection, Pose2, RangeScan, Reading};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::office;

/// Eight beams over a half turn from the corridor of the office map at (6.5, 7.5), heading 0.
pub const MESSAGE: &str = r#"{
  "header": {"stamp": {"sec": 1765790000, "nanosec": 0}, "frame_id": "laser"},
  "angle_min": -1.5707963,
  "angle_max": 1.5707963,
  "angle_increment": 0.44879895,
  "time_increment": 0.0,
  "scan_time": 0.1,
  "range_min": 0.05,
  "range_max": 10.0,
  "ranges": [0.85, 0.95, 1.9, 10.0, null, 1.9, 1.0, 0.8],
  "intensities": []
}"#;

/// Parses a LaserScan JSON and scores it at `poses`; also returns how many beams were valid.
///
/// # Errors
/// A message that is not a valid scan JSON.
pub fn score(text: &str, poses: &[Pose2]) -> Result<(usize, Vec<f64>), Box<dyn std::error::Error>> {
    let scan = RangeScan::from_json_str(text)?;
    let valid = (0..scan.geometry().beam_count())
        .filter(|&k| matches!(scan.reading(k), Reading::Valid(_)))
        .count();
    let params = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.15,
        max_range: scan.geometry().range_max(),
        distance_cap: None,
    };
    let field = LikelihoodField::new(&office().grid, params, FieldOptions::default())?;
    let beams = BeamSelection::All.indices(scan.geometry().beam_count());
    let mut out = vec![0.0; poses.len()];
    field.scan_log_likelihoods(&scan, &beams, poses, &mut out);
    Ok((valid, out))
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let text = match std::env::args_os().nth(1) {
        Some(path) => std::fs::read_to_string(path)?,
        None => MESSAGE.to_string(),
    };
    let poses = [
        Pose2::new(6.5, 7.5, 0.0),
        Pose2::new(6.5, 7.2, 0.0),
        Pose2::new(3.0, 4.0, 1.0),
    ];
    let (valid, scores) = score(&text, &poses)?;
    println!("{valid} valid readings");
    for (p, s) in poses.iter().zip(scores) {
        println!("({:.2}, {:.2}, {:.2})  {s:.2}", p.x, p.y, p.theta);
    }
    Ok(())
}
