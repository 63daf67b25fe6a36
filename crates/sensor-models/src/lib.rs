//! # sensor-models: the measurement half of the Bayes filter
//!
//! `p(z | x, m)` from *Probabilistic Robotics* (Thrun, Burgard, Fox), chapter 6, as a family of
//! small crates that this umbrella re-exports, each behind a cargo feature of its name:
//!
//! | feature | crate | what |
//! |---|---|---|
//! | (always) | [`core`] | poses, scans (REP 117), [`ScanModel`] and its contract, log-space weights |
//! | `maps` (default) | [`maps`] | poses, ROS grids, occupancy, exact distance fields, landmark maps, map_server I/O |
//! | `raycast` (default) | [`raycast`] | laser scans (REP 117), CARMEN logs, six range casters behind one trait |
//! | `beam` (default) | [`beam`] | Table 6.1 exactly, sampling, EM (Table 6.2 with the mixing weights), (z*, z) tables |
//! | `likelihood-field` (default) | [`likelihood_field`] | Table 6.3 at a table lookup per beam, nav2 compatibility, EM |
//! | `features` (default) | [`features`] | landmarks (Tables 6.4, 6.5), Jacobians, data association (ML, NN, GNN, JCBB) |
//! | `localization` (default) | [`localization`] | Monte Carlo localization on [`ScanModel`]: the model spec, the particle filter, nav2 compatibility, log replay |
//!
//! More features: `nav2` (default: nav2's amcl YAML), `ros` (default: ROS map_server YAML and images), `gzip` (default: gzipped
//! CARMEN logs), `nalgebra` and `glam` (default: Pose2 conversions), and `parallel` (rayon in
//! every crate that has a parallel path).
//!
//! Beside them: [`ScanModel`], the one trait a particle filter calls for a range scan
//! (implemented by the likelihood field, nav2's likelihood fields, and the beam model over any
//! caster, [`BeamScanModel`]; the contract is in `sensor_models_core`'s docs and
//! [`check_scan_model`] checks it), and the log-space weight arithmetic that keeps a filter healthy:
//! [`add_log_likelihoods`] (with a tempering exponent), [`normalize_log_weights`] (log-sum-exp),
//! [`effective_sample_size`]. `examples/mcl.rs` is a complete Monte Carlo localization loop.
//!
//! ## Example
//! ```
//! use sensor_models::prelude::*;
//!
//! let office = office();
//! let field = DistanceField::new(&office.grid);
//! assert_eq!(field.geometry().width(), 400);
//! ```
#![deny(missing_docs)]

#[cfg(feature = "beam")]
pub use sensor_models_beam as beam;
#[cfg(feature = "features")]
pub use sensor_models_features as features;
#[cfg(feature = "likelihood-field")]
pub use sensor_models_likelihood_field as likelihood_field;
#[cfg(feature = "maps")]
pub use sensor_models_maps as maps;
#[cfg(feature = "raycast")]
pub use sensor_models_raycast as raycast;
#[cfg(feature = "rosbag")]
pub use sensor_models_rosbag as rosbag;

#[cfg(feature = "beam")]
pub use sensor_models_beam::BeamScanModel;
pub use sensor_models_core as core;

/// The measurement interface and the log-space weight arithmetic, from `sensor-models-core`.
pub use sensor_models_core::{
    PreparedScan, ScanModel, add_log_likelihoods, check_scan_model, effective_sample_size,
    log_sum_exp, normalize_log_weights,
};
#[cfg(feature = "localization")]
pub use sensor_models_localization as localization;

/// The types most programs use, in one import.
pub mod prelude {
    #[cfg(feature = "beam")]
    pub use sensor_models_beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
    pub use sensor_models_core::{
        BeamSelection, JsonDocument, Pose2, PreparedScan, RangeScan, Reading, ScanGeometry,
        ScanLayout, ScanModel, add_log_likelihoods, effective_sample_size, log_sum_exp,
        normalize_log_weights, wrap_angle,
    };
    #[cfg(feature = "features")]
    pub use sensor_models_features::{
        AssociationMethod, AssociationOptions, FeatureModel, LandmarkParams, Measurement, associate,
    };
    #[cfg(feature = "likelihood-field")]
    pub use sensor_models_likelihood_field::{
        AmclAggregation, AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams,
        UnknownSpace,
    };
    #[cfg(feature = "maps")]
    pub use sensor_models_maps::{
        CellState, DistanceField, DistanceOptions, GridGeometry, Landmark, LandmarkMap,
        LoadOptions, MapError, OccupancyGrid, load_map, office, save_map,
    };
    #[cfg(feature = "raycast")]
    pub use sensor_models_raycast::{
        CastGrid, CasterKind, CasterOptions, ExactCaster, RangeCaster, UnknownCells, build_caster,
    };
}
