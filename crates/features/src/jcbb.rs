//! Joint Compatibility Branch and Bound (Neira & Tardos 2001): the search over hypotheses and
//! the joint test's incremental statistics ([`Joint`]); the relinearized test lives in
//! `relinearize.rs`.

use nalgebra::{Matrix3, Vector3};
use sensor_models_maps::Pose2;

use crate::association::Candidate;
use crate::chi2::JointGates;
use crate::relinearize::Relinearized;

/// The sufficient statistics of a hypothesis for the joint test: with `D = blockdiag(Q)` and
/// the stacked pose Jacobian `H`, `S = H P H^T + D` and, by the Woodbury identity,
/// `nu^T S^-1 nu = a - b^T (I + P C)^-1 P b` with `a = sum nu_i^T Q^-1 nu_i`,
/// `b = sum H_i^T Q^-1 nu_i`, `C = sum H_i^T Q^-1 H_i`. Adding a pairing adds to each: the joint
/// test of a hypothesis of any size is one 3 x 3 solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Joint {
    a: f64,
    b: Vector3<f64>,
    c: Matrix3<f64>,
}

impl Joint {
    pub(crate) const EMPTY: Joint = Joint {
        a: 0.0,
        b: Vector3::new(0.0, 0.0, 0.0),
        c: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    pub(crate) fn with(&self, candidate: &Candidate, q_inv: &Matrix3<f64>) -> Joint {
        let qv = q_inv * candidate.innovation;
        let ht = candidate.h.transpose();
        Joint {
            a: self.a + candidate.innovation.dot(&qv),
            b: self.b + ht * qv,
            c: self.c + ht * q_inv * candidate.h,
        }
    }

    /// The joint squared Mahalanobis distance, or `None` if the system is singular.
    pub(crate) fn d2(&self, p: &Matrix3<f64>) -> Option<f64> {
        let m = Matrix3::identity() + p * self.c;
        let pb = p * self.b;
        let x = m.lu().solve(&pb)?;
        Some(self.a - self.b.dot(&x))
    }
}

/// What every JCBB search of one association problem shares.
pub(crate) struct JointProblem<'a> {
    pub(crate) pose_cov: &'a Matrix3<f64>,
    pub(crate) noise_inverse: &'a Matrix3<f64>,
    pub(crate) gates: &'a JointGates,
    /// The relinearized joint test, when asked for (and the pose is uncertain).
    pub(crate) relinearized: Option<&'a Relinearized<'a>>,
    /// The believed pose.
    pub(crate) prior: Pose2,
}

/// Joint Compatibility Branch and Bound over one cluster.
pub(crate) struct Jcbb<'a> {
    candidates: &'a [Vec<Candidate>],
    cluster: &'a [usize],
    pose_cov: &'a Matrix3<f64>,
    noise_inverse: &'a Matrix3<f64>,
    /// The joint chi-square gates by number of pairings.
    gates: &'a JointGates,
    /// How many measurements from position i on in the cluster can still be paired.
    pairable_after: Vec<usize>,
    budget: usize,
    pub(crate) nodes: usize,
    used: Vec<bool>,
    current: Vec<Option<usize>>,
    pub(crate) best: Vec<Option<usize>>,
    best_pairs: usize,
    best_d2: f64,
    /// Pairings already made in earlier clusters (they count toward the joint gate).
    base_pairs: usize,
    /// The relinearized joint test, when asked for (and the pose is uncertain).
    relinearized: Option<&'a Relinearized<'a>>,
    /// The believed pose.
    prior: Pose2,
    /// The current hypothesis' pairings (measurement, landmark), earlier clusters' included.
    hypothesis: Vec<(usize, usize)>,
}

