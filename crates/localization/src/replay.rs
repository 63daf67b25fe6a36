//! A logged run as a filter sees it: the odometry ([`replay_odometry`]: the log's own, or derived
//! from its corrected poses with documented noise), the laser's mount ([`mount_laser`]: the
//! log's, an offset given, or one learned from where the poses turn), and a record per update
//! ([`UpdateRecord`]) that every front-end reports from.
//!
//! ```
//! use sensor_models_localization::replay::{OdometryNoise, OdometrySource, replay_odometry};
//! use sensor_models_core::Pose2;
//!
//! // A log whose odometry equals its corrected poses (as corrected logs often do): the odometry
//! // is derived from the poses, with Table 5.6 noise and a drift.
//! let poses: Vec<Pose2> = (0..20).map(|i| Pose2::new(0.3 * i as f64, 0.0, 0.0)).collect();
//! let (odometry, source) = replay_odometry(&poses, None, &OdometryNoise::default(), 1);
//! assert_eq!(source, OdometrySource::Derived);
//! assert_eq!(odometry.len(), 20);
//! assert_eq!(odometry[0], poses[0]);
//! ```

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models_core::{InvalidValue, Pose2, wrap_angle};
use sensor_models_raycast::LoggedScan;
use serde::Serialize;

use crate::error::LocalizationError;
use crate::filter::{ParticleFilter, UpdateReport};
use crate::motion::{OdometryDelta, OdometryMotionModel};
use crate::rotation_centre::{RotationCentreEstimate, estimate_rotation_centre};

/// The noise put on odometry derived from a log's corrected poses: Table 5.6's alpha1..4 on
/// each step, and a systematic drift (translation scale, rotation scale).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryNoise {
    /// The random noise (alpha1..4; the kind is differential).
    pub noise: OdometryMotionModel,
    /// Translation and rotation scale.
    pub drift: (f64, f64),
}

impl Default for OdometryNoise {
    /// alpha1..4 = 0.01, 0.005, 0.01, 0.005 and a drift of +2% in translation, -2% in rotation:
    /// odometry a little worse than a well-calibrated differential drive's.
    fn default() -> Self {
        Self {
            noise: OdometryMotionModel {
                alpha1: 0.01,
                alpha2: 0.005,
                alpha3: 0.01,
                alpha4: 0.005,
                ..OdometryMotionModel::default()
            },
            drift: (1.02, 0.98),
        }
    }
}

impl OdometryNoise {
    /// Checks the noise and the scales.
    ///
    /// # Errors
    /// A negative alpha, or a scale that is not positive and finite.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        self.noise.validate()?;
        for (field, v) in [
            ("translation_scale", self.drift.0),
            ("rotation_scale", self.drift.1),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new(field, v, "must be positive and finite"));
            }
        }
        Ok(())
    }
}

/// Where the odometry a filter sees came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum OdometrySource {
    /// The log's own raw odometry (it differs from the corrected poses).
    Logged,
    /// Derived from the corrected poses with [`OdometryNoise`].
    Derived,
}

/// The odometry of a run: `logged` when the log has genuine raw odometry for every pose (it
/// differs from the corrected poses somewhere by more than a millimetre or a milliradian), else
/// the corrected poses' relative motions (Table 5.5's decomposition) scaled by the drift and
/// corrupted by Table 5.6's noise, integrated from the first pose. Deterministic for a seed.
pub fn replay_odometry(
    poses: &[Pose2],
    logged: Option<&[Option<Pose2>]>,
    noise: &OdometryNoise,
    seed: u64,
) -> (Vec<Pose2>, OdometrySource) {
    if let Some(logged) = logged {
        let genuine = poses.iter().zip(logged).any(|(p, o)| {
            o.is_some_and(|o| o.distance(p) > 1e-3 || wrap_angle(o.theta - p.theta).abs() > 1e-3)
        });
        if genuine && logged.iter().all(Option::is_some) {
            return (
                logged.iter().flatten().copied().collect(),
                OdometrySource::Logged,
            );
        }
    }
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(poses.len());
    let Some(first) = poses.first() else {
        return (out, OdometrySource::Derived);
    };
    out.push(*first);
    for w in poses.windows(2) {
        let mut u = OdometryDelta::between(&w[0], &w[1]);
        u.trans *= noise.drift.0;
        u.rot1 *= noise.drift.1;
        u.rot2 *= noise.drift.1;
        let prev = out[out.len() - 1];
        out.push(noise.noise.sample(&u, &prev, &mut rng));
    }
    (out, OdometrySource::Derived)
}

