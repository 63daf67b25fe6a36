//! CARMEN laser logs with corrected poses: `FLASER` and `ROBOTLASER1` lines ([`read_carmen`]).
//!
//! - `FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp`:
//!   a front laser of 180 degrees starting at -pi/2 (beam i at `-pi/2 + i pi / n` for even n,
//!   `-pi/2 + i pi / (n - 1)` for odd n, CARMEN's convention), `x y theta` the (corrected) pose
//!   of the **laser**, which sits `PARAM robot_frontlaser_offset` metres ahead of the robot: the
//!   robot's pose is that offset behind it, and the laser's pose in the world is the line's pose
//!   exactly (docs/models.md gives the evidence).
//! - `ROBOTLASER1 type start_angle fov resolution max_range accuracy remission_mode n r_1 .. r_n
//!   m e_1 .. e_m laser_x laser_y laser_theta robot_x robot_y robot_theta tv rv fwd side turn
//!   ipc_timestamp host logger_timestamp`: geometry from the line itself; the mounting pose is
//!   the laser's pose relative to the robot's.
//!
//! Other lines (ODOM, PARAM, comments) are skipped; a malformed FLASER or ROBOTLASER1 line is an
//! error naming the file and the line number.

use std::io::{BufRead, BufReader, Read};
use std::path::Path;

use sensor_models_maps::Pose2;

use crate::error::RaycastError;
use sensor_models_core::{RangeScan, ScanGeometry, ScanLayout};

/// How to read a CARMEN log.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct CarmenOptions {
    /// Readings at or beyond this are "no return" (FLASER lines; ROBOTLASER1 lines carry their
    /// own `max_range`, and the smaller of the two is used). The SICK's no-return sentinel is
    /// 81.83 m, so the default is 81.6 m.
    pub range_max: f64,
    /// Readings below this are invalid.
    pub range_min: f64,
    /// Logs with more text than this (bytes, after decompression) are refused
    /// ([`DEFAULT_MAX_LOG_BYTES`] by default).
    pub max_bytes: u64,
}

impl CarmenOptions {
    /// Checks the options before any line is read, so that a bad limit is not blamed on a line
    /// of the log.
    ///
    /// # Errors
    /// `range_min` negative or not finite; `range_max` not above it or beyond
    /// [`sensor_models_core::MAX_DISTANCE`].
    pub fn validate(&self) -> Result<(), RaycastError> {
        if !(self.range_min.is_finite() && self.range_min >= 0.0) {
            return Err(crate::error::invalid(
                "range_min",
                self.range_min,
                "must be finite and >= 0",
            ));
        }
        if !(self.range_max > self.range_min && self.range_max <= sensor_models_core::MAX_DISTANCE)
        {
            return Err(crate::error::invalid(
                "max_range",
                self.range_max,
                &format!(
                    "must be greater than range_min and at most {}",
                    sensor_models_core::MAX_DISTANCE
                ),
            ));
        }
        Ok(())
    }
}

impl Default for CarmenOptions {
    fn default() -> Self {
        Self {
            range_max: 81.6,
            range_min: 0.0,
            max_bytes: DEFAULT_MAX_LOG_BYTES,
        }
    }
}

/// One laser scan of a log, with the pose it was taken from.
#[derive(Clone, Debug, PartialEq)]
pub struct LoggedScan {
    /// 1-based line number in the log.
    pub line: usize,
    /// The robot's (corrected) pose.
    pub pose: Pose2,
    /// The scan, its geometry including the laser's mounting pose on the robot.
    pub scan: RangeScan,
    /// The logger's timestamp, seconds.
    pub timestamp: f64,
    /// The robot's raw odometry pose when the line carries one (FLASER's `odom_x odom_y
    /// odom_theta`, the laser's odometry pose taken back by the mounting offset like the
    /// corrected pose); in corrected logs it often equals [`LoggedScan::pose`].
    pub odometry: Option<Pose2>,
}

