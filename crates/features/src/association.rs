//! Data association: which landmark did each measurement see? [`associate`].

use nalgebra::{Matrix3, Vector3};
use sensor_models_maps::{LandmarkMap, Pose2};

use crate::chi2::{JointGates, chi_square_quantile};
use crate::jcbb::{JointProblem, jcbb};
use crate::model::{FeatureModel, Measurement, mahalanobis_squared};
use crate::relinearize::Relinearized;

/// The association methods.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AssociationMethod {
    /// Each measurement takes the landmark of largest likelihood (the book's argmax; with a pose
    /// covariance, Table 7.3's `det(2 pi S)^(-1/2) exp(-d^2 / 2)`). Never refuses.
    MaximumLikelihood,
    /// Each measurement takes the landmark of smallest Mahalanobis distance within the gate, or
    /// none. Two measurements may take one landmark.
    NearestNeighbor,
    /// Global nearest neighbour: the one-to-one assignment of least total squared Mahalanobis
    /// distance (Hungarian method), a measurement left unassigned at the price of the gate.
    GlobalNearestNeighbor,
    /// Joint Compatibility Branch and Bound (Neira & Tardos 2001): the largest set of pairings
    /// that is jointly compatible (the joint chi-square test at every node), ties broken by the
    /// joint distance; past the budget of work, the global nearest neighbour cut to its
    /// jointly compatible part.
    Jcbb,
}

impl AssociationMethod {
    /// Every method, in the order the reports and benches list them.
    pub const ALL: [AssociationMethod; 4] = [
        Self::MaximumLikelihood,
        Self::NearestNeighbor,
        Self::GlobalNearestNeighbor,
        Self::Jcbb,
    ];
}

impl std::str::FromStr for AssociationMethod {
    type Err = sensor_models_core::InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "ml" => Ok(Self::MaximumLikelihood),
            "nn" => Ok(Self::NearestNeighbor),
            "gnn" => Ok(Self::GlobalNearestNeighbor),
            "jcbb" => Ok(Self::Jcbb),
            other => Err(sensor_models_core::InvalidValue::new(
                "method",
                other,
                "expected ml, nn, gnn or jcbb",
            )),
        }
    }
}

/// Options of [`associate`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct AssociationOptions {
    /// The method.
    pub method: AssociationMethod,
    /// Gate probability of the chi-square tests (0.95: 95% of true pairings pass).
    pub gate_probability: f64,
    /// JCBB's joint gate probability. `None` (the default): [`DEFAULT_JOINT_GATE`] (0.999) or
    /// `gate_probability` if that is higher; `Some(p)`: exactly p (`Some(gate_probability)` is
    /// Neira & Tardos' single probability). A joint gate of probability p rejects the hypothesis
    /// of all the true pairings in a share 1 - p of scenes, and JCBB then drops a true pairing
    /// that nearest neighbour keeps; at 0.999 over individual gates of 0.95 it keeps as many as
    /// nearest neighbour does and pairs no more wrongly (docs/models.md).
    pub joint_gate_probability: Option<f64>,
    /// The robot pose's covariance (zero: a known pose).
    pub pose_covariance: Matrix3<f64>,
    /// JCBB's budget of work before it searches cluster by cluster, and past eight of them
    /// falls back to the global nearest neighbour: in pairings evaluated (a node visited or a
    /// pairing tried with the linear test is one; with the relinearized test, one per pairing
    /// in each Gauss-Newton pass). About 30-60 ns a unit on one core.
    pub work_budget: usize,
    /// JCBB's joint test at each hypothesis' own pose estimate (Gauss-Newton on the pairings
    /// and the pose prior, [`JointTest::Relinearized`], the default) or linearised once at the
    /// believed pose ([`JointTest::Linear`], Neira & Tardos' original).
    pub joint_test: JointTest,
}

/// JCBB's default budget of work ([`AssociationOptions::work_budget`]): a few tens of
/// milliseconds a search.
pub const DEFAULT_WORK_BUDGET: usize = 1_000_000;