/// The odometry with a learned systematic scale taken out: each step's translation divided by
/// `scale.0`, its rotations by `scale.1`, re-integrated from the first pose (what a filter with
/// [`learn_motion`](crate::motion_learn::learn_motion)'s alphas should see).
pub fn unscale_odometry(odometry: &[Pose2], scale: (f64, f64)) -> Vec<Pose2> {
    let mut out = Vec::with_capacity(odometry.len());
    let Some(first) = odometry.first() else {
        return out;
    };
    out.push(*first);
    for w in odometry.windows(2) {
        let u = OdometryDelta::between(&w[0], &w[1]);
        let corrected = OdometryDelta {
            rot1: u.rot1 / scale.1,
            trans: u.trans / scale.0,
            rot2: u.rot2 / scale.1,
        };
        let prev = out[out.len() - 1];
        out.push(corrected.apply(&prev));
    }
    out
}

/// [`replay_odometry`] over a log's records (their corrected poses and raw odometry).
pub fn replay_log_odometry(
    records: &[LoggedScan],
    noise: &OdometryNoise,
    seed: u64,
) -> (Vec<Pose2>, OdometrySource) {
    let poses: Vec<Pose2> = records.iter().map(|r| r.pose).collect();
    let logged: Vec<Option<Pose2>> = records.iter().map(|r| r.odometry).collect();
    replay_odometry(&poses, Some(&logged), noise, seed)
}

/// Where the laser sits ahead of the robot's rotation centre.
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
pub const MAX_LASER_OFFSET: f64 = 10.0;

impl std::str::FromStr for LaserOffset {
    type Err = InvalidValue;
    /// `auto`, or a number of metres within [`MAX_LASER_OFFSET`].
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        if text == "auto" {
            return Ok(LaserOffset::Auto);
        }
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() && v.abs() <= MAX_LASER_OFFSET => Ok(LaserOffset::Metres(v)),
            _ => Err(InvalidValue::new(
                "laser_offset",
                text,
                format!("is neither `auto` nor a distance in metres within {MAX_LASER_OFFSET}"),
            )),
        }
    }
}

/// A log's records with the laser mounted as asked.
#[derive(Clone, Debug)]
pub struct MountedLog {
    /// The records (robot poses and odometry moved to the rotation centre when remounted).
    pub records: Vec<LoggedScan>,
    /// The offset used, metres ahead of the rotation centre.
    pub offset: f64,
    /// The estimate from the poses, when the path turns.
    pub estimate: Option<RotationCentreEstimate>,
    /// What a user should know: the log's mounting disagreeing with where its poses turn, or
    /// the offset learned.
    pub notes: Vec<String>,
}

