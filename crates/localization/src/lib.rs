//! # sensor-models-localization: Monte Carlo localization over the measurement trait
//!
//! The filter half that the measurement models of this workspace plug into:
//!
//! - [`ModelSpec`]: one description of a measurement model (its name, caster and parameters,
//!   [`spec::defaults`] for what it leaves out) that every front-end parses into, and
//!   [`ModelSpec::build`] to the model on a map;
//! - [`ParticleFilter`]: Monte Carlo localization (Table 8.2) with the odometry motion model
//!   (Tables 5.5, 5.6), low-variance resampling (Table 4.4), KLD-sampling (Fox 2003), augmented
//!   MCL's recovery (Table 8.3), adaptive annealing and a scan-aware proposal, its update
//!   composed of named steps ([`steps`]);
//! - [`ScanMatcher`], [`Reliability`], [`Relocalization`]: how well the scan agrees with the map
//!   at a pose and where on the whole map it fits best; the probability, reported by every
//!   update, that the estimate is within 0.5 m; and the filter's way back when it is lost;
//! - [`nav2`]: nav2_amcl's parameter file, its `max_beams` rule and convergence test;
//! - [`replay`]: a logged run as a filter sees it: odometry (the log's, or derived from its
//!   poses with documented noise), the laser's mount and rotation centre, and a record per
//!   update.
//!
//! ```
//! use sensor_models_localization::{FilterConfig, ModelKind, ModelSpec, ParticleFilter};
//! use sensor_models_core::{Pose2, ScanGeometry, ScanLayout};
//! use sensor_models_maps::office;
//!
//! let office = office();
//! let model = ModelSpec::new(ModelKind::LikelihoodField, 10.0).build(&office.grid).unwrap();
//! let mut filter = ParticleFilter::gaussian(
//!     FilterConfig::default().with_particles(100),
//!     Pose2::new(6.5, 7.5, 0.0),
//!     [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]],
//!     7,
//! ).unwrap();
//! assert_eq!(filter.poses().len(), 100);
//! let e = filter.estimate();
//! assert!((e.pose.x - 6.5).abs() < 0.1);
//! // One step per odometry reading and scan (here a scan of no returns, which scores nothing).
//! let geometry = ScanGeometry::new(ScanLayout::full_circle(36, 10.0)).unwrap();
//! let scan = sensor_models_core::RangeScan::new(geometry, vec![10.0; 36]).unwrap();
//! let beams: Vec<usize> = (0..36).collect();
//! filter.update_with(&Pose2::new(0.0, 0.0, 0.0), &scan, &beams, &model);
//! ```
#![deny(missing_docs)]

mod anneal;
mod config;
pub mod cut;
mod error;
mod estimate;
mod exponent;
mod filter;
mod free_space;
mod motion;
pub mod motion_learn;
pub mod nav2;
mod refine;
mod reliability;
mod relocalize;
pub mod replay;
mod resample;
mod rotation_centre;
mod scan_matcher;
pub mod spec;
pub mod steps;
pub mod summary;
pub mod tuning;

pub use anneal::{annealing_exponent, conditional_effective_sample_size};
pub use config::{FilterConfig, GLOBAL_ANNEAL_ESS, MotionTail, ResamplePolicy};
pub use error::LocalizationError;
pub use estimate::{Estimate, cloud_converged, estimate_heaviest_cluster, estimate_whole_cloud};
pub use exponent::{ExponentEstimate, ScoreSteps, estimate_likelihood_exponent};
pub use filter::{ParticleFilter, UpdateReport};
pub use free_space::FreeSpace;
pub use motion::{MotionKind, OdometryDelta, OdometryMotionModel};
pub use nav2::NAV2_CONVERGED_DISTANCE;
pub use refine::Refinement;
pub use reliability::{
    CalibrationBin, FLAGGED_BELOW, Reliability, ReliabilityFeatures, calibration_table,
    fit_reliability, recalibrate_reliability, roc_auc,
};
pub use relocalize::Relocalization;
pub use resample::{KldHistogram, kld_bound, low_variance_indices, normal_quantile};
pub use rotation_centre::{RotationCentreEstimate, estimate_rotation_centre};
pub use scan_matcher::{Candidate, MatcherSettings, ScanMatcher};
pub use spec::{FilterModel, ModelKind, ModelSpec};
