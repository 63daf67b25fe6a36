//! Data association: which landmark did each measurement see? [`associate`].

use nalgebra::{DMatrix, DVector, Matrix3};
use sensor_models_maps::{LandmarkMap, Pose2};

use crate::chi2::chi_square_quantile;
use crate::model::{FeatureModel, Measurement, mahalanobis_squared};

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
    /// joint distance; past the node budget, the global nearest neighbour.
    Jcbb,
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
    /// The robot pose's covariance (zero: a known pose).
    pub pose_covariance: Matrix3<f64>,
    /// JCBB's node budget before it falls back to the global nearest neighbour.
    pub node_budget: usize,
}

impl Default for AssociationOptions {
    fn default() -> Self {
        Self {
            method: AssociationMethod::Jcbb,
            gate_probability: 0.95,
            pose_covariance: Matrix3::zeros(),
            node_budget: 100_000,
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
    /// JCBB exceeded its budget and answered with the global nearest neighbour.
    pub fell_back: bool,
}

/// Per (measurement, landmark): the innovation, its covariance and the squared distance.
struct Pairing {
    innovation: nalgebra::Vector3<f64>,
    d2: f64,
    log_det: f64,
}

/// Associates each measurement, taken from robot pose `pose` (covariance in `options`), with a
/// landmark of `map`.
pub fn associate(
    model: &FeatureModel,
    map: &LandmarkMap,
    pose: &Pose2,
    measurements: &[Measurement],
    options: &AssociationOptions,
) -> Association {
    let landmarks = map.landmarks();
    let gate = chi_square_quantile(options.gate_probability, 3);
    // The gated methods never use a pairing outside the gate. Since d^2 >= v_k^2 / S_kk for each
    // component k of an SPD S, and S_kk <= |H_k|^2 trace(P) + Q_kk, a pairing whose range or
    // bearing innovation alone exceeds the gate under that bound is skipped exactly, before S is
    // formed.
    let prefilter = options.method != AssociationMethod::MaximumLikelihood;
    let trace_p = options.pose_covariance.trace().max(0.0);
    let q = model.params().noise();
    let pairings: Vec<Vec<Option<Pairing>>> = measurements
        .iter()
        .map(|z| {
            landmarks
                .iter()
                .map(|l| {
                    let v = model.innovation(z, &model.expected(pose, l));
                    if prefilter {
                        let h = model.jacobian_pose(pose, l);
                        for k in 0..2 {
                            let bound = h.row(k).norm_squared() * trace_p + q[(k, k)];
                            if v[k] * v[k] > gate * bound {
                                return None;
                            }
                        }
                    }
                    let s = model.innovation_covariance(pose, l, &options.pose_covariance);
                    let d2 = mahalanobis_squared(&v, &s)?;
                    Some(Pairing {
                        innovation: v,
                        d2,
                        log_det: s.determinant().ln(),
                    })
                })
                .collect()
        })
        .collect();
    let ids: Vec<u32> = landmarks.iter().map(|l| l.id).collect();
    let plain = |correspondences| Association {
        correspondences,
        nodes: 0,
        fell_back: false,
    };
    match options.method {
        AssociationMethod::MaximumLikelihood => plain(
            pairings
                .iter()
                .map(|row| best(row, |p| 0.5 * p.d2 + 0.5 * p.log_det).map(|j| ids[j]))
                .collect(),
        ),
        AssociationMethod::NearestNeighbor => plain(
            pairings
                .iter()
                .map(|row| {
                    best(row, |p| p.d2)
                        .filter(|&j| row[j].as_ref().is_some_and(|p| p.d2 <= gate))
                        .map(|j| ids[j])
                })
                .collect(),
        ),
        AssociationMethod::GlobalNearestNeighbor => plain(
            global_nearest(&pairings, gate)
                .into_iter()
                .map(|j| j.map(|j| ids[j]))
                .collect(),
        ),
        AssociationMethod::Jcbb => {
            let mut search = Jcbb::new(model, map, pose, &pairings, options, gate);
            search.run();
            if search.nodes > options.node_budget {
                return Association {
                    correspondences: global_nearest(&pairings, gate)
                        .into_iter()
                        .map(|j| j.map(|j| ids[j]))
                        .collect(),
                    nodes: search.nodes,
                    fell_back: true,
                };
            }
            Association {
                correspondences: search.best.iter().map(|j| j.map(|j| ids[j])).collect(),
                nodes: search.nodes,
                fell_back: false,
            }
        }
    }
}

/// The index of the pairing of least `cost`.
fn best(row: &[Option<Pairing>], cost: impl Fn(&Pairing) -> f64) -> Option<usize> {
    row.iter()
        .enumerate()
        .filter_map(|(j, p)| p.as_ref().map(|p| (j, cost(p))))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(j, _)| j)
}

/// The one-to-one assignment of least total d^2: measurements x (landmarks + one "none" per
/// measurement, priced at the gate); pairings outside the gate are not allowed.
fn global_nearest(pairings: &[Vec<Option<Pairing>>], gate: f64) -> Vec<Option<usize>> {
    let n = pairings.len();
    if n == 0 {
        return Vec::new();
    }
    let m = pairings[0].len();
    const FORBIDDEN: f64 = 1e12;
    let cols = m + n;
    let cost = |i: usize, j: usize| -> f64 {
        if j < m {
            match &pairings[i][j] {
                Some(p) if p.d2 <= gate => p.d2,
                _ => FORBIDDEN,
            }
        } else if j - m == i {
            gate
        } else {
            FORBIDDEN
        }
    };
    let assignment = hungarian(n, cols, cost);
    assignment
        .into_iter()
        .map(|j| (j < m).then_some(j))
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

/// Joint Compatibility Branch and Bound.
struct Jcbb<'a> {
    model: &'a FeatureModel,
    map: &'a LandmarkMap,
    pose: &'a Pose2,
    pairings: &'a [Vec<Option<Pairing>>],
    pose_cov: Matrix3<f64>,
    gate_probability: f64,
    individual_gate: f64,
    budget: usize,
    nodes: usize,
    current: Vec<Option<usize>>,
    best: Vec<Option<usize>>,
    best_pairs: usize,
    best_d2: f64,
}

impl<'a> Jcbb<'a> {
    fn new(
        model: &'a FeatureModel,
        map: &'a LandmarkMap,
        pose: &'a Pose2,
        pairings: &'a [Vec<Option<Pairing>>],
        options: &AssociationOptions,
        gate: f64,
    ) -> Self {
        let n = pairings.len();
        Self {
            model,
            map,
            pose,
            pairings,
            pose_cov: options.pose_covariance,
            gate_probability: options.gate_probability,
            individual_gate: gate,
            budget: options.node_budget,
            nodes: 0,
            current: vec![None; n],
            best: vec![None; n],
            best_pairs: 0,
            best_d2: f64::INFINITY,
        }
    }