impl LoggedScan {
    /// The laser's pose in the world: the robot's pose composed with the mounting pose.
    pub fn sensor_pose_in_world(&self) -> Pose2 {
        self.pose * self.scan.geometry().sensor_pose()
    }

    /// The same scan with the laser mounted at `mount` on the robot instead of where the log
    /// put it: the laser's pose in the world is kept (it is what the log measured), and the
    /// robot's pose and odometry move so that `pose * mount` is unchanged. For a log whose
    /// declared `robot_frontlaser_offset` is wrong (the Intel lab log's 0 where its poses turn
    /// about a point 8.5 cm behind the laser: `sensor_models::localization::estimate_rotation_centre`).
    ///
    /// # Errors
    /// A non-finite mounting pose, or one farther than
    /// [`MAX_DISTANCE`](sensor_models_core::MAX_DISTANCE).
    pub fn remounted(&self, mount: Pose2) -> Result<Self, sensor_models_core::InvalidValue> {
        let old = self.scan.geometry().sensor_pose();
        let scan = self.scan.remounted(mount)?;
        let back = mount.inverse();
        Ok(Self {
            line: self.line,
            pose: (self.pose * old * back).wrapped(),
            scan,
            timestamp: self.timestamp,
            odometry: self.odometry.map(|o| (o * old * back).wrapped()),
        })
    }
}

/// Logs longer than this (decompressed) are refused unless the caller raises
/// [`CarmenOptions::max_bytes`]: the Intel, ACES and Freiburg logs are 20 to 80 MB of text.
pub const DEFAULT_MAX_LOG_BYTES: u64 = 1 << 30;

/// Reads a CARMEN log (plain text, or gzip when the name ends in `.gz`: every member, as
/// `zcat` reads it), streaming: a line is read, parsed and dropped, so memory holds the scans
/// and one line, whatever the file's size; past [`CarmenOptions::max_bytes`] of text the log is
/// refused.
///
/// # Errors
/// The file cannot be read or decompressed, a line is not UTF-8, the text exceeds
/// `max_bytes`, or as [`parse_carmen`]; a `.gz` log without the `gzip` feature is
/// [`RaycastError::FeatureDisabled`].
pub fn read_carmen(
    path: impl AsRef<Path>,
    options: CarmenOptions,
) -> Result<Vec<LoggedScan>, RaycastError> {
    let path = path.as_ref();
    options.validate()?;
    let io = |source| RaycastError::Io {
        path: path.to_path_buf(),
        source,
    };
    let file = std::fs::File::open(path).map_err(io)?;
    if file.metadata().map_err(io)?.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a folder, not a log",
        )));
    }
    let file = BufReader::new(file);
    if path.extension().is_some_and(|e| e == "gz") {
        parse_lines(gunzip(path, file)?, path, options)
    } else {
        parse_lines(file, path, options)
    }
}

/// Every member of a gzip stream (bgzip, `pigz --independent` and `cat a.gz b.gz` write
/// several); bytes after the last member that are not a gzip member are an error.
#[cfg(feature = "gzip")]
fn gunzip<R: BufRead>(
    _path: &Path,
    file: R,
) -> Result<BufReader<flate2::bufread::MultiGzDecoder<R>>, RaycastError> {
    Ok(BufReader::new(flate2::bufread::MultiGzDecoder::new(file)))
}

#[cfg(not(feature = "gzip"))]
fn gunzip<R: BufRead>(path: &Path, _file: R) -> Result<R, RaycastError> {
    Err(RaycastError::FeatureDisabled {
        path: path.to_path_buf(),
        feature: "gzip",
    })
}

/// Parses CARMEN log text; `path` names the source in errors.
///
/// # Errors
/// Options out of range ([`CarmenOptions::validate`]), the text longer than
/// [`CarmenOptions::max_bytes`], or a malformed line (its number named).
pub fn parse_carmen(
    text: &str,
    path: &Path,
    options: CarmenOptions,
) -> Result<Vec<LoggedScan>, RaycastError> {
    options.validate()?;
    parse_lines(text.as_bytes(), path, options)
}

