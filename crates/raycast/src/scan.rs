//! Laser scans as sensor_msgs/LaserScan and REP 117 describe them: [`ScanGeometry`],
//! [`RangeScan`], [`Reading`].

use std::path::Path;

use sensor_models_maps::Pose2;
use serde::{Deserialize, Serialize};

use crate::error::{RaycastError, invalid, memory_path};

/// Scans with more beams than this are refused before allocating.
pub const MAX_BEAMS: usize = 1 << 20;

/// The geometry of a planar laser: which way each beam points and what ranges it can report.
///
/// Beam `k` has angle `angle_min + k * angle_increment` in the sensor frame; the sensor sits at
/// `sensor_pose` in the robot frame. The cosine and sine of every beam's angle in the robot
/// frame are computed once here, so that a caster rotates them by the robot's heading with two
/// multiplications instead of calling `sin_cos` per beam.
///
/// ```
/// use sensor_models_maps::Pose2;
/// use sensor_models_raycast::ScanGeometry;
/// use std::f64::consts::FRAC_PI_2;
/// let g = ScanGeometry::new(-FRAC_PI_2, FRAC_PI_2, 3, 0.1, 30.0, Pose2::new(0.2, 0.0, 0.0)).unwrap();
/// let robot = Pose2::new(1.0, 1.0, 0.0);
/// let end = g.endpoint(&robot, 1, 2.0); // the middle beam points straight ahead
/// assert!((end[0] - 3.2).abs() < 1e-12 && (end[1] - 1.0).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ScanGeometry {
    angle_min: f64,
    angle_increment: f64,
    beam_count: usize,
    range_min: f32,
    range_max: f32,
    sensor_pose: Pose2,
    /// (cos, sin) of each beam's heading in the robot frame (sensor yaw included).
    directions: Vec<[f64; 2]>,
}

impl ScanGeometry {
    /// A scan geometry; angles in radians, ranges in metres.
    pub fn new(
        angle_min: f64,
        angle_increment: f64,
        beam_count: usize,
        range_min: f32,
        range_max: f32,
        sensor_pose: Pose2,
    ) -> Result<Self, RaycastError> {
        if !angle_min.is_finite() {
            return Err(invalid("angle_min", angle_min, "must be finite"));
        }
        if !angle_increment.is_finite() {
            return Err(invalid(
                "angle_increment",
                angle_increment,
                "must be finite",
            ));
        }
        if beam_count == 0 || beam_count > MAX_BEAMS {
            return Err(invalid(
                "ranges",
                format!("{beam_count} beams"),
                &format!("a scan has 1 to {MAX_BEAMS} beams"),
            ));
        }
        if !(range_min.is_finite() && range_min >= 0.0) {
            return Err(invalid("range_min", range_min, "must be finite and >= 0"));
        }
        if !(range_max.is_finite() && range_max > range_min) {
            return Err(invalid(
                "range_max",
                range_max,
                "must be finite and greater than range_min",
            ));
        }
        if !sensor_pose.is_finite() {
            return Err(invalid(
                "sensor_pose",
                format!(
                    "[{}, {}, {}]",
                    sensor_pose.x, sensor_pose.y, sensor_pose.theta
                ),
                "must be finite",
            ));
        }
        let directions = (0..beam_count)
            .map(|k| {
                let (s, c) = (sensor_pose.theta + angle_min + k as f64 * angle_increment).sin_cos();
                [c, s]
            })
            .collect();
        Ok(Self {
            angle_min,
            angle_increment,
            beam_count,
            range_min,
            range_max,
            sensor_pose,
            directions,
        })
    }

    /// Angle of the first beam in the sensor frame.
    #[inline]
    pub fn angle_min(&self) -> f64 {
        self.angle_min
    }

    /// Angle between consecutive beams.
    #[inline]
    pub fn angle_increment(&self) -> f64 {
        self.angle_increment
    }

    /// Number of beams.
    #[inline]
    pub fn beam_count(&self) -> usize {
        self.beam_count
    }

    /// Shortest valid range in metres.
    #[inline]
    pub fn range_min(&self) -> f32 {
        self.range_min
    }

    /// The sensor's maximum range in metres: readings at or beyond it are "no return".
    #[inline]
    pub fn range_max(&self) -> f32 {
        self.range_max
    }

    /// Where the sensor sits in the robot frame.
    #[inline]
    pub fn sensor_pose(&self) -> Pose2 {
        self.sensor_pose
    }

    /// Beam `k`'s angle in the sensor frame.
    #[inline]
    pub fn beam_angle(&self, k: usize) -> f64 {
        self.angle_min + k as f64 * self.angle_increment
    }

    /// (cos, sin) of each beam's heading in the robot frame.
    #[inline]
    pub fn directions(&self) -> &[[f64; 2]] {
        &self.directions
    }