/// The records with the laser mounted `asked` (the laser's pose in the world stays the logged
/// one; the robot's pose and odometry move to the rotation centre). With the log's own mounting,
/// a note when the poses turn about another point.
///
/// # Errors
/// An offset asked for a log whose laser is mounted off the robot's axis or turned (the offset
/// moves the laser along the robot's heading only), or `auto` on a path that never turns.
pub fn mount_laser(
    records: Vec<LoggedScan>,
    asked: LaserOffset,
    name: &str,
) -> Result<MountedLog, LocalizationError> {
    let lasers: Vec<Pose2> = records
        .iter()
        .map(LoggedScan::sensor_pose_in_world)
        .collect();
    let estimate = estimate_rotation_centre(&lasers);
    let declared = records
        .first()
        .map_or(Pose2::IDENTITY, |r| r.scan.geometry().sensor_pose());
    let mut notes = Vec::new();
    let refuse = |message: String| LocalizationError::Replay {
        log: name.into(),
        message,
    };
    let offset = match (asked, estimate) {
        (LaserOffset::Logged, e) => {
            if let Some(e) = e
                && (e.offset - declared.x).abs() > (3.0 * e.standard_error).max(0.02)
            {
                notes.push(format!(
                    "warning: {name}: the laser sits {:.3} m (+-{:.3}) ahead of the point the corrected poses turn about, the log says {:.3} m: --laser-offset auto uses the estimate",
                    e.offset, e.standard_error, declared.x
                ));
            }
            return Ok(MountedLog {
                records,
                offset: declared.x,
                estimate,
                notes,
            });
        }
        (LaserOffset::Metres(v), _) => v,
        (LaserOffset::Auto, Some(e)) => e.offset,
        (LaserOffset::Auto, None) => {
            return Err(refuse(
                "laser offset auto: the path never turns, so where it turns cannot be learned (give the offset in metres)".into(),
            ));
        }
    };
    let mut out = Vec::with_capacity(records.len());
    for r in records {
        let mount = r.scan.geometry().sensor_pose();
        if mount.y != 0.0 || mount.theta != 0.0 {
            return Err(refuse(format!(
                "line {} mounts the laser at ({}, {}, {}): the laser offset moves a laser on the robot's axis, facing forward, only",
                r.line, mount.x, mount.y, mount.theta
            )));
        }
        let moved = r
            .remounted(Pose2::new(offset, 0.0, 0.0))
            .map_err(|source| LocalizationError::invalid("laser_offset", source))?;
        out.push(moved);
    }
    if let (LaserOffset::Auto, Some(e)) = (asked, estimate) {
        notes.push(format!(
            "{name}: the laser sits {:.3} m (+-{:.3}) ahead of where the corrected poses turn (the log says {:.3}; sideways motion per step {:.3} m RMS before, {:.3} after)",
            e.offset, e.standard_error, declared.x, e.lateral_rms_before, e.lateral_rms_after
        ));
    }
    Ok(MountedLog {
        records: out,
        offset,
        estimate,
        notes,
    })
}

/// A log to run a filter over: its records (scans and true poses), the odometry the filter sees
/// (one pose per record) and the beams it scores.
#[derive(Clone, Copy, Debug)]
pub struct LogRun<'a> {
    /// The records.
    pub records: &'a [LoggedScan],
    /// The odometry, one pose per record.
    pub odometry: &'a [Pose2],
    /// The beams scored of each scan.
    pub beams: &'a [usize],
}

impl LogRun<'_> {
    /// Runs `filter` over the log with `model`: a record per sensor update. `on_scan(i,
    /// filter, report)` is called after every scan (progress bars, pictures).
    ///
    /// # Panics
    /// If the odometry does not have one pose per record.
    pub fn run(
        &self,
        filter: &mut ParticleFilter,
        model: &crate::FilterModel<'_>,
        on_scan: &mut dyn FnMut(usize, &ParticleFilter, &UpdateReport),
    ) -> Vec<UpdateRecord> {
        assert_eq!(
            self.records.len(),
            self.odometry.len(),
            "one odometry pose per record"
        );
        let mut steps = Vec::new();
        let mut travelled = 0.0;
        for (i, (r, odom)) in self.records.iter().zip(self.odometry).enumerate() {
            if i > 0 {
                travelled += r.pose.distance(&self.records[i - 1].pose);
            }
            let report = filter.update_with(odom, &r.scan, self.beams, model);
            on_scan(i, filter, &report);
            if report.updated {
                steps.push(UpdateRecord::new(
                    i,
                    r.timestamp,
                    filter,
                    &report,
                    r.pose,
                    travelled,
                ));
            }
        }
        steps
    }
}

/// One sensor update of a run, as every front-end reports it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct UpdateRecord {
    /// The scan's index in the run.
    pub index: usize,
    /// The scan's timestamp, seconds.
    pub timestamp: f64,
    /// The filter's estimate after the update.
    pub estimate: Pose2,
    /// The true (corrected) pose.
    pub truth: Pose2,
    /// Position error, metres.
    pub error: f64,
    /// Heading error, radians in [-pi, pi).
    pub heading_error: f64,
    /// Particles after the update.
    pub particles: usize,
    /// Seconds in the motion, sensor and resampling steps.
    pub seconds: [f64; 3],
    /// Metres the true pose has travelled since the start.
    pub travelled: f64,
    /// The exponent on this update's likelihood (below the configured one while annealing).
    pub exponent: f64,
    /// The update's `ln p(z_t | z_1..t-1)` ([`UpdateReport::log_evidence`]).
    pub log_evidence: f64,
    /// The probability that the estimate is within 0.5 m of the truth, as the filter judges it
    /// ([`UpdateReport::reliability`]; NaN without a scan matcher).
    pub reliability: f64,
    /// What that judgement was made of (NaN without a scan matcher): the share of beams that
    /// agree with the map at the estimate, ...
    pub agreement: f64,
    /// ... the spread of the estimate's cluster, metres, ...
    pub spread: f64,
    /// ... and the share of the weight in that cluster.
    pub cluster_weight: f64,
    /// Particles the update drew around the scan's matches on the map (0: it did not
    /// relocalize).
    pub relocalized: usize,
}