/// The line parser over any reader, counting the bytes it reads against the limit.
fn parse_lines<R: BufRead>(
    mut reader: R,
    path: &Path,
    options: CarmenOptions,
) -> Result<Vec<LoggedScan>, RaycastError> {
    let mut offset = 0.0;
    let mut scans = Vec::new();
    let mut line = String::new();
    let mut total: u64 = 0;
    for number in 1.. {
        line.clear();
        // At most the bytes left under the limit, plus one to notice going past it.
        let left = options.max_bytes.saturating_sub(total).saturating_add(1);
        let read = (&mut reader)
            .take(left)
            .read_line(&mut line)
            .map_err(|e| match e.kind() {
                std::io::ErrorKind::InvalidData => RaycastError::LogLine {
                    path: path.to_path_buf(),
                    line: number,
                    message: "not UTF-8 text".into(),
                },
                _ => RaycastError::Io {
                    path: path.to_path_buf(),
                    source: e,
                },
            })?;
        if read == 0 {
            break;
        }
        total += read as u64;
        if total > options.max_bytes {
            return Err(RaycastError::LogLine {
                path: path.to_path_buf(),
                line: number,
                message: format!(
                    "the log is longer than {} bytes of text (raise CarmenOptions::max_bytes to read it)",
                    options.max_bytes
                ),
            });
        }
        let bad = |message: String| RaycastError::LogLine {
            path: path.to_path_buf(),
            line: number,
            message,
        };
        let mut fields = line.split_whitespace();
        match fields.next() {
            Some("PARAM") if fields.next() == Some("robot_frontlaser_offset") => {
                let v = fields.next().unwrap_or("");
                offset = v
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| bad(format!("robot_frontlaser_offset `{v}` is not a number")))?;
            }
            Some("FLASER") => {
                let values = numbers(fields, &bad)?;
                scans.push(flaser(&values, offset, options, number).map_err(bad)?);
            }
            Some("ROBOTLASER1") => {
                let values = numbers(fields, &bad)?;
                scans.push(robotlaser(&values, options, number).map_err(bad)?);
            }
            _ => {}
        }
    }
    Ok(scans)
}

/// The numeric fields of a line; the host name (the one word that is not a number) reads as NaN.
fn numbers<'a>(
    fields: impl Iterator<Item = &'a str>,
    bad: &dyn Fn(String) -> RaycastError,
) -> Result<Vec<f64>, RaycastError> {
    let mut out = Vec::new();
    let mut words = 0;
    for f in fields {
        match f.parse::<f64>() {
            Ok(v) => out.push(v),
            Err(_) => {
                words += 1;
                if words > 1 {
                    return Err(bad(format!("`{f}` is not a number")));
                }
                out.push(f64::NAN);
            }
        }
    }
    Ok(out)
}

fn count(values: &[f64], at: usize, what: &str) -> Result<usize, String> {
    match values.get(at) {
        Some(&n)
            if n.is_finite()
                && n >= 0.0
                && n.fract() == 0.0
                && n <= sensor_models_core::MAX_BEAMS as f64 =>
        {
            Ok(n as usize)
        }
        Some(n) => Err(format!("{what} {n} is not a valid count")),
        None => Err(format!("missing {what}")),
    }
}

fn finite(values: &[f64], at: usize, what: &str) -> Result<f64, String> {
    match values.get(at) {
        Some(&v) if v.is_finite() => Ok(v),
        Some(v) => Err(format!("{what} `{v}` is not a finite number")),
        None => Err(format!("the line ends before {what}")),
    }
}

