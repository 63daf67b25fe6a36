//! A log as a rosbag2 bag ([`write_bag`]): an MCAP file and its `metadata.yaml` in a new
//! directory, with the scans, the odometry on `/tf`, the laser's mount on `/tf_static` and the
//! ground truth as a pose topic, so that nav2 (or `ros2 bag play`) replays any log.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use sensor_models_core::Pose2;
use sensor_models_raycast::LoggedScan;

use crate::error::BagError;
use crate::frames::Transform3;
use crate::messages::{
    Header, LaserScan, PoseStamped, StampedPose, TfMessage, Time, TransformStamped, schema_text,
};

/// The names a written bag uses: nav2's by default.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct WriteOptions {
    /// The scans' topic.
    pub scan_topic: String,
    /// The ground truth's topic (`PoseStamped` in `map_frame`), or `None` to leave it out.
    pub truth_topic: Option<String>,
    /// The map frame.
    pub map_frame: String,
    /// The odometry frame.
    pub odom_frame: String,
    /// The robot's base frame.
    pub base_frame: String,
    /// The laser's frame.
    pub laser_frame: String,
}

impl Default for WriteOptions {
    fn default() -> Self {
        Self {
            scan_topic: "/scan".into(),
            truth_topic: Some("/ground_truth".into()),
            map_frame: "map".into(),
            odom_frame: "odom".into(),
            base_frame: "base_footprint".into(),
            laser_frame: "laser".into(),
        }
    }
}

/// What [`write_bag`] wrote.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct WriteSummary {
    /// The MCAP file in the bag's directory.
    pub mcap: PathBuf,
    /// Messages written, all topics.
    pub messages: usize,
    /// How often the log's time went back: the scans keep their stamps, and are logged 1
    /// microsecond after the message before.
    pub stamps_back: usize,
}

/// rosbag2's QoS profile of a recorded topic; `/tf_static` is transient local (durability 1) so
/// that a player's late subscribers get the mount, the others volatile (2).
fn qos(durability: u8) -> String {
    format!(
        "- history: 3\n  depth: 0\n  reliability: 1\n  durability: {durability}\n  \
         deadline:\n    sec: 9223372036\n    nsec: 854775807\n  lifespan:\n    sec: 9223372036\n    \
         nsec: 854775807\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 9223372036\n    \
         nsec: 854775807\n  avoid_ros_namespace_conventions: false\n"
    )
}

/// The stamps of the records (each record's timestamp to the nanosecond) and the times the
/// messages are logged at: the stamp, or 1 microsecond past the message before where the log's
/// time goes back (a recorder's clock does not, and a bag is replayed in logged order); with
/// how many went back.
fn stamps(path: &Path, records: &[LoggedScan]) -> Result<(Vec<Time>, Vec<u64>, usize), BagError> {
    let mut stamps: Vec<Time> = Vec::with_capacity(records.len());
    let mut logged: Vec<u64> = Vec::with_capacity(records.len());
    let mut back = 0;
    for r in records {
        let t = Time::from_seconds(r.timestamp).ok_or_else(|| BagError::Invalid {
            path: path.to_path_buf(),
            source: sensor_models_core::InvalidValue::new(
                "timestamp",
                r.timestamp,
                "must lie between 1970 and 2038 to be a ROS 2 stamp",
            ),
        })?;
        let ns = t.nanoseconds() as u64;
        let at = match logged.last() {
            Some(&prev) if ns <= prev => {
                back += usize::from(stamps.last().is_some_and(|p| t < *p));
                prev + 1000
            }
            _ => ns,
        };
        stamps.push(t);
        logged.push(at);
    }
    Ok((stamps, logged, back))
}

/// The scan of a record as a LaserScan (its angles and range limits rounded to `f32`).
pub fn laser_scan(record: &LoggedScan, stamp: Time, frame: &str) -> LaserScan {
    let g = record.scan.geometry();
    let n = g.beam_count();
    LaserScan {
        header: Header {
            stamp,
            frame_id: frame.into(),
        },
        angle_min: g.angle_min() as f32,
        angle_max: (g.angle_min() + (n.saturating_sub(1)) as f64 * g.angle_increment()) as f32,
        angle_increment: g.angle_increment() as f32,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: g.range_min() as f32,
        range_max: g.range_max() as f32,
        ranges: record.scan.ranges().to_vec(),
        intensities: Vec::new(),
    }
}

