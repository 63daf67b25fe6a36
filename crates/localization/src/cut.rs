//! Kidnapped-robot logs: scans cut out of a log, the odometry after each cut continuing from the
//! odometry before it, so that the robot jumps while its odometry says it barely moved
//! ([`cut_log`]). Any localizer can then run on the same input (`sensor-models log cut`).
//!
//! ```
//! use sensor_models_core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
//! use sensor_models_localization::cut::{Cut, cut_log};
//! use sensor_models_raycast::LoggedScan;
//!
//! // A drive east, 1 m a scan, its odometry the truth.
//! let geometry = ScanGeometry::new(ScanLayout::full_circle(4, 10.0)).unwrap();
//! let records: Vec<LoggedScan> = (0..10)
//!     .map(|i| LoggedScan {
//!         line: i + 1,
//!         pose: Pose2::new(i as f64, 0.0, 0.0),
//!         scan: RangeScan::new(geometry.clone(), vec![5.0; 4]).unwrap(),
//!         timestamp: i as f64,
//!         odometry: None,
//!     })
//!     .collect();
//! let odometry: Vec<Pose2> = records.iter().map(|r| r.pose).collect();
//! let cut = cut_log(&records, &odometry, &[Cut { from: 3, to: 7 }]).unwrap();
//! assert_eq!(cut.records.len(), 6);
//! // The truth jumps from x = 2 to x = 7; the odometry steps 1 m, from 2 to 3.
//! assert_eq!(cut.records[3].pose.x, 7.0);
//! assert!((cut.odometry[3].x - 3.0).abs() < 1e-12);
//! assert!((cut.jumps[0].jump_m - 5.0).abs() < 1e-12);
//! ```

use sensor_models_core::{InvalidValue, Pose2};
use sensor_models_raycast::LoggedScan;

use crate::error::LocalizationError;

/// Scans `from..to` (0-based, `to` excluded) of a log, to be cut out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cut {
    /// The first scan cut, >= 1 (a scan before the cut is kept).
    pub from: usize,
    /// The first scan kept after the cut, below the log's length.
    pub to: usize,
}

/// One cut as it came out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CutJump {
    /// The cut.
    pub cut: Cut,
    /// The index, in the cut log, of the first scan after it.
    pub at: usize,
    /// Metres between the true poses on either side of the cut.
    pub jump_m: f64,
    /// Metres the true pose travelled over the scans cut out.
    pub travel_m: f64,
}

/// A log with scans cut out.
#[derive(Clone, Debug)]
pub struct CutLog {
    /// The scans kept, their true poses unchanged.
    pub records: Vec<LoggedScan>,
    /// Their odometry: unchanged before the first cut; after each cut the odometry of the scan
    /// before it, followed by the log's own steps from the first scan after it.
    pub odometry: Vec<Pose2>,
    /// Each cut's jump.
    pub jumps: Vec<CutJump>,
}

fn refuse(field: &'static str, value: String, reason: String) -> LocalizationError {
    LocalizationError::invalid("log cut", InvalidValue::new(field, value, reason))
}

