//! # sensor-models: the measurement half of the Bayes filter
//!
//! `p(z | x, m)` from *Probabilistic Robotics* (Thrun, Burgard, Fox), chapter 6, as a family of
//! small crates that this umbrella re-exports, each behind a cargo feature of its name:
//!
//! | feature | crate | what |
//! |---|---|---|
//! | `maps` (default) | [`maps`] | poses, ROS grids, occupancy, exact distance fields, landmark maps, map_server I/O |
//!
//! The ray casters, the beam model, the likelihood field and the feature models join as their
//! crates land. `parallel` turns on rayon in every crate that has a parallel path.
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

#[cfg(feature = "maps")]
pub use sensor_models_maps as maps;

/// The types most programs use, in one import.
pub mod prelude {
    #[cfg(feature = "maps")]
    pub use sensor_models_maps::{
        CellState, DistanceField, DistanceOptions, GridGeometry, Landmark, LandmarkMap,
        LoadOptions, MapError, OccupancyGrid, Pose2, load_map, office, save_map, wrap_angle,
    };
}
