//! The ROS 2 messages a localization log needs, decoded from and encoded to CDR: a scan
//! ([`LaserScan`]), transforms ([`TfMessage`]), and poses ([`PoseStamped`],
//! `PoseWithCovarianceStamped` and `Odometry` read as a [`StampedPose`]).
//!
//! ```
//! use sensor_models_rosbag::messages::{Header, LaserScan, Time};
//! let scan = LaserScan {
//!     header: Header { stamp: Time { sec: 12, nanosec: 500_000_000 }, frame_id: "laser".into() },
//!     angle_min: -1.5,
//!     angle_max: 1.5,
//!     angle_increment: 0.5,
//!     time_increment: 0.0,
//!     scan_time: 0.1,
//!     range_min: 0.1,
//!     range_max: 30.0,
//!     ranges: vec![1.0, 2.0, f32::INFINITY, 3.0, 4.0, 5.0, 6.0],
//!     intensities: vec![],
//! };
//! let bytes = scan.to_cdr();
//! assert_eq!(LaserScan::from_cdr(&bytes).unwrap(), scan);
//! assert_eq!(scan.header.stamp.seconds(), 12.5);
//! ```

use crate::cdr::{CdrError, CdrReader, CdrWriter};
use crate::frames::Transform3;

/// `builtin_interfaces/msg/Time`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, PartialOrd, Ord)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds past `sec`, below 10^9.
    pub nanosec: u32,
}

impl Time {
    /// Nanoseconds since the epoch.
    pub fn nanoseconds(&self) -> i64 {
        i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
    }

    /// Seconds since the epoch.
    pub fn seconds(&self) -> f64 {
        f64::from(self.sec) + f64::from(self.nanosec) * 1e-9
    }

    /// The time nearest `seconds` (to the nanosecond), or `None` beyond what `Time` holds (the
    /// year 2038) or before the epoch.
    pub fn from_seconds(seconds: f64) -> Option<Self> {
        let ns = (seconds * 1e9).round();
        if !(ns.is_finite() && ns >= 0.0 && ns < i32::MAX as f64 * 1e9) {
            return None;
        }
        let ns = ns as i64;
        Some(Self {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        })
    }

    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        let sec = r.i32()?;
        let nanosec = r.u32()?;
        if nanosec >= 1_000_000_000 {
            return Err(CdrError(format!(
                "a stamp's nanosec {nanosec} is not below 10^9"
            )));
        }
        Ok(Self { sec, nanosec })
    }

    fn write(&self, w: &mut CdrWriter) {
        w.i32(self.sec);
        w.u32(self.nanosec);
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Header {
    /// When the data was taken.
    pub stamp: Time,
    /// The frame the data is in.
    pub frame_id: String,
}

impl Header {
    fn read(r: &mut CdrReader<'_>) -> Result<Self, CdrError> {
        Ok(Self {
            stamp: Time::read(r)?,
            frame_id: r.string()?,
        })
    }

    fn write(&self, w: &mut CdrWriter) {
        self.stamp.write(w);
        w.string(&self.frame_id);
    }
}

/// `sensor_msgs/msg/LaserScan`.
#[derive(Clone, Debug, PartialEq)]
pub struct LaserScan {
    /// The stamp of the first beam and the laser's frame.
    pub header: Header,
    /// Angle of the first beam, radians.
    pub angle_min: f32,
    /// Angle of the last beam, radians.
    pub angle_max: f32,
    /// Angle between beams, radians.
    pub angle_increment: f32,
    /// Time between beams, seconds.
    pub time_increment: f32,
    /// Time between scans, seconds.
    pub scan_time: f32,
    /// Shortest valid range, metres.
    pub range_min: f32,
    /// Longest valid range, metres.
    pub range_max: f32,
    /// The readings, metres (REP 117: NaN invalid, +inf no return, -inf too close).
    pub ranges: Vec<f32>,
    /// The intensities, one per reading or none.
    pub intensities: Vec<f32>,
}

impl LaserScan {
    /// The ROS 2 type name.
    pub const TYPE: &'static str = "sensor_msgs/msg/LaserScan";

    /// Decodes a serialized message.
    ///
    /// # Errors
    /// As [`CdrReader`]: too short, a length past the end, not UTF-8.
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        Ok(Self {
            header: Header::read(&mut r)?,
            angle_min: r.f32()?,
            angle_max: r.f32()?,
            angle_increment: r.f32()?,
            time_increment: r.f32()?,
            scan_time: r.f32()?,
            range_min: r.f32()?,
            range_max: r.f32()?,
            ranges: r.f32_sequence()?,
            intensities: r.f32_sequence()?,
        })
    }

    /// The serialized message.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        for v in [
            self.angle_min,
            self.angle_max,
            self.angle_increment,
            self.time_increment,
            self.scan_time,
            self.range_min,
            self.range_max,
        ] {
            w.f32(v);
        }
        w.f32_sequence(&self.ranges);
        w.f32_sequence(&self.intensities);
        w.finish()
    }
}

fn read_vector(r: &mut CdrReader<'_>) -> Result<[f64; 3], CdrError> {
    Ok([r.f64()?, r.f64()?, r.f64()?])
}

fn read_quaternion(r: &mut CdrReader<'_>) -> Result<[f64; 4], CdrError> {
    Ok([r.f64()?, r.f64()?, r.f64()?, r.f64()?])
}

fn write_transform(w: &mut CdrWriter, t: &Transform3) {
    for v in t.translation.iter().chain(&t.rotation) {
        w.f64(*v);
    }
}

fn read_transform(r: &mut CdrReader<'_>) -> Result<Transform3, CdrError> {
    Ok(Transform3 {
        translation: read_vector(r)?,
        rotation: read_quaternion(r)?,
    })
}

