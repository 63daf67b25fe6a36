//! The joint compatibility test evaluated at the hypothesis' own pose estimate, not at the
//! believed pose: JCBB's relinearized test.
//!
//! For the pairings `(z_i, m_i)` of a hypothesis and the pose prior `N(x0, P)`, the pose that
//! best explains them minimises
//! `J(x) = (x - x0)^T P^-1 (x - x0) + sum_i nu_i(x)^T Q^-1 nu_i(x)`, `nu_i(x) = z_i - h(x, m_i)`
//! (bearing wrapped); `J` at its minimum is the joint Mahalanobis distance, chi-square with
//! `3 k` degrees of freedom for `k` pairings (3 k measurement dimensions plus 3 of the prior,
//! less the 3 estimated). Linearised once at `x0`, the minimum is exactly the classic joint
//! distance `nu^T S^-1 nu`; when the sensor is much sharper than the prior the linearisation
//! error dominates that distance, and minimising `J` itself (Gauss-Newton, an iterated EKF
//! update with the prior as a measurement) removes it.

use nalgebra::{Matrix3, Vector3};
use sensor_models_core::{Pose2, wrap_angle};
use sensor_models_maps::Landmark;

use crate::model::{FeatureModel, Measurement};

/// The most Gauss-Newton steps per hypothesis (warm-started from the parent's estimate it
/// usually needs one or two).
const MAX_STEPS: usize = 12;

/// The relinearized joint test for one association problem.
pub(crate) struct Relinearized<'a> {
    model: &'a FeatureModel,
    measurements: &'a [Measurement],
    landmarks: &'a [Landmark],
    prior: Pose2,
    p_inv: Matrix3<f64>,
    q_inv: Matrix3<f64>,
}

impl<'a> Relinearized<'a> {
    /// `None` when the pose covariance is not invertible (a known pose: nothing to relinearize,
    /// the linear test is then exact).
    pub(crate) fn new(
        model: &'a FeatureModel,
        measurements: &'a [Measurement],
        landmarks: &'a [Landmark],
        prior: Pose2,
        pose_cov: &Matrix3<f64>,
        q_inv: Matrix3<f64>,
    ) -> Option<Self> {
        let p_inv = pose_cov.cholesky()?.inverse();
        Some(Self {
            model,
            measurements,
            landmarks,
            prior,
            p_inv,
            q_inv,
        })
    }

    fn prior_residual(&self, x: &Pose2) -> Vector3<f64> {
        Vector3::new(
            x.x - self.prior.x,
            x.y - self.prior.y,
            wrap_angle(x.theta - self.prior.theta),
        )
    }

    /// `J(x)` for the pairings `(measurement index, landmark index)`.
    pub(crate) fn cost(&self, pairs: &[(usize, usize)], x: &Pose2) -> f64 {
        let e = self.prior_residual(x);
        let mut j = e.dot(&(self.p_inv * e));
        for &(i, l) in pairs {
            let z = &self.measurements[i];
            let lm = &self.landmarks[l];
            let nu = self.model.innovation(z, &self.model.expected(x, lm));
            j += nu.dot(&(self.q_inv * nu));
        }
        j
    }