impl<'a> Jcbb<'a> {
    pub(crate) fn new(
        candidates: &'a [Vec<Candidate>],
        cluster: &'a [usize],
        problem: &JointProblem<'a>,
        budget: usize,
    ) -> Self {
        let JointProblem {
            pose_cov,
            noise_inverse,
            gates,
            relinearized,
            prior,
        } = *problem;
        let n = cluster.len();
        let mut pairable_after = vec![0usize; n + 1];
        for i in (0..n).rev() {
            pairable_after[i] =
                pairable_after[i + 1] + usize::from(!candidates[cluster[i]].is_empty());
        }
        let landmark_count = candidates
            .iter()
            .flat_map(|row| row.iter().map(|c| c.landmark + 1))
            .max()
            .unwrap_or(0);
        Self {
            candidates,
            cluster,
            pose_cov,
            noise_inverse,
            gates,
            pairable_after,
            budget,
            nodes: 0,
            used: vec![false; landmark_count],
            current: vec![None; n],
            best: vec![None; n],
            best_pairs: 0,
            best_d2: f64::INFINITY,
            base_pairs: 0,
            relinearized,
            prior,
            hypothesis: Vec::new(),
        }
    }

    /// Searches the cluster, starting from the hypothesis `base` of the pairings `base_pairs`
    /// made in earlier clusters.
    pub(crate) fn run(&mut self, base: Joint, base_pairs: &[(usize, usize)]) {
        self.base_pairs = base_pairs.len();
        self.hypothesis = base_pairs.to_vec();
        let (estimate, d2) = match self.relinearized {
            Some(r) => r
                .solve(&self.hypothesis, self.prior)
                .unwrap_or((self.prior, 0.0)),
            None => (self.prior, base.d2(self.pose_cov).unwrap_or(0.0)),
        };
        self.visit(0, 0, base, d2, estimate);
    }

    /// The joint distance of the hypothesis extended by `c` for measurement `measurement`,
    /// and its pose estimate.
    fn extend(
        &mut self,
        joint: &Joint,
        estimate: Pose2,
        measurement: usize,
        c: &Candidate,
    ) -> Option<(Joint, f64, Pose2)> {
        let next = joint.with(c, self.noise_inverse);
        match self.relinearized {
            Some(r) => {
                self.hypothesis.push((measurement, c.landmark));
                let solved = r.solve(&self.hypothesis, estimate);
                self.hypothesis.pop();
                let (x, d2) = solved?;
                Some((next, d2, x))
            }
            None => Some((next, next.d2(self.pose_cov)?, estimate)),
        }
    }

    fn visit(&mut self, i: usize, pairs: usize, joint: Joint, d2: f64, estimate: Pose2) {
        self.nodes += 1;
        if self.nodes > self.budget {
            return;
        }
        // Even pairing every measurement left cannot reach the best: prune.
        if pairs + self.pairable_after[i] < self.best_pairs {
            return;
        }
        if i == self.cluster.len() {
            if pairs > self.best_pairs || (pairs == self.best_pairs && d2 < self.best_d2) {
                self.best_pairs = pairs;
                self.best_d2 = d2;
                self.best.clone_from(&self.current);
            }
            return;
        }
        let measurement = self.cluster[i];
        let row = &self.candidates[measurement];
        for c in row {
            if self.used[c.landmark] {
                continue;
            }
            let Some((next, next_d2, next_estimate)) =
                self.extend(&joint, estimate, measurement, c)
            else {
                continue;
            };
            if next_d2 <= self.gates.gate(self.base_pairs + pairs + 1) {
                self.used[c.landmark] = true;
                self.current[i] = Some(c.landmark);
                self.hypothesis.push((measurement, c.landmark));
                self.visit(i + 1, pairs + 1, next, next_d2, next_estimate);
                self.hypothesis.pop();
                self.current[i] = None;
                self.used[c.landmark] = false;
                if self.nodes > self.budget {
                    return;
                }
            }
        }
        // Leave measurement i unpaired.
        self.visit(i + 1, pairs, joint, d2, estimate);
    }
}
