//! Range-only landmarks: radio or UWB beacons that report a distance and nothing else (the CMU
//! Plaza data sets). A variant of Table 6.4 with the bearing and signature rows dropped, a
//! learned bias, and a uniform outlier component; Table 6.5's idea carries over: one range
//! places the sensor on a circle around the beacon, heading free.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use sensor_models_core::{InvalidValue, Pose2, wrap_angle};
use sensor_models_maps::Landmark;

use crate::error::FeatureError;

/// The parameters of a range-only sensor: `z = |m - s| + bias + N(0, sigma^2)` with
/// probability `1 - outlier`, else uniform on `[0, max_range)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RangeOnlyParams {
    /// Standard deviation of the range, metres.
    pub sigma_range: f64,
    /// The systematic error added to every true range, metres.
    #[serde(default)]
    pub bias: f64,
    /// The share of readings that are outliers, uniform over `[0, max_range)`, in `[0, 1)`.
    #[serde(default)]
    pub outlier: f64,
    /// The largest range the sensor reports, metres (the outliers' support).
    pub max_range: f64,
}

impl RangeOnlyParams {
    /// Every value finite and in range.
    ///
    /// # Errors
    /// The first that is not.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        InvalidValue::check_range("sigma_range", self.sigma_range, 1e-9, 1e9)?;
        InvalidValue::check_range("bias", self.bias, -1e9, 1e9)?;
        InvalidValue::check_range("outlier", self.outlier, 0.0, 1.0 - 1e-12)?;
        InvalidValue::check_range("max_range", self.max_range, 1e-9, 1e9)?;
        Ok(())
    }
}

/// A range-only landmark sensor mounted on the robot.
///
/// ```
/// use sensor_models_features::{RangeOnlyModel, RangeOnlyParams};
/// use sensor_models_maps::{Landmark, Pose2};
/// let beacon = Landmark { id: 0, x: 3.0, y: 4.0, signature: 0.0 };
/// let model = RangeOnlyModel::new(RangeOnlyParams { sigma_range: 0.3, bias: 0.0, outlier: 0.0, max_range: 100.0 }, Pose2::IDENTITY).unwrap();
/// assert!((model.expected(&Pose2::IDENTITY, &beacon) - 5.0).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeOnlyModel {
    params: RangeOnlyParams,
    sensor_pose: Pose2,
}

