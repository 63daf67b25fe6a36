//! The filter's way back when it is lost: [`Relocalization`], sensor resetting near the scan's
//! best matches on the whole map, decided by the Bayes factor of a few scans.
//!
//! When an update's [`Reliability`](crate::Reliability) falls below `below`, the scan is matched
//! against the whole map ([`ScanMatcher::search`](crate::ScanMatcher::search)) and `particles`
//! particles are drawn around the matches: a challenger cloud, the hypothesis "the robot was
//! carried off at this update to anywhere in free space", as an importance sample of the scan's
//! likelihood over a uniform prior (each particle weighs `L(z | x) / (free area 2 pi) / q(x)`
//! for the density `q` it was drawn from). For `trial` updates the challenger runs beside the
//! cloud, moved by the same odometry and weighed by the same scans, and the log odds of the two
//! hypotheses add up: `ln kidnap_prior / (1 - kidnap_prior)` plus, each update, the difference of
//! their `ln p(z_t | ...)`. If at the end the challenger's estimate is elsewhere (1 m or more
//! from the cloud's), the odds favour it and it looks found (reliability at least `found`, and
//! above the cloud's), it becomes the cloud; else it is dropped. A challenger flagged at an
//! update where the cloud is flagged too is dropped at once and the scan searched again (one
//! started just before the robot was carried off is as lost as the cloud). One scan that a look-alike place explains better (a likelihood that counts
//! correlated beams as independent is sure of itself by tens of nats) does not move the robot;
//! a few in a row do. docs/models.md explains the choice.

use rand::RngExt;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{InvalidValue, Pose2, log_sum_exp, wrap_angle};

use crate::scan_matcher::Candidate;

/// When and how the filter relocalizes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct Relocalization {
    /// Relocalize at an update whose reliability is below this
    /// ([`FLAGGED_BELOW`](crate::FLAGGED_BELOW), 0.984).
    pub below: f64,
    /// A challenger replaces the cloud only when its own estimate's reliability is at least
    /// this (0.993) and above the cloud's: the place it found must look found, not merely less
    /// bad, and more so than where the cloud is.
    pub found: f64,
    /// The prior probability that the robot was carried off at an update it is run (0.01).
    pub kidnap_prior: f64,
    /// Particles drawn around the matches (1000).
    pub particles: usize,
    /// Their spread around each match: metres (0.1) and radians (0.05).
    pub spread: (f64, f64),
    /// Updates the challenger runs beside the cloud before the odds decide (6, the first
    /// included).
    pub trial: usize,
}

impl Default for Relocalization {
    fn default() -> Self {
        Self {
            below: crate::FLAGGED_BELOW,
            found: 0.993,
            kidnap_prior: 0.01,
            particles: 1000,
            spread: (0.1, 0.05),
            trial: 6,
        }
    }
}

sensor_models_core::option_setters!(Relocalization {
    with_below => below: f64,
    with_found => found: f64,
    with_kidnap_prior => kidnap_prior: f64,
    with_particles => particles: usize,
    with_spread => spread: (f64, f64),
    with_trial => trial: usize,
});

impl Relocalization {
    /// Checks every setting.
    ///
    /// # Errors
    /// The first setting out of range.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        for (name, v) in [("below", self.below), ("found", self.found)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(InvalidValue::new(name, v, "must be in [0, 1]"));
            }
        }
        if !(self.kidnap_prior > 0.0 && self.kidnap_prior <= 1.0) {
            return Err(InvalidValue::new(
                "kidnap_prior",
                self.kidnap_prior,
                "must be in (0, 1]",
            ));
        }
        if !(1..=1_000_000).contains(&self.particles) {
            return Err(InvalidValue::new(
                "particles",
                self.particles,
                "must be in 1..=1000000",
            ));
        }
        if !(1..=1000).contains(&self.trial) {
            return Err(InvalidValue::new(
                "trial",
                self.trial,
                "must be in 1..=1000",
            ));
        }
        for v in [self.spread.0, self.spread.1] {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new("spread", v, "must be finite and > 0"));
            }
        }
        Ok(())
    }
}

/// The hypothesis that the robot was carried off, run beside the cloud.
#[derive(Clone, Debug)]
pub(crate) struct Challenger {
    /// Its particles and their normalised log-weights.
    pub(crate) poses: Vec<Pose2>,
    pub(crate) log_weights: Vec<f64>,
    /// `ln` of the odds of the challenger against the cloud so far.
    pub(crate) log_odds: f64,
    /// Updates it has been weighed by.
    pub(crate) updates: usize,
}

impl Challenger {
    /// The challenger drawn around `candidates` and weighed by the scan's log-likelihoods
    /// `tempered` (`exponent` times the model's, one per pose) as an importance sample of the
    /// scan's likelihood over a uniform prior on `free_area` square metres; `cloud_evidence` is
    /// the cloud's `ln p(z_t | ...)` at the same update.
    pub(crate) fn new(
        poses: Vec<Pose2>,
        ln_q: &[f64],
        tempered: &[f64],
        free_area: f64,
        cloud_evidence: f64,
        settings: &Relocalization,
    ) -> Self {
        let ln_uniform = -(free_area * std::f64::consts::TAU).ln();
        let ln_m = (poses.len() as f64).ln();
        let mut log_weights: Vec<f64> = tempered
            .iter()
            .zip(ln_q)
            .map(|(l, q)| ln_uniform + l - q - ln_m)
            .collect();
        let evidence = log_sum_exp(&log_weights);
        sensor_models_core::normalize_log_weights(&mut log_weights);
        let prior = settings.kidnap_prior;
        Self {
            poses,
            log_weights,
            log_odds: prior.ln() - (-prior).ln_1p() + evidence - cloud_evidence,
            updates: 1,
        }
    }

