//! Laser scans as sensor_msgs/LaserScan and REP 117 describe them: [`ScanGeometry`],
//! [`ScanLayout`], [`RangeScan`], [`Reading`].

use std::path::Path;

use serde::de::IgnoredAny;
use serde::{Deserialize, Serialize};

use crate::error::{FileError, InvalidValue, JsonError};
use crate::pose::Pose2;

/// Scans with more beams than this are refused before allocating.
pub const MAX_BEAMS: usize = 1 << 20;

/// The six numbers of a sensor_msgs/LaserScan header that fix a scan's geometry, by name.
///
/// ```
/// use sensor_models_core::{Pose2, ScanGeometry, ScanLayout};
/// // A 270-degree scanner with 1081 beams, mounted 0.2 m ahead of the robot's centre.
/// let geometry = ScanGeometry::new(ScanLayout {
///     angle_min: -2.356,
///     angle_increment: 4.712 / 1080.0,
///     beam_count: 1081,
///     range_min: 0.05,
///     range_max: 30.0,
///     sensor_pose: Pose2::new(0.2, 0.0, 0.0),
/// })
/// .unwrap();
/// assert_eq!(geometry.beam_count(), 1081);
/// // The common full circle, then one field changed.
/// let lidar = ScanLayout { range_min: 0.1, ..ScanLayout::full_circle(360, 12.0) };
/// assert_eq!(ScanGeometry::new(lidar).unwrap().beam_angle(0), -std::f64::consts::PI);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanLayout {
    /// Angle of beam 0 in the sensor frame, radians.
    pub angle_min: f64,
    /// Angle from one beam to the next, radians (negative for a clockwise scanner).
    pub angle_increment: f64,
    /// Number of beams, 1 to [`MAX_BEAMS`].
    pub beam_count: usize,
    /// Shortest valid range, metres (readings below it are invalid).
    pub range_min: f64,
    /// The sensor's maximum range, metres (readings at or beyond it are "no return").
    pub range_max: f64,
    /// Where the sensor sits in the robot frame.
    pub sensor_pose: Pose2,
}

impl ScanLayout {
    /// `beam_count` beams evenly over the full circle, the first at `-pi` (the last one
    /// increment short of `+pi`), `range_min` 0, the sensor at the robot's origin.
    pub fn full_circle(beam_count: usize, range_max: f64) -> Self {
        Self {
            angle_min: -std::f64::consts::PI,
            angle_increment: std::f64::consts::TAU / beam_count.max(1) as f64,
            beam_count,
            range_min: 0.0,
            range_max,
            sensor_pose: Pose2::IDENTITY,
        }
    }
}

/// The geometry of a planar laser: which way each beam points and what ranges it can report.
///
/// Beam `k` has angle `angle_min + k * angle_increment` in the sensor frame; the sensor sits at
/// `sensor_pose` in the robot frame. The cosine and sine of every beam's angle in the robot
/// frame are computed once here, so that a caster rotates them by the robot's heading with two
/// multiplications instead of calling `sin_cos` per beam.
///
/// ```
/// use sensor_models_core::{Pose2, ScanGeometry, ScanLayout};
/// use std::f64::consts::FRAC_PI_2;
/// let g = ScanGeometry::new(ScanLayout {
///     angle_min: -FRAC_PI_2,
///     angle_increment: FRAC_PI_2,
///     beam_count: 3,
///     range_min: 0.1,
///     range_max: 30.0,
///     sensor_pose: Pose2::new(0.2, 0.0, 0.0),
/// })
/// .unwrap();
/// let robot = Pose2::new(1.0, 1.0, 0.0);
/// let end = g.endpoint(&robot, 1, 2.0); // the middle beam points straight ahead
/// assert!((end[0] - 3.2).abs() < 1e-12 && (end[1] - 1.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ScanGeometry {
    layout: ScanLayout,
    /// The range limits as readings are stored (f32), for classification.
    range_min_f32: f32,
    range_max_f32: f32,
    /// (cos, sin) of each beam's heading in the robot frame (sensor yaw included).
    directions: Vec<[f64; 2]>,
}

