//! A proposal that looks at the scan: adaptive multiple importance sampling around the best
//! particles of the motion step ([`Refinement`]).
//!
//! Table 8.2 draws each particle's motion from the odometry model alone and weighs it by the
//! scan. When the scan's likelihood is far narrower than the motion noise (the beam model's
//! 60 beams after nav2's 0.2 alphas over a 1 m step on the Intel log: about one particle in
//! 10,000 lands where the likelihood is), a few thousand particles leave the update to luck, and
//! one lucky particle in a wrong corridor can outweigh every particle near the truth. The
//! refinement spends part of the update's budget where the first draw found likelihood:
//!
//! 1. the pilot: every particle `j` moved by Table 5.6 with its standard normal noise `e_j`
//!    and scored (the plain filter's step);
//! 2. the `centres` pilot particles of highest weight each get `M / centres` more draws from the
//!    same ancestor, their noise `e_j + spread * xi` (`xi` standard normal, in the noise's own
//!    units, so the spread follows the motion's size), each scored;
//! 3. all `N + M` draws are weighted against the mixture they came from (the balance heuristic of
//!    multiple importance sampling): with the target over (ancestor `j`, noise `e`) proportional
//!    to `w_j phi(e) p(z | x(j, e))`, a draw's weight is `w_j p(z | x) phi(e) / (phi(e) + (M /
//!    centres) N(e; e_j, spread^2 I))` when its ancestor is a centre's, `w_j p(z | x)` otherwise.
//!
//! In the motion's noise space the prior is a standard normal whatever the motion, so no motion
//! density in (x, y, theta) (singular for a turn on the spot) is needed. The pilot decides the
//! centres, which makes this adaptive importance sampling (AMIS, Cornuet, Marin, Mira and Robert
//! 2012; population Monte Carlo, Cappe et al. 2004): consistent as the particles grow, with a
//! bias from the adaptation that vanishes with them. The update's cloud is then `N + M`
//! weighted particles, and resampling takes it back to the configured count. A score of the
//! whole cloud ([`ParticleFilter::update_cloud`](super::ParticleFilter::update_cloud), nav2's
//! beam skipping) is called a second time with the refined draws alone, as a cloud of their own.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{InvalidValue, Pose2};

use super::config::MotionTail;
use super::motion::{OdometryDelta, OdometryMotionModel};

/// The refinement's settings: `share` more draws than particles, around `centres` pilot
/// particles, `spread` standard deviations of the motion noise wide.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// Draws of the second stage per particle (M / N), > 0.
    pub share: f64,
    /// How many of the best pilot particles are refined, >= 1.
    pub centres: usize,
    /// The second stage's spread, in standard deviations of the motion noise, > 0.
    pub spread: f64,
}

impl Default for Refinement {
    /// One more draw per particle, around the 16 best, a tenth of the motion noise wide.
    fn default() -> Self {
        Self {
            share: 1.0,
            centres: 16,
            spread: 0.1,
        }
    }
}

