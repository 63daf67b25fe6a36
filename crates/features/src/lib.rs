//! # sensor-models-features: landmarks, Tables 6.4 and 6.5
//!
//! The feature-based side of *Probabilistic Robotics*, chapter 6, and what EKF localization and
//! SLAM (chapters 7 and 10) take from it.
//!
//! - [`FeatureModel`]: range-bearing-signature measurements of a [`LandmarkMap`](sensor_models_maps::LandmarkMap)
//!   (`sensor_models_maps`) from a sensor mounted on the robot; expected measurement, likelihood
//!   and its log (Table 6.4), innovations with wrapped bearings, Jacobians with respect to the
//!   pose and the landmark, `S = H P H^T + Q`, Mahalanobis distances ([`mahalanobis_squared`]),
//!   chi-square gates ([`chi_square_quantile`]).
//! - Sampling: poses consistent with one measurement (Table 6.5, [`FeatureModel::sample_pose`])
//!   and measurements of the visible landmarks ([`FeatureModel::sample_measurements`]).
//! - [`extract`]: landmarks from raw scans: segments at range jumps, circles (algebraic fit,
//!   geometric refinement, the diameter as signature) and line segments (split-and-merge), with
//!   covariances.
//! - [`associate`]: maximum likelihood, gated nearest neighbour, global nearest neighbour
//!   (Hungarian), and JCBB with the joint test at every node (relinearized by default, gated at
//!   99.9%: [`DEFAULT_JOINT_GATE`]).
//! - Partial sensors: [`RangeOnlyModel`] (radio and UWB beacons: a bias and an outlier
//!   component, learned robustly by [`learn_range_only`]) and [`BearingOnlyModel`] (markers
//!   seen by a camera), each with its likelihood, pose Jacobian and pose sampler.
//! - Lines as landmarks: [`LineModel`] (a wall's expected `(rho, alpha)` from a pose, its
//!   Jacobian, the likelihood of an extracted segment) and [`associate_lines`].
//!
//! ## Example
//! ```
//! use nalgebra::Matrix3;
//! use rand::SeedableRng;
//! use sensor_models_features::{associate, AssociationMethod, AssociationOptions, FeatureModel, LandmarkParams};
//! use sensor_models_maps::{office, Pose2};
//!
//! let pillars = office().pillars;
//! let model = FeatureModel::new(LandmarkParams { sigma_range: 0.05, sigma_bearing: 0.02, sigma_signature: 0.02 }, Pose2::IDENTITY).unwrap();
//! let truth = Pose2::new(6.5, 7.5, 0.0);
//! let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! let seen = model.sample_measurements(&pillars, &truth, std::f64::consts::TAU, 8.0, &mut rng);
//! let z: Vec<_> = seen.iter().map(|(_, z)| *z).collect();
//! let options = AssociationOptions::default().with_method(AssociationMethod::Jcbb).with_pose_covariance(Matrix3::from_diagonal_element(0.01));
//! let found = associate(&model, &pillars, &truth, &z, &options);
//! for ((id, _), got) in seen.iter().zip(&found.correspondences) {
//!     assert_eq!(Some(*id), *got);
//! }
//! ```
#![deny(missing_docs)]

mod association;
mod bayes;
mod bearing_only;
mod chi2;
mod error;
mod extract;
mod jcbb;
mod lines;
mod model;
mod range_only;
mod relinearize;
mod sample;

pub use association::{
    Association, AssociationMethod, AssociationOptions, DEFAULT_JOINT_GATE, JointTest, associate,
};
pub use bayes::{Clutter, Posterior, bayes_association};
pub use bearing_only::BearingOnlyModel;
pub use chi2::{chi_square_cdf, chi_square_quantile};
pub use error::FeatureError;
pub use extract::{
    CircleLandmark, ExtractOptions, Extracted, LineSegment, ScanPoints, extract, segments,
};
pub use lines::{LineMeasurement, LineModel, associate_lines};
pub use model::{FeatureModel, LandmarkParams, Measurement, mahalanobis_squared};
pub use range_only::{RangeOnlyFit, RangeOnlyModel, RangeOnlyParams, learn_range_only};