/// Angles beyond this magnitude are refused: a beam angle must be representable to well below
/// a microradian.
pub const MAX_ANGLE: f64 = 1e6;

/// Ranges and sensor offsets beyond this many metres are refused (a planet's circumference).
pub const MAX_DISTANCE: f64 = 1e7;

impl ScanGeometry {
    /// A scan geometry from its layout.
    ///
    /// # Errors
    /// A field out of range: angles non-finite or beyond [`MAX_ANGLE`], an `angle_increment`
    /// of 0 with more than one beam or of more than a full turn, 0 or more than
    /// [`MAX_BEAMS`] beams, `range_min` negative, `range_max` not above `range_min` or beyond
    /// [`MAX_DISTANCE`], a non-finite sensor pose.
    pub fn new(layout: ScanLayout) -> Result<Self, InvalidValue> {
        let ScanLayout {
            angle_min,
            angle_increment,
            beam_count,
            range_min,
            range_max,
            sensor_pose,
        } = layout;
        if !(angle_min.is_finite() && angle_min.abs() <= MAX_ANGLE) {
            return Err(InvalidValue::new(
                "angle_min",
                angle_min,
                format!("must be finite, at most {MAX_ANGLE} in magnitude"),
            ));
        }
        if !(angle_increment.is_finite() && angle_increment.abs() <= std::f64::consts::TAU) {
            return Err(InvalidValue::new(
                "angle_increment",
                angle_increment,
                "must be finite and at most a full turn (2 pi) in magnitude",
            ));
        }
        if angle_increment == 0.0 && beam_count > 1 {
            return Err(InvalidValue::new(
                "angle_increment",
                angle_increment,
                "must be non-zero when the scan has more than one beam",
            ));
        }
        if beam_count == 0 || beam_count > MAX_BEAMS {
            return Err(InvalidValue::new(
                "ranges",
                format!("{beam_count} beams"),
                format!("a scan has 1 to {MAX_BEAMS} beams"),
            ));
        }
        if !(range_min.is_finite() && range_min >= 0.0) {
            return Err(InvalidValue::new(
                "range_min",
                range_min,
                "must be finite and >= 0",
            ));
        }
        if !(range_max.is_finite() && range_max > range_min && range_max <= MAX_DISTANCE) {
            return Err(InvalidValue::new(
                "range_max",
                range_max,
                format!("must be finite, greater than range_min and at most {MAX_DISTANCE}"),
            ));
        }
        let pose_ok = sensor_pose.x.abs() <= MAX_DISTANCE
            && sensor_pose.y.abs() <= MAX_DISTANCE
            && sensor_pose.theta.abs() <= MAX_ANGLE;
        if !pose_ok {
            return Err(InvalidValue::new(
                "sensor_pose",
                format!(
                    "[{}, {}, {}]",
                    sensor_pose.x, sensor_pose.y, sensor_pose.theta
                ),
                format!(
                    "must be finite, within {MAX_DISTANCE} m and {MAX_ANGLE} rad of the robot's origin"
                ),
            ));
        }
        let directions = (0..beam_count)
            .map(|k| {
                let (s, c) = (sensor_pose.theta + angle_min + k as f64 * angle_increment).sin_cos();
                [c, s]
            })
            .collect();
        Ok(Self {
            layout,
            range_min_f32: range_min as f32,
            range_max_f32: range_max as f32,
            directions,
        })
    }

    /// `beam_count` beams over the full circle ([`ScanLayout::full_circle`]).
    ///
    /// # Errors
    /// As [`ScanGeometry::new`].
    pub fn full_circle(beam_count: usize, range_max: f64) -> Result<Self, InvalidValue> {
        Self::new(ScanLayout::full_circle(beam_count, range_max))
    }

    /// The layout this geometry was built from.
    #[inline]
    pub fn layout(&self) -> &ScanLayout {
        &self.layout
    }