fn transform(parent: &str, child: &str, stamp: Time, pose: Pose2) -> TransformStamped {
    TransformStamped {
        header: Header {
            stamp,
            frame_id: parent.into(),
        },
        child_frame_id: child.into(),
        transform: Transform3::from_pose2(pose),
    }
}

/// Writes `records` as a rosbag2 bag in the new directory `dir` (`<name>_0.mcap`, zstd chunks,
/// and `metadata.yaml`, version 5, which every ROS 2 from Humble on reads): `/tf_static` once
/// (base frame to laser), then per scan `/tf` (odom to base: the record's odometry, or its pose
/// where it has none), the scan, and the truth topic (the record's pose in the map frame). The
/// bag is written beside `dir` and renamed into place once complete.
///
/// # Errors
/// `dir` exists; no records; the records' mounts differ (one `/tf_static` holds one); a
/// timestamp outside ROS 2's range; the files cannot be written.
pub fn write_bag(
    dir: &Path,
    records: &[LoggedScan],
    options: &WriteOptions,
) -> Result<WriteSummary, BagError> {
    let invalid = |field: &str, value: String, reason: &str| BagError::Invalid {
        path: dir.to_path_buf(),
        source: sensor_models_core::InvalidValue::new(field, value, reason),
    };
    if dir.exists() {
        return Err(invalid(
            "out",
            dir.display().to_string(),
            "exists: a bag is written into a new folder",
        ));
    }
    let Some(first) = records.first() else {
        return Err(invalid(
            "records",
            "0".into(),
            "a bag needs at least one scan",
        ));
    };
    let mount = first.scan.geometry().sensor_pose();
    if let Some(r) = records.iter().find(|r| {
        let m = r.scan.geometry().sensor_pose();
        m.distance(&mount) > 1e-9 || (m.theta - mount.theta).abs() > 1e-9
    }) {
        return Err(invalid(
            "sensor_pose",
            format!("{:?}", r.scan.geometry().sensor_pose()),
            &format!(
                "the scan of line {} is mounted elsewhere than the first ({mount:?}): one /tf_static holds one mount",
                r.line
            ),
        ));
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "bag".into());
    let partial = dir.with_file_name(format!(".{name}.partial-{}", std::process::id()));
    let result = write_into(&partial, &name, records, options, mount).and_then(|summary| {
        std::fs::rename(&partial, dir).map_err(|source| BagError::Io {
            path: dir.to_path_buf(),
            source,
        })?;
        Ok(WriteSummary {
            mcap: dir.join(summary.mcap.file_name().unwrap_or_default()),
            ..summary
        })
    });
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&partial);
    }
    result
}

