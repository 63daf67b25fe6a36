//! Joint Compatibility Branch and Bound (Neira & Tardos 2001): the search over hypotheses, the
//! linear joint test's incremental statistics ([`Joint`]) and a hypothesis as the search holds
//! it ([`Hypothesis`]); the relinearized test lives in `relinearize.rs`.

use nalgebra::{Matrix3, Vector3};

use crate::association::{Candidate, global_nearest};
use crate::chi2::JointGates;
use crate::relinearize::{Relinearized, Solution};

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
}

/// A hypothesis as the search holds it: the linear test's statistics, the joint distance, and
/// with the relinearized test its solution.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hypothesis {
    joint: Joint,
    d2: f64,
    solution: Option<Solution>,
}

impl Hypothesis {
    /// The empty hypothesis of a problem.
    pub(crate) fn empty(problem: &JointProblem<'_>) -> Self {
        Self {
            joint: Joint::EMPTY,
            d2: 0.0,
            solution: problem.relinearized.map(Relinearized::empty),
        }
    }

    /// This hypothesis with the last of `pairs` (the whole hypothesis, that pairing included)
    /// added, and the work it took; `None` when a system is singular. `reject_above`: a joint
    /// distance past which the caller rejects the result anyway (see [`Relinearized::add`]).
    pub(crate) fn add(
        &self,
        problem: &JointProblem<'_>,
        candidate: &Candidate,
        pairs: &[(usize, usize)],
        reject_above: f64,
    ) -> Option<(Hypothesis, usize)> {
        let joint = self.joint.with(candidate, problem.noise_inverse);
        match (problem.relinearized, &self.solution) {
            (Some(r), Some(from)) => {
                let (solution, work) = r.add(from, pairs, reject_above)?;
                Some((
                    Hypothesis {
                        joint,
                        d2: solution.cost,
                        solution: Some(solution),
                    },
                    work,
                ))
            }
            _ => Some((
                Hypothesis {
                    joint,
                    d2: joint.d2(problem.pose_cov)?,
                    solution: None,
                },
                1,
            )),
        }
    }
}

/// Joint Compatibility Branch and Bound over one cluster, within a budget of work: a node
/// visited costs one unit, a pairing tried with the linear test one, with the relinearized
/// test one per pairing evaluated in its Gauss-Newton passes.
pub(crate) struct Jcbb<'a, 'p> {
    candidates: &'a [Vec<Candidate>],
    cluster: &'a [usize],
    problem: &'p JointProblem<'a>,
    /// How many measurements from position i on in the cluster can still be paired.
    pairable_after: Vec<usize>,
    budget: usize,
    pub(crate) nodes: usize,
    pub(crate) work: usize,
    used: Vec<bool>,
    current: Vec<Option<usize>>,
    pub(crate) best: Vec<Option<usize>>,
    best_pairs: usize,
    /// The best hypothesis' joint distance.
    pub(crate) best_d2: f64,
    /// The current hypothesis' pairings (measurement, landmark), earlier clusters' included.
    hypothesis: Vec<(usize, usize)>,
}

impl<'a, 'p> Jcbb<'a, 'p> {
    pub(crate) fn new(
        candidates: &'a [Vec<Candidate>],
        cluster: &'a [usize],
        problem: &'p JointProblem<'a>,
        budget: usize,
    ) -> Self {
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
            problem,
            pairable_after,
            budget,
            nodes: 0,
            work: 0,
            used: vec![false; landmark_count],
            current: vec![None; n],
            best: vec![None; n],
            best_pairs: 0,
            best_d2: f64::INFINITY,
            hypothesis: Vec::new(),
        }
    }

    /// Whether the search ran past its budget (its best is then not the optimum).
    pub(crate) fn exhausted(&self) -> bool {
        self.work > self.budget
    }

    /// Searches the cluster, starting from `base`, the hypothesis of the pairings `base_pairs`
    /// made in earlier clusters.
    pub(crate) fn run(&mut self, base: &Hypothesis, base_pairs: &[(usize, usize)]) {
        self.hypothesis = base_pairs.to_vec();
        self.visit(0, 0, base);
    }

    fn visit(&mut self, i: usize, pairs: usize, node: &Hypothesis) {
        self.nodes += 1;
        self.work += 1;
        if self.exhausted() {
            return;
        }
        // Even pairing every measurement left cannot reach the best, or can only tie it at a
        // joint distance no lower (adding a pairing never lowers it): prune.
        let reachable = pairs + self.pairable_after[i];
        if reachable < self.best_pairs || (reachable == self.best_pairs && node.d2 >= self.best_d2)
        {
            return;
        }
        if i == self.cluster.len() {
            if pairs > self.best_pairs || (pairs == self.best_pairs && node.d2 < self.best_d2) {
                self.best_pairs = pairs;
                self.best_d2 = node.d2;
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
            self.hypothesis.push((measurement, c.landmark));
            let gate = self.problem.gates.gate(self.hypothesis.len());
            let extended = node.add(self.problem, c, &self.hypothesis, gate);
            if let Some((next, work)) = extended {
                self.work += work;
                if next.d2 <= gate && !self.exhausted() {
                    self.used[c.landmark] = true;
                    self.current[i] = Some(c.landmark);
                    self.visit(i + 1, pairs + 1, &next);
                    self.current[i] = None;
                    self.used[c.landmark] = false;
                }
            }
            self.hypothesis.pop();
            if self.exhausted() {
                return;
            }
        }
        // Leave measurement i unpaired.
        self.visit(i + 1, pairs, node);
    }
}

