//! The pose estimate of a particle cloud: [`Estimate`].

use std::collections::HashMap;

use sensor_models_core::{Pose2, wrap_angle};

/// A weighted mean pose and its covariance over (x, y, theta) (theta by the circular mean; its
/// variance from the wrapped differences).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimate {
    /// The mean.
    pub pose: Pose2,
    /// Covariance of (x, y, theta).
    pub covariance: [[f64; 3]; 3],
    /// The weight behind it (1 for the whole cloud).
    pub weight: f64,
    /// Particles behind it.
    pub particles: usize,
}

fn weighted_estimate(poses: &[Pose2], weights: &[f64]) -> Estimate {
    let total: f64 = weights.iter().sum();
    if total.is_nan() || total <= 0.0 {
        return Estimate {
            pose: Pose2::new(f64::NAN, f64::NAN, f64::NAN),
            covariance: [[f64::NAN; 3]; 3],
            weight: 0.0,
            particles: poses.len(),
        };
    }
    let (mut x, mut y, mut s, mut c) = (0.0, 0.0, 0.0, 0.0);
    for (p, w) in poses.iter().zip(weights) {
        x += w * p.x;
        y += w * p.y;
        s += w * p.theta.sin();
        c += w * p.theta.cos();
    }
    let mean = Pose2::new(x / total, y / total, s.atan2(c));
    let mut cov = [[0.0; 3]; 3];
    for (p, w) in poses.iter().zip(weights) {
        let d = [p.x - mean.x, p.y - mean.y, wrap_angle(p.theta - mean.theta)];
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += w * d[i] * d[j] / total;
            }
        }
    }
    Estimate {
        pose: mean,
        covariance: cov,
        weight: total,
        particles: poses.len(),
    }
}

/// The weighted mean and covariance of the whole cloud (`log_weights` normalised).
pub fn estimate_whole_cloud(poses: &[Pose2], log_weights: &[f64]) -> Estimate {
    let w: Vec<f64> = log_weights.iter().map(|l| l.exp()).collect();
    weighted_estimate(poses, &w)
}

/// nav2's estimate: particles binned in cells of `cell.0` metres and `cell.1` radians,
/// clusters as the connected sets of occupied cells (26-neighbours, heading wrapping around),
/// and the weighted mean and covariance of the heaviest cluster.
pub fn estimate_heaviest_cluster(
    poses: &[Pose2],
    log_weights: &[f64],
    cell: (f64, f64),
) -> Estimate {
    let w: Vec<f64> = log_weights.iter().map(|l| l.exp()).collect();
    let turns = (std::f64::consts::TAU / cell.1).ceil() as i64;
    let key = |p: &Pose2| {
        (
            (p.x / cell.0).floor() as i64,
            (p.y / cell.0).floor() as i64,
            ((wrap_angle(p.theta) + std::f64::consts::PI) / cell.1).floor() as i64 % turns,
        )
    };
    let mut cells: HashMap<(i64, i64, i64), usize> = HashMap::new();
    let keys: Vec<_> = poses.iter().map(key).collect();
    for k in &keys {
        let next = cells.len();
        cells.entry(*k).or_insert(next);
    }
    // Union-find over occupied cells.
    let mut parent: Vec<usize> = (0..cells.len()).collect();
    fn find(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    // In the order the cells were first occupied, not the hash map's (which differs from run to
    // run): the roots, and so the tie-break between clusters of equal weight, are the same for
    // the same cloud.
    let mut list: Vec<((i64, i64, i64), usize)> = cells.iter().map(|(k, v)| (*k, *v)).collect();
    list.sort_unstable_by_key(|&(_, v)| v);
    for ((cx, cy, ct), i) in &list {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dt in -1..=1 {
                    let n = (cx + dx, cy + dy, (ct + dt).rem_euclid(turns));
                    if let Some(&j) = cells.get(&n) {
                        let (a, b) = (find(&mut parent, *i), find(&mut parent, j));
                        if a != b {
                            parent[a] = b;
                        }
                    }
                }
            }
        }
    }
    let mut weight_of: HashMap<usize, f64> = HashMap::new();
    let roots: Vec<usize> = keys.iter().map(|k| find(&mut parent, cells[k])).collect();
    for (r, wi) in roots.iter().zip(&w) {
        *weight_of.entry(*r).or_insert(0.0) += wi;
    }
    let Some((&best, _)) = weight_of
        .iter()
        .max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(a.0)))
    else {
        return weighted_estimate(poses, &w);
    };
    let (p, wi): (Vec<Pose2>, Vec<f64>) = poses
        .iter()
        .zip(&w)
        .zip(&roots)
        .filter(|(_, r)| **r == best)
        .map(|((p, w), _)| (*p, *w))
        .unzip();
    weighted_estimate(&p, &wi)
}

