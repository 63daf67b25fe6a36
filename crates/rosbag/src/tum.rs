//! TUM trajectories, the format `evo` and the TUM RGB-D benchmark read: a line per pose,
//! `timestamp x y z qx qy qz qw` (seconds, metres, a unit quaternion), `#` comments.
//!
//! ```
//! use sensor_models_core::Pose2;
//! use sensor_models_rosbag::tum::{parse_tum, tum_text};
//! let text = tum_text([(1.5, Pose2::new(1.0, 2.0, 0.5))].into_iter());
//! assert_eq!(text.lines().count(), 1);
//! let series = parse_tum(&text, std::path::Path::new("t.tum")).unwrap();
//! let p = series.at(1_500_000_000).unwrap().to_pose2();
//! assert!((p.theta - 0.5).abs() < 1e-8);
//! ```

use std::path::Path;

use sensor_models_core::Pose2;

use crate::error::BagError;
use crate::frames::{Transform3, TransformSeries};

/// Planar poses as TUM lines (z = 0, the heading as a rotation about z).
pub fn tum_text(poses: impl Iterator<Item = (f64, Pose2)>) -> String {
    let mut text = String::new();
    for (t, p) in poses {
        let (qz, qw) = (0.5 * p.theta).sin_cos();
        text.push_str(&format!(
            "{t:.6} {:.6} {:.6} 0 0 0 {qz:.9} {qw:.9}\n",
            p.x, p.y
        ));
    }
    text
}

/// Files larger than this are refused before reading (a TUM line is under 100 bytes: ten
/// million poses).
pub const MAX_TUM_BYTES: u64 = 1 << 30;

/// Reads a TUM file as a series of poses (stamps to the nanosecond).
///
/// # Errors
/// The file cannot be read, is larger than [`MAX_TUM_BYTES`], or a line is not eight finite
/// numbers with a quaternion (its number named).
pub fn read_tum(path: &Path) -> Result<TransformSeries, BagError> {
    let io = |source| BagError::Io {
        path: path.to_path_buf(),
        source,
    };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_TUM_BYTES {
        return Err(BagError::Truth {
            path: path.to_path_buf(),
            message: format!("{size} bytes: larger than a TUM file may be ({MAX_TUM_BYTES})"),
        });
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    parse_tum(&text, path)
}

/// Parses TUM text; `path` names it in errors.
///
/// # Errors
/// A line that is not eight finite numbers with a non-zero quaternion, or no pose at all.
pub fn parse_tum(text: &str, path: &Path) -> Result<TransformSeries, BagError> {
    let mut series = TransformSeries::default();
    for (i, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let bad = |what: &str| BagError::Truth {
            path: path.to_path_buf(),
            message: format!("line {}: {what}", i + 1),
        };
        let v: Vec<f64> = line
            .split_whitespace()
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map_err(|_| bad("not numbers (timestamp x y z qx qy qz qw)"))?;
        if v.len() != 8 || v.iter().any(|x| !x.is_finite()) {
            return Err(bad(
                "not eight finite numbers (timestamp x y z qx qy qz qw)",
            ));
        }
        let stamp = (v[0] * 1e9).round();
        if stamp.is_nan() || stamp.abs() >= 9e18 {
            return Err(bad("a timestamp out of range"));
        }
        let pose = Transform3 {
            translation: [v[1], v[2], v[3]],
            rotation: [v[4], v[5], v[6], v[7]],
        }
        .normalized()
        .ok_or_else(|| bad("the quaternion is zero"))?;
        series.push(stamp as i64, pose);
    }
    if series.is_empty() {
        return Err(BagError::Truth {
            path: path.to_path_buf(),
            message: "no pose in the file".into(),
        });
    }
    series.finish();
    Ok(series)
}
