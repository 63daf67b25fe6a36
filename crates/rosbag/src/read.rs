//! A bag as a localization log ([`read_bag`]): each scan of the scan topic with the laser's
//! mount from `/tf_static`, the odometry at its stamp from `/tf` (or an Odometry topic), and the
//! ground truth at its stamp when the bag or a TUM file has one: the same [`LoggedScan`]
//! records the CARMEN reader gives, so that every log command reads either.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sensor_models_core::{RangeScan, ScanGeometry, ScanLayout, f32_as_f64};
use sensor_models_raycast::LoggedScan;

use crate::error::BagError;
use crate::frames::{StaticTree, Transform3, TransformSeries};
use crate::messages::{LaserScan, POSE_TYPES, StampedPose, TfMessage};
use crate::storage::{RawMessage, for_each_message};
use crate::tum::read_tum;

/// Where the ground truth comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub enum Truth {
    /// None: the records' poses are the odometry, and [`BagLog::has_truth`] is false.
    #[default]
    None,
    /// A topic of the bag carrying `PoseStamped`, `PoseWithCovarianceStamped` or `Odometry`
    /// (motion capture, or a SLAM run's poses): the base frame's pose in the map.
    Topic(String),
    /// A TUM trajectory file (`timestamp x y z qx qy qz qw`).
    Tum(PathBuf),
}

/// How to read a bag: nav2's topic and frame names by default.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct BagOptions {
    /// The `sensor_msgs/msg/LaserScan` topic (nav2's `scan_topic`, `/scan`).
    pub scan_topic: String,
    /// The odometry frame (nav2's `odom_frame_id`, `odom`).
    pub odom_frame: String,
    /// The robot's base frame (nav2's `base_frame_id`, `base_footprint`).
    pub base_frame: String,
    /// An `nav_msgs/msg/Odometry` topic to read the odometry from instead of `/tf`.
    pub odom_topic: Option<String>,
    /// The ground truth.
    pub truth: Truth,
    /// Bags with more message data than this (bytes) are refused: the CARMEN reader's limit
    /// ([`DEFAULT_MAX_LOG_BYTES`](sensor_models_raycast::DEFAULT_MAX_LOG_BYTES)) by default.
    pub max_bytes: u64,
}

impl Default for BagOptions {
    fn default() -> Self {
        Self {
            scan_topic: "/scan".into(),
            odom_frame: "odom".into(),
            base_frame: "base_footprint".into(),
            odom_topic: None,
            truth: Truth::None,
            max_bytes: sensor_models_raycast::DEFAULT_MAX_LOG_BYTES,
        }
    }
}

/// A bag read as a log.
#[derive(Clone, Debug)]
pub struct BagLog {
    /// One record per scan covered by the odometry (and the truth, when given), in the order
    /// the recorder received them (as a live filter sees them, whatever their stamps):
    /// `line` the scan's 1-based message number on its topic, `pose` the ground truth (the
    /// odometry when there is none), `odometry` the odometry, `timestamp` the scan's stamp.
    pub scans: Vec<LoggedScan>,
    /// Whether the poses are a ground truth.
    pub has_truth: bool,
    /// The laser's mount on the base frame, as `/tf_static` has it.
    pub mount: Transform3,
    /// What a user should know: scans left out at the ends, an upside-down laser.
    pub notes: Vec<String>,
}

/// A scan as it came, before frames are resolved.
struct PendingScan {
    index: usize,
    stamp: i64,
    message: LaserScan,
}

/// Everything one pass over the bag collects.
#[derive(Default)]
struct Collected {
    scans: Vec<PendingScan>,
    statics: StaticTree,
    odometry: TransformSeries,
    truth: TransformSeries,
    /// Each topic's type and message count.
    topics: BTreeMap<String, (String, usize)>,
    /// The moving transforms `/tf` carries, `parent -> child`.
    dynamic_edges: BTreeMap<String, usize>,
}