/// What [`jcbb`] found: per measurement the landmark index or none, and the effort.
pub(crate) struct Found {
    pub(crate) pairings: Vec<Option<usize>>,
    pub(crate) nodes: usize,
    pub(crate) work: usize,
    pub(crate) fell_back: bool,
}

/// The pairings chosen so far in the cluster-by-cluster search, as one hypothesis.
#[derive(Clone)]
struct Decided {
    hypothesis: Hypothesis,
    pairs: Vec<(usize, usize)>,
}

impl Decided {
    /// Adds the pairings in order; with `gated`, only those that keep the hypothesis jointly
    /// compatible (without, a pairing whose system is singular still counts, chosen jointly
    /// compatible by a search, but does not move the pose). Returns the work done.
    fn admit<'c>(
        &mut self,
        problem: &JointProblem<'_>,
        pairings: impl IntoIterator<Item = (usize, &'c Candidate)>,
        gated: bool,
    ) -> usize {
        let mut work = 0;
        for (i, c) in pairings {
            self.pairs.push((i, c.landmark));
            let gate = if gated {
                problem.gates.gate(self.pairs.len())
            } else {
                f64::INFINITY
            };
            let extended = self.hypothesis.add(problem, c, &self.pairs, gate);
            work += extended.as_ref().map_or(1, |(_, w)| *w);
            match extended {
                Some((next, _)) if next.d2 <= gate => self.hypothesis = next,
                _ if !gated => {}
                _ => {
                    self.pairs.pop();
                }
            }
        }
        work
    }
}

/// The candidate of measurement `i` for landmark `j`.
fn candidate(candidates: &[Vec<Candidate>], i: usize, j: usize) -> Option<&Candidate> {
    candidates[i].iter().find(|c| c.landmark == j)
}

/// JCBB over the clusters `groups` (see [`crate::associate`]): first the exact search over every
/// measurement at once (cluster after cluster, so that the shared pose couples all pairings)
/// within `budget`; past it, cluster by cluster, each search starting from the pairings the
/// clusters before it chose, so that every pairing made is jointly compatible with all the
/// others. A cluster past its own budget, or any once 8 budgets are spent, takes the better (more
/// pairings, then lower joint distance) of its search's best so far and GNN's assignment cut to the part jointly
/// compatible with everything decided (pairings admitted nearest first).
pub(crate) fn jcbb(
    candidates: &[Vec<Candidate>],
    groups: &[Vec<usize>],
    problem: &JointProblem<'_>,
    budget: usize,
    gate: f64,
) -> Found {
    let mut found = Found {
        pairings: vec![None; candidates.len()],
        nodes: 0,
        work: 0,
        fell_back: false,
    };
    let everyone: Vec<usize> = groups.concat();
    let empty = Hypothesis::empty(problem);
    let mut whole = Jcbb::new(candidates, &everyone, problem, budget);
    whole.run(&empty, &[]);
    (found.nodes, found.work) = (whole.nodes, whole.work);
    if !whole.exhausted() {
        for (&i, &j) in everyone.iter().zip(&whole.best) {
            found.pairings[i] = j;
        }
        return found;
    }
    let total_budget = budget.saturating_mul(8);
    let mut decided = Decided {
        hypothesis: empty,
        pairs: Vec::new(),
    };
    for cluster in groups {
        let budget = budget.min(total_budget.saturating_sub(found.work));
        let mut search = Jcbb::new(candidates, cluster, problem, budget);
        search.run(&decided.hypothesis, &decided.pairs);
        found.nodes += search.nodes;
        found.work += search.work;
        let searched: Vec<(usize, &Candidate)> = cluster
            .iter()
            .zip(&search.best)
            .filter_map(|(&i, j)| Some((i, candidate(candidates, i, (*j)?)?)))
            .collect();
        let before = decided.pairs.len();
        if search.exhausted() {
            found.fell_back = true;
            let mut nearest: Vec<(usize, &Candidate)> = global_nearest(candidates, cluster, gate)
                .into_iter()
                .filter_map(|(i, j)| Some((i, candidate(candidates, i, j?)?)))
                .collect();
            nearest.sort_by(|a, b| a.1.d2.total_cmp(&b.1.d2));
            let mut trial = decided.clone();
            found.work += trial.admit(problem, nearest, true);
            let (kept, searched_pairs) = (trial.pairs.len() - before, searched.len());
            if kept > searched_pairs
                || (kept == searched_pairs && trial.hypothesis.d2 < search.best_d2)
            {
                decided = trial;
            } else {
                found.work += decided.admit(problem, searched, false);
            }
        } else {
            found.work += decided.admit(problem, searched, false);
        }
        for &(i, j) in &decided.pairs[before..] {
            found.pairings[i] = Some(j);
        }
    }
    found
}
