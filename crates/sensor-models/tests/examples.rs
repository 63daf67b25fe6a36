//! Every example a first-time user reads, run and checked.

#[path = "../examples/laser_scan_json.rs"]
mod laser_scan_json;
#[path = "../examples/own_caster.rs"]
mod own_caster;
#[path = "../examples/ros_map_likelihood_field.rs"]
mod ros_map_likelihood_field;

use sensor_models::core::Pose2;

#[test]
fn a_ros_map_is_loaded_and_scored() {
    let dir = std::env::temp_dir().join(format!("sm-example-ros-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let yaml = ros_map_likelihood_field::write_office(&dir);
    assert!(dir.join("office.pgm").exists());
    let outcome = ros_map_likelihood_field::run(&yaml).unwrap();
    assert!(
        outcome.at_truth > outcome.beside + 5.0,
        "{} vs {}",
        outcome.at_truth,
        outcome.beside
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn an_own_caster_serves_the_beam_model() {
    let (worst, ours, exact) = own_caster::compare(Pose2::new(6.5, 7.5, 0.3));
    // A quarter-cell step (0.0125 m) is late by at most a step, or a cell at a clipped corner.
    assert!(worst <= 0.05 + 1e-4, "{worst}");
    assert!(ours.is_finite() && exact.is_finite());
    assert!(
        (ours - exact).abs() < 0.1 * exact.abs(),
        "{ours} vs {exact}"
    );
}

#[test]
fn a_laser_scan_message_is_read_and_scored() {
    let poses = [Pose2::new(6.5, 7.5, 0.0), Pose2::new(6.5, 7.2, 0.0)];
    let (valid, scores) = laser_scan_json::score(laser_scan_json::MESSAGE, &poses).unwrap();
    // 8 beams: one null (invalid), one at range_max (no return).
    assert_eq!(valid, 6);
    assert!(scores[0] > scores[1], "{scores:?}");
    // A message whose angle_max disagrees with its beams is refused, naming the field.
    let bad = laser_scan_json::MESSAGE.replace("\"angle_max\": 1.5707963", "\"angle_max\": 3.0");
    let e = laser_scan_json::score(&bad, &poses)
        .unwrap_err()
        .to_string();
    assert!(e.contains("angle_max"), "{e}");
}