/// JCBB's joint gate probability unless [`AssociationOptions::joint_gate_probability`] says
/// otherwise (or the individual gates are wider).
pub const DEFAULT_JOINT_GATE: f64 = 0.999;

impl AssociationOptions {
    /// The probability JCBB's joint test gates at: `joint_gate_probability`, or by default the
    /// larger of [`DEFAULT_JOINT_GATE`] and `gate_probability`.
    pub fn joint_gate(&self) -> f64 {
        self.joint_gate_probability
            .unwrap_or(DEFAULT_JOINT_GATE.max(self.gate_probability))
    }
}

/// How JCBB evaluates the joint compatibility of a hypothesis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum JointTest {
    /// `nu^T S^-1 nu` with every measurement function linearised at the believed pose: one
    /// 3 x 3 solve per node whatever the hypothesis' size. Exact when the pose is known; off
    /// by the linearisation error otherwise, which dominates when the sensor is much sharper
    /// than the pose prior (true hypotheses then fail the gate and are left out).
    Linear,
    /// The minimum over the pose of `(x - x0)^T P^-1 (x - x0) + sum nu_i(x)^T Q^-1 nu_i(x)`,
    /// by Gauss-Newton warm-started from the parent hypothesis' estimate: the same statistic
    /// with the linearisation error removed. A pairing tried is added against the parent's
    /// quadratic summary (O(1)); the whole hypothesis is relinearized (O(k) a step for k
    /// pairings) while it is small, when its size has doubled since it last was, and after a
    /// large step.
    #[default]
    Relinearized,
}

impl Default for AssociationOptions {
    fn default() -> Self {
        Self {
            method: AssociationMethod::Jcbb,
            gate_probability: 0.95,
            joint_gate_probability: None,
            pose_covariance: Matrix3::zeros(),
            work_budget: DEFAULT_WORK_BUDGET,
            joint_test: JointTest::default(),
        }
    }
}

/// The result of [`associate`].
#[derive(Clone, Debug, PartialEq)]
pub struct Association {
    /// Per measurement, the landmark id or none.
    pub correspondences: Vec<Option<u32>>,
    /// JCBB's nodes visited (0 for the other methods).
    pub nodes: usize,
    /// JCBB's work done, in the units of [`AssociationOptions::work_budget`] (0 for the other
    /// methods).
    pub work: usize,
    /// JCBB exceeded its budget and answered with the global nearest neighbour.
    pub fell_back: bool,
}

/// One measurement's pairing with one landmark inside the individual gate.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Candidate {
    /// Index of the landmark in the map.
    pub(crate) landmark: usize,
    /// `z - z_hat`, bearing wrapped.
    pub(crate) innovation: Vector3<f64>,
    /// The pose Jacobian of the expected measurement.
    pub(crate) h: Matrix3<f64>,
    /// The squared Mahalanobis distance under `S = H P H^T + Q`.
    pub(crate) d2: f64,
}