    /// The sensor's pose in the world for a robot pose.
    #[inline]
    pub fn sensor_in_world(&self, robot: &Pose2) -> Pose2 {
        robot.compose(&self.sensor_pose)
    }

    /// Beam `k` as a world ray for a robot pose: origin (the sensor) and heading.
    #[inline]
    pub fn beam_ray(&self, robot: &Pose2, k: usize) -> Pose2 {
        let sensor = self.sensor_in_world(robot);
        Pose2::new(sensor.x, sensor.y, sensor.theta + self.beam_angle(k))
    }

    /// The world point that beam `k` reports at `range` metres, for a robot pose.
    #[inline]
    pub fn endpoint(&self, robot: &Pose2, k: usize, range: f64) -> [f64; 2] {
        let sensor = self.sensor_in_world(robot);
        let [c, s] = self.directions[k];
        // Rotate the robot-frame direction by the robot's heading.
        let (sr, cr) = robot.theta.sin_cos();
        [
            sensor.x + range * (cr * c - sr * s),
            sensor.y + range * (sr * c + cr * s),
        ]
    }

    /// The class of a reading under REP 117 (see [`Reading`]).
    #[inline]
    pub fn classify(&self, range: f32) -> Reading {
        Reading::classify(range, self.range_min, self.range_max)
    }
}

/// What a reading means, per REP 117 and DESIGN.md.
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
/// Read from and written to DESIGN.md's scan JSON: `{"angle_min", "angle_increment",
/// "range_min", "range_max", "ranges": [...], "sensor_pose": [x, y, theta]}`; `sensor_pose` is
/// optional (default at the robot's origin) and `null` in `ranges` is NaN (invalid).
#[derive(Clone, Debug, PartialEq)]
pub struct RangeScan {
    geometry: ScanGeometry,
    ranges: Vec<f32>,
}

#[derive(Serialize, Deserialize)]
struct ScanJson {
    angle_min: f64,
    angle_increment: f64,
    range_min: f32,
    range_max: f32,
    ranges: Vec<Option<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    sensor_pose: Option<[f64; 3]>,
}

impl RangeScan {
    /// A scan from a geometry and its readings; there must be one reading per beam.
    pub fn new(geometry: ScanGeometry, ranges: Vec<f32>) -> Result<Self, RaycastError> {
        if ranges.len() != geometry.beam_count() {
            return Err(invalid(
                "ranges",
                format!("{} readings", ranges.len()),
                &format!("the geometry has {} beams", geometry.beam_count()),
            ));
        }
        Ok(Self { geometry, ranges })
    }

    /// The geometry.
    #[inline]
    pub fn geometry(&self) -> &ScanGeometry {
        &self.geometry
    }

    /// The readings in metres.
    #[inline]
    pub fn ranges(&self) -> &[f32] {
        &self.ranges
    }

    /// The class of beam `k`'s reading.
    #[inline]
    pub fn reading(&self, k: usize) -> Reading {
        self.geometry.classify(self.ranges[k])
    }

    /// Parses a scan JSON; `path` names the source in errors.
    pub fn from_json_str(text: &str, path: &Path) -> Result<Self, RaycastError> {
        let json: ScanJson = serde_json::from_str(text).map_err(|e| RaycastError::Json {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let with_path = |e: RaycastError| match e {
            RaycastError::InvalidField {
                field,
                value,
                reason,
                ..
            } => RaycastError::InvalidField {
                path: path.to_path_buf(),
                field,
                value,
                reason,
            },
            other => other,
        };
        let sensor_pose = json.sensor_pose.map_or(Pose2::IDENTITY, Pose2::from);
        let geometry = ScanGeometry::new(
            json.angle_min,
            json.angle_increment,
            json.ranges.len(),
            json.range_min,
            json.range_max,
            sensor_pose,
        )
        .map_err(with_path)?;
        let ranges = json
            .ranges
            .iter()
            .map(|r| r.map_or(f32::NAN, |r| r as f32))
            .collect();
        Self::new(geometry, ranges).map_err(with_path)
    }

    /// Reads a scan JSON file.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, RaycastError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| RaycastError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_json_str(&text, path)
    }

    /// The scan JSON. NaN and `-inf` readings are written as `null` (invalid), `+inf` as
    /// `range_max` (a max-range reading), so that the file stays valid JSON.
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
                        Some(f64::from(g.range_max()))
                    } else {
                        Some(f64::from(r))
                    }
                })
                .collect(),
            sensor_pose: (sp != Pose2::IDENTITY).then_some([sp.x, sp.y, sp.theta]),
        };
        serde_json::to_string(&json).unwrap_or_default()
    }

    /// Parses a scan JSON given in memory.
    pub fn parse(text: &str) -> Result<Self, RaycastError> {
        Self::from_json_str(text, &memory_path())
    }
}
