//! The odometry motion model of *Probabilistic Robotics*, Tables 5.5 and 5.6, with nav2's names:
//! [`OdometryMotionModel`].

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{InvalidValue, Pose2, wrap_angle};

/// Which of nav2_amcl's odometry models: the book's differential drive (nav2's
/// `nav2_amcl::DifferentialMotionModel`), or the omnidirectional one with `alpha5`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum MotionKind {
    /// rot1, trans, rot2 (Table 5.6), nav2's `robot_model_type: nav2_amcl::DifferentialMotionModel`.
    #[default]
    Differential,
    /// Translation along the motion's direction and across it plus a rotation, nav2's
    /// `nav2_amcl::OmniMotionModel` (alpha5: strafe noise from translation).
    Omni,
}

/// Odometry noise: nav2's `alpha1`..`alpha5` (the book's alpha1..alpha4).
///
/// - `alpha1`: rotation noise from rotation, `alpha2`: rotation noise from translation,
/// - `alpha3`: translation noise from translation, `alpha4`: translation noise from rotation,
/// - `alpha5`: strafe noise from translation (omni only).
///
/// Variances, as in Table 5.6: `var(rot1) = alpha1 rot1^2 + alpha2 trans^2`, `var(trans) =
/// alpha3 trans^2 + alpha4 (rot1^2 + rot2^2)`, `var(rot2) = alpha1 rot2^2 + alpha2 trans^2`
/// (rotations in radians, translations in metres: the alphas are unitless only in nav2's
/// reading; so are they here).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryMotionModel {
    /// Rotation noise from rotation.
    pub alpha1: f64,
    /// Rotation noise from translation.
    pub alpha2: f64,
    /// Translation noise from translation.
    pub alpha3: f64,
    /// Translation noise from rotation.
    pub alpha4: f64,
    /// Strafe noise from translation (omni only).
    pub alpha5: f64,
    /// Differential or omni.
    pub kind: MotionKind,
}

impl Default for OdometryMotionModel {
    /// nav2's defaults: alpha1..alpha5 = 0.2, differential.
    fn default() -> Self {
        Self {
            alpha1: 0.2,
            alpha2: 0.2,
            alpha3: 0.2,
            alpha4: 0.2,
            alpha5: 0.2,
            kind: MotionKind::Differential,
        }
    }
}

/// The motion between two odometry poses as Table 5.6's (rot1, trans, rot2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryDelta {
    /// Turn toward the direction of travel, radians.
    pub rot1: f64,
    /// Distance travelled, metres.
    pub trans: f64,
    /// Final turn, radians.
    pub rot2: f64,
}

/// Below this translation (metres) the direction of travel is undefined and rot1 is taken as 0
/// (as nav2 does), so that turning on the spot is all rot2.
const MIN_TRANSLATION: f64 = 0.01;

impl OdometryDelta {
    /// The (rot1, trans, rot2) taking `from` to `to` (both in one odometry frame).
    pub fn between(from: &Pose2, to: &Pose2) -> Self {
        let (dx, dy) = (to.x - from.x, to.y - from.y);
        let trans = dx.hypot(dy);
        let rot1 = if trans < MIN_TRANSLATION {
            0.0
        } else {
            wrap_angle(dy.atan2(dx) - from.theta)
        };
        let rot2 = wrap_angle(to.theta - from.theta - rot1);
        Self { rot1, trans, rot2 }
    }

    /// The pose reached from `from` by this motion.
    pub fn apply(&self, from: &Pose2) -> Pose2 {
        let heading = from.theta + self.rot1;
        Pose2::new(
            from.x + self.trans * heading.cos(),
            from.y + self.trans * heading.sin(),
            wrap_angle(from.theta + self.rot1 + self.rot2),
        )
    }
}

/// A rotation's size for the noise: the smaller of it and its difference from pi, so that
/// driving backwards (rot1 near pi) is not taken for a half turn (nav2's `delta_rot1_noise`).
fn rotation_for_noise(rot: f64) -> f64 {
    let r = wrap_angle(rot).abs();
    r.min(std::f64::consts::PI - r)
}

fn normal_density(x: f64, variance: f64) -> f64 {
    if variance <= 0.0 {
        return if x == 0.0 { f64::INFINITY } else { 0.0 };
    }
    (-0.5 * x * x / variance).exp() / (std::f64::consts::TAU * variance).sqrt()
}

