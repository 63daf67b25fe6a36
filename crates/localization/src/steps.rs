//! The steps a [`ParticleFilter`](crate::ParticleFilter) update is made of, each with its own
//! settings, in the order the update runs them:
//!
//! 1. **gate** ([`OdometryGate`]): a sensor update only once the odometry has moved
//!    `update_min_d` or turned `update_min_a` since the last one (nav2's rule);
//! 2. **predict** ([`predict`]): every particle moved by Table 5.6's sampler, keeping each
//!    draw's ancestor and noise when the refinement needs them;
//! 3. **score**: the model's log-likelihood of the scan at every moved particle;
//! 4. **temper** ([`Annealing`]): the exponent on this update's likelihood, below the configured
//!    one while adaptive annealing holds the effective sample size up;
//! 5. **reweight**: the weights times the tempered likelihood, in logs;
//! 6. **refine** (optional, [`Refinement`](crate::Refinement)): a second stage of draws around
//!    the best particles of the first;
//! 7. **recover** ([`Recovery`]): augmented MCL's short- and long-term averages of the weight
//!    (Table 8.3), which set the share of random particles at resampling;
//! 8. **relocalize** (optional, [`Relocalization`](crate::Relocalization), with a
//!    [`ScanMatcher`](crate::ScanMatcher)): when the estimate's reliability is low, the scan's
//!    matches on the whole map run beside the cloud and replace it when the odds say so;
//! 9. **resample** ([`resample`]): Table 4.4's low-variance sampler for a fixed count, else
//!    KLD-sampling with random particles mixed in.

use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{Pose2, log_sum_exp, wrap_angle};

use crate::anneal::annealing_exponent;
use crate::config::{FilterConfig, MotionTail, ResamplePolicy};
use crate::free_space::FreeSpace;
use crate::motion::{OdometryDelta, OdometryMotionModel};
use crate::resample::{KldHistogram, kld_bound, low_variance_indices, normal_quantile};

/// Step 1: when the odometry has moved enough for a sensor update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OdometryGate {
    /// Metres of travel (nav2 `update_min_d`).
    pub min_distance: f64,
    /// Radians of turn (nav2 `update_min_a`).
    pub min_angle: f64,
}

impl OdometryGate {
    /// The gate of `config`.
    pub fn of(config: &FilterConfig) -> Self {
        Self {
            min_distance: config.update_min_d,
            min_angle: config.update_min_a,
        }
    }

    /// The motion from `last` to `now` when it is enough for an update, else None.
    pub fn pass(&self, last: &Pose2, now: &Pose2) -> Option<OdometryDelta> {
        let u = OdometryDelta::between(last, now);
        let turned = wrap_angle(now.theta - last.theta).abs();
        (u.trans >= self.min_distance || turned >= self.min_angle).then_some(u)
    }
}

/// What the refinement needs of the first stage: each particle's ancestor, its noise draw and
/// the weights before the update.
pub(crate) struct PilotDraws {
    pub(crate) ancestors: Vec<Pose2>,
    pub(crate) normals: Vec<[f64; 3]>,
    pub(crate) prior_log_weights: Vec<f64>,
}

/// Three standard normals for one motion draw, scaled by the tail's `scale` with probability
/// its `share` ([`MotionTail`]).
pub(crate) fn motion_normals(tail: Option<&MotionTail>, rng: &mut StdRng) -> [f64; 3] {
    let e: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(rng));
    match tail {
        Some(t) if rng.random::<f64>() < t.share => [e[0] * t.scale, e[1], e[2] * t.scale],
        _ => e,
    }
}

/// Step 2: moves every particle by `motion`'s sampler (with heavy tails when `tail` is given)
/// with the odometry motion `u`. With `keep_draws` the ancestors, noise draws and
/// `log_weights` are returned for the refinement.
pub(crate) fn predict(
    motion: &OdometryMotionModel,
    tail: Option<&MotionTail>,
    u: &OdometryDelta,
    poses: &mut [Pose2],
    log_weights: &[f64],
    keep_draws: bool,
    rng: &mut StdRng,
) -> Option<PilotDraws> {
    if !keep_draws {
        for p in poses.iter_mut() {
            *p = motion.sample_with_normals(u, p, motion_normals(tail, rng));
        }
        return None;
    }
    let ancestors = poses.to_vec();
    let normals: Vec<[f64; 3]> = (0..ancestors.len())
        .map(|_| motion_normals(tail, rng))
        .collect();
    for ((p, a), e) in poses.iter_mut().zip(&ancestors).zip(&normals) {
        *p = motion.sample_with_normals(u, a, *e);
    }
    Some(PilotDraws {
        ancestors,
        normals,
        prior_log_weights: log_weights.to_vec(),
    })
}

/// Step 4: adaptive annealing's state. While on, each update's likelihood is tempered to keep
/// the effective sample size at `target` of the particles; it ends at the first update that
/// needs no tempering, or (with `until_converged`) once the cloud has converged.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Annealing {
    /// The share of effective particles to keep (None: no annealing).
    pub target: Option<f64>,
    /// End also once the cloud has converged in nav2's sense.
    pub until_converged: bool,
    /// Whether annealing is over (or was never asked for).
    pub done: bool,
}

impl Annealing {
    /// The annealing of `config`, not yet begun.
    pub fn of(config: &FilterConfig) -> Self {
        Self {
            target: config.anneal_ess,
            until_converged: config.anneal_until_converged,
            done: config.anneal_ess.is_none(),
        }
    }

