//! The range-bearing-signature landmark model (Table 6.4) and its Jacobians: [`FeatureModel`].

use nalgebra::{Matrix3, Matrix3x2, Vector3};
use sensor_models_maps::{Landmark, Pose2, wrap_angle};
use serde::{Deserialize, Serialize};

use sensor_models_core::{InvalidValue, Validate};

use crate::error::FeatureError;

/// One landmark measurement: range (m), bearing (rad, in the sensor frame) and signature.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Measurement {
    /// Distance to the landmark, metres.
    pub range: f64,
    /// Direction of the landmark in the sensor frame, radians.
    pub bearing: f64,
    /// The landmark's signature as sensed.
    pub signature: f64,
}

impl Measurement {
    /// The measurement as a vector (range, bearing, signature).
    pub fn to_vector(&self) -> Vector3<f64> {
        Vector3::new(self.range, self.bearing, self.signature)
    }
}

/// The noise of the landmark sensor (Table 6.4's sigma_r, sigma_phi, sigma_s).
///
/// JSON: `{"sigma_range", "sigma_bearing", "sigma_signature"}`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LandmarkParams {
    /// Range noise, metres.
    pub sigma_range: f64,
    /// Bearing noise, radians.
    pub sigma_bearing: f64,
    /// Signature noise.
    pub sigma_signature: f64,
}

impl LandmarkParams {
    /// Every sigma must be finite, from 1e-12 to 1e12 (beyond, the Gaussians underflow or
    /// overflow f64).
    ///
    /// # Errors
    /// The first sigma that is not.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (field, v) in [
            ("sigma_range", self.sigma_range),
            ("sigma_bearing", self.sigma_bearing),
            ("sigma_signature", self.sigma_signature),
        ] {
            InvalidValue::check_range(field, v, 1e-12, 1e12)?;
        }
        Ok(())
    }

    /// The measurement noise covariance `Q = diag(sigma_r^2, sigma_phi^2, sigma_s^2)`.
    pub fn noise(&self) -> Matrix3<f64> {
        Matrix3::from_diagonal(&Vector3::new(
            self.sigma_range.powi(2),
            self.sigma_bearing.powi(2),
            self.sigma_signature.powi(2),
        ))
    }
}

/// The landmark model of a sensor mounted at `sensor_pose` on the robot (Table 6.4).
///
/// For robot pose x = (x, y, theta), sensor s = x ⊕ sensor_pose, landmark (m_x, m_y, s_j):
/// `r_hat = |m - s|`, `phi_hat = atan2(m_y - s_y, m_x - s_x) - s_theta`, signature `s_j`, and
/// `p(z | x, m) = N(r - r_hat; 0, sigma_r^2) N(wrap(phi - phi_hat); 0, sigma_phi^2)
/// N(s - s_j; 0, sigma_s^2)`. (The printed Table 6.4 drops the `- theta` in the bearing; see
/// docs/models.md.)
///
/// ```
/// use sensor_models_features::{FeatureModel, LandmarkParams, Measurement};
/// use sensor_models_maps::{Landmark, Pose2};
/// let model = FeatureModel::new(LandmarkParams { sigma_range: 0.1, sigma_bearing: 0.05, sigma_signature: 0.1 }, Pose2::IDENTITY).unwrap();
/// let m = Landmark { id: 1, x: 3.0, y: 4.0, signature: 0.3 };
/// let z = model.expected(&Pose2::IDENTITY, &m);
/// assert!((z.range - 5.0).abs() < 1e-12);
/// assert!(model.likelihood(&z, &Pose2::IDENTITY, &m) > model.likelihood(&z, &Pose2::new(0.5, 0.0, 0.0), &m));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeatureModel {
    params: LandmarkParams,
    sensor_pose: Pose2,
    /// A systematic error of the sensor, added to every expected range and bearing.
    bias: [f64; 2],
}

/// `ln N(e; 0, sigma^2)`.
#[inline]
fn log_normal(e: f64, sigma: f64) -> f64 {
    -0.5 * (e / sigma).powi(2) - sigma.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln()
}

impl FeatureModel {
    /// A model with validated noise and a sensor mounting pose on the robot.
    ///
    /// # Errors
    /// A sigma that is not finite and > 0.
    pub fn new(params: LandmarkParams, sensor_pose: Pose2) -> Result<Self, FeatureError> {
        params.validate()?;
        Ok(Self {
            params,
            sensor_pose,
            bias: [0.0, 0.0],
        })
    }

    /// The same model with a systematic sensor error: `range` metres and `bearing` radians
    /// added to every expected measurement (Table 6.4's `z_hat` becomes `h(x, m) + b`), as
    /// learned from residuals against ground truth (a camera's range estimate, say, reading 5.6
    /// cm short). The Jacobians do not change. Departure from the book, which has no bias.
    ///
    /// # Errors
    /// A bias that is not finite.
    pub fn with_bias(mut self, range: f64, bearing: f64) -> Result<Self, FeatureError> {
        for (field, v) in [("bias.range", range), ("bias.bearing", bearing)] {
            sensor_models_core::InvalidValue::check_range(field, v, -1e6, 1e6)?;
        }
        self.bias = [range, bearing];
        Ok(self)
    }

