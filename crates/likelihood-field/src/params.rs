//! The parameters of the likelihood field: [`LikelihoodFieldParams`].

use serde::{Deserialize, Serialize};

use sensor_models_core::{InvalidValue, Validate};

/// The likelihood field's parameters, with nav2_amcl's names (Table 6.3: z_hit, z_rand,
/// sigma_hit; z_max is not needed because max-range readings are skipped).
///
/// JSON: `{"z_hit", "z_rand", "sigma_hit", "max_range"}` and optionally `"distance_cap"`
/// (metres; nav2's `laser_likelihood_max_dist`).
///
/// ```
/// use sensor_models_core::JsonDocument;
/// use sensor_models_likelihood_field::LikelihoodFieldParams;
/// let p = LikelihoodFieldParams::from_json_str(
///     r#"{"z_hit": 0.9, "z_rand": 0.1, "sigma_hit": 0.2, "max_range": 12.0}"#).unwrap();
/// assert_eq!(p.distance_cap, None);
/// assert!(LikelihoodFieldParams { sigma_hit: 0.0, ..p }.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LikelihoodFieldParams {
    /// Weight of the Gaussian around the nearest obstacle.
    pub z_hit: f64,
    /// Weight of random readings, uniform over [0, max_range).
    pub z_rand: f64,
    /// Standard deviation of the Gaussian, metres.
    pub sigma_hit: f64,
    /// The sensor's maximum range, metres: readings at or beyond it are skipped.
    pub max_range: f64,
    /// Distances above this are read as this (metres). `None`: exact distances.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub distance_cap: Option<f64>,
}

impl Default for LikelihoodFieldParams {
    /// nav2_amcl's defaults for z_hit, z_rand, sigma_hit (0.5, 0.5, 0.2), max range 12 m,
    /// no cap.
    fn default() -> Self {
        Self {
            z_hit: 0.5,
            z_rand: 0.5,
            sigma_hit: 0.2,
            max_range: 12.0,
            distance_cap: None,
        }
    }
}

fn bad(field: &'static str, value: f64, reason: &str) -> InvalidValue {
    InvalidValue::new(field, value, reason)
}

impl LikelihoodFieldParams {
    /// Typical parameters at `max_range` (z_hit 0.9, z_rand 0.1, sigma_hit 0.2 m, no cap): the
    /// starting point `sensor-models evaluate` scores the "default" column with.
    pub fn typical(max_range: f64) -> Self {
        Self {
            z_hit: 0.9,
            z_rand: 0.1,
            sigma_hit: 0.2,
            max_range,
            distance_cap: None,
        }
    }

    /// Checks every field: weights finite and >= 0 with `0 < z_hit + z_rand <= 1`,
    /// `sigma_hit` from 1e-6 to 1e6 m, `max_range` from 1e-6 to 1e7 m, a cap (if any) from 0 to 1e7 m, all finite.
    ///
    /// # Errors
    /// The first field out of range, named.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (field, v) in [("z_hit", self.z_hit), ("z_rand", self.z_rand)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(field, v, "must be finite and >= 0"));
            }
        }
        let sum = self.z_hit + self.z_rand;
        if !(sum > 0.0 && sum <= 1.0 + 1e-6) {
            return Err(bad(
                "z_rand",
                self.z_rand,
                &format!("z_hit + z_rand = {sum} must lie in (0, 1]"),
            ));
        }
        InvalidValue::check_range("sigma_hit", self.sigma_hit, 1e-6, 1e6)?;
        InvalidValue::check_range(
            "max_range",
            self.max_range,
            1e-6,
            sensor_models_core::MAX_DISTANCE,
        )?;
        if let Some(c) = self.distance_cap
            && !(0.0..=sensor_models_core::MAX_DISTANCE).contains(&c)
        {
            return Err(bad(
                "distance_cap",
                c,
                "must be finite, from 0 to 10000000 metres",
            ));
        }
        Ok(())
    }

    /// `q(d) = z_hit N(d; 0, sigma_hit^2) + z_rand / max_range`, Table 6.3's per-beam factor.
    #[inline]
    pub fn q(&self, distance: f64) -> f64 {
        let s = self.sigma_hit;
        let n = (-0.5 * (distance / s).powi(2)).exp() / (s * (2.0 * std::f64::consts::PI).sqrt());
        self.z_hit * n + self.z_rand / self.max_range
    }
}

/// The parameters JSON: [`JsonDocument`](sensor_models_core::JsonDocument)'s
/// `from_json_str`, `read` and `to_json_string` (unknown keys refused, every field validated).
impl Validate for LikelihoodFieldParams {
    fn validate(&self) -> Result<(), InvalidValue> {
        LikelihoodFieldParams::validate(self)
    }
}