impl Refinement {
    /// Checks the settings.
    ///
    /// # Errors
    /// `share` or `spread` not finite and positive (share at most 100), `centres` 0.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if !(self.share > 0.0 && self.share <= 100.0) {
            return Err(InvalidValue::new(
                "refine share",
                self.share,
                "must be in (0, 100]",
            ));
        }
        if self.centres == 0 {
            return Err(InvalidValue::new("refine centres", 0, "must be at least 1"));
        }
        if !(self.spread.is_finite() && self.spread > 0.0) {
            return Err(InvalidValue::new(
                "refine spread",
                self.spread,
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// The pilot draw of one update: the motion it drew from, each particle's ancestor, prior log
/// weight, noise and (tempered) log-likelihood.
pub(super) struct Pilot<'a> {
    pub motion: &'a OdometryMotionModel,
    pub tail: Option<&'a MotionTail>,
    pub u: &'a OdometryDelta,
    pub ancestors: &'a [Pose2],
    pub prior_log_weights: &'a [f64],
    pub normals: &'a [[f64; 3]],
    pub log_likelihoods: &'a [f64],
}

/// `ln phi(e)` of a standard normal triple, up to the constant it shares with the kernel.
fn log_standard_normal(e: &[f64; 3]) -> f64 {
    -0.5 * (e[0] * e[0] + e[1] * e[1] + e[2] * e[2])
}

/// `ln N(e; c, s^2 I)` up to the same constant as [`log_standard_normal`].
fn log_kernel(e: &[f64; 3], c: &[f64; 3], spread: f64) -> f64 {
    let d2 = (e[0] - c[0]).powi(2) + (e[1] - c[1]).powi(2) + (e[2] - c[2]).powi(2);
    -0.5 * d2 / (spread * spread) - 3.0 * spread.ln()
}

/// `ln(exp(a) + exp(b))`.
fn log_add(a: f64, b: f64) -> f64 {
    let m = a.max(b);
    if m == f64::NEG_INFINITY {
        return m;
    }
    m + ((a - m).exp() + (b - m).exp()).ln()
}

/// Steps 2 and 3 of the module docs: the second stage's draws scored by `score` (and tempered
/// by `exponent`), and every draw's log weight (unnormalised). Returns the poses and log weights
/// of all `N + M` draws, the pilot's first.
pub(super) fn refine<R: Rng + ?Sized>(
    settings: &Refinement,
    pilot: &Pilot<'_>,
    pilot_poses: Vec<Pose2>,
    exponent: f64,
    score: &mut dyn FnMut(&[Pose2], &mut [f64]),
    rng: &mut R,
) -> (Vec<Pose2>, Vec<f64>) {
    let n = pilot_poses.len();
    let mut order: Vec<usize> = (0..n)
        .filter(|&j| (pilot.prior_log_weights[j] + pilot.log_likelihoods[j]).is_finite())
        .collect();
    let key = |j: usize| pilot.prior_log_weights[j] + pilot.log_likelihoods[j];
    order.sort_unstable_by(|&a, &b| key(b).total_cmp(&key(a)));
    order.truncate(settings.centres.min(n));
    let m_total = ((settings.share * n as f64).round() as usize).max(order.len());
    // Equal draws per centre (the remainder to the first ones).
    let k = order.len();
    let mut poses = pilot_poses;
    let mut log_weights: Vec<f64> = (0..n).map(key).collect();
    if k == 0 {
        return (poses, log_weights);
    }
    let per_centre: Vec<usize> = (0..k)
        .map(|c| m_total / k + usize::from(c < m_total % k))
        .collect();
    let mut refined_poses = Vec::with_capacity(m_total);
    let mut refined_noise = Vec::with_capacity(m_total);
    let mut refined_centre = Vec::with_capacity(m_total);
    for (c, (&j, &count)) in order.iter().zip(&per_centre).enumerate() {
        for _ in 0..count {
            let e: [f64; 3] = std::array::from_fn(|d| {
                let xi: f64 = StandardNormal.sample(rng);
                pilot.normals[j][d] + settings.spread * xi
            });
            refined_poses.push(
                pilot
                    .motion
                    .sample_with_normals(pilot.u, &pilot.ancestors[j], e),
            );
            refined_noise.push(e);
            refined_centre.push(c);
        }
    }
    let mut ll = vec![0.0; refined_poses.len()];
    score(&refined_poses, &mut ll);
    // The balance heuristic: a draw whose ancestor is centre c's came from phi(e) (the pilot,
    // one draw per ancestor) or from centre c's kernel (count_c draws).
    let prior = |e: &[f64; 3]| match pilot.tail {
        Some(t) => t.log_density(e),
        None => log_standard_normal(e),
    };
    let mixture = |e: &[f64; 3], c: usize| {
        let j = order[c];
        log_add(
            prior(e),
            (per_centre[c] as f64).ln() + log_kernel(e, &pilot.normals[j], settings.spread),
        )
    };
    for (c, &j) in order.iter().enumerate() {
        let e = &pilot.normals[j];
        log_weights[j] = key(j) + prior(e) - mixture(e, c);
    }
    for ((pose, e), (&c, l)) in refined_poses
        .into_iter()
        .zip(&refined_noise)
        .zip(refined_centre.iter().zip(ll))
    {
        let j = order[c];
        let lw = pilot.prior_log_weights[j] + exponent * l + prior(e) - mixture(e, c);
        poses.push(pose);
        log_weights.push(if lw.is_nan() { f64::NEG_INFINITY } else { lw });
    }
    (poses, log_weights)
}
