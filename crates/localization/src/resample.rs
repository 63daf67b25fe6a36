//! Resampling: Table 4.4's low-variance sampler and Fox's KLD bound on the particle count.

use std::collections::HashSet;

use rand::{Rng, RngExt};
use sensor_models_core::Pose2;

/// Table 4.4, `low_variance_sampler`: `count` indices drawn from normalised `weights` with one
/// random number (`r` in `[0, 1/count)`, then steps of `1/count`): particle `i` is drawn
/// `floor` or `ceil` of `count w_i` times, never more or less.
///
/// # Panics
/// If `weights` is empty.
pub fn low_variance_indices<R: Rng + ?Sized>(
    weights: &[f64],
    count: usize,
    rng: &mut R,
) -> Vec<usize> {
    assert!(!weights.is_empty(), "nothing to resample");
    let total: f64 = weights.iter().sum();
    let step = total / count as f64;
    let mut u = rng.random_range(0.0..1.0) * step;
    let mut out = Vec::with_capacity(count);
    let mut i = 0;
    let mut c = weights[0];
    for _ in 0..count {
        while u > c && i + 1 < weights.len() {
            i += 1;
            c += weights[i];
        }
        out.push(i);
        u += step;
    }
    out
}

/// The KLD-sampling bound (Fox 2003, nav2's `pf_err` and `pf_z`): the number of particles that
/// keeps the Kullback-Leibler distance between the sample-based and the true posterior below
/// `epsilon` with probability `1 - delta` when the samples fall in `k` histogram bins; `z` is the
/// upper `1 - delta` quantile of the standard normal (nav2's default 0.99 is the quantile itself:
/// 2.326).
pub fn kld_bound(k: usize, epsilon: f64, z: f64) -> usize {
    if k <= 1 {
        return 1;
    }
    let km1 = (k - 1) as f64;
    let a = 2.0 / (9.0 * km1);
    let b = 1.0 - a + a.sqrt() * z;
    (km1 / (2.0 * epsilon) * b * b * b).ceil() as usize
}

/// The upper quantile `z` of the standard normal for a probability `p` in (0.5, 1): nav2's
/// `pf_z` is 0.99, meaning z = 2.326 (Acklam's rational approximation, error below 1e-8).
pub fn normal_quantile(p: f64) -> f64 {
    // Beasley-Springer-Moro / Acklam coefficients for the central and tail regions.
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    let p = p.clamp(1e-300, 1.0 - 1e-16);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < 0.02425 {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - 0.02425 {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// The histogram of KLD-sampling: cells of `xy` metres and `theta` radians (nav2: 0.5 m, 10
/// degrees); counts the occupied ones.
#[derive(Clone, Debug)]
pub struct KldHistogram {
    xy: f64,
    theta: f64,
    occupied: HashSet<(i64, i64, i64)>,
}

impl KldHistogram {
    /// An empty histogram with cells `xy` metres by `theta` radians.
    pub fn new(xy: f64, theta: f64) -> Self {
        Self {
            xy,
            theta,
            occupied: HashSet::new(),
        }
    }

    /// The cell of a pose.
    pub fn cell(&self, p: &Pose2) -> (i64, i64, i64) {
        (
            (p.x / self.xy).floor() as i64,
            (p.y / self.xy).floor() as i64,
            (p.theta / self.theta).floor() as i64,
        )
    }

    /// Adds a pose; true when its cell was empty.
    pub fn insert(&mut self, p: &Pose2) -> bool {
        self.occupied.insert(self.cell(p))
    }

    /// Occupied cells.
    pub fn occupied(&self) -> usize {
        self.occupied.len()
    }
}
