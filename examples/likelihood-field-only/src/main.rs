//! A likelihood-field user with nothing else: the map arrives as a `nav_msgs/OccupancyGrid`-like
//! array (width, height, resolution, origin, row-major cells with row 0 at the bottom), a scan
//! as a `sensor_msgs/LaserScan`-like set of fields, and the field scores the scan at 100 poses.
//!
//! Depends on `sensor-models-likelihood-field` with default features off (no image, YAML,
//! nalgebra or glam) and `sensor-models-core`. `cargo run -p likelihood-field-only`.

use sensor_models_core::{Pose2, PreparedScan, RangeScan, ScanGeometry, ScanLayout};
use sensor_models_likelihood_field::maps::{GridGeometry, OccupancyGrid};
use sensor_models_likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};

/// A 10 m x 10 m room (0.05 m cells) with walls all round, as map_server would send it.
fn room() -> OccupancyGrid {
    let (width, height) = (200usize, 200usize);
    let mut data = vec![0i8; width * height];
    for row in 0..height {
        for col in 0..width {
            if row < 2 || col < 2 || row >= height - 2 || col >= width - 2 {
                data[row * width + col] = 100;
            }
        }
    }
    let geometry = GridGeometry::new(width, height, 0.05, Pose2::new(-5.0, -5.0, 0.0)).unwrap();
    OccupancyGrid::new(geometry, data).unwrap()
}

/// The ranges a perfect 360-beam scanner at `pose` reports in that room (walls at +-4.9 m).
fn scan_at(pose: Pose2) -> RangeScan {
    let geometry = ScanGeometry::new(ScanLayout {
        range_min: 0.1,
        ..ScanLayout::full_circle(360, 12.0)
    })
    .unwrap();
    let ranges = (0..360)
        .map(|k| {
            let a = pose.theta + geometry.beam_angle(k);
            let (s, c) = a.sin_cos();
            let to_x = if c > 0.0 {
                (4.9 - pose.x) / c
            } else {
                (-4.9 - pose.x) / c
            };
            let to_y = if s > 0.0 {
                (4.9 - pose.y) / s
            } else {
                (-4.9 - pose.y) / s
            };
            to_x.min(to_y) as f32
        })
        .collect();
    RangeScan::new(geometry, ranges).unwrap()
}

/// Scores the scan taken at `truth` at 100 poses on a line through it; returns the best pose.
fn best_of_100(truth: Pose2) -> (Pose2, f64) {
    let params = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range: 12.0,
        distance_cap: None,
    };
    let field = LikelihoodField::new(&room(), params, FieldOptions::default()).unwrap();
    let scan = scan_at(truth);
    let beams: Vec<usize> = (0..360).collect();
    let prepared = field.prepare_scan(&scan, &beams);
    let poses: Vec<Pose2> = (0..100)
        .map(|i| Pose2::new(truth.x - 1.0 + 0.02 * i as f64, truth.y, truth.theta))
        .collect();
    let mut scores = vec![0.0; poses.len()];
    prepared.log_likelihoods(&poses, &mut scores);
    let (i, best) =
        scores.iter().enumerate().fold(
            (0, f64::NEG_INFINITY),
            |b, (i, &s)| if s > b.1 { (i, s) } else { b },
        );
    (poses[i], best)
}

fn main() {
    let truth = Pose2::new(1.0, -0.5, 0.3);
    let (best, score) = best_of_100(truth);
    println!("truth {truth:?}\nbest  {best:?} (log-likelihood {score:.1})");
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_best_of_100_poses_is_the_truth() {
        let truth = Pose2::new(1.0, -0.5, 0.3);
        let (best, score) = best_of_100(truth);
        assert!(best.distance(&truth) < 0.021, "{best:?}");
        assert!(score.is_finite());
    }
}