    fn run(&mut self) {
        self.visit(0, 0);
    }

    /// The joint squared Mahalanobis distance of the current hypothesis (with the poses' shared
    /// uncertainty: S = H P H^T + blockdiag(Q)), or `None` if S is not positive definite.
    fn joint_d2(&self) -> Option<f64> {
        let pairs: Vec<(usize, usize)> = self
            .current
            .iter()
            .enumerate()
            .filter_map(|(i, j)| j.map(|j| (i, j)))
            .collect();
        let k = pairs.len();
        if k == 0 {
            return Some(0.0);
        }
        let mut h = DMatrix::<f64>::zeros(3 * k, 3);
        let mut nu = DVector::<f64>::zeros(3 * k);
        let q = self.model.params().noise();
        let landmarks = self.map.landmarks();
        for (row, &(i, j)) in pairs.iter().enumerate() {
            let hj = self.model.jacobian_pose(self.pose, &landmarks[j]);
            h.view_mut((3 * row, 0), (3, 3)).copy_from(&hj);
            let p = self.pairings[i][j].as_ref()?;
            nu.rows_mut(3 * row, 3).copy_from(&p.innovation);
        }
        let p = DMatrix::from_iterator(3, 3, self.pose_cov.iter().copied());
        let mut s = &h * p * h.transpose();
        for row in 0..k {
            let mut block = s.view_mut((3 * row, 3 * row), (3, 3));
            block += q;
        }
        let chol = s.cholesky()?;
        Some(nu.dot(&chol.solve(&nu)))
    }

    fn visit(&mut self, i: usize, pairs: usize) {
        self.nodes += 1;
        if self.nodes > self.budget {
            return;
        }
        let n = self.pairings.len();
        if i == n {
            let d2 = self.joint_d2().unwrap_or(f64::INFINITY);
            if pairs > self.best_pairs || (pairs == self.best_pairs && d2 < self.best_d2) {
                self.best_pairs = pairs;
                self.best_d2 = d2;
                self.best = self.current.clone();
            }
            return;
        }
        let m = self.pairings[i].len();
        for j in 0..m {
            let individually = self.pairings[i][j]
                .as_ref()
                .is_some_and(|p| p.d2 <= self.individual_gate);
            if !individually || self.current.contains(&Some(j)) {
                continue;
            }
            self.current[i] = Some(j);
            let gate = chi_square_quantile(self.gate_probability, 3 * (pairs + 1));
            if self.joint_d2().is_some_and(|d2| d2 <= gate) {
                self.visit(i + 1, pairs + 1);
            }
            self.current[i] = None;
        }
        // Leave measurement i unpaired only if that can still beat (or tie) the best.
        if pairs + (n - i - 1) >= self.best_pairs {
            self.visit(i + 1, pairs);
        }
    }
}

sensor_models_core::option_setters!(AssociationOptions {
    with_method => method: AssociationMethod,
    with_gate_probability => gate_probability: f64,
    with_pose_covariance => pose_covariance: Matrix3<f64>,
    with_node_budget => node_budget: usize,
});