impl Collected {
    fn topic_list(&self) -> String {
        if self.topics.is_empty() {
            return "none".into();
        }
        self.topics
            .iter()
            .map(|(t, (ty, n))| format!("{t} [{ty}] x{n}"))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// Reads the bag at `path` (its directory, or one `.mcap` / `.db3` file) as a log, streaming its
/// messages once.
///
/// # Errors
/// As [`for_each_message`]; the scan topic absent or not a LaserScan; a message that does not
/// decode; no transform from the base frame to the laser's frame (when they differ); no odometry
/// transform, or none covering any scan; the truth unreadable or covering no scan; a scan's
/// geometry out of range.
pub fn read_bag(path: impl AsRef<Path>, options: &BagOptions) -> Result<BagLog, BagError> {
    let path = path.as_ref();
    let mut c = Collected::default();
    for_each_message(path, options.max_bytes, &mut |m| {
        collect(path, options, &mut c, m)
    })?;
    finish(path, options, c)
}

/// [`read_bag`] over an MCAP stream (a file already open, bytes in memory); `name` names it in
/// errors. A TUM truth file is still read from its path.
///
/// # Errors
/// As [`read_bag`].
pub fn read_mcap(
    source: impl std::io::Read,
    name: &Path,
    options: &BagOptions,
) -> Result<BagLog, BagError> {
    let mut c = Collected::default();
    crate::storage::for_each_mcap_message(source, name, options.max_bytes, &mut |m| {
        collect(name, options, &mut c, m)
    })?;
    finish(name, options, c)
}

fn finish(path: &Path, options: &BagOptions, mut c: Collected) -> Result<BagLog, BagError> {
    if c.scans.is_empty() {
        return Err(BagError::MissingTopic {
            path: path.to_path_buf(),
            topic: options.scan_topic.clone(),
            available: c.topic_list(),
        });
    }
    c.odometry.finish();
    c.truth.finish();
    let frames = |message: String| BagError::Frames {
        path: path.to_path_buf(),
        message,
    };
    if c.odometry.is_empty() {
        return Err(frames(match &options.odom_topic {
            Some(t) => format!("no Odometry message on {t}"),
            None => format!(
                "no transform {} -> {} on /tf (its moving transforms: {}; --odom-frame and --base-frame name others)",
                options.odom_frame,
                options.base_frame,
                if c.dynamic_edges.is_empty() {
                    "none".to_string()
                } else {
                    c.dynamic_edges
                        .keys()
                        .cloned()
                        .collect::<Vec<_>>()
                        .join(", ")
                }
            ),
        }));
    }
    let truth = match &options.truth {
        Truth::None => None,
        Truth::Topic(topic) => {
            if c.truth.is_empty() {
                return Err(BagError::MissingTopic {
                    path: path.to_path_buf(),
                    topic: topic.clone(),
                    available: c.topic_list(),
                });
            }
            Some((c.truth, path.to_path_buf()))
        }
        Truth::Tum(file) => Some((read_tum(file)?, file.clone())),
    };
    resolve(path, options, c.scans, &c.statics, &c.odometry, truth)
}

fn collect(
    path: &Path,
    options: &BagOptions,
    c: &mut Collected,
    m: RawMessage<'_>,
) -> Result<(), BagError> {
    let entry = c
        .topics
        .entry(m.topic.to_string())
        .or_insert_with(|| (m.type_name.to_string(), 0));
    entry.1 += 1;
    let index = entry.1;
    let decode_error = |message: String| BagError::Message {
        path: path.to_path_buf(),
        topic: m.topic.to_string(),
        type_name: m.type_name.to_string(),
        index,
        message,
    };
    let expect = |expected: &str| {
        if m.type_name == expected || expected.split(", ").any(|e| e == m.type_name) {
            Ok(())
        } else {
            Err(BagError::UnsupportedType {
                path: path.to_path_buf(),
                topic: m.topic.to_string(),
                type_name: m.type_name.to_string(),
                expected: expected.to_string(),
            })
        }
    };
    let is_truth = matches!(&options.truth, Truth::Topic(t) if t == m.topic);
    if m.topic == options.scan_topic {
        expect(LaserScan::TYPE)?;
        let message = LaserScan::from_cdr(m.data).map_err(|e| decode_error(e.0))?;
        c.scans.push(PendingScan {
            index,
            stamp: message.header.stamp.nanoseconds(),
            message,
        });
    } else if m.topic == "/tf_static" || m.topic == "/tf" {
        expect(TfMessage::TYPE)?;
        let tf = TfMessage::from_cdr(m.data).map_err(|e| decode_error(e.0))?;
        for t in tf.transforms {
            let transform = t
                .transform
                .normalized()
                .ok_or_else(|| decode_error("a transform's rotation is not a quaternion".into()))?;
            let parent = t.header.frame_id.trim_start_matches('/');
            let child = t.child_frame_id.trim_start_matches('/');
            if m.topic == "/tf_static" {
                c.statics.insert(parent, child, transform);
            } else {
                *c.dynamic_edges
                    .entry(format!("{parent} -> {child}"))
                    .or_default() += 1;
                if options.odom_topic.is_none()
                    && parent == options.odom_frame
                    && child == options.base_frame
                {
                    c.odometry.push(t.header.stamp.nanoseconds(), transform);
                }
            }
        }
    } else if options.odom_topic.as_deref() == Some(m.topic) || is_truth {
        expect(&POSE_TYPES.join(", "))?;
        let p = StampedPose::from_cdr(m.type_name, m.data).map_err(|e| decode_error(e.0))?;
        let pose = p
            .pose
            .normalized()
            .ok_or_else(|| decode_error("the orientation is not a quaternion".into()))?;
        let stamp = p.header.stamp.nanoseconds();
        if is_truth {
            c.truth.push(stamp, pose);
        }
        if options.odom_topic.as_deref() == Some(m.topic) {
            c.odometry.push(stamp, pose);
        }
    }
    Ok(())
}

/// The laser's mount for a scan frame, cached per frame.
fn mount_of(
    path: &Path,
    options: &BagOptions,
    statics: &StaticTree,
    frame: &str,
) -> Result<Transform3, BagError> {
    let frame = frame.trim_start_matches('/');
    if frame == options.base_frame {
        return Ok(Transform3::IDENTITY);
    }
    statics.lookup(&options.base_frame, frame).ok_or_else(|| BagError::Frames {
        path: path.to_path_buf(),
        message: if statics.is_empty() {
            format!(
                "no /tf_static in the bag: the laser's mount ({} -> {frame}) is unknown (record /tf_static too)",
                options.base_frame
            )
        } else {
            format!(
                "no static transform from {} to the scans' frame {frame} (/tf_static has {})",
                options.base_frame,
                statics.edges().join(", ")
            )
        },
    })
}

fn resolve(
    path: &Path,
    options: &BagOptions,
    scans: Vec<PendingScan>,
    statics: &StaticTree,
    odometry: &TransformSeries,
    truth: Option<(TransformSeries, PathBuf)>,
) -> Result<BagLog, BagError> {
    let mut notes = Vec::new();
    let mut mounts: BTreeMap<String, Transform3> = BTreeMap::new();
    let mut out = Vec::with_capacity(scans.len());
    let (mut no_odometry, mut no_truth) = (0usize, 0usize);
    let mut upside_down = false;
    let scan_span = format!(
        "{:.3} to {:.3} s",
        scans.first().map_or(0.0, |s| s.stamp as f64 * 1e-9),
        scans.last().map_or(0.0, |s| s.stamp as f64 * 1e-9)
    );
    // By value: each scan's readings move into its record rather than being copied.
    for s in scans {
        let frame = &s.message.header.frame_id;
        let mount = match mounts.get(frame) {
            Some(m) => *m,
            None => {
                let m = mount_of(path, options, statics, frame)?;
                mounts.insert(frame.clone(), m);
                m
            }
        };
        let Some(odom) = odometry.at(s.stamp) else {
            no_odometry += 1;
            continue;
        };
        let odom = odom.to_pose2();
        let pose = match &truth {
            Some((series, _)) => match series.at(s.stamp) {
                Some(t) => t.to_pose2(),
                None => {
                    no_truth += 1;
                    continue;
                }
            },
            None => odom,
        };
        upside_down |= mount.is_upside_down();
        let timestamp = s.message.header.stamp.seconds();
        let scan = scan_of(s.message, &mount).map_err(|source| BagError::Invalid {
            path: path.to_path_buf(),
            source,
        })?;
        out.push(LoggedScan {
            line: s.index,
            pose,
            scan,
            timestamp,
            odometry: Some(odom),
        });
    }
    let span = |series: &TransformSeries| {
        series.span().map_or(String::new(), |(a, b)| {
            format!(" (from {:.3} to {:.3} s)", a as f64 * 1e-9, b as f64 * 1e-9)
        })
    };
    let odom_name = match &options.odom_topic {
        Some(t) => t.clone(),
        None => format!("/tf's {} -> {}", options.odom_frame, options.base_frame),
    };
    if no_odometry > 0 {
        if out.is_empty() && no_truth == 0 {
            return Err(BagError::Frames {
                path: path.to_path_buf(),
                message: format!(
                    "no scan's stamp is covered by {odom_name}{}: the scans run {scan_span}",
                    span(odometry)
                ),
            });
        }
        notes.push(format!(
            "{}: {no_odometry} scans outside {odom_name}{} were left out",
            path.display(),
            span(odometry)
        ));
    }
    if let Some((series, source)) = &truth {
        if out.is_empty() {
            return Err(BagError::Truth {
                path: source.clone(),
                message: format!("the ground truth{} covers no scan", span(series)),
            });
        }
        if no_truth > 0 {
            notes.push(format!(
                "{}: {no_truth} scans outside the ground truth{} were left out",
                source.display(),
                span(series)
            ));
        }
    }
    if upside_down {
        notes.push(format!(
            "{}: the laser is mounted upside down (its z axis points down): its beams are read in the other direction",
            path.display()
        ));
    }
    Ok(BagLog {
        scans: out,
        has_truth: truth.is_some(),
        mount: mounts.into_values().next().unwrap_or(Transform3::IDENTITY),
        notes,
    })
}

/// A LaserScan as a [`RangeScan`] on a robot whose laser sits at `mount`: the angles as the
/// message stores them (`f32`, widened exactly), the range limits as their decimals, and an
/// upside-down laser's angles negated (its beams sweep the other way in the base frame).
///
/// # Errors
/// The geometry out of range (no beams, a non-finite angle).
pub fn range_scan(
    message: &LaserScan,
    mount: &Transform3,
) -> Result<RangeScan, sensor_models_core::InvalidValue> {
    scan_of(message.clone(), mount)
}

/// [`range_scan`], the message's readings moved into the scan.
fn scan_of(
    message: LaserScan,
    mount: &Transform3,
) -> Result<RangeScan, sensor_models_core::InvalidValue> {
    let sign = if mount.is_upside_down() { -1.0 } else { 1.0 };
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: sign * f64::from(message.angle_min),
        angle_increment: sign * f64::from(message.angle_increment),
        beam_count: message.ranges.len(),
        range_min: f32_as_f64(message.range_min),
        range_max: f32_as_f64(message.range_max),
        sensor_pose: mount.to_pose2(),
    })?;
    RangeScan::new(geometry, message.ranges)
}

sensor_models_core::option_setters!(BagOptions {
    with_scan_topic => scan_topic: String,
    with_odom_frame => odom_frame: String,
    with_base_frame => base_frame: String,
    with_odom_topic => odom_topic: Option<String>,
    with_truth => truth: Truth,
    with_max_bytes => max_bytes: u64,
});
