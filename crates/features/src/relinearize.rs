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

/// The most Gauss-Newton steps per minimisation (warm-started it usually needs one or two).
const MAX_STEPS: usize = 12;

/// Hypotheses of at most this many pairings are relinearized whole at every extension: with
/// few pairings the pose is loosely held and a step moves it far (the sharp sensor's first
/// pairings against a wide prior), and the whole solve costs little.
const ALWAYS_RELINEARIZE: usize = 3;

/// A step that raises the other pairings' cost (their quadratic summary) by more than this is
/// checked by relinearizing them all: the summary is a second-order expansion around the
/// parent's pose and may not hold that far from it.
const STEP_LIMIT: f64 = 1.0;

/// A hypothesis' relinearized solution: the pose minimising `J`, `J` there, and `J`'s
/// Gauss-Newton information at that pose, `A = P^-1 + sum H_i^T Q^-1 H_i`. Around its pose the
/// solution summarises all its pairings as the quadratic `J + dx^T A dx` (second order: the
/// gradient vanishes at the minimum), which is what lets a pairing be added in O(1).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Solution {
    /// The minimising pose.
    pub(crate) pose: Pose2,
    /// `J` at `pose`: the joint squared Mahalanobis distance.
    pub(crate) cost: f64,
    information: Matrix3<f64>,
    /// The hypothesis' size when its pairings were last relinearized all at once.
    relinearized_at: usize,
}

/// The relinearized joint test for one association problem.
pub(crate) struct Relinearized<'a> {
    model: &'a FeatureModel,
    measurements: &'a [Measurement],
    landmarks: &'a [Landmark],
    prior: Pose2,
    p_inv: Matrix3<f64>,
    q_inv: Matrix3<f64>,
}