/// Associates each measurement, taken from robot pose `pose` (covariance in `options`), with a
/// landmark of `map`.
///
/// Cost: every (measurement, landmark) pair's expected measurement is computed once (O(n m)
/// cheap operations; pairs outside the gate by range or bearing alone are dropped before their
/// covariance is formed, exactly). The gated methods then work on the pairs inside the gate
/// only: GNN and JCBB split the measurements into clusters that share no candidate landmark and
/// solve each alone (exact for GNN, whose assignment problem separates; for JCBB see below).
/// JCBB's linear joint test is incremental, a 3 x 3 solve per pairing tried whatever the
/// hypothesis' size; the relinearized test adds a pairing against the parent hypothesis'
/// quadratic summary (a few 3 x 3 Gauss-Newton steps) and relinearizes the whole hypothesis only
/// when that summary may not hold (small hypotheses, sizes doubled, large steps): O(1) a
/// pairing tried, O(k) a pairing accepted, amortised.
///
/// JCBB: the largest jointly compatible hypothesis over all measurements (ties broken by the
/// joint distance), by branch and bound within `work_budget`; past the budget, cluster by
/// cluster, each the largest hypothesis jointly compatible with the pairings already chosen in
/// the clusters before it (exact within a cluster, greedy across clusters; with a known pose,
/// `P = 0`, clusters are independent and this is exact too). A cluster whose search exceeds
/// `work_budget`, and every cluster once 8 x `work_budget` has been spent in all, is answered
/// by the better of the search's best so far and GNN's assignment cut to its jointly
/// compatible part (`fell_back`).
pub fn associate(
    model: &FeatureModel,
    map: &LandmarkMap,
    pose: &Pose2,
    measurements: &[Measurement],
    options: &AssociationOptions,
) -> Association {
    let landmarks = map.landmarks();
    let ids: Vec<u32> = landmarks.iter().map(|l| l.id).collect();
    let gate = chi_square_quantile(options.gate_probability, 3);
    let p = &options.pose_covariance;
    let plain = |correspondences| Association {
        correspondences,
        nodes: 0,
        work: 0,
        fell_back: false,
    };
    if options.method == AssociationMethod::MaximumLikelihood {
        // Every landmark is a candidate: streamed, nothing stored.
        let choose = |z: &Measurement| -> Option<u32> {
            let mut best: Option<(usize, f64)> = None;
            for (j, l) in landmarks.iter().enumerate() {
                let v = model.innovation(z, &model.expected(pose, l));
                let s = model.innovation_covariance(pose, l, p);
                let Some(d2) = mahalanobis_squared(&v, &s) else {
                    continue;
                };
                let cost = 0.5 * d2 + 0.5 * s.determinant().ln();
                if best.is_none_or(|(_, c)| cost < c) {
                    best = Some((j, cost));
                }
            }
            best.map(|(j, _)| ids[j])
        };
        return plain(measurements.iter().map(choose).collect());
    }
    let candidates = gated_candidates(model, landmarks, pose, measurements, p, gate);
    match options.method {
        AssociationMethod::NearestNeighbor => plain(
            candidates
                .iter()
                .map(|row| {
                    row.iter()
                        .min_by(|a, b| a.d2.total_cmp(&b.d2))
                        .map(|c| ids[c.landmark])
                })
                .collect(),
        ),
        AssociationMethod::GlobalNearestNeighbor => {
            let mut out = vec![None; measurements.len()];
            for cluster in clusters(&candidates, landmarks.len()) {
                for (i, j) in global_nearest(&candidates, &cluster, gate) {
                    out[i] = j.map(|j| ids[j]);
                }
            }
            plain(out)
        }
        _ => {
            let noise_inverse = model
                .params()
                .noise()
                .try_inverse()
                .unwrap_or_else(Matrix3::zeros);
            let gates = JointGates::new(options.joint_gate());
            let relinearized = match options.joint_test {
                JointTest::Relinearized => {
                    Relinearized::new(model, measurements, landmarks, *pose, p, noise_inverse)
                }
                JointTest::Linear => None,
            };
            let problem = JointProblem {
                pose_cov: p,
                noise_inverse: &noise_inverse,
                gates: &gates,
                relinearized: relinearized.as_ref(),
            };
            let groups = clusters(&candidates, landmarks.len());
            let found = jcbb(&candidates, &groups, &problem, options.work_budget, gate);
            Association {
                correspondences: found.pairings.iter().map(|j| j.map(|j| ids[j])).collect(),
                nodes: found.nodes,
                work: found.work,
                fell_back: found.fell_back,
            }
        }
    }
}

