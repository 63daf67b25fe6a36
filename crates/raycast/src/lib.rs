//! # sensor-models-raycast: where the beams would land
//!
//! The beam model of *Probabilistic Robotics* (Table 6.1) needs, for every beam of every
//! particle, the range `z*` that a perfect sensor would report. This crate computes it, and
//! describes the scans it is compared against.
//!
//! - [`ScanGeometry`], [`RangeScan`], [`Reading`]: sensor_msgs/LaserScan with REP 117's reading
//!   classes (NaN and `< range_min` invalid, `>= range_max` or `+inf` "no return"), a sensor
//!   mounting pose, beam angles and endpoints, and the scan JSON (re-exported from
//!   `sensor-models-core`, where they live).
//! - [`read_carmen`]: CARMEN logs (`FLASER`, `ROBOTLASER1`) with corrected poses, gzipped
//!   (every member; feature `gzip`, on by default) or not.
//! - [`find_no_return`]: a log's no-return value (81.83 m, 50.0 m, 51.1 m, 32.77 m on the logs
//!   of the CARMEN collection), found from its readings, and [`with_range_max`].
//! - [`build_map`]: occupancy grids from scans at known poses (log-odds, free space along each
//!   beam, max-range beams cleared up to a limit).
//! - [`BeamSelection`]: every k-th beam, or nav2's `max_beams` (guarded where nav2 loops forever).
//! - [`RangeCaster`]: the one trait (`Send + Sync`) over every caster: one ray, a batch, the
//!   expected scan of a pose, many poses at once (parallel with the `parallel` feature), max
//!   range and memory.
//! - The casters, all over a [`CastGrid`] (one obstacle byte per cell, unknown cells free by
//!   default or occupied on request, [`UnknownCells`]):
//!
//! | caster | method | error vs exact |
//! |---|---|---|
//! | [`ExactCaster`] (`dda`) | Amanatides & Woo grid traversal | the reference |
//! | [`BresenhamCaster`] | integer line walk | under a cell, typically |
//! | [`MarchingCaster`] | sphere tracing on the exact EDT, exact finish | none (rounding) |
//! | [`CddtCaster`] (plain, pruned) | Walsh & Karaman's compressed directional DT | heading bins, half-cell lanes |
//! | [`LookupTableCaster`] | u16 table over (cell, heading bin) | cell centre, bins, quantum |
//!
//! Every range is clamped to max range. A ray that leaves the map, starts off it, or has a
//! non-finite pose returns max range.
//!
//! ## Example
//! ```
//! use sensor_models_maps::{office, Pose2};
//! use sensor_models_raycast::{
//!     BeamSelection, CasterOptions, ExactCaster, RangeCaster, ScanGeometry, ScanLayout,
//! };
//!
//! let map = office();
//! let caster = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).unwrap();
//! let scan = ScanGeometry::new(ScanLayout {
//!     sensor_pose: Pose2::new(0.1, 0.0, 0.0),
//!     ..ScanLayout::full_circle(62, 10.0)
//! })
//! .unwrap();
//! let beams = BeamSelection::Every(2).indices(scan.beam_count());
//! let mut ranges = vec![0.0; beams.len()];
//! caster.expected_scan(&Pose2::new(6.5, 7.5, 0.0), &scan, &beams, &mut ranges);
//! assert!(ranges.iter().all(|&r| r > 0.0 && r <= 10.0));
//! ```
#![deny(missing_docs)]

mod batch;
mod bresenham;
mod carmen;
mod caster;
mod cddt;
mod dda;
mod error;
mod lut;
mod mapping;
mod marching;
mod method;
mod prefetch;
mod sentinel;

pub use bresenham::BresenhamCaster;
pub use carmen::{CarmenOptions, DEFAULT_MAX_LOG_BYTES, LoggedScan, parse_carmen, read_carmen};
pub use caster::{CastGrid, GridRay, MAX_RANGE_CELLS, RangeCaster, UnknownCells};
pub use cddt::{CddtCaster, DEFAULT_HEADING_BINS};
pub use dda::ExactCaster;
pub use error::RaycastError;
pub use lut::{DEFAULT_LUT_BUDGET, LookupTableCaster};
pub use mapping::{MapBuildOptions, build_map};
pub use marching::MarchingCaster;
pub use method::{CasterKind, CasterOptions, build_caster};
pub use sentinel::{NoReturn, find_no_return, with_range_max};
// The scan types live in the bottom crate; re-exported so that a caster user needs one import.
pub use sensor_models_core::{
    BeamSelection, MAX_BEAMS, Pose2, RangeScan, Reading, ScanGeometry, ScanLayout,
};