    /// The exponent on this update's likelihood `ll` given the weights before it and the
    /// configured `exponent`.
    pub fn exponent(&mut self, log_weights: &[f64], ll: &[f64], exponent: f64) -> f64 {
        match (self.done, self.target) {
            (false, Some(target)) => {
                let (tempered, done) = annealing_exponent(log_weights, ll, exponent, target);
                self.done = done;
                tempered
            }
            _ => exponent,
        }
    }

    /// After resampling: ends annealing when asked to at convergence and the cloud has
    /// converged.
    pub fn after_resampling(&mut self, poses: &[Pose2]) {
        if !self.done
            && self.until_converged
            && crate::cloud_converged(poses, crate::NAV2_CONVERGED_DISTANCE)
        {
            self.done = true;
        }
    }
}

/// Step 7: augmented MCL's averages of the weight (Table 8.3, in logs), with nav2's rates
/// `recovery_alpha_slow` and `recovery_alpha_fast`; off when either is 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Recovery {
    /// The slow rate.
    pub alpha_slow: f64,
    /// The fast rate.
    pub alpha_fast: f64,
    /// ln w_slow and ln w_fast (None before the first update, and after an injection).
    log_w: Option<(f64, f64)>,
}

impl Recovery {
    /// The recovery of `config`, with no history.
    pub fn of(config: &FilterConfig) -> Self {
        Self {
            alpha_slow: config.recovery_alpha_slow,
            alpha_fast: config.recovery_alpha_fast,
            log_w: None,
        }
    }

    /// Folds in an update's average weight `ln w_avg` (the log of the sum of the weights before
    /// they were normalised).
    pub fn track(&mut self, log_w_avg: f64) {
        let (slow, fast) = (self.alpha_slow, self.alpha_fast);
        if slow <= 0.0 || fast <= 0.0 || !log_w_avg.is_finite() {
            return;
        }
        let ema = |prev: Option<f64>, a: f64| match prev {
            None => log_w_avg,
            Some(p) => log_sum_exp(&[(1.0 - a).ln() + p, a.ln() + log_w_avg]),
        };
        self.log_w = Some((
            ema(self.log_w.map(|w| w.0), slow),
            ema(self.log_w.map(|w| w.1), fast),
        ));
    }

    /// The probability of a random particle at resampling: `max(0, 1 - w_fast / w_slow)`.
    pub fn random_particle_probability(&self) -> f64 {
        match self.log_w {
            Some((s, f)) => (1.0 - (f - s).exp()).max(0.0),
            None => 0.0,
        }
    }

    /// Forgets the averages (nav2 does after injecting, so that recovery does not persist).
    pub fn reset(&mut self) {
        self.log_w = None;
    }
}

/// Whether step 9 is due: more particles than the maximum (the refinement's second stage), or
/// the policy says so after `updates_since` updates.
pub(crate) fn resample_due(
    config: &FilterConfig,
    particles: usize,
    updates_since: usize,
    log_weights: &[f64],
) -> bool {
    particles > config.max_particles
        || match config.resample {
            ResamplePolicy::Every(k) => updates_since >= k,
            ResamplePolicy::EffectiveSampleSize(s) => {
                sensor_models_core::effective_sample_size(log_weights) < s * particles as f64
            }
        }
}

/// Step 9: a new cloud drawn from `poses` by their weights, each drawn instead uniformly from
/// `free` with probability `p_random`: Table 4.4's low-variance sampler when the count is fixed
/// and no random particle is due, else KLD-sampling (Fox 2003, as nav2's
/// `pf_update_resample`), drawing until the count reaches the bound for the histogram cells
/// occupied so far. Returns the cloud and how many random particles it holds.
pub(crate) fn resample(
    config: &FilterConfig,
    poses: &[Pose2],
    log_weights: &[f64],
    p_random: f64,
    free: Option<&FreeSpace>,
    rng: &mut StdRng,
) -> (Vec<Pose2>, usize) {
    let weights: Vec<f64> = log_weights.iter().map(|w| w.exp()).collect();
    let (min, max) = (config.min_particles, config.max_particles);
    if min == max && p_random == 0.0 {
        let cloud = low_variance_indices(&weights, max, rng)
            .into_iter()
            .map(|i| poses[i])
            .collect();
        return (cloud, 0);
    }
    let mut cumulative = Vec::with_capacity(weights.len());
    let mut c = 0.0;
    for w in &weights {
        c += w;
        cumulative.push(c);
    }
    let z = normal_quantile(config.kld_z);
    let mut histogram = KldHistogram::new(config.kld_cell.0, config.kld_cell.1);
    let mut out = Vec::with_capacity(max);
    let mut injected = 0;
    while out.len() < max {
        let pose = if p_random > 0.0 && rng.random_range(0.0..1.0) < p_random {
            injected += 1;
            free.map_or(poses[0], |f| f.sample(rng))
        } else {
            let u = rng.random_range(0.0..c);
            let i = cumulative
                .partition_point(|&x| x < u)
                .min(weights.len() - 1);
            poses[i]
        };
        histogram.insert(&pose);
        out.push(pose);
        let bound = kld_bound(histogram.occupied(), config.kld_err, z).max(min);
        if out.len() >= bound {
            break;
        }
    }
    (out, injected)
}