fn write_into(
    dir: &Path,
    name: &str,
    records: &[LoggedScan],
    options: &WriteOptions,
    mount: Pose2,
) -> Result<WriteSummary, BagError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| BagError::Io { path, source }
    };
    std::fs::create_dir(dir).map_err(io(dir))?;
    let file_name = format!("{name}_0.mcap");
    let mcap_path = dir.join(&file_name);
    let mcap_error = |e: mcap::McapError| BagError::Storage {
        path: mcap_path.clone(),
        message: format!("writing MCAP: {e}"),
    };
    let (stamps, logged, back) = stamps(dir, records)?;
    let file = std::fs::File::create(&mcap_path).map_err(io(&mcap_path))?;
    let mut writer = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("sensor-models ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(mcap_error)?;
    let mut topics: Vec<(String, &'static str, u8)> = vec![
        ("/tf_static".into(), TfMessage::TYPE, 1),
        ("/tf".into(), TfMessage::TYPE, 2),
        (options.scan_topic.clone(), LaserScan::TYPE, 2),
    ];
    if let Some(t) = &options.truth_topic {
        topics.push((t.clone(), PoseStamped::TYPE, 2));
    }
    let mut channels: BTreeMap<String, u16> = BTreeMap::new();
    let mut schemas: BTreeMap<&'static str, u16> = BTreeMap::new();
    for (topic, type_name, durability) in &topics {
        let schema = match schemas.get(type_name) {
            Some(id) => *id,
            None => {
                let text = schema_text(type_name).expect("a type this crate writes");
                let id = writer
                    .add_schema(type_name, "ros2msg", text.as_bytes())
                    .map_err(mcap_error)?;
                schemas.insert(type_name, id);
                id
            }
        };
        let metadata = BTreeMap::from([("offered_qos_profiles".to_string(), qos(*durability))]);
        let id = writer
            .add_channel(schema, topic, "cdr", &metadata)
            .map_err(mcap_error)?;
        channels.insert(topic.clone(), id);
    }
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut sequence = 0u32;
    let mut put = |writer: &mut mcap::Writer<BufWriter<std::fs::File>>,
                   topic: &str,
                   ns: u64,
                   data: &[u8]|
     -> Result<(), BagError> {
        sequence += 1;
        *counts.entry(topic.to_string()).or_default() += 1;
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: channels[topic],
                    sequence,
                    log_time: ns,
                    publish_time: ns,
                },
                data,
            )
            .map_err(mcap_error)
    };
    let tf_static = TfMessage {
        transforms: vec![transform(
            &options.base_frame,
            &options.laser_frame,
            stamps[0],
            mount,
        )],
    };
    put(&mut writer, "/tf_static", logged[0], &tf_static.to_cdr())?;
    for ((r, &stamp), &at) in records.iter().zip(&stamps).zip(&logged) {
        let odom = r.odometry.unwrap_or(r.pose);
        let tf = TfMessage {
            transforms: vec![transform(
                &options.odom_frame,
                &options.base_frame,
                stamp,
                odom,
            )],
        };
        put(&mut writer, "/tf", at, &tf.to_cdr())?;
        let scan = laser_scan(r, stamp, &options.laser_frame);
        put(&mut writer, &options.scan_topic, at, &scan.to_cdr())?;
        if let Some(t) = &options.truth_topic {
            let truth = StampedPose {
                header: Header {
                    stamp,
                    frame_id: options.map_frame.clone(),
                },
                child_frame_id: String::new(),
                pose: Transform3::from_pose2(r.pose),
            };
            put(&mut writer, t, at, &truth.to_cdr())?;
        }
    }
    writer.finish().map_err(mcap_error)?;
    let file = writer.into_inner().into_inner().map_err(|e| BagError::Io {
        path: mcap_path.clone(),
        source: e.into_error(),
    })?;
    file.sync_all().map_err(io(&mcap_path))?;
    let messages: usize = counts.values().sum();
    let start = logged[0] as i64;
    let duration = logged[logged.len() - 1] as i64 - start;
    let yaml = metadata_yaml(&file_name, &topics, &counts, start, duration);
    let yaml_path = dir.join("metadata.yaml");
    std::fs::write(&yaml_path, yaml).map_err(io(&yaml_path))?;
    Ok(WriteSummary {
        mcap: mcap_path,
        messages,
        stamps_back: back,
    })
}

fn metadata_yaml(
    file_name: &str,
    topics: &[(String, &'static str, u8)],
    counts: &BTreeMap<String, usize>,
    start: i64,
    duration: i64,
) -> String {
    let messages: usize = counts.values().sum();
    let mut y = String::from("rosbag2_bagfile_information:\n  version: 5\n");
    let _ = write!(
        y,
        "  storage_identifier: mcap\n  duration:\n    nanoseconds: {duration}\n  \
         starting_time:\n    nanoseconds_since_epoch: {start}\n  message_count: {messages}\n  \
         topics_with_message_count:\n"
    );
    for (topic, type_name, durability) in topics {
        let profile = qos(*durability).replace('\n', "\\n").replace('"', "\\\"");
        let _ = write!(
            y,
            "    - topic_metadata:\n        name: {topic}\n        type: {type_name}\n        \
             serialization_format: cdr\n        offered_qos_profiles: \"{profile}\"\n      \
             message_count: {}\n",
            counts.get(topic).copied().unwrap_or(0)
        );
    }
    let _ = write!(
        y,
        "  compression_format: \"\"\n  compression_mode: \"\"\n  relative_file_paths:\n    - {file_name}\n  \
         files:\n    - path: {file_name}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      \
         duration:\n        nanoseconds: {duration}\n      message_count: {messages}\n"
    );
    y
}

sensor_models_core::option_setters!(WriteOptions {
    with_scan_topic => scan_topic: String,
    with_truth_topic => truth_topic: Option<String>,
    with_map_frame => map_frame: String,
    with_odom_frame => odom_frame: String,
    with_base_frame => base_frame: String,
    with_laser_frame => laser_frame: String,
});
