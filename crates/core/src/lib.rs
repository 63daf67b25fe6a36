//! # sensor-models-core: the measurement interface at the bottom of sensor-models
//!
//! The small crate every other crate of [sensor-models](../../docs/architecture.md) stands on,
//! and the only one a third-party measurement model (or a filter that takes any model) needs:
//!
//! - [`Pose2`] and [`wrap_angle`]: planar poses in f64 (conversions to nalgebra's `Isometry2`
//!   and glam's `DAffine2` behind the `nalgebra` and `glam` features).
//! - [`ScanLayout`], [`ScanGeometry`], [`RangeScan`], [`Reading`]: sensor_msgs/LaserScan with
//!   REP 117's reading classes (NaN and below `range_min` invalid, `range_max` or `+inf` "no
//!   return"), a sensor mounting pose, and the scan JSON.
//! - [`BeamSelection`]: every k-th beam, or nav2's `max_beams`.
//! - [`ScanModel`] and [`PreparedScan`]: the one trait a particle filter calls, with its
//!   contract written down and checkable ([`check_scan_model`]); forwarding impls for `&T`,
//!   `Box<T>` and `Arc<T>`.
//! - Log-space weights: [`log_sum_exp`], [`normalize_log_weights`], [`effective_sample_size`],
//!   [`add_log_likelihoods`].
//! - Files written so that nothing is lost ([`write_atomically`], [`AtomicFile`]): a temporary
//!   file beside the target, renamed into place only when complete.
//! - The shared errors ([`InvalidValue`], [`JsonError`], [`FileError`]) and JSON reader
//!   ([`parse_json`], [`read_json`], [`Validate`]).
//!
//! Dependencies: serde, serde_json and thiserror (plus nalgebra or glam when asked for).
//!
//! ## Example: a scan from a LaserScan message's fields, scored by a model of your own
//! See [`ScanModel`] for a model written from scratch; the model crates
//! (`sensor-models-likelihood-field`, `sensor-models-beam`) implement it for theirs.
//! ```
//! use sensor_models_core::{BeamSelection, Pose2, RangeScan, ScanGeometry, ScanLayout};
//! let geometry = ScanGeometry::new(ScanLayout {
//!     angle_min: -1.0,
//!     angle_increment: 0.5,
//!     beam_count: 5,
//!     range_min: 0.1,
//!     range_max: 8.0,
//!     sensor_pose: Pose2::new(0.1, 0.0, 0.0),
//! })
//! .unwrap();
//! let scan = RangeScan::new(geometry, vec![1.0, f32::NAN, 8.0, 0.05, 3.0]).unwrap();
//! let beams = BeamSelection::Every(2).indices(5);
//! assert_eq!(beams, [0, 2, 4]);
//! ```
#![deny(missing_docs)]

mod batch;
mod contract;
mod error;
mod files;
mod json;
mod model;
mod pose;
mod scan;
mod selection;
mod sincos;
mod weights;

pub use batch::{PoseChunks, in_pose_chunks};
pub use contract::{ContractViolation, check_scan_model};
pub use error::{FileError, FileErrorKind, InvalidValue, JsonError};
pub use files::{AtomicFile, same_file, write_all_atomically, write_atomically};
pub use json::{JsonDocument, Validate, parse_json, read_json, to_json_string};
pub use model::{PreparedScan, ScanModel, assert_beams_in_scan, assert_one_output_per_pose};
pub use pose::{Pose2, wrap_angle};
pub use scan::{
    MAX_ANGLE, MAX_BEAMS, MAX_DISTANCE, RangeScan, Reading, ScanGeometry, ScanLayout, f32_as_f64,
};
pub use selection::BeamSelection;
pub use sincos::sin_cos;
pub use weights::{add_log_likelihoods, effective_sample_size, log_sum_exp, normalize_log_weights};

/// Builder-style setters for an options struct whose fields are public but which is
/// `#[non_exhaustive]` (so that it cannot be built by a struct literal outside its crate): for
/// each `with_field => field: Type`, a method `with_field(self, value: Type) -> Self`.
///
/// ```
/// #[derive(Default)]
/// #[non_exhaustive]
/// pub struct Options {
///     /// Cells per metre.
///     pub density: f64,
/// }
/// sensor_models_core::option_setters!(Options { with_density => density: f64 });
/// assert_eq!(Options::default().with_density(2.0).density, 2.0);
/// ```
#[macro_export]
macro_rules! option_setters {
    ($options:ty { $($setter:ident => $field:ident: $type:ty),* $(,)? }) => {
        impl $options {
            $(
                #[doc = concat!("These options with `", stringify!($field), "` set to `value`.")]
                #[must_use]
                pub fn $setter(mut self, value: $type) -> Self {
                    self.$field = value;
                    self
                }
            )*
        }
    };
}