/// `geometry_msgs/msg/TransformStamped`: `child_frame_id`'s pose in `header.frame_id`.
#[derive(Clone, Debug, PartialEq)]
pub struct TransformStamped {
    /// The stamp and the parent frame.
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The child's pose in the parent.
    pub transform: Transform3,
}

/// `tf2_msgs/msg/TFMessage`, the message of `/tf` and `/tf_static`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TfMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

impl TfMessage {
    /// The ROS 2 type name.
    pub const TYPE: &'static str = "tf2_msgs/msg/TFMessage";

    /// Decodes a serialized message.
    ///
    /// # Errors
    /// As [`CdrReader`].
    pub fn from_cdr(bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        // A transform takes at least 4 + 4 + 4 + 4 + 56 bytes.
        let n = r.count(72)?;
        let mut transforms = Vec::with_capacity(n);
        for _ in 0..n {
            transforms.push(TransformStamped {
                header: Header::read(&mut r)?,
                child_frame_id: r.string()?,
                transform: read_transform(&mut r)?,
            });
        }
        Ok(Self { transforms })
    }

    /// The serialized message.
    ///
    /// # Panics
    /// More than `u32::MAX` transforms.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        w.u32(u32::try_from(self.transforms.len()).expect("under 2^32 transforms"));
        for t in &self.transforms {
            t.header.write(&mut w);
            w.string(&t.child_frame_id);
            write_transform(&mut w, &t.transform);
        }
        w.finish()
    }
}

/// A pose with its stamp and frame, as `geometry_msgs/msg/PoseStamped`,
/// `geometry_msgs/msg/PoseWithCovarianceStamped` and `nav_msgs/msg/Odometry` carry one (the
/// covariance and the twist are read past and dropped).
#[derive(Clone, Debug, PartialEq)]
pub struct StampedPose {
    /// The stamp and the frame the pose is in.
    pub header: Header,
    /// Odometry's `child_frame_id` (the frame whose pose it is); empty for the others.
    pub child_frame_id: String,
    /// The pose.
    pub pose: Transform3,
}

/// `geometry_msgs/msg/PoseStamped` (what [`StampedPose::to_cdr`] writes).
pub struct PoseStamped;

impl PoseStamped {
    /// The ROS 2 type name.
    pub const TYPE: &'static str = "geometry_msgs/msg/PoseStamped";
}

/// The pose message types [`StampedPose::from_cdr`] reads.
pub const POSE_TYPES: [&str; 3] = [
    PoseStamped::TYPE,
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "nav_msgs/msg/Odometry",
];

impl StampedPose {
    /// Decodes a message of one of [`POSE_TYPES`], `type_name`.
    ///
    /// # Errors
    /// As [`CdrReader`], or a type that is not one of [`POSE_TYPES`].
    pub fn from_cdr(type_name: &str, bytes: &[u8]) -> Result<Self, CdrError> {
        let mut r = CdrReader::new(bytes)?;
        let header = Header::read(&mut r)?;
        let child_frame_id = match type_name {
            "nav_msgs/msg/Odometry" => r.string()?,
            t if POSE_TYPES.contains(&t) => String::new(),
            t => return Err(CdrError(format!("{t} is not a pose message"))),
        };
        let pose = read_transform(&mut r)?;
        if type_name != PoseStamped::TYPE {
            r.skip_f64s(36)?;
        }
        Ok(Self {
            header,
            child_frame_id,
            pose,
        })
    }

    /// The pose as a serialized `geometry_msgs/msg/PoseStamped`.
    pub fn to_cdr(&self) -> Vec<u8> {
        let mut w = CdrWriter::new();
        self.header.write(&mut w);
        write_transform(&mut w, &self.pose);
        w.finish()
    }
}

const RULE: &str =
    "================================================================================\n";

fn definition(main: &str, dependencies: &[(&str, &str)]) -> String {
    let mut text = main.to_string();
    for (name, body) in dependencies {
        text.push_str(RULE);
        text.push_str("MSG: ");
        text.push_str(name);
        text.push('\n');
        text.push_str(body);
    }
    text
}

const TIME: (&str, &str) = ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n");
const HEADER: (&str, &str) = (
    "std_msgs/Header",
    "builtin_interfaces/Time stamp\nstring frame_id\n",
);
const VECTOR3: (&str, &str) = ("geometry_msgs/Vector3", "float64 x\nfloat64 y\nfloat64 z\n");
const POINT: (&str, &str) = ("geometry_msgs/Point", "float64 x\nfloat64 y\nfloat64 z\n");
const QUATERNION: (&str, &str) = (
    "geometry_msgs/Quaternion",
    "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
);

/// The `ros2msg` schema text rosbag2 stores for a type this crate writes (the definition, then
/// each type it uses after a line of `=`), or `None` for another type.
pub fn schema_text(type_name: &str) -> Option<String> {
    Some(match type_name {
        LaserScan::TYPE => definition(
            "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
             float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
             float32[] ranges\nfloat32[] intensities\n",
            &[HEADER, TIME],
        ),
        TfMessage::TYPE => definition(
            "geometry_msgs/TransformStamped[] transforms\n",
            &[
                (
                    "geometry_msgs/TransformStamped",
                    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
                ),
                HEADER,
                TIME,
                (
                    "geometry_msgs/Transform",
                    "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
                ),
                VECTOR3,
                QUATERNION,
            ],
        ),
        PoseStamped::TYPE => definition(
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
            &[
                HEADER,
                TIME,
                (
                    "geometry_msgs/Pose",
                    "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
                ),
                POINT,
                QUATERNION,
            ],
        ),
        _ => return None,
    })
}