/// nav2's test of a converged cloud (`pf_update_converged`): every particle within
/// `distance` (nav2: 0.5 m) of the cloud's unweighted mean in both x and y. nav2 applies beam
/// skipping only to a converged cloud.
pub fn cloud_converged(poses: &[Pose2], distance: f64) -> bool {
    if poses.is_empty() {
        return false;
    }
    let n = poses.len() as f64;
    let mx = poses.iter().map(|p| p.x).sum::<f64>() / n;
    let my = poses.iter().map(|p| p.y).sum::<f64>() / n;
    poses
        .iter()
        .all(|p| (p.x - mx).abs() <= distance && (p.y - my).abs() <= distance)
}

/// The lower-triangular Cholesky factor of a symmetric positive semi-definite 3 x 3 matrix.
pub(crate) fn cholesky3(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
    for (i, row) in a.iter().enumerate() {
        for (j, v) in row.iter().enumerate() {
            if !v.is_finite() || (v - a[j][i]).abs() > 1e-9 * (1.0 + v.abs()) {
                return None;
            }
        }
    }
    let mut l = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = a[i][i] - s;
                if d < -1e-12 {
                    return None;
                }
                l[i][j] = d.max(0.0).sqrt();
            } else {
                l[i][j] = if l[j][j] > 0.0 {
                    (a[i][j] - s) / l[j][j]
                } else {
                    0.0
                };
            }
        }
    }
    Some(l)
}

#[cfg(test)]
mod converged_tests {
    use super::*;

    #[test]
    fn converged_is_every_particle_within_the_distance_of_the_mean() {
        let tight = [
            Pose2::new(1.0, 1.0, 0.0),
            Pose2::new(1.4, 0.8, 3.0),
            Pose2::new(0.8, 1.3, -2.0),
        ];
        // Mean (1.067, 1.033): the farthest x is 0.33 away, the farthest y 0.27.
        assert!(cloud_converged(&tight, 0.5));
        assert!(!cloud_converged(&tight, 0.3));
        let mut spread = tight.to_vec();
        spread.push(Pose2::new(3.0, 1.0, 0.0));
        assert!(!cloud_converged(&spread, 0.5));
        assert!(!cloud_converged(&[], 0.5));
    }
}

#[cfg(test)]
mod cluster_tests {
    use super::*;

    #[test]
    fn clusters_of_equal_weight_give_the_same_estimate_every_time() {
        // Four clusters of five particles each, far apart, every weight equal (as after
        // resampling): a tie that must break the same way for every hash map.
        let poses: Vec<Pose2> = (0..20)
            .map(|i| {
                let c = (i / 5) as f64;
                Pose2::new(10.0 * c + 0.01 * i as f64, -7.0 * c, 0.3 * c)
            })
            .collect();
        let log_w = vec![-(20f64).ln(); 20];
        let first = estimate_heaviest_cluster(&poses, &log_w, (0.5, 0.17));
        assert_eq!(first.particles, 5);
        for _ in 0..50 {
            let again = estimate_heaviest_cluster(&poses, &log_w, (0.5, 0.17));
            assert_eq!(again.pose, first.pose);
        }
    }
}
