//! What a filter calls: [`ScanModel`] (one per map and parameter set) and the [`PreparedScan`]
//! it makes of each scan.
//!
//! # The contract
//! Every implementation in this project is held to it by [`check_scan_model`], and a
//! third-party model can be too.
//!
//! - **Prepare once, score many.** [`ScanModel::prepare`] does the per-scan work (classify the
//!   readings, compute the beam endpoints in the robot frame) once; [`PreparedScan::log_likelihood`]
//!   then scores one robot pose without allocating, and [`PreparedScan::log_likelihoods`] a whole
//!   particle cloud (dynamic dispatch costs one call per batch, not per beam).
//! - **Beams are indices into the scan**, in any order, repeats counted each time. An index
//!   past the scan's last beam panics in `prepare` with a message saying so.
//! - **The value** is `ln p(z | x, m)`, the sum over the chosen beams of each beam's log
//!   density, in f64. Invalid readings (REP 117: NaN, below `range_min`) add nothing; what a
//!   max-range reading adds is the model's to say (the likelihood field skips it, the beam model
//!   adds `ln z_max`). No beams, or only invalid ones, give exactly `0.0`.
//! - **A non-finite pose** (any of x, y, theta NaN or infinite) scores `-inf`: zero weight, which
//!   [`normalize_log_weights`](crate::normalize_log_weights) drops from the cloud.
//! - **Never NaN**: for a finite pose the value is finite or `-inf`.
//! - **Batches agree with single poses** to rounding: `log_likelihoods(poses, out)` writes what
//!   `log_likelihood` gives for each pose.
//! - **Off the map** each model says what a beam scores (in its own docs): the likelihood field
//!   gives an endpoint off the map `ln(1 / max_range)` (the book) or the cap's value (AMCL), the
//!   beam model casts rays that leave the map to max range.
//!
//! # Panics
//! `prepare` panics when a beam index is not a beam of the scan; `log_likelihoods` when `poses`
//! and `out` differ in length. Both are programming errors, not input errors.

use std::sync::Arc;

use crate::pose::Pose2;
use crate::scan::RangeScan;

/// A range-scan measurement model `p(z | x, m)`: the map and the parameters are the model's, the
/// scan is prepared once ([`ScanModel::prepare`]) and scored at many poses.
///
/// ```
/// use sensor_models_core::{Pose2, PreparedScan, RangeScan, ScanGeometry, ScanModel, Reading};
///
/// /// A toy model: every valid reading is 2 m, give or take 0.1 m.
/// struct TwoMetres;
/// struct Prepared(Vec<f32>);
/// impl ScanModel for TwoMetres {
///     fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
///         let valid = beams.iter().filter_map(|&k| match scan.reading(k) {
///             Reading::Valid(z) => Some(z),
///             _ => None,
///         });
///         Box::new(Prepared(valid.collect()))
///     }
/// }
/// impl PreparedScan for Prepared {
///     fn log_likelihood(&self, pose: &Pose2) -> f64 {
///         if !pose.is_finite() {
///             return f64::NEG_INFINITY;
///         }
///         self.0.iter().map(|&z| -0.5 * ((f64::from(z) - 2.0) / 0.1).powi(2)).sum()
///     }
/// }
///
/// let scan = RangeScan::new(ScanGeometry::full_circle(4, 10.0).unwrap(), vec![2.0, 2.1, f32::NAN, 10.0]).unwrap();
/// let score = TwoMetres.scan_log_likelihood(&scan, &[0, 1, 2, 3], &Pose2::IDENTITY);
/// assert!((score + 0.5).abs() < 1e-6);
/// sensor_models_core::check_scan_model(&TwoMetres, &scan, &[Pose2::IDENTITY]).unwrap();
/// ```
pub trait ScanModel: Send + Sync {
    /// Does the per-scan work for beams `beams` of `scan`, once.
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a>;

    /// The log-likelihood of beams `beams` of `scan` at robot pose `pose` (prepares the scan:
    /// use [`ScanModel::prepare`] to score one scan at many poses).
    fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        self.prepare(scan, beams).log_likelihood(pose)
    }

    /// The log-likelihood of beams `beams` of `scan` at every pose, into `out`.
    ///
    /// # Panics
    /// If `poses` and `out` differ in length, or a beam index is not a beam of the scan.
    fn scan_log_likelihoods(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        self.prepare(scan, beams).log_likelihoods(poses, out);
    }
}

/// One scan, prepared by a [`ScanModel`], scored at robot poses.
pub trait PreparedScan: Send + Sync {
    /// `ln p(z | pose, m)`; `-inf` for a non-finite pose, never NaN.
    fn log_likelihood(&self, pose: &Pose2) -> f64;

    /// The log-likelihood at every pose, into `out`. Implementations batch (and parallelize)
    /// where they can.
    ///
    /// # Panics
    /// If `poses` and `out` differ in length.
    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        assert_one_output_per_pose(poses, out);
        for (o, p) in out.iter_mut().zip(poses) {
            *o = self.log_likelihood(p);
        }
    }
}

/// Panics unless `out` has one slot per pose: the check every `log_likelihoods` makes.
///
/// # Panics
/// With a message giving both lengths.
#[inline]
pub fn assert_one_output_per_pose(poses: &[Pose2], out: &[f64]) {
    assert_eq!(
        poses.len(),
        out.len(),
        "log_likelihoods: {} poses but {} outputs",
        poses.len(),
        out.len()
    );
}

/// Panics unless every beam index is a beam of the scan: the check every `prepare` makes.
///
/// # Panics
/// With a message naming the first index that is not a beam of the scan.
#[inline]
pub fn assert_beams_in_scan(scan: &RangeScan, beams: &[usize]) {
    let n = scan.geometry().beam_count();
    if let Some(&k) = beams.iter().find(|&&k| k >= n) {
        panic!("beam index {k} is not a beam of a scan of {n} beams");
    }
}

macro_rules! forward_scan_model {
    ($($wrapper:ty),*) => {$(
        impl<T: ScanModel + ?Sized> ScanModel for $wrapper {
            #[inline]
            fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
                (**self).prepare(scan, beams)
            }
            #[inline]
            fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
                (**self).scan_log_likelihood(scan, beams, pose)
            }
            #[inline]
            fn scan_log_likelihoods(
                &self,
                scan: &RangeScan,
                beams: &[usize],
                poses: &[Pose2],
                out: &mut [f64],
            ) {
                (**self).scan_log_likelihoods(scan, beams, poses, out)
            }
        }
    )*};
}

forward_scan_model!(&T, Box<T>, Arc<T>);

impl<T: PreparedScan + ?Sized> PreparedScan for Box<T> {
    #[inline]
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        (**self).log_likelihood(pose)
    }
    #[inline]
    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        (**self).log_likelihoods(poses, out)
    }
}

impl<T: PreparedScan + ?Sized> PreparedScan for &T {
    #[inline]
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        (**self).log_likelihood(pose)
    }
    #[inline]
    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        (**self).log_likelihoods(poses, out)
    }
}
