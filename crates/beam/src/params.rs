//! The beam model's parameters: [`BeamParams`].

use serde::{Deserialize, Serialize};

use sensor_models_core::{InvalidValue, Validate};

/// The intrinsic parameters of the beam model (Table 6.1), with the book's and nav2's names;
/// `max_range` is the sensor's range (the book's `z_max` as a distance).
///
/// JSON: `{"z_hit", "z_short", "z_max", "z_rand", "sigma_hit", "lambda_short", "max_range"}`.
///
/// ```
/// use sensor_models_beam::BeamParams;
/// // nav2's defaults sum to 1.1: refused until renormalized on purpose.
/// let nav2 = BeamParams::nav2_defaults(12.0);
/// assert!(nav2.validate().is_err());
/// let fixed = nav2.renormalized();
/// assert!(fixed.validate().is_ok());
/// assert!((fixed.z_hit - 0.5 / 1.1).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamParams {
    /// Weight of the correct range with local noise.
    pub z_hit: f64,
    /// Weight of unexpected objects (short readings).
    pub z_short: f64,
    /// Weight of max-range failures.
    pub z_max: f64,
    /// Weight of random measurements.
    pub z_rand: f64,
    /// Standard deviation of the hit Gaussian, metres.
    pub sigma_hit: f64,
    /// Rate of the short exponential, 1/metres.
    pub lambda_short: f64,
    /// The sensor's maximum range, metres.
    pub max_range: f64,
}

/// The smallest sigma_hit, lambda_short and max_range accepted (a micrometre, a micro-inverse
/// metre).
pub const MIN_SCALE: f64 = 1e-6;
/// The largest sigma_hit and lambda_short accepted.
pub const MAX_SCALE: f64 = 1e6;

impl Default for BeamParams {
    /// Typical laser weights (as in the book's Fig. 6.3 discussion), 10 m range.
    fn default() -> Self {
        Self {
            z_hit: 0.8,
            z_short: 0.1,
            z_max: 0.05,
            z_rand: 0.05,
            sigma_hit: 0.1,
            lambda_short: 1.0,
            max_range: 10.0,
        }
    }
}

fn bad(field: &'static str, value: f64, reason: &str) -> InvalidValue {
    InvalidValue::new(field, value, reason)
}

impl BeamParams {
    /// nav2_amcl's defaults for the beam model (z_hit 0.5, z_short 0.05, z_max 0.05, z_rand 0.5,
    /// sigma_hit 0.2, lambda_short 0.1) at `max_range`: the weights sum to 1.1, so this does
    /// not validate until [`BeamParams::renormalized`].
    pub fn nav2_defaults(max_range: f64) -> Self {
        Self {
            z_hit: 0.5,
            z_short: 0.05,
            z_max: 0.05,
            z_rand: 0.5,
            sigma_hit: 0.2,
            lambda_short: 0.1,
            max_range,
        }
    }

    /// Typical laser parameters at `max_range` (z_hit 0.8, z_short 0.1, z_max 0.05, z_rand 0.05,
    /// sigma_hit 0.2 m, lambda_short 0.1): the starting point `sensor-models evaluate` scores
    /// every model's "default" column with, beside the parameters it learns.
    pub fn typical(max_range: f64) -> Self {
        Self {
            z_hit: 0.8,
            z_short: 0.1,
            z_max: 0.05,
            z_rand: 0.05,
            sigma_hit: 0.2,
            lambda_short: 0.1,
            max_range,
        }
    }

    /// The four mixing weights in order hit, short, max, rand.
    pub fn weights(&self) -> [f64; 4] {
        [self.z_hit, self.z_short, self.z_max, self.z_rand]
    }

    /// Checks every field: weights finite, >= 0 and summing to 1 within 1e-6; sigma_hit
    /// (metres) and lambda_short (per metre) from [`MIN_SCALE`] to [`MAX_SCALE`]; max_range from
    /// [`MIN_SCALE`] to [`sensor_models_core::MAX_DISTANCE`] metres. Outside these ranges the
    /// model's numbers stop being meaningful in f64 (a sigma of 1e-300 overflows the density).
    ///
    /// # Errors
    /// The first field out of range, named.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let names = ["z_hit", "z_short", "z_max", "z_rand"];
        for (name, w) in names.into_iter().zip(self.weights()) {
            if !(w.is_finite() && w >= 0.0) {
                return Err(bad(name, w, "must be finite and >= 0"));
            }
        }
        let sum: f64 = self.weights().iter().sum();
        if (sum - 1.0).abs() > 1e-6 {
            return Err(bad(
                "z_rand",
                self.z_rand,
                &format!("the four weights sum to {sum}, not 1 (renormalize them on purpose)"),
            ));
        }
        InvalidValue::check_range("sigma_hit", self.sigma_hit, MIN_SCALE, MAX_SCALE)?;
        InvalidValue::check_range("lambda_short", self.lambda_short, MIN_SCALE, MAX_SCALE)?;
        InvalidValue::check_range(
            "max_range",
            self.max_range,
            MIN_SCALE,
            sensor_models_core::MAX_DISTANCE,
        )?;
        Ok(())
    }

    /// The same parameters with the four weights divided by their sum (nav2's defaults sum to
    /// 1.1). Call it on purpose; [`BeamParams::validate`] refuses weights that do not sum to 1.
    pub fn renormalized(&self) -> Self {
        let sum: f64 = self.weights().iter().sum();
        if !(sum > 0.0 && sum.is_finite()) {
            return *self;
        }
        Self {
            z_hit: self.z_hit / sum,
            z_short: self.z_short / sum,
            z_max: self.z_max / sum,
            z_rand: self.z_rand / sum,
            ..*self
        }
    }
}

/// The parameters JSON: [`JsonDocument`](sensor_models_core::JsonDocument)'s
/// `from_json_str`, `read` and `to_json_string` (unknown keys refused, every field validated).
impl Validate for BeamParams {
    fn validate(&self) -> Result<(), InvalidValue> {
        BeamParams::validate(self)
    }
}
