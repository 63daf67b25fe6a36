//! Lines as landmarks: a corridor's walls. The expected `(rho, alpha)` of a map line seen from
//! a pose, its Jacobians, the likelihood of an extracted segment ([`LineSegment`](crate::LineSegment)
//! gives `(rho, alpha)` with a covariance), and gated association of segments with map lines.

use nalgebra::{Matrix2, Matrix2x3, Matrix3, Vector2};
use sensor_models_core::{InvalidValue, Pose2, wrap_angle};
use sensor_models_maps::LineLandmark;

use crate::chi2::chi_square_quantile;
use crate::error::FeatureError;

/// A line measurement in the sensor frame: `x cos alpha + y sin alpha = rho`, `rho >= 0`, with
/// the covariance of `(rho, alpha)` (an extracted segment's own, or the model's).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineMeasurement {
    /// Distance of the line from the sensor, metres.
    pub rho: f64,
    /// Direction of its normal in the sensor frame, radians.
    pub alpha: f64,
    /// Covariance of (rho, alpha); `None`: the model's `diag(sigma_rho^2, sigma_alpha^2)`.
    pub covariance: Option<[[f64; 2]; 2]>,
}

impl From<&crate::LineSegment> for LineMeasurement {
    fn from(s: &crate::LineSegment) -> Self {
        Self {
            rho: s.rho,
            alpha: s.alpha,
            covariance: Some(s.covariance),
        }
    }
}

/// The line sensor: Gaussian noise `sigma_rho`, `sigma_alpha` on `(rho, alpha)`, mounted at
/// `sensor_pose` on the robot.
///
/// ```
/// use sensor_models_features::LineModel;
/// use sensor_models_maps::{LineLandmark, Pose2};
/// let wall = LineLandmark { id: 1, rho: 8.45, alpha: std::f64::consts::FRAC_PI_2 }; // y = 8.45
/// let model = LineModel::new(0.02, 0.01, Pose2::IDENTITY).unwrap();
/// let (rho, alpha) = model.expected(&Pose2::new(3.0, 7.5, 0.0), &wall);
/// assert!((rho - 0.95).abs() < 1e-12 && (alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineModel {
    sigma_rho: f64,
    sigma_alpha: f64,
    sensor_pose: Pose2,
}

impl LineModel {
    /// A line sensor with noise `sigma_rho` (metres) and `sigma_alpha` (radians).
    ///
    /// # Errors
    /// A sigma that is not finite and > 0.
    pub fn new(sigma_rho: f64, sigma_alpha: f64, sensor_pose: Pose2) -> Result<Self, FeatureError> {
        InvalidValue::check_range("sigma_rho", sigma_rho, 1e-12, 1e12)?;
        InvalidValue::check_range("sigma_alpha", sigma_alpha, 1e-12, std::f64::consts::PI)?;
        Ok(Self {
            sigma_rho,
            sigma_alpha,
            sensor_pose,
        })
    }

    fn sensor(&self, pose: &Pose2) -> Pose2 {
        pose.compose(&self.sensor_pose)
    }

    /// `(rho, alpha, flipped)` before and after making rho non-negative.
    fn raw(&self, pose: &Pose2, line: &LineLandmark) -> (f64, f64, bool) {
        let s = self.sensor(pose);
        let (c, sn) = (line.alpha.cos(), line.alpha.sin());
        let rho = line.rho - (s.x * c + s.y * sn);
        let alpha = line.alpha - s.theta;
        if rho < 0.0 {
            (-rho, wrap_angle(alpha + std::f64::consts::PI), true)
        } else {
            (rho, wrap_angle(alpha), false)
        }
    }

    /// The `(rho, alpha)` of `line` seen from robot pose `pose`, in the sensor frame, with
    /// `rho >= 0` (the normal then points from the sensor toward the line).
    pub fn expected(&self, pose: &Pose2, line: &LineLandmark) -> (f64, f64) {
        let (rho, alpha, _) = self.raw(pose, line);
        (rho, alpha)
    }

    /// `d (rho, alpha) / d (x, y, theta)`, the sensor offset included.
    pub fn jacobian_pose(&self, pose: &Pose2, line: &LineLandmark) -> Matrix2x3<f64> {
        let (_, _, flipped) = self.raw(pose, line);
        let (c, sn) = (line.alpha.cos(), line.alpha.sin());
        let (st, ct) = pose.theta.sin_cos();
        let (ox, oy) = (self.sensor_pose.x, self.sensor_pose.y);
        let dsx_dt = -st * ox - ct * oy;
        let dsy_dt = ct * ox - st * oy;
        let sign = if flipped { -1.0 } else { 1.0 };
        Matrix2x3::new(
            -sign * c,
            -sign * sn,
            -sign * (c * dsx_dt + sn * dsy_dt),
            0.0,
            0.0,
            -1.0,
        )
    }

    /// `z - z_hat` with the angle wrapped.
    pub fn innovation(
        &self,
        z: &LineMeasurement,
        pose: &Pose2,
        line: &LineLandmark,
    ) -> Vector2<f64> {
        let (rho, alpha) = self.expected(pose, line);
        Vector2::new(z.rho - rho, wrap_angle(z.alpha - alpha))
    }

    /// The measurement's noise: its own covariance, or the model's.
    pub fn noise(&self, z: &LineMeasurement) -> Matrix2<f64> {
        match z.covariance {
            Some(c) => Matrix2::new(c[0][0], c[0][1], c[1][0], c[1][1]),
            None => Matrix2::new(
                self.sigma_rho * self.sigma_rho,
                0.0,
                0.0,
                self.sigma_alpha * self.sigma_alpha,
            ),
        }
    }

    /// `ln N(z; z_hat, R)` for the measurement's noise `R`; `-inf` if `R` is not positive
    /// definite.
    pub fn log_likelihood(&self, z: &LineMeasurement, pose: &Pose2, line: &LineLandmark) -> f64 {
        let v = self.innovation(z, pose, line);
        let r = self.noise(z);
        let Some(chol) = r.cholesky() else {
            return f64::NEG_INFINITY;
        };
        let d2 = v.dot(&chol.solve(&v));
        -0.5 * d2 - (2.0 * std::f64::consts::PI).ln() - 0.5 * r.determinant().ln()
    }
}

/// Pairs each segment with the map line of smallest Mahalanobis distance under `S = H P H^T +
/// R` within the `gate_probability` chi-square gate (2 degrees of freedom), or none. A wall
/// broken by doors gives several segments of one line, so lines may be shared (gated nearest
/// neighbour, not one-to-one). Returns the line ids.
pub fn associate_lines(
    model: &LineModel,
    lines: &[LineLandmark],
    pose: &Pose2,
    pose_covariance: &Matrix3<f64>,
    segments: &[LineMeasurement],
    gate_probability: f64,
) -> Vec<Option<u32>> {
    let gate = chi_square_quantile(gate_probability, 2);
    segments
        .iter()
        .map(|z| {
            lines
                .iter()
                .filter_map(|l| {
                    let v = model.innovation(z, pose, l);
                    let h = model.jacobian_pose(pose, l);
                    let s = h * pose_covariance * h.transpose() + model.noise(z);
                    let d2 = v.dot(&s.cholesky()?.solve(&v));
                    (d2 <= gate).then_some((l.id, d2))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(id, _)| id)
        })
        .collect()
}
