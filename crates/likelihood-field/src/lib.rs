//! # sensor-models-likelihood-field: Table 6.3 at a table lookup per beam
//!
//! The likelihood field model of *Probabilistic Robotics* (Thrun, Burgard, Fox), Table 6.3: a
//! beam's endpoint is likely when it lies near an obstacle. Per valid reading `z` with endpoint
//! `e`, `q = z_hit N(dist(e); 0, sigma_hit^2) + z_rand / max_range`; a scan's log-likelihood is
//! `sum ln q`. Max-range and invalid readings are skipped.
//!
//! - [`LikelihoodFieldParams`]: z_hit, z_rand, sigma_hit, max_range, optional distance cap.
//! - [`LikelihoodField`]: one table of `ln q` per cell (f32) built from the exact distance field
//!   of the maps crate, so a beam costs a transform, a read and an add;
//!   [`LikelihoodField::prepare_scan`] computes a scan's endpoints once ([`FieldScan`]) and
//!   scores poses without allocating; a `sensor_models_core::ScanModel`; batches of particles
//!   (parallel with the `parallel` feature); unknown space the book's way by default or AMCL's
//!   ([`UnknownSpace`]); nearest-cell or bilinear endpoint lookup ([`EndpointLookup`]).
//! - [`AmclLikelihoodField`]: nav2_amcl's two models reproduced (unnormalized Gaussian, `1 +
//!   sum pz^3`, the product with beam skipping), for users who must match what they had; a
//!   `ScanModel` too ([`AmclAggregation`]).
//!
//! Dependencies: `sensor-models-core` and `sensor-models-maps` only, re-exported as [`core`]
//! and [`maps`]; with `default-features = false`, no image or YAML crate (feature `ros` adds
//! them for map_server files).
//! - [`learn_from_distances`], [`learn_from_scans`]: EM for z_hit, z_rand, sigma_hit.
//!
//! ## Example
//! ```
//! use sensor_models_maps::{office, Pose2};
//! use sensor_models_likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
//! use sensor_models_raycast::{BeamSelection, CasterOptions, ExactCaster, RangeCaster, RangeScan, ScanGeometry, ScanLayout};
//!
//! let map = office();
//! // Simulate a perfect 90-beam scan at the true pose with the exact ray caster...
//! let truth = Pose2::new(6.5, 7.5, 0.3);
//! let geometry = ScanGeometry::new(ScanLayout { angle_min: -3.1, angle_increment: 0.07, beam_count: 90, range_min: 0.05, range_max: 10.0, sensor_pose: Pose2::IDENTITY }).unwrap();
//! let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
//! let beams = BeamSelection::All.indices(90);
//! let mut ranges = vec![0.0; 90];
//! caster.expected_scan(&truth, &geometry, &beams, &mut ranges);
//! let scan = RangeScan::new(geometry, ranges).unwrap();
//! // ...and score it at the truth and 0.3 m off.
//! let params = LikelihoodFieldParams { z_hit: 0.9, z_rand: 0.1, sigma_hit: 0.1, max_range: 10.0, distance_cap: None };
//! let field = LikelihoodField::new(&map.grid, params, FieldOptions::default()).unwrap();
//! let here = field.scan_log_likelihood(&scan, &beams, &truth);
//! let off = field.scan_log_likelihood(&scan, &beams, &Pose2::new(6.8, 7.5, 0.3));
//! assert!(here > off + 10.0);
//! ```
#![deny(missing_docs)]

mod amcl;
mod error;
mod field;
mod lanes;
mod learn;
mod params;

/// The scan types and the [`ScanModel`](sensor_models_core::ScanModel) trait.
pub use sensor_models_core as core;
/// The grids and distance fields the field is built from (`sensor-models-maps`), so that a
/// likelihood-field user needs no other dependency for them.
pub use sensor_models_maps as maps;

pub use amcl::{AmclAggregation, AmclLikelihoodField, AmclScan, BeamSkip};
pub use error::LikelihoodFieldError;
pub use field::{
    AMCL_DEFAULT_DISTANCE_CAP, EndpointLookup, FieldOptions, FieldScan, LikelihoodField,
    UnknownSpace,
};
pub use learn::{
    LearnOptions, Learned, endpoint_distances, learn_from_distances, learn_from_scans,
};
pub use params::LikelihoodFieldParams;