    /// The systematic error (range, bearing) added to every expected measurement.
    pub fn bias(&self) -> [f64; 2] {
        self.bias
    }

    /// The noise parameters.
    pub fn params(&self) -> &LandmarkParams {
        &self.params
    }

    /// The sensor's mounting pose on the robot.
    pub fn sensor_pose(&self) -> Pose2 {
        self.sensor_pose
    }

    /// The measurement a noise-free sensor would report of `landmark` from robot pose `pose`.
    pub fn expected(&self, pose: &Pose2, landmark: &Landmark) -> Measurement {
        let s = pose.compose(&self.sensor_pose);
        let (dx, dy) = (landmark.x - s.x, landmark.y - s.y);
        Measurement {
            range: dx.hypot(dy) + self.bias[0],
            bearing: wrap_angle(dy.atan2(dx) - s.theta + self.bias[1]),
            signature: landmark.signature,
        }
    }

    /// The innovation `z - z_hat` with the bearing difference wrapped to [-pi, pi).
    pub fn innovation(&self, z: &Measurement, expected: &Measurement) -> Vector3<f64> {
        Vector3::new(
            z.range - expected.range,
            wrap_angle(z.bearing - expected.bearing),
            z.signature - expected.signature,
        )
    }

    /// `ln p(z | x, m)` (Table 6.4, in log form).
    pub fn log_likelihood(&self, z: &Measurement, pose: &Pose2, landmark: &Landmark) -> f64 {
        let v = self.innovation(z, &self.expected(pose, landmark));
        let p = &self.params;
        log_normal(v[0], p.sigma_range)
            + log_normal(v[1], p.sigma_bearing)
            + log_normal(v[2], p.sigma_signature)
    }

    /// `p(z | x, m)` (Table 6.4).
    pub fn likelihood(&self, z: &Measurement, pose: &Pose2, landmark: &Landmark) -> f64 {
        self.log_likelihood(z, pose, landmark).exp()
    }

    /// `d z_hat / d (x, y, theta)`: the measurement's Jacobian with respect to the robot pose
    /// (rows range, bearing, signature), the sensor offset included.
    pub fn jacobian_pose(&self, pose: &Pose2, landmark: &Landmark) -> Matrix3<f64> {
        let s = pose.compose(&self.sensor_pose);
        let (dx, dy) = (landmark.x - s.x, landmark.y - s.y);
        let q = dx * dx + dy * dy;
        let r = q.sqrt();
        // The sensor's position moves with theta: d s / d theta = R'(theta) offset.
        let (st, ct) = pose.theta.sin_cos();
        let (ox, oy) = (self.sensor_pose.x, self.sensor_pose.y);
        let dsx_dt = -st * ox - ct * oy;
        let dsy_dt = ct * ox - st * oy;
        // r = |m - s|: dr/ds = -(m - s)/r; phi = atan2(dy, dx) - theta - theta_s.
        let dr_dsx = -dx / r;
        let dr_dsy = -dy / r;
        let dphi_dsx = dy / q;
        let dphi_dsy = -dx / q;
        Matrix3::new(
            dr_dsx,
            dr_dsy,
            dr_dsx * dsx_dt + dr_dsy * dsy_dt,
            dphi_dsx,
            dphi_dsy,
            dphi_dsx * dsx_dt + dphi_dsy * dsy_dt - 1.0,
            0.0,
            0.0,
            0.0,
        )
    }

    /// `d z_hat / d (m_x, m_y)`: the Jacobian with respect to the landmark's position.
    pub fn jacobian_landmark(&self, pose: &Pose2, landmark: &Landmark) -> Matrix3x2<f64> {
        let s = pose.compose(&self.sensor_pose);
        let (dx, dy) = (landmark.x - s.x, landmark.y - s.y);
        let q = dx * dx + dy * dy;
        let r = q.sqrt();
        Matrix3x2::new(dx / r, dy / r, -dy / q, dx / q, 0.0, 0.0)
    }

    /// The innovation covariance `S = H P H^T + Q` for pose covariance `P`.
    pub fn innovation_covariance(
        &self,
        pose: &Pose2,
        landmark: &Landmark,
        pose_cov: &Matrix3<f64>,
    ) -> Matrix3<f64> {
        let h = self.jacobian_pose(pose, landmark);
        h * pose_cov * h.transpose() + self.params.noise()
    }
}

/// The squared Mahalanobis distance `v^T S^-1 v`, or `None` if S is not positive definite.
pub fn mahalanobis_squared(v: &Vector3<f64>, s: &Matrix3<f64>) -> Option<f64> {
    let chol = s.cholesky()?;
    Some(v.dot(&chol.solve(v)))
}

/// The parameters JSON: [`JsonDocument`](sensor_models_core::JsonDocument)'s
/// `from_json_str`, `read` and `to_json_string` (unknown keys refused, every field validated).
impl Validate for LandmarkParams {
    fn validate(&self) -> Result<(), InvalidValue> {
        LandmarkParams::validate(self)
    }
}
