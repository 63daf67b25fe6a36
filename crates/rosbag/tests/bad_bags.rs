//! Bad bags get one line naming the file and what is wrong, never a panic: a truncated MCAP
//! chunk, a compressed chunk that does not decompress, a topic of an unknown type, a missing
//! `/tf_static`, scans no transform covers, a truncated message, a topic that is not there,
//! metadata that is not rosbag2's, a bag over the size limit.

use std::collections::BTreeMap;
use std::path::Path;

use sensor_models_core::Pose2;
use sensor_models_rosbag::frames::Transform3;
use sensor_models_rosbag::messages::{
    Header, LaserScan, TfMessage, Time, TransformStamped, schema_text,
};
use sensor_models_rosbag::{BagError, BagOptions, WriteOptions, read_bag, write_bag};

mod common;
use common::{source_scans, tmp};

/// A message for [`mcap_file`]: topic, type, stamp (ns), CDR bytes.
type Raw = (&'static str, &'static str, u64, Vec<u8>);

/// An MCAP file of `messages`, chunks compressed or not, chunk CRCs on or off.
fn mcap_file(path: &Path, messages: &[Raw], compression: Option<mcap::Compression>, crcs: bool) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(compression)
        .calculate_chunk_crcs(crcs)
        .create(file)
        .unwrap();
    let mut channels = BTreeMap::new();
    for (topic, type_name, _, _) in messages {
        if channels.contains_key(topic) {
            continue;
        }
        let text = schema_text(type_name).unwrap_or_else(|| "string data\n".into());
        let schema = w.add_schema(type_name, "ros2msg", text.as_bytes()).unwrap();
        let id = w
            .add_channel(schema, topic, "cdr", &BTreeMap::new())
            .unwrap();
        channels.insert(*topic, id);
    }
    for (i, (topic, _, t, data)) in messages.iter().enumerate() {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: channels[topic],
                sequence: i as u32,
                log_time: *t,
                publish_time: *t,
            },
            data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

fn time(ns: u64) -> Time {
    Time {
        sec: (ns / 1_000_000_000) as i32,
        nanosec: (ns % 1_000_000_000) as u32,
    }
}

fn scan(ns: u64) -> Vec<u8> {
    LaserScan {
        header: Header {
            stamp: time(ns),
            frame_id: "laser".into(),
        },
        angle_min: -1.0,
        angle_max: 1.0,
        angle_increment: 0.5,
        time_increment: 0.0,
        scan_time: 0.0,
        range_min: 0.1,
        range_max: 20.0,
        ranges: vec![1.0, 2.0, 3.0, 4.0, 5.0],
        intensities: vec![],
    }
    .to_cdr()
}

fn tf(ns: u64, parent: &str, child: &str, x: f64) -> Vec<u8> {
    TfMessage {
        transforms: vec![TransformStamped {
            header: Header {
                stamp: time(ns),
                frame_id: parent.into(),
            },
            child_frame_id: child.into(),
            transform: Transform3::from_pose2(Pose2::new(x, 0.0, 0.0)),
        }],
    }
    .to_cdr()
}

/// A good bag's messages: the mount, then ten scans each with its odometry, 0.1 s apart.
fn good_messages() -> Vec<Raw> {
    let mut m: Vec<Raw> = vec![(
        "/tf_static",
        TfMessage::TYPE,
        1_000_000_000,
        tf(1_000_000_000, "base_footprint", "laser", 0.1),
    )];
    for i in 0..10u64 {
        let t = 1_000_000_000 + i * 100_000_000;
        m.push((
            "/tf",
            TfMessage::TYPE,
            t,
            tf(t, "odom", "base_footprint", 0.1 * i as f64),
        ));
        m.push(("/scan", LaserScan::TYPE, t, scan(t)));
    }
    m
}

