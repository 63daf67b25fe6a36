//! One module per command group.

pub mod beam;
mod cached_caster;
pub mod demo;
pub mod evaluate;
pub mod exponent;
pub mod features;
pub mod filter_model;
pub mod likelihood_field;
pub mod localize;
mod localize_output;
mod localize_settings;
mod localize_tuning;
pub mod log;
pub mod map;
pub mod motion;
pub mod raycast;
pub mod reliability;
pub mod serve;
pub mod shared;
pub mod to_bag;