fn flaser(
    values: &[f64],
    offset: f64,
    options: CarmenOptions,
    line: usize,
) -> Result<LoggedScan, String> {
    let n = count(values, 0, "reading count")?;
    if n == 0 {
        return Err("a scan of 0 readings".into());
    }
    let ranges = &values
        .get(1..=n)
        .ok_or("the line ends inside the readings")?;
    // The line's pose is the laser's (CARMEN's robot module published the laser's position in
    // its laser messages, and CARMEN's converter writes ROBOTLASER1's laser_pose there): the
    // robot is the mounting offset behind it.
    let laser = Pose2::new(
        finite(values, n + 1, "x")?,
        finite(values, n + 2, "y")?,
        finite(values, n + 3, "theta")?,
    );
    let pose = laser * Pose2::new(offset, 0.0, 0.0).inverse();
    let odometry = match (values.get(n + 4), values.get(n + 5), values.get(n + 6)) {
        (Some(&x), Some(&y), Some(&t)) if x.is_finite() && y.is_finite() && t.is_finite() => {
            Some(Pose2::new(x, y, t) * Pose2::new(offset, 0.0, 0.0).inverse())
        }
        _ => None,
    };
    let timestamp = values
        .get(n + 9)
        .copied()
        .filter(|t| t.is_finite())
        .unwrap_or(0.0);
    let span = if n % 2 == 1 && n > 1 { n - 1 } else { n };
    let increment = std::f64::consts::PI / span as f64;
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::FRAC_PI_2,
        angle_increment: increment,
        beam_count: n,
        range_min: options.range_min,
        range_max: options.range_max,
        sensor_pose: Pose2::new(offset, 0.0, 0.0),
    });
    logged(line, pose, timestamp, geometry, ranges).map(|s| LoggedScan { odometry, ..s })
}

/// The scan of a log line from its geometry and readings.
fn logged(
    line: usize,
    pose: Pose2,
    timestamp: f64,
    geometry: Result<ScanGeometry, sensor_models_core::InvalidValue>,
    ranges: &[f64],
) -> Result<LoggedScan, String> {
    let geometry = geometry.map_err(|e| e.to_string())?;
    let scan = RangeScan::new(geometry, ranges.iter().map(|&r| r as f32).collect())
        .map_err(|e| e.to_string())?;
    Ok(LoggedScan {
        line,
        pose,
        scan,
        timestamp,
        odometry: None,
    })
}

fn robotlaser(values: &[f64], options: CarmenOptions, line: usize) -> Result<LoggedScan, String> {
    let start = finite(values, 1, "start_angle")?;
    let resolution = finite(values, 3, "angular_resolution")?;
    let max_range = finite(values, 4, "maximum_range")?;
    let n = count(values, 7, "reading count")?;
    if n == 0 {
        return Err("a scan of 0 readings".into());
    }
    let ranges = values
        .get(8..8 + n)
        .ok_or("the line ends inside the readings")?;
    let m = count(values, 8 + n, "remission count")?;
    let base = 9 + n + m;
    let laser = Pose2::new(
        finite(values, base, "laser_x")?,
        finite(values, base + 1, "laser_y")?,
        finite(values, base + 2, "laser_theta")?,
    );
    let pose = Pose2::new(
        finite(values, base + 3, "robot_x")?,
        finite(values, base + 4, "robot_y")?,
        finite(values, base + 5, "robot_theta")?,
    );
    let timestamp = values
        .get(base + 11)
        .copied()
        .filter(|t| t.is_finite())
        .unwrap_or(0.0);
    let range_max = if max_range > 0.0 {
        max_range.min(options.range_max)
    } else {
        options.range_max
    };
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: start,
        angle_increment: resolution,
        beam_count: n,
        range_min: options.range_min,
        range_max,
        sensor_pose: pose.inverse() * laser,
    });
    logged(line, pose, timestamp, geometry, ranges)
}

sensor_models_core::option_setters!(CarmenOptions {
    with_range_max => range_max: f64,
    with_range_min => range_min: f64,
    with_max_bytes => max_bytes: u64,
});