    /// Angle of the first beam in the sensor frame.
    #[inline]
    pub fn angle_min(&self) -> f64 {
        self.layout.angle_min
    }

    /// Angle between consecutive beams.
    #[inline]
    pub fn angle_increment(&self) -> f64 {
        self.layout.angle_increment
    }

    /// Number of beams.
    #[inline]
    pub fn beam_count(&self) -> usize {
        self.layout.beam_count
    }

    /// Shortest valid range in metres.
    #[inline]
    pub fn range_min(&self) -> f64 {
        self.layout.range_min
    }

    /// The sensor's maximum range in metres: readings at or beyond it are "no return".
    #[inline]
    pub fn range_max(&self) -> f64 {
        self.layout.range_max
    }

    /// Where the sensor sits in the robot frame.
    #[inline]
    pub fn sensor_pose(&self) -> Pose2 {
        self.layout.sensor_pose
    }

    /// Beam `k`'s angle in the sensor frame.
    #[inline]
    pub fn beam_angle(&self, k: usize) -> f64 {
        self.layout.angle_min + k as f64 * self.layout.angle_increment
    }

    /// (cos, sin) of each beam's heading in the robot frame.
    #[inline]
    pub fn directions(&self) -> &[[f64; 2]] {
        &self.directions
    }

    /// The sensor's pose in the world for a robot pose.
    #[inline]
    pub fn sensor_in_world(&self, robot: &Pose2) -> Pose2 {
        robot.compose(&self.layout.sensor_pose)
    }

    /// Beam `k` as a world ray for a robot pose: origin (the sensor) and heading.
    #[inline]
    pub fn beam_ray(&self, robot: &Pose2, k: usize) -> Pose2 {
        let sensor = self.sensor_in_world(robot);
        Pose2::new(sensor.x, sensor.y, sensor.theta + self.beam_angle(k))
    }

    /// The point that beam `k` reports at `range` metres, in the robot frame.
    #[inline]
    pub fn endpoint_in_robot(&self, k: usize, range: f64) -> [f64; 2] {
        let sp = self.layout.sensor_pose;
        let [c, s] = self.directions[k];
        [sp.x + range * c, sp.y + range * s]
    }

    /// The world point that beam `k` reports at `range` metres, for a robot pose.
    #[inline]
    pub fn endpoint(&self, robot: &Pose2, k: usize, range: f64) -> [f64; 2] {
        robot.transform_point(self.endpoint_in_robot(k, range))
    }

    /// The class of a reading under REP 117 (see [`Reading`]).
    #[inline]
    pub fn classify(&self, range: f32) -> Reading {
        Reading::classify(range, self.range_min_f32, self.range_max_f32)
    }
}

/// What a reading means, per REP 117 (docs/architecture.md).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Reading {
    /// A return at this range (in `[range_min, range_max)`).
    Valid(f32),
    /// No return: the reading is at or beyond `range_max`, or `+inf`.
    MaxRange,
    /// Not a measurement: NaN, or below `range_min` (including `-inf`). Skipped by the models.
    Invalid,
}

impl Reading {
    /// Whether reading `z` (metres, f32 as stored) is at or beyond the limit `limit` (f64, as
    /// configured), compared at the readings' precision: a reading equal to max range however
    /// it was given (10.708043 in a scan, 10.708043330233867 in a params file) is the max-range
    /// event, not a reading just below it.
    ///
    /// ```
    /// use sensor_models_core::Reading;
    /// let max = 10.708043330233867_f64;
    /// assert!(Reading::reaches(max as f32, max));
    /// assert!(!Reading::reaches(10.7, max));
    /// ```
    #[inline]
    pub fn reaches(z: f32, limit: f64) -> bool {
        z >= limit as f32
    }

    /// Classifies a reading against the sensor's range limits.
    #[inline]
    pub fn classify(range: f32, range_min: f32, range_max: f32) -> Reading {
        if range.is_nan() || range < range_min {
            Reading::Invalid
        } else if range >= range_max {
            Reading::MaxRange
        } else {
            Reading::Valid(range)
        }
    }
}

