//! A log's no-return value, found from its readings: [`find_no_return`], and scans re-read with
//! the max range it implies ([`with_range_max`]).
//!
//! A SICK reports "no return" as a fixed reading at the top of its range: 81.83 m on the Intel
//! log, 50.0 m on ACES, 51.05-51.16 m or 32.77 m on other logs of the same collection. With too
//! large a max range those readings count as hits (rings of phantom obstacles in `map build`, a
//! learned z_max of 0). The value shows in the data: a dense cluster of readings at the very top
//! of the range, with few readings just below it.

use sensor_models_core::{InvalidValue, RangeScan, ScanGeometry, ScanLayout};

use crate::carmen::LoggedScan;

/// The no-return readings of a log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoReturn {
    /// The lowest reading of the no-return cluster, metres.
    pub value: f64,
    /// The highest, metres.
    pub top: f64,
    /// How many readings are in the cluster.
    pub count: usize,
    /// Their share of all finite positive readings.
    pub share: f64,
}

impl NoReturn {
    /// The max range that makes every no-return reading a max-range reading: 5 mm below the
    /// cluster's lowest reading.
    pub fn max_range(&self) -> f64 {
        self.value - 0.005
    }
}

/// Width of the top cluster, metres.
const CLUSTER: f64 = 0.25;
/// Width of the band below it that must be sparse, metres.
const BELOW: f64 = 2.0;

/// The no-return value of a log, if its readings show one: at least 20 readings and 0.5% of all
/// within 0.25 m of the largest reading, at over 20 times the density (per metre) of the
/// readings in the 2 m below. When one repeated value (within 1 mm) makes 80% of that cluster,
/// the no-return value is that value; otherwise (a spread sentinel, 51.05-51.16 m) the cluster's
/// lowest reading. `None` for a log without such a spike (every beam returned, or
/// the sensor reports no return as NaN or +inf).
pub fn find_no_return(scans: &[LoggedScan]) -> Option<NoReturn> {
    let readings = || {
        scans
            .iter()
            .flat_map(|s| s.scan.ranges().iter().copied())
            .filter(|r| r.is_finite() && *r > 0.0)
            .map(f64::from)
    };
    let n = readings().count();
    let top = readings().fold(f64::NEG_INFINITY, f64::max);
    if n < 100 || !top.is_finite() {
        return None;
    }
    // One pass: the cluster's readings (few) kept, the band below only counted.
    let (mut cluster, mut below) = (Vec::new(), 0usize);
    for r in readings() {
        if r >= top - CLUSTER {
            cluster.push(r);
        } else if r >= top - CLUSTER - BELOW {
            below += 1;
        }
    }
    let count = cluster.len();
    let mut value = cluster.iter().copied().fold(top, f64::min);
    // A single repeated value (81.83, 50.0, 32.77) makes nearly all of the cluster: then the
    // few real returns just below it stay returns.
    let at_top: Vec<f64> = cluster.into_iter().filter(|&r| r >= top - 0.001).collect();
    if at_top.len() as f64 >= 0.8 * count as f64 {
        value = at_top.iter().copied().fold(top, f64::min);
    }
    let dense = count as f64 / CLUSTER;
    let sparse = below as f64 / BELOW;
    // The readings are f32: report them as the decimals that were logged (81.91, not
    // 81.91000366210938).
    let logged = |x: f64| sensor_models_core::f32_as_f64(x as f32);
    (count >= 20 && count as f64 >= 0.005 * n as f64 && sparse * 20.0 < dense).then(|| NoReturn {
        value: logged(value),
        top: logged(top),
        count,
        share: count as f64 / n as f64,
    })
}

/// The scan with its max range lowered to `range_max` (kept where the scan's own is smaller,
/// as ROBOTLASER1 lines carry theirs).
///
/// # Errors
/// A `range_max` not above the scan's `range_min`.
pub fn with_range_max(scan: &RangeScan, range_max: f64) -> Result<RangeScan, InvalidValue> {
    let layout = *scan.geometry().layout();
    let geometry = ScanGeometry::new(ScanLayout {
        range_max: range_max.min(layout.range_max),
        ..layout
    })?;
    RangeScan::new(geometry, scan.ranges().to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use sensor_models_core::Pose2;

    fn log(sentinel: Option<(f64, f64)>, share: f64, seed: u64) -> Vec<LoggedScan> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let geometry = ScanGeometry::new(ScanLayout {
            angle_min: -1.5,
            angle_increment: 3.0 / 179.0,
            beam_count: 180,
            range_min: 0.0,
            range_max: 1e6,
            sensor_pose: Pose2::IDENTITY,
        })
        .unwrap();
        (0..200)
            .map(|line| {
                let ranges = (0..180)
                    .map(|_| match sentinel {
                        Some((lo, hi)) if rng.random_range(0.0..1.0) < share => {
                            rng.random_range(lo..=hi) as f32
                        }
                        // Returns spread over the room, thinning out with range.
                        _ => (0.3 + 25.0 * rng.random_range(0.0f64..1.0).powi(2)) as f32,
                    })
                    .collect();
                LoggedScan {
                    line,
                    pose: Pose2::IDENTITY,
                    scan: RangeScan::new(geometry.clone(), ranges).unwrap(),
                    timestamp: 0.0,
                    odometry: None,
                }
            })
            .collect()
    }

    #[test]
    fn each_sentinel_of_the_collection_is_found() {
        for (seed, (lo, hi)) in [(81.83, 81.83), (50.0, 50.0), (51.05, 51.16), (32.77, 32.77)]
            .into_iter()
            .enumerate()
        {
            for share in [0.01, 0.1, 0.4] {
                let scans = log(Some((lo, hi)), share, seed as u64);
                let found = find_no_return(&scans).unwrap_or_else(|| panic!("{lo}: none"));
                assert!((found.value - lo).abs() < 1e-3, "{lo}-{hi}: {found:?}");
                assert!((found.top - hi).abs() < 1e-3, "{lo}-{hi}: {found:?}");
                // Every sentinel reading is a max-range reading at the chosen range.
                let max = found.max_range();
                for s in &scans {
                    let s = with_range_max(&s.scan, max).unwrap();
                    for k in 0..180 {
                        let r = f64::from(s.ranges()[k]);
                        if r >= lo - 1e-4 {
                            assert_eq!(s.reading(k), sensor_models_core::Reading::MaxRange);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn a_log_where_every_beam_returns_has_no_sentinel() {
        assert_eq!(find_no_return(&log(None, 0.0, 7)), None);
        assert_eq!(find_no_return(&[]), None);
    }
}
