//! `sensor-models log to-bag`: a CARMEN log as a ROS 2 bag (`rosbag::write_bag`), for nav2 and
//! for every command that reads `--bag`.

use std::path::PathBuf;

use serde_json::json;

use sensor_models::rosbag::{WriteOptions, write_bag};

use crate::args::JsonOutput;
use crate::commands::shared::{LogRef, ScanSubset, log_records_noted};
use crate::error::CliError;

/// `log to-bag --carmen LOG --out DIR`.
#[derive(clap::Args, Debug)]
pub struct ToBagArgs {
    /// The CARMEN log.
    #[arg(long)]
    carmen: PathBuf,
    /// The bag's folder, which must not exist: `metadata.yaml` and `<name>_0.mcap` are written
    /// into it.
    #[arg(long)]
    out: PathBuf,
    /// The scans' topic.
    #[arg(long, default_value = "/scan")]
    scan_topic: String,
    /// The corrected poses' topic (geometry_msgs/PoseStamped in the map frame).
    #[arg(long, default_value = "/ground_truth")]
    truth_topic: String,
    /// The robot's base frame.
    #[arg(long, default_value = "base_footprint")]
    base_frame: String,
    /// The laser's frame.
    #[arg(long, default_value = "laser")]
    laser_frame: String,
    #[command(flatten)]
    output: JsonOutput,
}

/// Runs `log to-bag`.
pub fn to_bag(a: &ToBagArgs) -> Result<(), CliError> {
    crate::commands::map::refuse_overwriting_inputs(&[&a.carmen], &a.out)?;
    let (records, max_range, notes) =
        log_records_noted(&LogRef::Carmen(&a.carmen), None, ScanSubset::All)?;
    let options = WriteOptions::default()
        .with_scan_topic(a.scan_topic.clone())
        .with_truth_topic(Some(a.truth_topic.clone()))
        .with_base_frame(a.base_frame.clone())
        .with_laser_frame(a.laser_frame.clone());
    let written = write_bag(&a.out, &records, &options)?;
    for note in notes {
        eprintln!("{note}");
    }
    if written.stamps_back > 0 {
        eprintln!(
            "sensor-models: {}: the log's time goes back {} times: the scans keep their stamps and are logged in the log's order",
            a.carmen.display(),
            written.stamps_back
        );
    }
    if a.output.json {
        outln!(
            "{}",
            json!({
                "scans": records.len(),
                "messages": written.messages,
                "max_range": max_range,
                "stamps_back": written.stamps_back,
                "out": a.out.display().to_string(),
                "mcap": written.mcap.display().to_string(),
            })
        );
        return Ok(());
    }
    outln!(
        "{}: {} scans written to {} ({} messages: {}, /tf, /tf_static, {}; max range {max_range} m)",
        a.carmen.display(),
        records.len(),
        a.out.display(),
        written.messages,
        a.scan_topic,
        a.truth_topic
    );
    Ok(())
}