impl UpdateRecord {
    /// The record of the update `report` of `filter` at the scan `index` taken at `truth`.
    pub fn new(
        index: usize,
        timestamp: f64,
        filter: &ParticleFilter,
        report: &UpdateReport,
        truth: Pose2,
        travelled: f64,
    ) -> Self {
        let estimate = filter.estimate().pose;
        Self {
            index,
            timestamp,
            estimate,
            truth,
            error: estimate.distance(&truth),
            heading_error: wrap_angle(estimate.theta - truth.theta),
            particles: report.particles,
            seconds: report.seconds,
            travelled,
            exponent: report.exponent,
            log_evidence: report.log_evidence,
            reliability: report.reliability,
            agreement: report.features.map_or(f64::NAN, |f| f.agreement),
            spread: report.features.map_or(f64::NAN, |f| f.spread),
            cluster_weight: report.features.map_or(f64::NAN, |f| f.cluster_weight),
            relocalized: report.relocalized,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_auto_numbers_and_refuses_the_rest() {
        assert_eq!("auto".parse::<LaserOffset>().unwrap(), LaserOffset::Auto);
        assert_eq!(
            "-0.04".parse::<LaserOffset>().unwrap(),
            LaserOffset::Metres(-0.04)
        );
        for bad in ["nan", "11", "x", ""] {
            assert!(bad.parse::<LaserOffset>().is_err(), "{bad}");
        }
    }

    #[test]
    fn unscaling_takes_a_drift_out() {
        let truth: Vec<Pose2> = (0..40)
            .map(|i| {
                let a = 0.1 * i as f64;
                Pose2::new(2.0 * a.sin(), 2.0 * (1.0 - a.cos()), a)
            })
            .collect();
        let quiet = OdometryMotionModel {
            alpha1: 0.0,
            alpha2: 0.0,
            alpha3: 0.0,
            alpha4: 0.0,
            ..OdometryMotionModel::default()
        };
        let drift = OdometryNoise {
            noise: quiet,
            drift: (1.05, 0.9),
        };
        let (odometry, _) = replay_odometry(&truth, None, &drift, 1);
        let back = unscale_odometry(&odometry, drift.drift);
        for (b, t) in back.iter().zip(&truth) {
            assert!(b.distance(t) < 1e-9 && wrap_angle(b.theta - t.theta).abs() < 1e-9);
        }
    }

    #[test]
    fn genuine_odometry_is_used_and_derived_odometry_follows_the_drift() {
        let poses: Vec<Pose2> = (0..50)
            .map(|i| Pose2::new(0.2 * i as f64, 0.0, 0.0))
            .collect();
        let raw: Vec<Option<Pose2>> = poses
            .iter()
            .map(|p| Some(Pose2::new(p.x * 1.1, 0.5, 0.0)))
            .collect();
        let (odometry, source) = replay_odometry(&poses, Some(&raw), &OdometryNoise::default(), 3);
        assert_eq!(source, OdometrySource::Logged);
        assert_eq!(odometry[10], raw[10].unwrap());
        // No random noise, a 10% translation scale: the derived path ends 10% further.
        let noise = OdometryNoise {
            noise: OdometryMotionModel {
                alpha1: 0.0,
                alpha2: 0.0,
                alpha3: 0.0,
                alpha4: 0.0,
                ..OdometryMotionModel::default()
            },
            drift: (1.1, 1.0),
        };
        let (odometry, source) = replay_odometry(&poses, None, &noise, 3);
        assert_eq!(source, OdometrySource::Derived);
        let end = odometry[49];
        assert!((end.x - 0.2 * 49.0 * 1.1).abs() < 1e-9, "{end:?}");
    }
}