impl RangeOnlyModel {
    /// A model with validated parameters and the sensor's mounting pose on the robot.
    ///
    /// # Errors
    /// A parameter out of range.
    pub fn new(params: RangeOnlyParams, sensor_pose: Pose2) -> Result<Self, FeatureError> {
        params.validate()?;
        Ok(Self {
            params,
            sensor_pose,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &RangeOnlyParams {
        &self.params
    }

    /// The noise-free, unbiased range from robot pose `pose` to `landmark`.
    pub fn expected(&self, pose: &Pose2, landmark: &Landmark) -> f64 {
        let s = pose.compose(&self.sensor_pose);
        (landmark.x - s.x).hypot(landmark.y - s.y)
    }

    /// `ln p(z | pose, landmark)`: `ln((1 - outlier) N(z; r + bias, sigma^2) + outlier /
    /// max_range)`, the outlier term only on `[0, max_range)`. A density over `z`.
    pub fn log_likelihood(&self, z: f64, pose: &Pose2, landmark: &Landmark) -> f64 {
        let p = &self.params;
        let e = z - self.expected(pose, landmark) - p.bias;
        let gauss = (-0.5 * (e / p.sigma_range).powi(2)).exp()
            / (p.sigma_range * (2.0 * std::f64::consts::PI).sqrt());
        let uniform = if (0.0..p.max_range).contains(&z) {
            p.outlier / p.max_range
        } else {
            0.0
        };
        let mix = (1.0 - p.outlier) * gauss + uniform;
        if mix > 0.0 {
            mix.ln()
        } else {
            // Far in the Gaussian's tail with no outlier mass: the Gaussian's own log.
            (1.0 - p.outlier).ln()
                - 0.5 * (e / p.sigma_range).powi(2)
                - (p.sigma_range * (2.0 * std::f64::consts::PI).sqrt()).ln()
        }
    }

    /// `d r / d (x, y, theta)`: the range's Jacobian with respect to the robot pose (the
    /// sensor offset included).
    pub fn jacobian_pose(&self, pose: &Pose2, landmark: &Landmark) -> [f64; 3] {
        let s = pose.compose(&self.sensor_pose);
        let (dx, dy) = (landmark.x - s.x, landmark.y - s.y);
        let r = dx.hypot(dy).max(f64::MIN_POSITIVE);
        let (st, ct) = pose.theta.sin_cos();
        let (ox, oy) = (self.sensor_pose.x, self.sensor_pose.y);
        let dsx_dt = -st * ox - ct * oy;
        let dsy_dt = ct * ox - st * oy;
        [-dx / r, -dy / r, -(dx * dsx_dt + dy * dsy_dt) / r]
    }

    /// Table 6.5's idea for a range: a robot pose consistent with reading `z` of `landmark`:
    /// the sensor at a uniform direction `gamma` from the landmark at distance `z - bias` plus
    /// the range noise (redrawn while not positive, at most 64 times), the heading uniform
    /// (a range says nothing about it), then the robot pose that carries the sensor there.
    pub fn sample_pose<R: Rng + ?Sized>(&self, z: f64, landmark: &Landmark, rng: &mut R) -> Pose2 {
        let p = &self.params;
        let noise = Normal::new(0.0, p.sigma_range).unwrap_or_else(|_| unreachable!("sigma > 0"));
        let mut r = -1.0;
        for _ in 0..64 {
            r = z - p.bias + noise.sample(rng);
            if r > 0.0 {
                break;
            }
        }
        let r = r.max(0.0);
        let gamma: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let heading: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let sensor = Pose2::new(
            landmark.x + r * gamma.cos(),
            landmark.y + r * gamma.sin(),
            wrap_angle(heading),
        );
        (sensor * self.sensor_pose.inverse()).wrapped()
    }
}

/// What [`learn_range_only`] found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangeOnlyFit {
    /// The Gaussian component's mean residual (the bias), metres.
    pub bias: f64,
    /// Its standard deviation, metres.
    pub sigma_range: f64,
    /// The outliers' share.
    pub outlier: f64,
    /// EM iterations run.
    pub iterations: usize,
}

/// A robust fit of a range sensor's errors: EM for a Gaussian (bias, sigma) plus a uniform
/// over `[lo, hi]` (the residuals' own span: outliers can be anything the data shows) on
/// residuals `z - |m - s|` against ground truth. Starts from the median and 1.4826 MAD (so the
/// outliers cannot drag the start), stops when the log-likelihood gains less than 1e-10 per
/// residual or after 500 iterations.
///
/// # Errors
/// Fewer than 10 finite residuals, or all of them equal.
pub fn learn_range_only(residuals: &[f64]) -> Result<RangeOnlyFit, FeatureError> {
    let mut e: Vec<f64> = residuals
        .iter()
        .copied()
        .filter(|v| v.is_finite())
        .collect();
    if e.len() < 10 {
        return Err(InvalidValue::new("residuals", e.len(), "at least 10 finite residuals").into());
    }
    e.sort_by(f64::total_cmp);
    let (lo, hi) = (e[0], e[e.len() - 1]);
    if hi - lo <= 0.0 {
        return Err(InvalidValue::new("residuals", lo, "all equal: no spread to learn").into());
    }
    let median = e[e.len() / 2];
    let mut dev: Vec<f64> = e.iter().map(|v| (v - median).abs()).collect();
    dev.sort_by(f64::total_cmp);
    let mut mu = median;
    let mut sigma = (1.4826 * dev[dev.len() / 2]).max(1e-6 * (hi - lo));
    let mut w = 0.9;
    let uniform = 1.0 / (hi - lo);
    let n = e.len() as f64;
    let mut last = f64::NEG_INFINITY;
    let mut iterations = 0;
    let mut r = vec![0.0; e.len()];
    for it in 1..=500 {
        iterations = it;
        let mut ll = 0.0;
        for (ri, &v) in r.iter_mut().zip(&e) {
            let g = w * (-0.5 * ((v - mu) / sigma).powi(2)).exp()
                / (sigma * (2.0 * std::f64::consts::PI).sqrt());
            let u = (1.0 - w) * uniform;
            *ri = g / (g + u);
            ll += (g + u).ln();
        }
        let sr: f64 = r.iter().sum();
        w = (sr / n).clamp(1e-9, 1.0 - 1e-9);
        mu = r.iter().zip(&e).map(|(ri, v)| ri * v).sum::<f64>() / sr;
        sigma = (r
            .iter()
            .zip(&e)
            .map(|(ri, v)| ri * (v - mu).powi(2))
            .sum::<f64>()
            / sr)
            .sqrt()
            .max(1e-9);
        if ll - last < 1e-10 * n {
            break;
        }
        last = ll;
    }
    Ok(RangeOnlyFit {
        bias: mu,
        sigma_range: sigma,
        outlier: 1.0 - w,
        iterations,
    })
}

impl RangeOnlyModel {
    /// Which beacon each range came from, seen from `pose` with covariance `pose_cov`: the
    /// beacon of smallest `(z - r - bias)^2 / s` with `s = J P J^T + sigma^2`, inside the
    /// 1-degree-of-freedom chi-square gate of `gate_probability`, or none (gated nearest
    /// neighbour; a range says little, so with several beacons at similar distances it can
    /// only be as good as the pose).
    pub fn associate(
        &self,
        beacons: &[Landmark],
        pose: &Pose2,
        pose_cov: &nalgebra::Matrix3<f64>,
        ranges: &[f64],
        gate_probability: f64,
    ) -> Vec<Option<u32>> {
        let gate = crate::chi2::chi_square_quantile(gate_probability, 1);
        let sigma2 = self.params.sigma_range * self.params.sigma_range;
        ranges
            .iter()
            .map(|&z| {
                beacons
                    .iter()
                    .filter_map(|b| {
                        let e = z - self.expected(pose, b) - self.params.bias;
                        let j = nalgebra::Vector3::from(self.jacobian_pose(pose, b));
                        let s = j.dot(&(pose_cov * j)) + sigma2;
                        let d2 = e * e / s;
                        (d2.is_finite() && d2 <= gate).then_some((b.id, d2))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(id, _)| id)
            })
            .collect()
    }
}
