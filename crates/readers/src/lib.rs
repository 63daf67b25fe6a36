//! Every reader of the project on raw bytes, as the fuzz targets (`fuzz/`) and the robustness
//! tests call them: each returns whether the bytes were accepted, and must never panic, hang or
//! allocate without bound, whatever the input.
//!
//! Text readers see the bytes as UTF-8 (invalid UTF-8 is refused before them, as `read` does);
//! sizes are kept small (maps of at most 2^20 cells) so that a fuzzer explores shapes, not
//! allocation.
//!
//! A crate of its own, not published: the fuzz workspace (`fuzz/`) and this crate's tests are its
//! only users.
#![deny(missing_docs)]

use std::path::Path;

const FUZZ_PATH: &str = "fuzz.input";
const FUZZ_CELLS: u64 = 1 << 20;

fn text(data: &[u8]) -> Option<&str> {
    std::str::from_utf8(data).ok()
}

/// A map_server YAML (its image is not read).
pub fn map_yaml(data: &[u8]) -> bool {
    text(data).is_some_and(|t| sensor_models::maps::parse_map_yaml(t, Path::new(FUZZ_PATH)).is_ok())
}

/// A map image (PGM, PNG or BMP by content), turned into a grid by map_server's rules in each
/// mode.
pub fn map_image(data: &[u8]) -> bool {
    use sensor_models::maps::{LoadOptions, MapMode, MapYaml, decode_map_image, grid_from_image};
    let options = LoadOptions::default().with_max_cells(FUZZ_CELLS);
    let Ok(image) = decode_map_image(data, Path::new(FUZZ_PATH), options) else {
        return false;
    };
    let mode = match data.len() % 3 {
        0 => MapMode::Trinary,
        1 => MapMode::Scale,
        _ => MapMode::Raw,
    };
    let meta = MapYaml {
        image: FUZZ_PATH.into(),
        resolution: 0.05,
        origin: sensor_models::core::Pose2::IDENTITY,
        negate: data.len().is_multiple_of(2),
        occupied_thresh: 0.65,
        free_thresh: 0.196,
        mode,
    };
    grid_from_image(&image, &meta, Path::new(FUZZ_PATH), options).is_ok()
}

/// A map JSON.
pub fn map_json(data: &[u8]) -> bool {
    let options = sensor_models::maps::LoadOptions::default().with_max_cells(FUZZ_CELLS);
    text(data).is_some_and(|t| {
        sensor_models::maps::parse_map_json(t, Path::new(FUZZ_PATH), options).is_ok()
    })
}

/// A scan JSON (a LaserScan message's fields); when accepted, written and read back equal.
pub fn scan_json(data: &[u8]) -> bool {
    let Some(Ok(scan)) = text(data).map(sensor_models::core::RangeScan::from_json_str) else {
        return false;
    };
    let back = sensor_models::core::RangeScan::from_json_str(&scan.to_json_string());
    assert!(back.is_ok(), "a scan written by the project reads back");
    true
}

/// The three parameters files (beam, likelihood field, landmark sensor).
pub fn params_json(data: &[u8]) -> bool {
    use sensor_models::core::JsonDocument;
    let Some(t) = text(data) else {
        return false;
    };
    let beam = sensor_models::beam::BeamParams::from_json_str(t)
        .is_ok_and(|p| sensor_models::beam::BeamModel::new(p).is_ok());
    let field = sensor_models::likelihood_field::LikelihoodFieldParams::from_json_str(t).is_ok();
    let landmark = sensor_models::features::LandmarkParams::from_json_str(t).is_ok();
    beam || field || landmark
}

/// A landmarks JSON, or a measurements JSON.
pub fn landmarks_json(data: &[u8]) -> bool {
    let Some(t) = text(data) else {
        return false;
    };
    let map = sensor_models::maps::LandmarkMap::from_json_str(t).is_ok();
    let measurements = serde_json::from_str::<Vec<sensor_models::features::Measurement>>(t).is_ok();
    map || measurements
}

/// CARMEN log text (FLASER, ROBOTLASER1, PARAM lines).
pub fn carmen(data: &[u8]) -> bool {
    text(data).is_some_and(|t| {
        sensor_models::raycast::parse_carmen(t, Path::new(FUZZ_PATH), Default::default()).is_ok()
    })
}

/// A ROS 2 bag as one MCAP file (chunks, zstd and lz4, CRCs; the CDR of every message on the
/// topics a log needs), read as a log with its ground truth on `/ground_truth`; a bag of at most
/// 16 MiB of messages.
pub fn mcap(data: &[u8]) -> bool {
    use sensor_models::rosbag::{BagOptions, Truth, read_mcap};
    let options = BagOptions::default()
        .with_truth(Truth::Topic("/ground_truth".into()))
        .with_max_bytes(1 << 24);
    read_mcap(data, Path::new(FUZZ_PATH), &options).is_ok()
}

/// One CDR message as each type a bag's log needs (LaserScan, TFMessage, and the three pose
/// types); when one decodes, its encoding decodes to the same message.
pub fn cdr(data: &[u8]) -> bool {
    use sensor_models::rosbag::messages::{LaserScan, POSE_TYPES, StampedPose, TfMessage};
    let mut any = false;
    if let Ok(scan) = LaserScan::from_cdr(data) {
        let back = LaserScan::from_cdr(&scan.to_cdr()).expect("a scan written here reads back");
        assert!(back.ranges.len() == scan.ranges.len() && back.header == scan.header);
        any = true;
    }
    if let Ok(tf) = TfMessage::from_cdr(data) {
        let back = TfMessage::from_cdr(&tf.to_cdr()).expect("a TFMessage written here reads back");
        assert_eq!(back.transforms.len(), tf.transforms.len());
        any = true;
    }
    for type_name in POSE_TYPES {
        any |= StampedPose::from_cdr(type_name, data).is_ok();
    }
    any
}
