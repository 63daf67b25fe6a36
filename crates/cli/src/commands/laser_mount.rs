//! `localize --laser-offset`: where the laser sits ahead of the robot's rotation centre, for the
//! odometry derived from a log's corrected poses (docs/models.md, "Where the robot turns").

use sensor_models::localization::{RotationCentreEstimate, estimate_rotation_centre};
use sensor_models::maps::Pose2;
use sensor_models::raycast::LoggedScan;

use crate::error::CliError;

/// What `--laser-offset` asked for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LaserOffset {
    /// The log's own mounting (`PARAM robot_frontlaser_offset`, or ROBOTLASER1's pose).
    Logged,
    /// Learned from the corrected poses' sideways motion on turns.
    Auto,
    /// This many metres ahead of the rotation centre.
    Metres(f64),
}

/// Offsets beyond this many metres are refused: no laser sits 10 m from its robot's axle.
const MAX_OFFSET: f64 = 10.0;

/// Parses `--laser-offset`: `auto` or a number of metres (`None`: the log's).
///
/// # Errors
/// Neither `auto` nor a finite number within 10 m.
pub fn parse_laser_offset(text: Option<&str>) -> Result<LaserOffset, CliError> {
    let Some(text) = text else {
        return Ok(LaserOffset::Logged);
    };
    if text == "auto" {
        return Ok(LaserOffset::Auto);
    }
    match text.parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= MAX_OFFSET => Ok(LaserOffset::Metres(v)),
        _ => Err(CliError::Argument {
            flag: "--laser-offset".into(),
            message: format!(
                "`{text}` is neither `auto` nor a distance in metres within {MAX_OFFSET}"
            ),
        }),
    }
}

/// The records with the laser mounted as asked, the offset used (metres ahead of the rotation
/// centre), and the estimate from the poses (when the path turns). With the log's own
/// mounting, a note when the poses turn about another point.
///
/// # Errors
/// `--laser-offset` given for a log whose laser is mounted off the robot's axis or turned
/// (ROBOTLASER1: the offset moves the laser along the robot's heading only), or `auto` on a
/// path that never turns.
pub fn mount_laser(
    records: Vec<LoggedScan>,
    asked: LaserOffset,
    name: &str,
    notes: &mut Vec<String>,
) -> Result<(Vec<LoggedScan>, f64, Option<RotationCentreEstimate>), CliError> {
    let lasers: Vec<Pose2> = records
        .iter()
        .map(LoggedScan::sensor_pose_in_world)
        .collect();
    let estimate = estimate_rotation_centre(&lasers);
    let declared = records
        .first()
        .map_or(Pose2::IDENTITY, |r| r.scan.geometry().sensor_pose());
    let offset = match (asked, estimate) {
        (LaserOffset::Logged, e) => {
            if let Some(e) = e
                && (e.offset - declared.x).abs() > (3.0 * e.standard_error).max(0.02)
            {
                notes.push(format!(
                    "sensor-models: warning: {name}: the laser sits {:.3} m (+-{:.3}) ahead of the point the corrected poses turn about, the log says {:.3} m: --laser-offset auto uses the estimate",
                    e.offset, e.standard_error, declared.x
                ));
            }
            return Ok((records, declared.x, estimate));
        }
        (LaserOffset::Metres(v), _) => v,
        (LaserOffset::Auto, Some(e)) => e.offset,
        (LaserOffset::Auto, None) => {
            return Err(CliError::Argument {
                flag: "--laser-offset".into(),
                message: format!(
                    "auto: the path of {name} never turns, so where it turns cannot be learned (give the offset in metres)"
                ),
            });
        }
    };
    let mut out = Vec::with_capacity(records.len());
    for r in records {
        let mount = r.scan.geometry().sensor_pose();
        if mount.y != 0.0 || mount.theta != 0.0 {
            return Err(CliError::Argument {
                flag: "--laser-offset".into(),
                message: format!(
                    "line {} of {name} mounts the laser at ({}, {}, {}): the offset moves a laser on the robot's axis, facing forward, only",
                    r.line, mount.x, mount.y, mount.theta
                ),
            });
        }
        let moved = r
            .remounted(Pose2::new(offset, 0.0, 0.0))
            .map_err(|source| CliError::Invalid {
                context: "--laser-offset".into(),
                source,
            })?;
        out.push(moved);
    }
    if let (LaserOffset::Auto, Some(e)) = (asked, estimate) {
        notes.push(format!(
            "sensor-models: {name}: the laser sits {:.3} m (+-{:.3}) ahead of where the corrected poses turn (the log says {:.3}; sideways motion per step {:.3} m RMS before, {:.3} after)",
            e.offset, e.standard_error, declared.x, e.lateral_rms_before, e.lateral_rms_after
        ));
    }
    Ok((out, offset, estimate))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_auto_numbers_and_refuses_the_rest() {
        assert_eq!(parse_laser_offset(None).unwrap(), LaserOffset::Logged);
        assert_eq!(parse_laser_offset(Some("auto")).unwrap(), LaserOffset::Auto);
        assert_eq!(
            parse_laser_offset(Some("-0.04")).unwrap(),
            LaserOffset::Metres(-0.04)
        );
        for bad in ["nan", "11", "x", ""] {
            assert!(parse_laser_offset(Some(bad)).is_err(), "{bad}");
        }
    }
}