    /// The pose minimising `J` for `pairs`, from `start`, and `J` there: Gauss-Newton with
    /// step halving (every accepted step lowers `J`). `None` if the normal equations are
    /// singular.
    pub(crate) fn solve(&self, pairs: &[(usize, usize)], start: Pose2) -> Option<(Pose2, f64)> {
        let mut x = start;
        let mut j = self.cost(pairs, &x);
        for _ in 0..MAX_STEPS {
            let e = self.prior_residual(&x);
            let mut a = self.p_inv;
            let mut g = -(self.p_inv * e);
            for &(i, l) in pairs {
                let z = &self.measurements[i];
                let lm = &self.landmarks[l];
                let h = self.model.jacobian_pose(&x, lm);
                let nu = self.model.innovation(z, &self.model.expected(&x, lm));
                let ht_q = h.transpose() * self.q_inv;
                a += ht_q * h;
                g += ht_q * nu;
            }
            let delta = a.cholesky()?.solve(&g);
            let mut step = 1.0;
            let mut accepted = false;
            for _ in 0..20 {
                let next = Pose2::new(
                    x.x + step * delta[0],
                    x.y + step * delta[1],
                    wrap_angle(x.theta + step * delta[2]),
                );
                let jn = self.cost(pairs, &next);
                if jn <= j {
                    let converged = j - jn <= 1e-12 * (1.0 + j);
                    x = next;
                    j = jn;
                    accepted = true;
                    if converged {
                        return Some((x, j));
                    }
                    break;
                }
                step *= 0.5;
            }
            if !accepted || delta.norm() * step < 1e-12 {
                break;
            }
        }
        Some((x, j))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::LandmarkParams;

    /// The model, four landmarks, the true pose, its noiseless measurements, and a prior 0.5 m,
    /// 0.5 m and 0.1 rad off with a 0.7 m / 0.1 rad covariance.
    #[allow(clippy::type_complexity)] // a test fixture's parts
    fn setup() -> (
        FeatureModel,
        Vec<Landmark>,
        Pose2,
        Vec<Measurement>,
        Pose2,
        Matrix3<f64>,
    ) {
        let model = FeatureModel::new(
            LandmarkParams {
                sigma_range: 0.05,
                sigma_bearing: 0.01,
                sigma_signature: 1.0,
            },
            Pose2::new(0.1, 0.0, 0.0),
        )
        .unwrap();
        let landmarks: Vec<Landmark> = [(4.0, 0.5), (1.0, 5.0), (-3.0, 2.0), (2.0, -4.0)]
            .iter()
            .enumerate()
            .map(|(id, &(x, y))| Landmark {
                id: id as u32,
                x,
                y,
                signature: 0.0,
            })
            .collect();
        let truth = Pose2::new(0.3, -0.2, 0.4);
        let z: Vec<Measurement> = landmarks
            .iter()
            .map(|l| model.expected(&truth, l))
            .collect();
        let prior = Pose2::new(truth.x + 0.5, truth.y - 0.5, truth.theta + 0.1);
        let p = Matrix3::from_diagonal(&Vector3::new(0.49, 0.49, 0.01));
        (model, landmarks, truth, z, prior, p)
    }

    /// With the noiseless measurements of the true pose and a prior 0.7 m and 0.1 rad off,
    /// the minimiser lands next to the truth (the sensor outweighs the prior), and its J is the
    /// minimum: no pose on a fine grid around it scores lower (brute force).
    #[test]
    fn gauss_newton_finds_the_minimum_that_brute_force_finds() {
        let (model, landmarks, truth, z, prior, p) = setup();
        let q_inv = model.params().noise().try_inverse().unwrap();
        let r = Relinearized::new(&model, &z, &landmarks, prior, &p, q_inv).unwrap();
        let pairs: Vec<(usize, usize)> = (0..4).map(|i| (i, i)).collect();
        let (x, j) = r.solve(&pairs, prior).unwrap();
        assert!(x.distance(&truth) < 0.01, "{x:?}");
        let mut best = f64::INFINITY;
        for a in -20..=20 {
            for b in -20..=20 {
                for c in -20..=20 {
                    let q = Pose2::new(
                        x.x + a as f64 * 2e-4,
                        x.y + b as f64 * 2e-4,
                        x.theta + c as f64 * 5e-5,
                    );
                    best = best.min(r.cost(&pairs, &q));
                }
            }
        }
        assert!(j <= best + 1e-9, "{j} vs brute force {best}");
        // About the prior's own distance: the truth explains the measurements exactly.
        let e = Vector3::new(0.5, -0.5, 0.1);
        let at_truth = e.dot(&(r.p_inv * e));
        assert!(
            j <= at_truth + 1e-9 && j > 0.5 * at_truth,
            "{j} vs {at_truth}"
        );
    }

    /// The classic joint distance, linearised at a prior this far off, is far larger than the
    /// relinearized one (the dense `nu^T S^-1 nu` of the stacked system against `min J`).
    #[test]
    fn the_relinearized_distance_is_far_below_the_linear_one() {
        let (model, landmarks, _, z, prior, p) = setup();
        let q = model.params().noise();
        let q_inv = q.try_inverse().unwrap();
        // The dense linear test: nu^T S^-1 nu with S = H P H^T + Q stacked.
        let n = landmarks.len();
        let mut h = nalgebra::DMatrix::zeros(3 * n, 3);
        let mut nu = nalgebra::DVector::zeros(3 * n);
        let mut s = nalgebra::DMatrix::zeros(3 * n, 3 * n);
        for (k, l) in landmarks.iter().enumerate() {
            let hk = model.jacobian_pose(&prior, l);
            let v = model.innovation(&z[k], &model.expected(&prior, l));
            for r in 0..3 {
                nu[3 * k + r] = v[r];
                for c in 0..3 {
                    h[(3 * k + r, c)] = hk[(r, c)];
                    s[(3 * k + r, 3 * k + c)] = q[(r, c)];
                }
            }
        }
        let pd = nalgebra::DMatrix::from_fn(3, 3, |r, c| p[(r, c)]);
        let s = &h * pd * h.transpose() + s;
        let linear = (nu.transpose() * s.try_inverse().unwrap() * &nu)[(0, 0)];
        let r = Relinearized::new(&model, &z, &landmarks, prior, &p, q_inv).unwrap();
        let pairs: Vec<(usize, usize)> = (0..n).map(|i| (i, i)).collect();
        let (_, relinearized) = r.solve(&pairs, prior).unwrap();
        assert!(linear > 3.0 * relinearized, "{linear} vs {relinearized}");
    }
}