/// Each measurement's candidates: the landmarks inside its individual gate, nearest first.
fn gated_candidates(
    model: &FeatureModel,
    landmarks: &[sensor_models_maps::Landmark],
    pose: &Pose2,
    measurements: &[Measurement],
    p: &Matrix3<f64>,
    gate: f64,
) -> Vec<Vec<Candidate>> {
    // Since d^2 >= v_k^2 / S_kk for each component k of an SPD S, and
    // S_kk <= |H_k|^2 trace(P) + Q_kk, a pair whose range or bearing innovation alone exceeds
    // the gate under that bound is outside the gate: skipped exactly, before S is formed.
    let trace_p = p.trace().max(0.0);
    let q = model.params().noise();
    measurements
        .iter()
        .map(|z| {
            let mut row: Vec<Candidate> = landmarks
                .iter()
                .enumerate()
                .filter_map(|(j, l)| {
                    let v = model.innovation(z, &model.expected(pose, l));
                    let h = model.jacobian_pose(pose, l);
                    for k in 0..2 {
                        let bound = h.row(k).norm_squared() * trace_p + q[(k, k)];
                        if v[k] * v[k] > gate * bound {
                            return None;
                        }
                    }
                    let s = h * p * h.transpose() + q;
                    let d2 = mahalanobis_squared(&v, &s)?;
                    (d2 <= gate).then_some(Candidate {
                        landmark: j,
                        innovation: v,
                        h,
                        d2,
                    })
                })
                .collect();
            row.sort_by(|a, b| a.d2.total_cmp(&b.d2));
            row
        })
        .collect()
}

