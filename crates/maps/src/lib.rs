//! # sensor-models-maps: the world the sensor models look at
//!
//! The map crate of sensor-models, just above `sensor-models-core`: everything a measurement
//! model `p(z | x, m)` needs to know about `m`.
//!
//! - [`Pose2`] and [`wrap_angle`], re-exported from `sensor-models-core` (conversions to
//!   nalgebra's `Isometry2` and glam's `DAffine2` with the `nalgebra` and `glam` features, on by
//!   default).
//! - [`GridGeometry`]: the ROS grid convention. `origin` is the world pose of the lower-left
//!   corner of cell (0, 0) (its yaw may be non-zero); row 0 is the bottom row;
//!   `index = row * width + col`.
//! - [`OccupancyGrid`]: nav_msgs/OccupancyGrid cells (-1 unknown, 0..=100), classified by
//!   [`CellState`] (occupied when >= 65).
//! - [`DistanceField`]: the exact Euclidean distance transform (Felzenszwalb & Huttenlocher) in
//!   metres, linear time, optionally capped; parallel with the `parallel` feature.
//! - [`LandmarkMap`]: point landmarks with ids and signatures.
//! - ROS map_server I/O (`read_ros_map`, `write_ros_map`; feature `ros`, on by default) with
//!   nav2's exact pixel rules, the map JSON ([`parse_map_json`], [`map_json_string`]), and [`load_map`] / [`save_map`] by
//!   extension.
//! - [`office`]: the built-in 20 m x 15 m office floor with pillars and an unknown region.
//!
//! Errors are one [`MapError`] enum naming the file and the field at fault; no function panics on
//! bad input, and grids above [`DEFAULT_MAX_CELLS`] are refused before anything is allocated.
//!
//! ## Example
//! ```
//! use sensor_models_maps::{office, DistanceField, Pose2};
//!
//! let map = office();
//! let field = DistanceField::new(&map.grid);
//! // A robot in the corridor, and a point 1 m ahead of it.
//! let robot = Pose2::new(6.5, 7.5, 0.0);
//! let [x, y] = robot.transform_point([1.0, 0.0]);
//! let d = field.at_world(x, y).unwrap();
//! assert!(d > 0.5 && d < 1.1, "{d}"); // the corridor walls are about 0.9 m away
//! println!("{:?}", map.grid.counts());
//! ```
#![deny(missing_docs)]

mod builtin;
mod distance;
mod error;
mod fields;
mod grid;
mod io;
mod json;
mod landmarks;
mod occupancy;
#[cfg(feature = "ros")]
mod ros;

pub use builtin::{OFFICE_START_POSE, OfficeMap, office};
pub use distance::{DistanceField, DistanceOptions};
pub use error::MapError;
pub use fields::LoadOptions;
pub use grid::{DEFAULT_MAX_CELLS, GeometryError, GridGeometry, MAX_RESOLUTION, MIN_RESOLUTION};
pub use io::{load_map, save_map};
pub use json::{map_json_string, parse_map_json};
pub use landmarks::{Landmark, LandmarkMap, LineLandmark};
pub use occupancy::{
    CellCounts, CellState, FREE, OCCUPIED, OCCUPIED_THRESHOLD, OccupancyGrid, UNKNOWN,
};
#[cfg(feature = "ros")]
pub use ros::{
    MapMode, MapYaml, YAML_KEYS, decode_map_image, grid_from_image, map_picture, parse_map_yaml,
    read_ros_map, ros_image_path, write_ros_map,
};
pub use sensor_models_core::{Pose2, wrap_angle};