/// `records` with the scans of each of `cuts` left out, and `odometry` (one pose a record)
/// rewritten so that across each cut it takes one ordinary step: from the scan before the cut,
/// by the log's own step into the first scan after it (the step from that scan's predecessor).
/// The relative motion between any two kept scans on the same side of every cut is the log's.
///
/// # Errors
/// Different lengths, no cut, a cut that is empty, starts at scan 0, reaches the end of the
/// log, or overlaps or touches the one before it (cuts are given in order, with a kept scan
/// between each two).
pub fn cut_log(
    records: &[LoggedScan],
    odometry: &[Pose2],
    cuts: &[Cut],
) -> Result<CutLog, LocalizationError> {
    let n = records.len();
    if odometry.len() != n {
        return Err(refuse(
            "odometry",
            format!("{} poses", odometry.len()),
            format!("must match the {n} scans"),
        ));
    }
    if cuts.is_empty() {
        return Err(refuse(
            "cuts",
            "none".into(),
            "at least one is needed".into(),
        ));
    }
    let mut last_to = 0;
    for c in cuts {
        let text = format!("{}..{}", c.from, c.to);
        if c.from == 0 || c.from >= c.to || c.to >= n {
            return Err(refuse(
                "cut",
                text,
                format!("must satisfy 1 <= from < to < {n} (the scans; one kept on each side)"),
            ));
        }
        if c.from <= last_to {
            return Err(refuse(
                "cut",
                text,
                format!(
                    "must start after the cut before it (which ends at {last_to}) with a scan kept between"
                ),
            ));
        }
        last_to = c.to;
    }
    // The kept odometry is the log's moved by `shift`, which each cut updates so that the scan
    // after it lands one step past the scan before it.
    let mut shift = Pose2::IDENTITY;
    let mut kept = Vec::with_capacity(n);
    let mut kept_odometry = Vec::with_capacity(n);
    let mut jumps = Vec::with_capacity(cuts.len());
    let mut next = 0;
    for (i, (r, o)) in records.iter().zip(odometry).enumerate() {
        if let Some(c) = cuts.get(next)
            && i == c.from
        {
            shift = shift * odometry[c.from - 1] * odometry[c.to - 1].inverse();
            let travel_m = records[c.from - 1..=c.to]
                .windows(2)
                .map(|w| w[0].pose.distance(&w[1].pose))
                .sum();
            jumps.push(CutJump {
                cut: *c,
                at: kept.len(),
                jump_m: records[c.from - 1].pose.distance(&records[c.to].pose),
                travel_m,
            });
        }
        if let Some(c) = cuts.get(next)
            && (c.from..c.to).contains(&i)
        {
            if i + 1 == c.to {
                next += 1;
            }
            continue;
        }
        kept.push(r.clone());
        kept_odometry.push(shift * *o);
    }
    Ok(CutLog {
        records: kept,
        odometry: kept_odometry,
        jumps,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use sensor_models_core::{RangeScan, ScanGeometry, ScanLayout, wrap_angle};

    /// A drive that turns as it goes, and odometry that drifts from it.
    fn drive(n: usize) -> (Vec<LoggedScan>, Vec<Pose2>) {
        let geometry = ScanGeometry::new(ScanLayout::full_circle(4, 10.0)).unwrap();
        let mut pose = Pose2::new(1.0, 2.0, 0.3);
        let mut odom = Pose2::new(-4.0, 0.5, 1.0);
        let mut records = Vec::new();
        let mut odometry = Vec::new();
        for i in 0..n {
            records.push(LoggedScan {
                line: i + 1,
                pose,
                scan: RangeScan::new(geometry.clone(), vec![5.0; 4]).unwrap(),
                timestamp: i as f64,
                odometry: None,
            });
            odometry.push(odom);
            let step = Pose2::new(0.5, 0.02 * i as f64, 0.1);
            pose = pose * step;
            odom = odom * Pose2::new(0.51, 0.02 * i as f64, 0.098);
        }
        (records, odometry)
    }

    fn step(a: &Pose2, b: &Pose2) -> Pose2 {
        a.inverse() * *b
    }

    fn same(a: &Pose2, b: &Pose2) -> bool {
        (a.x - b.x).abs() < 1e-9
            && (a.y - b.y).abs() < 1e-9
            && wrap_angle(a.theta - b.theta).abs() < 1e-9
    }

    #[test]
    fn the_odometry_steps_across_each_cut_as_it_stepped_into_the_scan_after_it() {
        let (records, odometry) = drive(40);
        let cuts = [Cut { from: 5, to: 15 }, Cut { from: 20, to: 31 }];
        let out = cut_log(&records, &odometry, &cuts).unwrap();
        let kept: Vec<usize> = (0..5).chain(15..20).chain(31..40).collect();
        assert_eq!(out.records.len(), kept.len());
        assert_eq!(out.odometry.len(), kept.len());
        for (k, &i) in kept.iter().enumerate() {
            // Truth, scans and lines are the log's.
            assert_eq!(out.records[k].line, records[i].line);
            assert_eq!(out.records[k].pose, records[i].pose);
            if k == 0 {
                assert_eq!(out.odometry[0], odometry[0]);
                continue;
            }
            // Every odometry step is the log's step into that scan: across a cut, the step
            // from the cut's last scan; elsewhere the step from the previous scan.
            let logged = step(&odometry[i - 1], &odometry[i]);
            let written = step(&out.odometry[k - 1], &out.odometry[k]);
            assert!(
                same(&logged, &written),
                "scan {i}: {logged:?} vs {written:?}"
            );
        }
        // Before the first cut the odometry is untouched.
        assert_eq!(out.odometry[..5], odometry[..5]);
        assert_eq!(out.jumps.len(), 2);
        assert_eq!(out.jumps[0].at, 5);
        assert_eq!(out.jumps[1].at, 10);
        let jump = records[4].pose.distance(&records[15].pose);
        assert!((out.jumps[0].jump_m - jump).abs() < 1e-12);
        // Eleven steps of 0.5 m and their sideways parts, 4 -> 15.
        let travel: f64 = (4..15)
            .map(|i| records[i].pose.distance(&records[i + 1].pose))
            .sum();
        assert!((out.jumps[0].travel_m - travel).abs() < 1e-12);
    }

    #[test]
    fn bad_cuts_are_refused() {
        let (records, odometry) = drive(20);
        let go = |cuts: &[Cut]| cut_log(&records, &odometry, cuts);
        for bad in [
            vec![],
            vec![Cut { from: 0, to: 5 }],
            vec![Cut { from: 5, to: 5 }],
            vec![Cut { from: 6, to: 5 }],
            vec![Cut { from: 5, to: 20 }],
            vec![Cut { from: 5, to: 10 }, Cut { from: 8, to: 12 }],
            vec![Cut { from: 5, to: 10 }, Cut { from: 10, to: 12 }],
            vec![Cut { from: 10, to: 12 }, Cut { from: 5, to: 8 }],
        ] {
            assert!(go(&bad).is_err(), "{bad:?}");
        }
        assert!(go(&[Cut { from: 5, to: 10 }, Cut { from: 11, to: 12 }]).is_ok());
        assert!(cut_log(&records, &odometry[1..], &[Cut { from: 5, to: 10 }]).is_err());
    }
}