/// `a - b` on the pose manifold: components, heading wrapped.
fn difference(a: &Pose2, b: &Pose2) -> Vector3<f64> {
    Vector3::new(a.x - b.x, a.y - b.y, wrap_angle(a.theta - b.theta))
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

    /// The empty hypothesis: the prior itself.
    pub(crate) fn empty(&self) -> Solution {
        Solution {
            pose: self.prior,
            cost: 0.0,
            information: self.p_inv,
            relinearized_at: 0,
        }
    }

    /// The pairing's whitened cost `nu(x)^T Q^-1 nu(x)`.
    fn pairing_cost(&self, (i, l): (usize, usize), x: &Pose2) -> f64 {
        let z = &self.measurements[i];
        let nu = self
            .model
            .innovation(z, &self.model.expected(x, &self.landmarks[l]));
        nu.dot(&(self.q_inv * nu))
    }

    /// `J(x)` for the pairings `(measurement index, landmark index)`.
    #[cfg(test)]
    pub(crate) fn cost(&self, pairs: &[(usize, usize)], x: &Pose2) -> f64 {
        self.objective(&self.prior, &self.p_inv, pairs, x)
    }

    /// `(x - centre)^T a (x - centre) + sum over pairs of nu^T Q^-1 nu`.
    fn objective(
        &self,
        centre: &Pose2,
        a: &Matrix3<f64>,
        pairs: &[(usize, usize)],
        x: &Pose2,
    ) -> f64 {
        let e = difference(x, centre);
        e.dot(&(a * e))
            + pairs
                .iter()
                .map(|&pair| self.pairing_cost(pair, x))
                .sum::<f64>()
    }

    /// The objective's Gauss-Newton normal matrix and right-hand side at `x`.
    fn normal_equations(
        &self,
        centre: &Pose2,
        a: &Matrix3<f64>,
        pairs: &[(usize, usize)],
        x: &Pose2,
    ) -> (Matrix3<f64>, Vector3<f64>) {
        let mut n = *a;
        let mut g = -(a * difference(x, centre));
        for &(i, l) in pairs {
            let lm = &self.landmarks[l];
            let h = self.model.jacobian_pose(x, lm);
            let nu = self
                .model
                .innovation(&self.measurements[i], &self.model.expected(x, lm));
            let ht_q = h.transpose() * self.q_inv;
            n += ht_q * h;
            g += ht_q * nu;
        }
        (n, g)
    }

    /// Minimises [`Self::objective`] from `start`: Gauss-Newton with step halving (every
    /// accepted step lowers it). Returns the pose, the objective there, the normal matrix there
    /// and the work done (pairings evaluated). `None` if the normal equations are singular.
    fn minimise(
        &self,
        centre: &Pose2,
        a: &Matrix3<f64>,
        pairs: &[(usize, usize)],
        start: Pose2,
    ) -> Option<(Pose2, f64, Matrix3<f64>, usize)> {
        let per_pass = pairs.len().max(1);
        let mut work = per_pass;
        let mut x = start;
        let mut j = self.objective(centre, a, pairs, &x);
        for _ in 0..MAX_STEPS {
            let (n, g) = self.normal_equations(centre, a, pairs, &x);
            work += per_pass;
            let delta = n.cholesky()?.solve(&g);
            // The Gauss-Newton model's decrease, g^T delta: below this the minimum is reached
            // to far better than any gate needs.
            if g.dot(&delta) <= 1e-10 * (1.0 + j) {
                break;
            }
            let mut step = 1.0;
            let mut accepted = false;
            let mut converged = false;
            for _ in 0..20 {
                let next = Pose2::new(
                    x.x + step * delta[0],
                    x.y + step * delta[1],
                    wrap_angle(x.theta + step * delta[2]),
                );
                let jn = self.objective(centre, a, pairs, &next);
                work += per_pass;
                if jn <= j {
                    converged = j - jn <= 1e-12 * (1.0 + j);
                    x = next;
                    j = jn;
                    accepted = true;
                    break;
                }
                step *= 0.5;
            }
            if converged || !accepted || delta.norm() * step < 1e-12 {
                break;
            }
        }
        let (n, _) = self.normal_equations(centre, a, pairs, &x);
        Some((x, j, n, work + per_pass))
    }

    /// The pose minimising `J` for `pairs`, from `start`, and `J` there, every pairing
    /// relinearized; and the work done. `None` if the normal equations are singular.
    pub(crate) fn solve(
        &self,
        pairs: &[(usize, usize)],
        start: Pose2,
    ) -> Option<(Solution, usize)> {
        let (pose, cost, information, work) =
            self.minimise(&self.prior, &self.p_inv, pairs, start)?;
        Some((
            Solution {
                pose,
                cost,
                information,
                relinearized_at: pairs.len(),
            },
            work,
        ))
    }

    /// The hypothesis `pairs` whose last pairing is new, from `from`, the solution of the
    /// others; and the work done. The new pairing's residual is minimised exactly against
    /// `from`'s quadratic summary of the others (O(1)); then every pairing is relinearized at
    /// once (O(k) a step) when the summary may not hold: after a step that moved the others'
    /// cost by more than [`STEP_LIMIT`] (far from where the summary was taken, it can overstate
    /// the cost as well as understate it), and for a small hypothesis
    /// ([`ALWAYS_RELINEARIZE`]) or one twice the size it had when last relinearized (so that
    /// along any branch the whole solves cost O(k) a pairing added, in all) unless the
    /// summary's cost already exceeds `reject_above` (the caller's gate rejects it).
    pub(crate) fn add(
        &self,
        from: &Solution,
        pairs: &[(usize, usize)],
        reject_above: f64,
    ) -> Option<(Solution, usize)> {
        let (&new, _) = pairs.split_last()?;
        let (pose, added, information, work) =
            self.minimise(&from.pose, &from.information, &[new], from.pose)?;
        let extended = Solution {
            pose,
            cost: from.cost + added,
            information,
            relinearized_at: from.relinearized_at,
        };
        let moved = difference(&pose, &from.pose);
        let far = moved.dot(&(from.information * moved)) > STEP_LIMIT;
        let k = pairs.len();
        let due = far || k <= ALWAYS_RELINEARIZE || k >= 2 * from.relinearized_at;
        if !due || (!far && extended.cost > reject_above) {
            return Some((extended, work));
        }
        let (solved, more) = self.solve(pairs, pose)?;
        Some((solved, work + more))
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
        let (solved, _) = r.solve(&pairs, prior).unwrap();
        let (x, j) = (solved.pose, solved.cost);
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
        let relinearized = r.solve(&pairs, prior).unwrap().0.cost;
        assert!(linear > 3.0 * relinearized, "{linear} vs {relinearized}");
    }

    /// A hypothesis grown one pairing at a time (`add`: mostly against the parent's quadratic
    /// summary, relinearized whole only now and then) against every pairing relinearized at
    /// once (`solve`, itself checked against brute force above), at every size: the same
    /// minimum and pose, to the summary's error. Thirty landmarks, a sharp sensor, noisy measurements and a prior 0.5 m
    /// and 0.1 rad off.
    #[test]
    fn pairings_added_one_at_a_time_reach_the_minimum_of_all_at_once() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        let (model, _, truth, _, prior, p) = setup();
        let mut rng = rand::rngs::StdRng::seed_from_u64(30);
        let spread = Normal::new(0.0, 6.0).unwrap();
        let landmarks: Vec<Landmark> = (0..30)
            .map(|id| Landmark {
                id,
                x: spread.sample(&mut rng),
                y: spread.sample(&mut rng),
                signature: 0.0,
            })
            .collect();
        let (nr, nb) = (
            Normal::new(0.0, 0.05).unwrap(),
            Normal::new(0.0, 0.01).unwrap(),
        );
        let z: Vec<Measurement> = landmarks
            .iter()
            .map(|l| {
                let e = model.expected(&truth, l);
                Measurement {
                    range: e.range + nr.sample(&mut rng),
                    bearing: e.bearing + nb.sample(&mut rng),
                    signature: 0.0,
                }
            })
            .collect();
        let q_inv = model.params().noise().try_inverse().unwrap();
        let r = Relinearized::new(&model, &z, &landmarks, prior, &p, q_inv).unwrap();
        let mut grown = r.empty();
        let mut pairs = Vec::new();
        let mut incremental_only = 0;
        for i in 0..landmarks.len() {
            pairs.push((i, i));
            let before = grown.relinearized_at;
            grown = r.add(&grown, &pairs, f64::INFINITY).unwrap().0;
            incremental_only += usize::from(grown.relinearized_at == before);
            let (whole, _) = r.solve(&pairs, prior).unwrap();
            // Within 0.02 of the joint distance (the gate rises about 3 a pairing): the
            // summary's third-order error where a step is not relinearized.
            assert!(
                (grown.cost - whole.cost).abs() <= 0.02,
                "{} pairings: {} added against {} at once",
                pairs.len(),
                grown.cost,
                whole.cost
            );
            assert!(
                grown.pose.distance(&whole.pose) < 5e-4,
                "{} pairings",
                pairs.len()
            );
            assert!(wrap_angle(grown.pose.theta - whole.pose.theta).abs() < 5e-5);
        }
        // Most of the additions were the O(1) kind (sizes 5-7, 9-15, 17-29 here).
        assert!(incremental_only >= 20, "{incremental_only}");
    }
}
