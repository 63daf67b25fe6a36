//! Load a ROS map_server map (YAML + image) and score a scan with the likelihood field.
//!
//! `cargo run --release -p sensor-models --example ros_map_likelihood_field -- MAP.yaml`
//! scores a simulated scan on your map; without an argument the example writes the built-in
//! office as `office.yaml` + `office.pgm` (map_saver's format) into a temporary folder first and
//! reads that back, so it runs on a fresh clone.

use std::path::{Path, PathBuf};

use sensor_models::core::{BeamSelection, Pose2, RangeScan, ScanLayout};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::{LoadOptions, OccupancyGrid, load_map, office, save_map};
use sensor_models::raycast::{CasterOptions, ExactCaster, RangeCaster, ScanGeometry};

/// What the example found: the log-likelihood at the pose the scan was taken from, and at a
/// pose 0.3 m beside it.
pub struct Outcome {
    /// At the true pose.
    pub at_truth: f64,
    /// 0.3 m to the side.
    pub beside: f64,
}

/// Writes the office map as a ROS map into `dir` and returns the YAML's path.
pub fn write_office(dir: &Path) -> PathBuf {
    let yaml = dir.join("office.yaml");
    save_map(&office().grid, &yaml).expect("the office map writes");
    yaml
}

/// A free pose near the map's centre: the free cell closest to it.
fn free_pose_near_centre(grid: &OccupancyGrid) -> Pose2 {
    let g = grid.geometry();
    let (cw, ch) = (g.width() / 2, g.height() / 2);
    let mut best = (usize::MAX, cw, ch);
    for row in 0..g.height() {
        for col in 0..g.width() {
            let v = grid.data()[row * g.width() + col];
            let d = col.abs_diff(cw).pow(2) + row.abs_diff(ch).pow(2);
            if (0..20).contains(&v) && d < best.0 {
                best = (d, col, row);
            }
        }
    }
    let [x, y] = g.cell_center(best.1, best.2);
    Pose2::new(x, y, 0.2)
}

/// Loads `yaml`, simulates a 180-beam scan at a free pose with the exact caster, and scores it.
///
/// # Errors
/// A map that cannot be read, or a scan or field that cannot be built.
pub fn run(yaml: &Path) -> Result<Outcome, Box<dyn std::error::Error>> {
    let grid = load_map(yaml, LoadOptions::default())?;
    let truth = free_pose_near_centre(&grid);
    let max_range = 12.0;
    let geometry = ScanGeometry::new(ScanLayout {
        range_min: 0.05,
        ..ScanLayout::full_circle(180, max_range)
    })?;
    let caster = ExactCaster::new(&grid, max_range, CasterOptions::default())?;
    let beams = BeamSelection::All.indices(geometry.beam_count());
    let mut ranges = vec![0.0; beams.len()];
    caster.expected_scan(&truth, &geometry, &beams, &mut ranges);
    let scan = RangeScan::new(geometry, ranges)?;

    let params = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range,
        distance_cap: None,
    };
    let field = LikelihoodField::new(&grid, params, FieldOptions::default())?;
    // Prepare the scan once; then each pose is a cheap call.
    let prepared = field.prepare_scan(&scan, &beams);
    use sensor_models::PreparedScan;
    Ok(Outcome {
        at_truth: prepared.log_likelihood(&truth),
        beside: prepared.log_likelihood(&Pose2::new(truth.x, truth.y + 0.3, truth.theta)),
    })
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let yaml = match std::env::args_os().nth(1) {
        Some(path) => PathBuf::from(path),
        None => {
            let dir =
                std::env::temp_dir().join(format!("sensor-models-ros-{}", std::process::id()));
            std::fs::create_dir_all(&dir)?;
            write_office(&dir)
        }
    };
    let outcome = run(&yaml)?;
    println!(
        "{}: log-likelihood {:.1} at the true pose, {:.1} 0.3 m beside it",
        yaml.display(),
        outcome.at_truth,
        outcome.beside
    );
    Ok(())
}
