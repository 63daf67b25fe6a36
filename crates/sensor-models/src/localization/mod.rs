//! Monte Carlo localization on the measurement trait: the odometry motion model (Tables 5.5,
//! 5.6), low-variance resampling (Table 4.4), KLD-sampling (Fox 2003), augmented MCL's recovery
//! (Table 8.3), nav2's estimate and adaptive annealing for global localization, in a [`ParticleFilter`] that takes any
//! [`ScanModel`](sensor_models_core::ScanModel).
//!
//! ```
//! use sensor_models::localization::{FilterConfig, ParticleFilter};
//! use sensor_models::core::Pose2;
//! let filter = ParticleFilter::gaussian(
//!     FilterConfig::default().with_particles(100),
//!     Pose2::new(6.5, 7.5, 0.0),
//!     [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]],
//!     7,
//! ).unwrap();
//! assert_eq!(filter.poses().len(), 100);
//! let e = filter.estimate();
//! assert!((e.pose.x - 6.5).abs() < 0.1);
//! ```

mod anneal;
mod estimate;
mod exponent;
mod filter;
mod motion;
mod refine;
mod resample;
mod rotation_centre;

pub use anneal::{annealing_exponent, conditional_effective_sample_size};
pub use estimate::{Estimate, cloud_converged, estimate_heaviest_cluster, estimate_whole_cloud};
pub use exponent::{ExponentEstimate, ScoreSteps, estimate_likelihood_exponent};
pub use filter::{FilterConfig, FreeSpace, ParticleFilter, ResamplePolicy, UpdateReport};
pub use motion::{MotionKind, OdometryDelta, OdometryMotionModel};
pub use refine::Refinement;
pub use resample::{KldHistogram, kld_bound, low_variance_indices, normal_quantile};
pub use rotation_centre::{RotationCentreEstimate, estimate_rotation_centre};