/// A scan: its geometry and one reading (f32 metres) per beam.
///
/// Read from and written to the scan JSON: `{"angle_min", "angle_increment",
/// "range_min", "range_max", "ranges": [...], "sensor_pose": [x, y, theta]}`; `sensor_pose` is
/// optional (default at the robot's origin) and `null` in `ranges` is NaN (invalid).
#[derive(Clone, Debug, PartialEq)]
pub struct RangeScan {
    geometry: ScanGeometry,
    ranges: Vec<f32>,
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanJson {
    angle_min: f64,
    angle_increment: f64,
    range_min: f64,
    range_max: f64,
    ranges: Vec<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sensor_pose: Option<[f64; 3]>,
    /// sensor_msgs/LaserScan's redundant last angle: checked when given.
    #[serde(default, skip_serializing)]
    angle_max: Option<f64>,
    /// The rest of a LaserScan message, accepted and not used (read only by serde).
    #[allow(dead_code)]
    #[serde(default, skip_serializing)]
    header: Option<IgnoredAny>,
    #[allow(dead_code)]
    #[serde(default, skip_serializing)]
    time_increment: Option<IgnoredAny>,
    #[allow(dead_code)]
    #[serde(default, skip_serializing)]
    scan_time: Option<IgnoredAny>,
    #[allow(dead_code)]
    #[serde(default, skip_serializing)]
    intensities: Option<IgnoredAny>,
}

impl RangeScan {
    /// A scan from a geometry and its readings; there must be one reading per beam.
    ///
    /// # Errors
    /// When the number of readings is not the geometry's beam count.
    pub fn new(geometry: ScanGeometry, ranges: Vec<f32>) -> Result<Self, InvalidValue> {
        if ranges.len() != geometry.beam_count() {
            return Err(InvalidValue::new(
                "ranges",
                format!("{} readings", ranges.len()),
                format!("the geometry has {} beams", geometry.beam_count()),
            ));
        }
        Ok(Self { geometry, ranges })
    }

    /// The geometry.
    #[inline]
    pub fn geometry(&self) -> &ScanGeometry {
        &self.geometry
    }

    /// The same readings from a sensor mounted at `mount` on the robot (the scan's own mount
    /// replaced).
    ///
    /// # Errors
    /// A mount that is not finite.
    pub fn remounted(&self, mount: Pose2) -> Result<Self, InvalidValue> {
        if mount == self.geometry.sensor_pose() {
            return Ok(self.clone());
        }
        let layout = ScanLayout {
            sensor_pose: mount,
            ..*self.geometry.layout()
        };
        Ok(Self {
            geometry: ScanGeometry::new(layout)?,
            ranges: self.ranges.clone(),
        })
    }

    /// The readings in metres.
    #[inline]
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }

    /// The class of beam `k`'s reading.
    ///
    /// # Panics
    /// If `k` is not a beam of the scan.
    #[inline]
    pub fn reading(&self, k: usize) -> Reading {
        self.geometry.classify(self.ranges[k])
    }

