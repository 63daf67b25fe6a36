//! Bearing-only landmarks: a camera that sees markers and reports only their direction (as
//! Beluga's bearing sensor model). A variant of Table 6.4 with the range and signature rows
//! dropped; Table 6.5's idea carries over: for any heading, one bearing places the sensor on a
//! ray from the landmark.

use rand::{Rng, RngExt};
use rand_distr::{Distribution, Normal};
use sensor_models_core::{InvalidValue, Pose2, wrap_angle};
use sensor_models_maps::Landmark;

use crate::error::FeatureError;

/// A bearing-only landmark sensor mounted on the robot: `z = atan2(m - s) - theta_s +
/// N(0, sigma_bearing^2)`, wrapped.
///
/// ```
/// use sensor_models_features::BearingOnlyModel;
/// use sensor_models_maps::{Landmark, Pose2};
/// let marker = Landmark { id: 0, x: 0.0, y: 2.0, signature: 0.0 };
/// let model = BearingOnlyModel::new(0.02, Pose2::IDENTITY).unwrap();
/// assert!((model.expected(&Pose2::IDENTITY, &marker) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BearingOnlyModel {
    sigma_bearing: f64,
    sensor_pose: Pose2,
}

impl BearingOnlyModel {
    /// A model with bearing noise `sigma_bearing` (radians) and the sensor's mounting pose.
    ///
    /// # Errors
    /// A sigma that is not finite and in (0, pi].
    pub fn new(sigma_bearing: f64, sensor_pose: Pose2) -> Result<Self, FeatureError> {
        InvalidValue::check_range("sigma_bearing", sigma_bearing, 1e-12, std::f64::consts::PI)?;
        Ok(Self {
            sigma_bearing,
            sensor_pose,
        })
    }

    /// The bearing noise, radians.
    pub fn sigma_bearing(&self) -> f64 {
        self.sigma_bearing
    }

    /// The noise-free bearing of `landmark` from robot pose `pose`, in the sensor's frame.
    pub fn expected(&self, pose: &Pose2, landmark: &Landmark) -> f64 {
        let s = pose.compose(&self.sensor_pose);
        wrap_angle((landmark.y - s.y).atan2(landmark.x - s.x) - s.theta)
    }

    /// `ln p(z | pose, landmark)`: a Gaussian in the wrapped bearing error (a density over
    /// the circle for sigma well below pi; the wrapped normal's other windings are dropped).
    pub fn log_likelihood(&self, z: f64, pose: &Pose2, landmark: &Landmark) -> f64 {
        let e = wrap_angle(z - self.expected(pose, landmark));
        let s = self.sigma_bearing;
        -0.5 * (e / s).powi(2) - (s * (2.0 * std::f64::consts::PI).sqrt()).ln()
    }

    /// `d phi / d (x, y, theta)`: the bearing's Jacobian with respect to the robot pose.
    pub fn jacobian_pose(&self, pose: &Pose2, landmark: &Landmark) -> [f64; 3] {
        let s = pose.compose(&self.sensor_pose);
        let (dx, dy) = (landmark.x - s.x, landmark.y - s.y);
        let q = (dx * dx + dy * dy).max(f64::MIN_POSITIVE);
        let (st, ct) = pose.theta.sin_cos();
        let (ox, oy) = (self.sensor_pose.x, self.sensor_pose.y);
        let dsx_dt = -st * ox - ct * oy;
        let dsy_dt = ct * ox - st * oy;
        let (dpx, dpy) = (dy / q, -dx / q);
        [dpx, dpy, dpx * dsx_dt + dpy * dsy_dt - 1.0]
    }

    /// Table 6.5's idea for a bearing: a robot pose consistent with bearing `z` of `landmark`:
    /// the heading uniform, the bearing with its noise, the sensor at a distance uniform in
    /// `[min_range, max_range]` from the landmark on the ray that sees it at that bearing, then
    /// the robot pose that carries the sensor there. The interval is taken in either order and
    /// clamped at 0; a bound that is not finite puts the sensor on the landmark.
    pub fn sample_pose<R: Rng + ?Sized>(
        &self,
        z: f64,
        landmark: &Landmark,
        min_range: f64,
        max_range: f64,
        rng: &mut R,
    ) -> Pose2 {
        let (lo, hi) = if min_range.is_finite() && max_range.is_finite() {
            (
                min_range.min(max_range).max(0.0),
                max_range.max(min_range).max(0.0),
            )
        } else {
            (0.0, 0.0)
        };
        let noise =
            Normal::new(0.0, self.sigma_bearing).unwrap_or_else(|_| unreachable!("sigma > 0"));
        let heading: f64 = rng.random_range(-std::f64::consts::PI..std::f64::consts::PI);
        let phi = z + noise.sample(rng);
        let d = if hi > lo {
            rng.random_range(lo..hi)
        } else {
            lo
        };
        let a = heading + phi;
        let sensor = Pose2::new(
            landmark.x - d * a.cos(),
            landmark.y - d * a.sin(),
            wrap_angle(heading),
        );
        (sensor * self.sensor_pose.inverse()).wrapped()
    }
}

impl BearingOnlyModel {
    /// Which landmark each bearing saw from `pose` with covariance `pose_cov`: the landmark of
    /// smallest wrapped `e^2 / s`, `s = J P J^T + sigma^2`, inside the 1-degree-of-freedom
    /// chi-square gate of `gate_probability`, or none (gated nearest neighbour).
    pub fn associate(
        &self,
        landmarks: &[Landmark],
        pose: &Pose2,
        pose_cov: &nalgebra::Matrix3<f64>,
        bearings: &[f64],
        gate_probability: f64,
    ) -> Vec<Option<u32>> {
        let gate = crate::chi2::chi_square_quantile(gate_probability, 1);
        let sigma2 = self.sigma_bearing * self.sigma_bearing;
        bearings
            .iter()
            .map(|&z| {
                landmarks
                    .iter()
                    .filter_map(|l| {
                        let e = wrap_angle(z - self.expected(pose, l));
                        let j = nalgebra::Vector3::from(self.jacobian_pose(pose, l));
                        let s = j.dot(&(pose_cov * j)) + sigma2;
                        let d2 = e * e / s;
                        (d2.is_finite() && d2 <= gate).then_some((l.id, d2))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .map(|(id, _)| id)
            })
            .collect()
    }
}
