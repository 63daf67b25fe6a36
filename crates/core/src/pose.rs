//! Planar rigid transforms: [`Pose2`] and angle wrapping.

use std::f64::consts::{PI, TAU};
use std::ops::Mul;

use serde::{Deserialize, Serialize};

/// Wraps an angle to `[-pi, pi)`.
///
/// Non-finite input is returned unchanged (NaN stays NaN), so that a caller's
/// validity check still sees it.
///
/// ```
/// use sensor_models_core::wrap_angle;
/// use std::f64::consts::PI;
/// assert!((wrap_angle(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-12);
/// assert_eq!(wrap_angle(PI), -PI);
/// ```
#[inline]
pub fn wrap_angle(angle: f64) -> f64 {
    if !angle.is_finite() {
        return angle;
    }
    if (-PI..PI).contains(&angle) {
        return angle;
    }
    let wrapped = (angle + PI).rem_euclid(TAU) - PI;
    // rem_euclid can round up to exactly TAU for inputs just below a multiple of TAU.
    if wrapped >= PI {
        wrapped - TAU
    } else {
        wrapped
    }
}

/// A pose in the plane: position in metres, heading in radians (f64).
///
/// A pose is the transform from its own frame to its parent frame: a point `p`
/// given in the pose's frame is at `pose.transform_point(p)` in the parent frame.
/// Composition follows that reading: `a * b` is `b` expressed in `a`'s parent.
///
/// ```
/// use sensor_models_core::Pose2;
/// use std::f64::consts::FRAC_PI_2;
/// let robot = Pose2::new(1.0, 2.0, FRAC_PI_2);
/// let laser_on_robot = Pose2::new(0.2, 0.0, 0.0);
/// let laser_in_world = robot * laser_on_robot;
/// assert!((laser_in_world.x - 1.0).abs() < 1e-12);
/// assert!((laser_in_world.y - 2.2).abs() < 1e-12);
/// let back = robot.inverse() * laser_in_world;
/// assert!((back.x - 0.2).abs() < 1e-12 && back.y.abs() < 1e-12);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose2 {
    /// x position in metres.
    pub x: f64,
    /// y position in metres.
    pub y: f64,
    /// Heading in radians, counter-clockwise from the parent's x axis.
    pub theta: f64,
}

impl Pose2 {
    /// The identity pose (0, 0, 0).
    pub const IDENTITY: Pose2 = Pose2 {
        x: 0.0,
        y: 0.0,
        theta: 0.0,
    };

    /// A pose from its parts; the heading is stored as given (see [`Pose2::wrapped`]).
    #[inline]
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// The same pose with its heading wrapped to `[-pi, pi)`.
    #[inline]
    pub fn wrapped(self) -> Self {
        Self::new(self.x, self.y, wrap_angle(self.theta))
    }

    /// True when x, y and theta are all finite.
    #[inline]
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.theta.is_finite()
    }

    /// `self ⊕ other`: `other` (given in this pose's frame) expressed in this pose's parent frame.
    /// The heading of the result is wrapped.
    #[inline]
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )
    }

    /// The inverse transform: `pose.compose(&pose.inverse())` is the identity.
    #[inline]
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(
            -c * self.x - s * self.y,
            s * self.x - c * self.y,
            wrap_angle(-self.theta),
        )
    }

    /// Maps a point from this pose's frame to the parent frame.
    #[inline]
    pub fn transform_point(&self, point: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        [
            self.x + c * point[0] - s * point[1],
            self.y + s * point[0] + c * point[1],
        ]
    }

    /// Maps a point from the parent frame into this pose's frame.
    #[inline]
    pub fn inverse_transform_point(&self, point: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.theta.sin_cos();
        let dx = point[0] - self.x;
        let dy = point[1] - self.y;
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// Euclidean distance between the positions of two poses.
    #[inline]
    pub fn distance(&self, other: &Pose2) -> f64 {
        (self.x - other.x).hypot(self.y - other.y)
    }

    /// The pose as a nalgebra isometry (feature `nalgebra`).
    #[cfg(feature = "nalgebra")]
    pub fn to_isometry(&self) -> nalgebra::Isometry2<f64> {
        nalgebra::Isometry2::new(nalgebra::Vector2::new(self.x, self.y), self.theta)
    }

    /// The pose as a glam affine transform (rotation and translation only; feature `glam`).
    #[cfg(feature = "glam")]
    pub fn to_daffine2(&self) -> glam::DAffine2 {
        glam::DAffine2::from_angle_translation(self.theta, glam::DVec2::new(self.x, self.y))
    }

    /// The pose of a glam affine transform; the heading is read from the image of the x axis,
    /// so any scale or shear in the matrix is discarded (feature `glam`).
    #[cfg(feature = "glam")]
    pub fn from_daffine2(affine: &glam::DAffine2) -> Pose2 {
        let axis = affine.matrix2.x_axis;
        Pose2::new(
            affine.translation.x,
            affine.translation.y,
            axis.y.atan2(axis.x),
        )
    }
}