    /// Parses a scan JSON (sensor_msgs/LaserScan's fields; `null` readings are NaN).
    ///
    /// A whole LaserScan message as rosbridge or `rostopic echo --json` writes it is accepted:
    /// `angle_max` is checked against `angle_min + (n - 1) angle_increment` (within one
    /// increment, as drivers round it), and `header`, `time_increment`, `scan_time` and
    /// `intensities` are read and ignored. Any other key is an error.
    ///
    /// ```
    /// use sensor_models_core::{RangeScan, Reading};
    /// let scan = RangeScan::from_json_str(
    ///     r#"{"angle_min": -1.57, "angle_increment": 1.57, "range_min": 0.1,
    ///         "range_max": 30.0, "ranges": [2.5, null, 30.0]}"#,
    /// )
    /// .unwrap();
    /// assert_eq!(scan.reading(0), Reading::Valid(2.5));
    /// assert_eq!(scan.reading(1), Reading::Invalid);
    /// assert_eq!(scan.reading(2), Reading::MaxRange);
    /// ```
    ///
    /// # Errors
    /// Text that is not a scan JSON (unknown keys included), or a field out of range (see
    /// [`ScanGeometry::new`]); readings past f32's range are refused.
    pub fn from_json_str(text: &str) -> Result<Self, JsonError> {
        let json: ScanJson = serde_json::from_str(text)?;
        let sensor_pose = json.sensor_pose.map_or(Pose2::IDENTITY, Pose2::from);
        let geometry = ScanGeometry::new(ScanLayout {
            angle_min: json.angle_min,
            angle_increment: json.angle_increment,
            beam_count: json.ranges.len(),
            range_min: json.range_min,
            range_max: json.range_max,
            sensor_pose,
        })?;
        if let Some(angle_max) = json.angle_max {
            let last = geometry.beam_angle(geometry.beam_count() - 1);
            let close =
                (angle_max - last).abs() <= json.angle_increment.abs() * (1.0 + 1e-9) + 1e-9;
            if !close {
                return Err(InvalidValue::new(
                    "angle_max",
                    angle_max,
                    format!(
                        "the last of {} beams is at {last} (angle_min + (n - 1) angle_increment)",
                        geometry.beam_count()
                    ),
                )
                .into());
            }
        }
        let mut ranges = Vec::with_capacity(json.ranges.len());
        for (k, r) in json.ranges.iter().enumerate() {
            let r = match *r {
                None => f32::NAN,
                Some(r) if r.abs() > f64::from(f32::MAX) => {
                    return Err(InvalidValue::new(
                        format!("ranges[{k}]"),
                        r,
                        "beyond f32's range (write null for an invalid reading)",
                    )
                    .into());
                }
                Some(r) => r as f32,
            };
            ranges.push(r);
        }
        Ok(Self::new(geometry, ranges)?)
    }

    /// Reads a scan JSON file.
    ///
    /// # Errors
    /// The file's path with the operating system's error or the [`RangeScan::from_json_str`]
    /// error.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, FileError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| FileError::new(path, e))?;
        Self::from_json_str(&text).map_err(|e| FileError::new(path, e))
    }

    /// The scan JSON. NaN and `-inf` readings are written as `null` (invalid), `+inf` as
    /// `range_max` (a max-range reading), so that the file stays valid JSON. Readings are
    /// written as the shortest decimal that reads back to the same f32 (0.1, not
    /// 0.10000000149011612).
    pub fn to_json_string(&self) -> String {
        let g = &self.geometry;
        let sp = g.sensor_pose();
        let json = ScanJson {
            angle_min: g.angle_min(),
            angle_increment: g.angle_increment(),
            range_min: g.range_min(),
            range_max: g.range_max(),
            ranges: self
                .ranges
                .iter()
                .map(|&r| {
                    if r.is_nan() || r == f32::NEG_INFINITY {
                        None
                    } else if r == f32::INFINITY {
                        Some(g.range_max())
                    } else {
                        Some(f32_as_f64(r))
                    }
                })
                .collect(),
            sensor_pose: (sp != Pose2::IDENTITY).then_some([sp.x, sp.y, sp.theta]),
            angle_max: None,
            header: None,
            time_increment: None,
            scan_time: None,
            intensities: None,
        };
        crate::json::to_json_string(&json, false)
    }
}

/// The f64 whose shortest decimal is the f32's shortest decimal: 0.1f32 becomes 0.1, not
/// 0.10000000149011612, so that JSON output shows the number that was stored.
pub fn f32_as_f64(value: f32) -> f64 {
    if !value.is_finite() {
        return f64::from(value);
    }
    // Rust's Display of f32 is the shortest text that reads back to the same f32.
    value.to_string().parse().unwrap_or(f64::from(value))
}