/// The error of reading `path` with `options`: one line, naming `needle` (the file) and saying
/// `says`.
fn refused(path: &Path, options: &BagOptions, says: &str) -> BagError {
    let e = read_bag(path, options).expect_err("a bad bag is refused");
    let text = e.to_string();
    assert!(!text.contains('\n'), "one line: {text}");
    let name = path.file_name().unwrap().to_string_lossy();
    assert!(text.contains(&*name), "names {name}: {text}");
    assert!(text.contains(says), "says `{says}`: {text}");
    e
}

#[test]
fn a_good_bag_reads_and_interpolates_the_odometry() {
    let dir = tmp("bad_bags_good");
    let path = dir.join("good.mcap");
    let mut m = good_messages();
    // A scan halfway between two transforms reads the odometry halfway.
    m.push(("/scan", LaserScan::TYPE, 1_050_000_000, scan(1_050_000_000)));
    mcap_file(&path, &m, Some(mcap::Compression::Zstd), true);
    let log = read_bag(&path, &BagOptions::default()).unwrap();
    assert!(!log.has_truth);
    assert_eq!(log.scans.len(), 11);
    // In the order they were logged, not their stamps'.
    let half = &log.scans[10];
    assert!((half.timestamp - 1.05).abs() < 1e-12);
    assert!((half.odometry.unwrap().x - 0.05).abs() < 1e-12);
    assert!((log.scans[9].odometry.unwrap().x - 0.9).abs() < 1e-12);
    assert!((half.scan.geometry().sensor_pose().x - 0.1).abs() < 1e-12);
}

#[test]
fn a_truncated_chunk_is_refused() {
    let dir = tmp("bad_bags_truncated");
    let good = dir.join("good.mcap");
    mcap_file(&good, &good_messages(), Some(mcap::Compression::Zstd), true);
    let bytes = std::fs::read(&good).unwrap();
    let path = dir.join("truncated.mcap");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    refused(&path, &BagOptions::default(), "not a readable MCAP file");
}

#[test]
fn a_chunk_that_does_not_decompress_is_refused() {
    let dir = tmp("bad_bags_decompress");
    let good = dir.join("good.mcap");
    for compression in [mcap::Compression::Zstd, mcap::Compression::Lz4] {
        // No chunk CRC, so that the decompressor meets the damage.
        mcap_file(&good, &good_messages(), Some(compression), false);
        let mut bytes = std::fs::read(&good).unwrap();
        // The chunk's compressed records: the bytes after its header, in the file's middle.
        let chunk = bytes.iter().position(|&b| b == 0x06).unwrap();
        let start = chunk + 60;
        for b in &mut bytes[start..start + 40] {
            *b ^= 0x5a;
        }
        let path = dir.join("garbled.mcap");
        std::fs::write(&path, &bytes).unwrap();
        refused(&path, &BagOptions::default(), "not a readable MCAP file");
    }
}

#[test]
fn a_scan_topic_of_another_type_is_refused() {
    let dir = tmp("bad_bags_type");
    let path = dir.join("strings.mcap");
    let mut m = good_messages();
    m.retain(|(t, ..)| *t != "/scan");
    m.push((
        "/scan",
        "std_msgs/msg/String",
        1_000_000_000,
        vec![0, 1, 0, 0, 1, 0, 0, 0, 0],
    ));
    mcap_file(&path, &m, None, true);
    refused(
        &path,
        &BagOptions::default(),
        "topic /scan carries std_msgs/msg/String, not sensor_msgs/msg/LaserScan",
    );
}

#[test]
fn a_bag_without_tf_static_is_refused() {
    let dir = tmp("bad_bags_static");
    let path = dir.join("no_static.mcap");
    let mut m = good_messages();
    m.retain(|(t, ..)| *t != "/tf_static");
    mcap_file(&path, &m, None, true);
    refused(&path, &BagOptions::default(), "no /tf_static in the bag");
    // A mount to another frame than the scans' is named too.
    let path = dir.join("other_static.mcap");
    let mut m = good_messages();
    m[0].3 = tf(1_000_000_000, "base_footprint", "camera", 0.1);
    mcap_file(&path, &m, None, true);
    refused(
        &path,
        &BagOptions::default(),
        "no static transform from base_footprint to the scans' frame laser (/tf_static has base_footprint -> camera)",
    );
}

