//! Table 6.1 of *Probabilistic Robotics*, exactly: [`BeamModel`].

use crate::error::BeamError;
use crate::params::BeamParams;

const SQRT_2: f64 = std::f64::consts::SQRT_2;
const INV_SQRT_2PI: f64 = 0.398_942_280_401_432_7;

/// The standard normal CDF.
#[inline]
pub(crate) fn phi_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / SQRT_2)
}

/// The standard normal density.
#[inline]
pub(crate) fn phi_pdf(x: f64) -> f64 {
    INV_SQRT_2PI * (-0.5 * x * x).exp()
}

/// The four weighted components of the density at one reading.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Components {
    /// `z_hit p_hit(z)`.
    pub hit: f64,
    /// `z_short p_short(z)`.
    pub short: f64,
    /// `z_max` when `z >= max_range`, else 0 (a probability, not a density).
    pub max: f64,
    /// `z_rand / max_range` on `[0, max_range)`.
    pub rand: f64,
}

impl Components {
    /// Their sum: the density of a reading below max range, or the probability of a max-range
    /// reading.
    #[inline]
    pub fn total(&self) -> f64 {
        self.hit + self.short + self.max + self.rand
    }
}

/// The beam model of one sensor (Table 6.1): for a reading `z` and the expected range `z*`,
///
/// - `p_hit = eta N(z; z*, sigma_hit^2)` on `[0, max_range]`, `eta` the inverse of the Gaussian's
///   mass on that interval (from erf);
/// - `p_short = eta lambda e^(-lambda z)` on `[0, z*]`, `eta = 1 / (1 - e^(-lambda z*))`; 0 where
///   `z* = 0`;
/// - `p_max`: the event `z >= max_range`;
/// - `p_rand = 1 / max_range` on `[0, max_range)`;
///
/// mixed with weights z_hit, z_short, z_max, z_rand. **Departure from the book's listing**: a
/// max-range reading is a discrete event of probability `z_max` (the continuous components
/// put no mass at a single point), not `z_max` plus density values; readings below max range
/// get the continuous density. So `integral_0^max p dz + z_max = 1` for every `z* > 0`
/// (`1 - z_short` at `z* = 0`, where p_short vanishes: docs/models.md).
///
/// ```
/// use sensor_models_beam::{BeamModel, BeamParams};
/// let model = BeamModel::new(BeamParams::default()).unwrap();
/// let at_wall = model.density(5.0, 5.0);
/// let short = model.density(2.0, 5.0);
/// assert!(at_wall > 10.0 * short);
/// assert_eq!(model.density(10.0, 5.0), 0.05); // a max-range reading: z_max
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamModel {
    params: BeamParams,
}

impl BeamModel {
    /// The model of validated parameters.
    ///
    /// # Errors
    /// A parameter out of range ([`BeamParams::validate`](crate::BeamParams::validate)).
    pub fn new(params: BeamParams) -> Result<Self, BeamError> {
        params.validate()?;
        Ok(Self { params })
    }

    /// The parameters.
    #[inline]
    pub fn params(&self) -> &BeamParams {
        &self.params
    }

    /// `1 / integral_0^max N(u; z*, sigma^2) du`.
    #[inline]
    pub fn hit_normalizer(&self, z_star: f64) -> f64 {
        let s = self.params.sigma_hit;
        let mass = phi_cdf((self.params.max_range - z_star) / s) - phi_cdf(-z_star / s);
        if mass > 0.0 { 1.0 / mass } else { 0.0 }
    }

    /// `p_hit(z | z*)` (unweighted).
    #[inline]
    pub fn p_hit(&self, z: f64, z_star: f64) -> f64 {
        let p = &self.params;
        if !(0.0..=p.max_range).contains(&z) {
            return 0.0;
        }
        let s = p.sigma_hit;
        self.hit_normalizer(z_star) * phi_pdf((z - z_star) / s) / s
    }

    /// `p_short(z | z*)` (unweighted): 0 outside `[0, z*]` and where `z* = 0`.
    #[inline]
    pub fn p_short(&self, z: f64, z_star: f64) -> f64 {
        let l = self.params.lambda_short;
        if z_star <= 0.0 || !(0.0..=z_star).contains(&z) {
            return 0.0;
        }
        // 1 - e^(-l z*) without cancellation for small l z*.
        l * (-l * z).exp() / -(-l * z_star).exp_m1()
    }

    /// The weighted components at reading `z` for expected range `z*` (clamped to
    /// `[0, max_range]`).
    pub fn components(&self, z: f64, z_star: f64) -> Components {
        let p = &self.params;
        let z_star = z_star.clamp(0.0, p.max_range);
        if z >= p.max_range {
            return Components {
                max: p.z_max,
                ..Components::default()
            };
        }
        if z < 0.0 || z.is_nan() {
            return Components::default();
        }
        Components {
            hit: p.z_hit * self.p_hit(z, z_star),
            short: p.z_short * self.p_short(z, z_star),
            max: 0.0,
            rand: p.z_rand / p.max_range,
        }
    }

    /// `p(z | z*)`: the density of a reading below max range, the probability `z_max` of a
    /// max-range reading; 0 for a negative or NaN reading.
    #[inline]
    pub fn density(&self, z: f64, z_star: f64) -> f64 {
        self.components(z, z_star).total()
    }

    /// `ln p(z | z*)`.
    #[inline]
    pub fn log_density(&self, z: f64, z_star: f64) -> f64 {
        self.density(z, z_star).ln()
    }
}
