//! # sensor-models-beam: the beam model of Table 6.1
//!
//! The physics-based range finder model of *Probabilistic Robotics* (Thrun, Burgard, Fox),
//! section 6.3: four failure modes mixed into one density over a reading `z` given the expected
//! range `z*` that a ray caster (crate `sensor-models-raycast`) computes.
//!
//! - [`BeamParams`]: z_hit, z_short, z_max, z_rand, sigma_hit, lambda_short, max_range,
//!   validated, with [`BeamParams::renormalized`] for weights that do not sum to 1.
//! - [`BeamModel`]: each component and the mixture exactly (the truncated Gaussian's normalizer
//!   from erf, p_short's `1 / (1 - e^(-lambda z*))`, the max-range event, p_rand), and exact
//!   sampling of readings and whole scans.
//! - [`BeamScorer`]: the scan log-likelihood for a pose and for a particle cloud against any
//!   ray caster: by default Table 6.1 evaluated per beam to 1e-4 nats ([`DirectDensity`],
//!   [`Evaluation::Direct`]), or the f64 reference ([`Evaluation::Exact`]), or the faster,
//!   approximate (z*, z) table [`BeamTable`] ([`Evaluation::Table`]);
//!   [`BeamScorer::prepare_scan`] classifies a scan's readings once ([`BeamScan`]), then each
//!   pose costs its ray casts and one density a beam, in bounded memory for any cloud.
//! - [`BeamScanModel`]: the beam model over a caster `C` (owned, boxed, `Arc`-shared or
//!   borrowed) as a `sensor_models_core::ScanModel`, the trait a particle filter calls.
//! - [`learn`]: EM (Table 6.2) with the mixing weights in the E-step and a truncation-aware
//!   M-step; the book's printed variant for comparison ([`EmVariant::Book`]).
//!
//! ## Example
//! ```
//! use sensor_models_beam::{BeamModel, BeamParams, LearnOptions, learn};
//! use rand::SeedableRng;
//!
//! let truth = BeamParams::default();
//! let model = BeamModel::new(truth).unwrap();
//! let mut rng = rand::rngs::StdRng::seed_from_u64(1);
//! let pairs: Vec<[f64; 2]> = (0..20_000)
//!     .map(|i| {
//!         let z_star = 1.0 + 8.0 * (i as f64 / 20_000.0);
//!         [model.sample(z_star, &mut rng), z_star]
//!     })
//!     .collect();
//! let learned = learn(&pairs, 10.0, BeamParams { sigma_hit: 0.5, lambda_short: 0.3, ..truth }, LearnOptions::default()).unwrap();
//! assert!((learned.params.z_hit - truth.z_hit).abs() < 0.03);
//! ```
#![deny(missing_docs)]

mod density;
mod direct;
mod error;
mod fastexp;
mod learn;
mod params;
mod sample;
mod score;
mod table;

pub use density::{BeamModel, Components};
pub use direct::DirectDensity;
pub use error::BeamError;
pub use learn::{
    EmVariant, LearnOptions, Learned, default_starts, learn, learn_from_pairs, pairs_from_scans,
};
pub use params::{BeamParams, MAX_SCALE, MIN_SCALE};
pub use score::{BeamScan, BeamScanModel, BeamScorer, Evaluation};
pub use table::{BeamTable, MAX_TABLE_ENTRIES};