impl Mul for Pose2 {
    type Output = Pose2;
    #[inline]
    fn mul(self, rhs: Pose2) -> Pose2 {
        self.compose(&rhs)
    }
}

#[cfg(feature = "nalgebra")]
impl From<nalgebra::Isometry2<f64>> for Pose2 {
    fn from(iso: nalgebra::Isometry2<f64>) -> Self {
        Pose2::new(
            iso.translation.vector.x,
            iso.translation.vector.y,
            iso.rotation.angle(),
        )
    }
}

#[cfg(feature = "nalgebra")]
impl From<Pose2> for nalgebra::Isometry2<f64> {
    fn from(pose: Pose2) -> Self {
        pose.to_isometry()
    }
}

#[cfg(feature = "glam")]
impl From<glam::DAffine2> for Pose2 {
    fn from(affine: glam::DAffine2) -> Self {
        Pose2::from_daffine2(&affine)
    }
}

#[cfg(feature = "glam")]
impl From<Pose2> for glam::DAffine2 {
    fn from(pose: Pose2) -> Self {
        pose.to_daffine2()
    }
}

impl From<[f64; 3]> for Pose2 {
    fn from(v: [f64; 3]) -> Self {
        Pose2::new(v[0], v[1], v[2])
    }
}

impl From<Pose2> for [f64; 3] {
    fn from(p: Pose2) -> Self {
        [p.x, p.y, p.theta]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn wrap_angle_range_and_values() {
        for k in -2000..2000 {
            let a = k as f64 * 0.0137;
            let w = wrap_angle(a);
            assert!((-PI..PI).contains(&w), "{a} -> {w}");
            let turns = (a - w) / TAU;
            assert_relative_eq!(turns, turns.round(), epsilon = 1e-9);
        }
        assert_eq!(wrap_angle(-PI), -PI);
        assert_eq!(wrap_angle(PI), -PI);
        assert!(wrap_angle(f64::NAN).is_nan());
    }

    #[test]
    fn compose_inverse_identity_and_points() {
        let a = Pose2::new(1.5, -0.3, 2.7);
        let b = Pose2::new(-0.4, 2.0, -1.9);
        let id = a * a.inverse();
        assert_relative_eq!(id.x, 0.0, epsilon = 1e-12);
        assert_relative_eq!(id.y, 0.0, epsilon = 1e-12);
        assert_relative_eq!(id.theta, 0.0, epsilon = 1e-12);
        // Composition agrees with transforming points.
        let p = [0.7, -1.1];
        let via_compose = (a * b).transform_point(p);
        let via_points = a.transform_point(b.transform_point(p));
        assert_relative_eq!(via_compose[0], via_points[0], epsilon = 1e-12);
        assert_relative_eq!(via_compose[1], via_points[1], epsilon = 1e-12);
        let q = a.inverse_transform_point(a.transform_point(p));
        assert_relative_eq!(q[0], p[0], epsilon = 1e-12);
        assert_relative_eq!(q[1], p[1], epsilon = 1e-12);
    }

    #[test]
    #[cfg(all(feature = "nalgebra", feature = "glam"))]
    fn conversions_agree_with_nalgebra_and_glam() {
        let a = Pose2::new(1.5, -0.3, 2.7);
        let b = Pose2::new(-0.4, 2.0, -1.9);
        let iso: nalgebra::Isometry2<f64> = a.into();
        let iso_ab = iso * b.to_isometry();
        let ab = a * b;
        let back = Pose2::from(iso_ab);
        assert_relative_eq!(back.x, ab.x, epsilon = 1e-12);
        assert_relative_eq!(back.y, ab.y, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(back.theta - ab.theta), 0.0, epsilon = 1e-12);
        let aff = a.to_daffine2() * b.to_daffine2();
        let back = Pose2::from(aff);
        assert_relative_eq!(back.x, ab.x, epsilon = 1e-12);
        assert_relative_eq!(back.y, ab.y, epsilon = 1e-12);
        assert_relative_eq!(wrap_angle(back.theta - ab.theta), 0.0, epsilon = 1e-12);
        let p = aff.transform_point2(glam::DVec2::new(0.3, 0.9));
        let q = ab.transform_point([0.3, 0.9]);
        assert_relative_eq!(p.x, q[0], epsilon = 1e-12);
        assert_relative_eq!(p.y, q[1], epsilon = 1e-12);
    }
}