impl OdometryMotionModel {
    /// Checks the alphas: finite and >= 0.
    ///
    /// # Errors
    /// The first alpha out of range, named as nav2 names it.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (name, a) in [
            ("alpha1", self.alpha1),
            ("alpha2", self.alpha2),
            ("alpha3", self.alpha3),
            ("alpha4", self.alpha4),
            ("alpha5", self.alpha5),
        ] {
            if !(a.is_finite() && a >= 0.0) {
                return Err(InvalidValue::new(name, a, "must be finite and >= 0"));
            }
        }
        Ok(())
    }

    /// The three variances of Table 5.6 for the motion `d`.
    pub(crate) fn variances(&self, d: &OdometryDelta) -> [f64; 3] {
        let (r1, r2) = (rotation_for_noise(d.rot1), rotation_for_noise(d.rot2));
        let t2 = d.trans * d.trans;
        [
            self.alpha1 * r1 * r1 + self.alpha2 * t2,
            self.alpha3 * t2 + self.alpha4 * (r1 * r1 + r2 * r2),
            self.alpha1 * r2 * r2 + self.alpha2 * t2,
        ]
    }

    /// Table 5.6, `sample_motion_model_odometry`: a pose drawn from `p(x' | u, x)` for the
    /// odometry motion `u` (from [`OdometryDelta::between`] of two odometry readings) and the
    /// pose `x`. Omni: translation along the travel direction with variance `alpha3 trans^2 +
    /// alpha1 rot^2`, across it with `alpha5 trans^2 + alpha4 rot^2`, rotation with `alpha1 rot^2
    /// + alpha2 trans^2` (nav2's omni model), `rot` the whole turn.
    pub fn sample<R: Rng + ?Sized>(&self, u: &OdometryDelta, x: &Pose2, rng: &mut R) -> Pose2 {
        let normals: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(rng));
        self.sample_with_normals(u, x, normals)
    }

    /// [`OdometryMotionModel::sample`] with its three standard normal draws given: rot1, trans
    /// and rot2 for the differential model; along, across and turn for omni. For samplers that
    /// place the draws themselves (the filter's quasi-random motion sampling).
    pub fn sample_with_normals(&self, u: &OdometryDelta, x: &Pose2, normals: [f64; 3]) -> Pose2 {
        let gauss = |k: usize, variance: f64| normals[k] * variance.max(0.0).sqrt();
        match self.kind {
            MotionKind::Differential => {
                let [v1, vt, v2] = self.variances(u);
                let hat = OdometryDelta {
                    rot1: wrap_angle(u.rot1 - gauss(0, v1)),
                    trans: u.trans - gauss(1, vt),
                    rot2: wrap_angle(u.rot2 - gauss(2, v2)),
                };
                hat.apply(x)
            }
            MotionKind::Omni => {
                let rot = wrap_angle(u.rot1 + u.rot2);
                let t2 = u.trans * u.trans;
                let r2 = rot * rot;
                let along = u.trans + gauss(0, self.alpha3 * t2 + self.alpha1 * r2);
                let across = gauss(1, self.alpha5 * t2 + self.alpha4 * r2);
                let turn = rot + gauss(2, self.alpha1 * r2 + self.alpha2 * t2);
                let heading = x.theta + u.rot1;
                let (s, c) = heading.sin_cos();
                Pose2::new(
                    x.x + along * c - across * s,
                    x.y + along * s + across * c,
                    wrap_angle(x.theta + turn),
                )
            }
        }
    }

    /// Table 5.5, `motion_model_odometry`: the density of `x'` given the odometry motion `u` and
    /// `x`, as a density over (rot1, trans, rot2) of the hypothesised motion (the book's
    /// convention: it is not normalised over (x, y, theta), whose Jacobian is `1 / trans`).
    /// Differential model only; the variances are those of the sampler (from `u`; the book's
    /// listing takes them from the hypothesised motion, which makes sampler and density
    /// disagree when the noise is large: docs/models.md).
    pub fn density(&self, x_next: &Pose2, u: &OdometryDelta, x: &Pose2) -> f64 {
        let hat = OdometryDelta::between(x, x_next);
        let [v1, vt, v2] = self.variances(u);
        normal_density(wrap_angle(u.rot1 - hat.rot1), v1)
            * normal_density(u.trans - hat.trans, vt)
            * normal_density(wrap_angle(u.rot2 - hat.rot2), v2)
    }
}