    /// One more update: the challenger's log-weights plus `tempered` (its particles already
    /// moved), the odds by its evidence against the cloud's `cloud_evidence`, then its
    /// particles resampled (Table 4.4) to as many as it had.
    pub(crate) fn weigh(&mut self, tempered: &[f64], cloud_evidence: f64, rng: &mut StdRng) {
        for (w, l) in self.log_weights.iter_mut().zip(tempered) {
            *w += l;
        }
        let evidence = log_sum_exp(&self.log_weights);
        self.log_odds += evidence - cloud_evidence;
        self.updates += 1;
        sensor_models_core::normalize_log_weights(&mut self.log_weights);
        if evidence.is_finite() {
            let weights: Vec<f64> = self.log_weights.iter().map(|w| w.exp()).collect();
            let n = self.poses.len();
            self.poses = crate::resample::low_variance_indices(&weights, n, rng)
                .into_iter()
                .map(|i| self.poses[i])
                .collect();
            self.log_weights = vec![-(n as f64).ln(); n];
        }
    }
}

/// Poses drawn around the candidates (one chosen uniformly, then a Gaussian of `spread`), with
/// `ln` of the density each was drawn from.
pub(crate) fn draw_near(
    candidates: &[Candidate],
    settings: &Relocalization,
    rng: &mut StdRng,
) -> (Vec<Pose2>, Vec<f64>) {
    let (sd, sa) = settings.spread;
    let poses: Vec<Pose2> = (0..settings.particles)
        .map(|_| {
            let c = candidates[rng.random_range(0..candidates.len())].pose;
            let e: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(rng));
            Pose2::new(
                c.x + sd * e[0],
                c.y + sd * e[1],
                wrap_angle(c.theta + sa * e[2]),
            )
        })
        .collect();
    let ln_norm = -(candidates.len() as f64).ln()
        - 1.5 * std::f64::consts::TAU.ln()
        - 2.0 * sd.ln()
        - sa.ln();
    let mut terms = vec![0.0; candidates.len()];
    let ln_q = poses
        .iter()
        .map(|p| {
            for (t, c) in terms.iter_mut().zip(candidates) {
                let dx = (p.x - c.pose.x) / sd;
                let dy = (p.y - c.pose.y) / sd;
                let da = wrap_angle(p.theta - c.pose.theta) / sa;
                *t = ln_norm - 0.5 * (dx * dx + dy * dy + da * da);
            }
            log_sum_exp(&terms)
        })
        .collect();
    (poses, ln_q)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_draws_density_is_what_the_sampler_draws() {
        let candidates = [
            Candidate {
                pose: Pose2::new(0.0, 0.0, 3.1),
                score: 1.0,
            },
            Candidate {
                pose: Pose2::new(0.15, 0.0, 0.0),
                score: 1.0,
            },
        ];
        let settings = Relocalization {
            particles: 1_000_000,
            ..Relocalization::default()
        };
        let mut rng = StdRng::seed_from_u64(1);
        let (poses, ln_q) = draw_near(&candidates, &settings, &mut rng);
        // The mixture's density written out, independent of the code under test.
        let (sd, sa) = settings.spread;
        let density = |p: &Pose2| -> f64 {
            candidates
                .iter()
                .map(|c| {
                    let d = [
                        (p.x - c.pose.x) / sd,
                        (p.y - c.pose.y) / sd,
                        wrap_angle(p.theta - c.pose.theta) / sa,
                    ];
                    0.5 * (-0.5 * d.iter().map(|v| v * v).sum::<f64>()).exp()
                        / (std::f64::consts::TAU.powf(1.5) * sd * sd * sa)
                })
                .sum()
        };
        // Monte Carlo: the share of draws in a small box is the density's integral over it.
        let (hx, ha) = (0.02, 0.02);
        for probe in [Pose2::new(0.05, 0.03, 3.1), Pose2::new(0.15, -0.05, 0.02)] {
            let inside = poses
                .iter()
                .filter(|p| {
                    (p.x - probe.x).abs() < hx
                        && (p.y - probe.y).abs() < hx
                        && wrap_angle(p.theta - probe.theta).abs() < ha
                })
                .count() as f64
                / poses.len() as f64;
            // The density's integral over the box by the midpoint rule on 10^3 cells.
            let n = 10;
            let mut integral = 0.0;
            for i in 0..n {
                for j in 0..n {
                    for k in 0..n {
                        let at = |c: usize, h: f64| -h + (2 * c + 1) as f64 * h / n as f64;
                        let p = Pose2::new(
                            probe.x + at(i, hx),
                            probe.y + at(j, hx),
                            probe.theta + at(k, ha),
                        );
                        integral += density(&p);
                    }
                }
            }
            let q = integral / (n * n * n) as f64 * 8.0 * hx * hx * ha;
            assert!(
                (inside - q).abs() < 0.06 * q,
                "{probe:?}: {inside} of the draws against {q}"
            );
        }
        // And the ln q returned with each draw is that density.
        for i in [0, 7, 1000] {
            assert!((ln_q[i] - density(&poses[i]).ln()).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_settings_are_refused() {
        for bad in [
            Relocalization {
                kidnap_prior: 0.0,
                ..Relocalization::default()
            },
            Relocalization {
                below: 1.5,
                ..Relocalization::default()
            },
            Relocalization {
                spread: (0.1, f64::NAN),
                ..Relocalization::default()
            },
        ] {
            assert!(bad.validate().is_err());
        }
    }
}