#[test]
fn scans_no_transform_covers_are_refused_or_left_out() {
    let dir = tmp("bad_bags_uncovered");
    // Every odometry transform long before the scans: nothing to interpolate.
    let path = dir.join("uncovered.mcap");
    let m: Vec<Raw> = good_messages()
        .into_iter()
        .map(|(topic, ty, t, data)| match topic {
            "/tf" => {
                let early = t / 10;
                (topic, ty, early, tf(early, "odom", "base_footprint", 0.0))
            }
            _ => (topic, ty, t, data),
        })
        .collect();
    mcap_file(&path, &m, None, true);
    refused(
        &path,
        &BagOptions::default(),
        "no scan's stamp is covered by /tf's odom -> base_footprint",
    );
    // One scan past the last transform is left out, and the log says so.
    let path = dir.join("one_late.mcap");
    let mut m = good_messages();
    m.push(("/scan", LaserScan::TYPE, 3_000_000_000, scan(3_000_000_000)));
    mcap_file(&path, &m, None, true);
    let log = read_bag(&path, &BagOptions::default()).unwrap();
    assert_eq!(log.scans.len(), 10);
    assert!(log.notes[0].contains("1 scans outside"), "{:?}", log.notes);
    // No odometry frame of that name.
    refused(
        &dir.join("one_late.mcap"),
        &BagOptions::default().with_odom_frame("world".into()),
        "no transform world -> base_footprint on /tf (its moving transforms: odom -> base_footprint",
    );
}

#[test]
fn a_truncated_message_and_a_missing_topic_are_refused() {
    let dir = tmp("bad_bags_message");
    let path = dir.join("short.mcap");
    let mut m = good_messages();
    let cut = m[2].3.len() - 9;
    m[2].3.truncate(cut);
    mcap_file(&path, &m, None, true);
    refused(
        &path,
        &BagOptions::default(),
        "message 1 of /scan (sensor_msgs/msg/LaserScan)",
    );
    let path = dir.join("good.mcap");
    mcap_file(&path, &good_messages(), None, true);
    refused(
        &path,
        &BagOptions::default().with_scan_topic("/base_scan".into()),
        "no topic /base_scan in the bag (its topics: /scan [sensor_msgs/msg/LaserScan] x10",
    );
    refused(
        &path,
        &BagOptions::default().with_max_bytes(500),
        "more than 500 bytes of messages",
    );
}

#[test]
fn a_folder_needs_rosbag2_metadata() {
    let dir = tmp("bad_bags_metadata");
    let bag = dir.join("bag");
    write_bag(&bag, &source_scans(5), &WriteOptions::default()).unwrap();
    let yaml = bag.join("metadata.yaml");
    std::fs::write(&yaml, "just: text\n").unwrap();
    refused(&bag, &BagOptions::default(), "not a rosbag2 metadata file");
    std::fs::write(
        &yaml,
        "rosbag2_bagfile_information:\n  storage_identifier: bagz\n  relative_file_paths: [x]\n",
    )
    .unwrap();
    refused(&bag, &BagOptions::default(), "storage_identifier `bagz`");
    std::fs::remove_file(&yaml).unwrap();
    refused(&bag, &BagOptions::default(), "metadata.yaml");
    // Writing never replaces a bag.
    let e = write_bag(&bag, &source_scans(5), &WriteOptions::default()).unwrap_err();
    assert!(e.to_string().contains("exists"), "{e}");
}

#[cfg(feature = "sqlite")]
#[test]
fn a_db3_that_is_not_a_database_is_refused() {
    let dir = tmp("bad_bags_sqlite");
    let path = dir.join("bag_0.db3");
    std::fs::write(&path, b"SQLite format 3\0 but nothing after").unwrap();
    refused(
        &path,
        &BagOptions::default(),
        "not a readable rosbag2 sqlite3 file",
    );
}