/// The measurements grouped so that no two groups share a candidate landmark (connected
/// components of the candidate graph), each group in measurement order; measurements with no
/// candidate are left out (they stay unassigned).
fn clusters(candidates: &[Vec<Candidate>], landmark_count: usize) -> Vec<Vec<usize>> {
    let n = candidates.len();
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    let mut owner = vec![usize::MAX; landmark_count];
    for (i, row) in candidates.iter().enumerate() {
        for c in row {
            match owner[c.landmark] {
                usize::MAX => owner[c.landmark] = i,
                k => {
                    let (a, b) = (find(&mut parent, i), find(&mut parent, k));
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut index_of_root = vec![usize::MAX; n];
    let mut groups: Vec<Vec<usize>> = Vec::new();
    for (i, row) in candidates.iter().enumerate() {
        if row.is_empty() {
            continue;
        }
        let r = find(&mut parent, i);
        if index_of_root[r] == usize::MAX {
            index_of_root[r] = groups.len();
            groups.push(Vec::new());
        }
        groups[index_of_root[r]].push(i);
    }
    groups
}

/// GNN within one cluster: the one-to-one assignment of least total d^2 over the cluster's
/// measurements x (its landmarks + one "none" per measurement, priced at the gate).
pub(crate) fn global_nearest(
    candidates: &[Vec<Candidate>],
    cluster: &[usize],
    gate: f64,
) -> Vec<(usize, Option<usize>)> {
    let mut columns: Vec<usize> = cluster
        .iter()
        .flat_map(|&i| candidates[i].iter().map(|c| c.landmark))
        .collect();
    columns.sort_unstable();
    columns.dedup();
    let r = cluster.len();
    let m = columns.len();
    const FORBIDDEN: f64 = 1e12;
    let cost = |row: usize, col: usize| -> f64 {
        if col < m {
            let j = columns[col];
            candidates[cluster[row]]
                .iter()
                .find(|c| c.landmark == j)
                .map_or(FORBIDDEN, |c| c.d2)
        } else if col - m == row {
            gate
        } else {
            FORBIDDEN
        }
    };
    hungarian(r, m + r, cost)
        .into_iter()
        .enumerate()
        .map(|(row, col)| (cluster[row], (col < m).then(|| columns[col])))
        .collect()
}

/// Minimum-cost assignment of `rows <= cols` rows to distinct columns (Kuhn-Munkres with
/// potentials, O(rows^2 cols)). Returns each row's column.
fn hungarian(rows: usize, cols: usize, cost: impl Fn(usize, usize) -> f64) -> Vec<usize> {
    // 1-based arrays as in the classic formulation; column 0 is a sentinel.
    let mut u = vec![0.0; rows + 1];
    let mut v = vec![0.0; cols + 1];
    let mut owner = vec![0usize; cols + 1]; // owner[j] = row matched to column j
    let mut way = vec![0usize; cols + 1];
    for i in 1..=rows {
        owner[0] = i;
        let mut j0 = 0;
        let mut min_to = vec![f64::INFINITY; cols + 1];
        let mut used = vec![false; cols + 1];
        loop {
            used[j0] = true;
            let i0 = owner[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=cols {
                if !used[j] {
                    let reduced = cost(i0 - 1, j - 1) - u[i0] - v[j];
                    if reduced < min_to[j] {
                        min_to[j] = reduced;
                        way[j] = j0;
                    }
                    if min_to[j] < delta {
                        delta = min_to[j];
                        j1 = j;
                    }
                }
            }
            for j in 0..=cols {
                if used[j] {
                    u[owner[j]] += delta;
                    v[j] -= delta;
                } else {
                    min_to[j] -= delta;
                }
            }
            j0 = j1;
            if owner[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            owner[j0] = owner[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![0usize; rows];
    for j in 1..=cols {
        if owner[j] > 0 {
            out[owner[j] - 1] = j - 1;
        }
    }
    out
}

sensor_models_core::option_setters!(AssociationOptions {
    with_method => method: AssociationMethod,
    with_gate_probability => gate_probability: f64,
    with_joint_gate_probability => joint_gate_probability: Option<f64>,
    with_pose_covariance => pose_covariance: Matrix3<f64>,
    with_work_budget => work_budget: usize,
    with_joint_test => joint_test: JointTest,
});

#[cfg(test)]
mod tests {
    use super::*;
    use crate::jcbb::Joint;
    use nalgebra::DMatrix;
    use rand::{RngExt, SeedableRng};

    /// The incremental joint distance against the dense `nu^T S^-1 nu` with S built whole.
    #[test]
    fn the_incremental_joint_test_equals_the_dense_one() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let q = Matrix3::from_diagonal(&Vector3::new(0.04, 0.001, 0.01));
        let q_inv = q.try_inverse().unwrap();
        for &scale in &[0.0, 1e-4, 0.05, 1.0] {
            let a = Matrix3::from_fn(|_, _| rng.random_range(-1.0..1.0));
            let p = a * a.transpose() * scale;
            for k in 1..=6 {
                let cands: Vec<Candidate> = (0..k)
                    .map(|j| Candidate {
                        landmark: j,
                        innovation: Vector3::from_fn(|_, _| rng.random_range(-0.3..0.3)),
                        h: Matrix3::from_fn(|r, _| {
                            if r == 2 {
                                0.0
                            } else {
                                rng.random_range(-2.0..2.0)
                            }
                        }),
                        d2: 0.0,
                    })
                    .collect();
                let joint = cands.iter().fold(Joint::EMPTY, |j, c| j.with(c, &q_inv));
                let mut h = DMatrix::<f64>::zeros(3 * k, 3);
                let mut nu = nalgebra::DVector::<f64>::zeros(3 * k);
                for (r, c) in cands.iter().enumerate() {
                    h.view_mut((3 * r, 0), (3, 3)).copy_from(&c.h);
                    nu.rows_mut(3 * r, 3).copy_from(&c.innovation);
                }
                let pd = DMatrix::from_iterator(3, 3, p.iter().copied());
                let mut s = &h * pd * h.transpose();
                for r in 0..k {
                    let mut block = s.view_mut((3 * r, 3 * r), (3, 3));
                    block += q;
                }
                let dense = nu.dot(&s.cholesky().unwrap().solve(&nu));
                let fast = joint.d2(&p).unwrap();
                assert!(
                    (dense - fast).abs() <= 1e-9 * dense.max(1.0),
                    "{scale} {k}: {dense} vs {fast}"
                );
            }
        }
    }

    /// Clusters share no landmark and cover every measurement that has a candidate.
    #[test]
    fn clusters_partition_the_candidate_graph() {
        let c = |landmark| Candidate {
            landmark,
            innovation: Vector3::zeros(),
            h: Matrix3::zeros(),
            d2: 0.0,
        };
        let candidates = vec![
            vec![c(0), c(1)],
            vec![],
            vec![c(2)],
            vec![c(1), c(3)],
            vec![c(4)],
            vec![c(3)],
        ];
        let groups = clusters(&candidates, 5);
        assert_eq!(groups, vec![vec![0, 3, 5], vec![2], vec![4]]);
    }
}
