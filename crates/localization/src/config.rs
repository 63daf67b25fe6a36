//! The filter's settings: [`FilterConfig`], with nav2_amcl's names and defaults.

use sensor_models_core::{InvalidValue, log_sum_exp};

use crate::motion::OdometryMotionModel;
use crate::refine::Refinement;
use crate::relocalize::Relocalization;

/// The share of effective particles adaptive annealing keeps for a global start (uniform over
/// the free cells): what `sensor-models localize --init global`, the interactive page and
/// Python's `ParticleFilter.uniform` use unless told otherwise.
pub const GLOBAL_ANNEAL_ESS: f64 = 0.05;

/// When the filter resamples.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum ResamplePolicy {
    /// Every `k` sensor updates (nav2's `resample_interval`, default 1).
    Every(usize),
    /// When the effective sample size falls below this share of the particle count.
    EffectiveSampleSize(f64),
}

/// The filter's settings, with nav2_amcl's names and defaults where nav2 has them.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct FilterConfig {
    /// Fewest particles (nav2 `min_particles`, 500).
    pub min_particles: usize,
    /// Most particles (nav2 `max_particles`, 2000); with `min == max` the count is fixed and
    /// resampling is Table 4.4's low-variance sampler.
    pub max_particles: usize,
    /// KLD-sampling's bound on the Kullback-Leibler error (nav2 `pf_err`, 0.05).
    pub kld_err: f64,
    /// KLD-sampling's confidence (nav2 `pf_z`, 0.99).
    pub kld_z: f64,
    /// KLD histogram cell: metres (0.5) and radians (10 degrees), as nav2.
    pub kld_cell: (f64, f64),
    /// When to resample.
    pub resample: ResamplePolicy,
    /// Sensor updates only after the odometry moved this far (nav2 `update_min_d`, 0.25 m) ...
    pub update_min_d: f64,
    /// ... or turned this much (nav2 `update_min_a`, 0.2 rad).
    pub update_min_a: f64,
    /// Augmented MCL's slow average rate (nav2 `recovery_alpha_slow`, 0: off).
    pub recovery_alpha_slow: f64,
    /// Augmented MCL's fast average rate (nav2 `recovery_alpha_fast`, 0: off).
    pub recovery_alpha_fast: f64,
    /// The odometry noise.
    pub motion: OdometryMotionModel,
    /// A second stage of draws around the best particles of each update
    /// ([`Refinement`]); None (the default, nav2's way) is Table 8.2's motion-only proposal.
    pub refine: Option<Refinement>,
    /// Estimate from the heaviest cluster (nav2's way, default) or from the whole cloud.
    pub estimate_heaviest_cluster: bool,
    /// The exponent on each scan's likelihood (1: the Bayes filter as written). Below 1 it
    /// tempers a likelihood that treats correlated beams as independent and so is too sure of
    /// itself (with parameters learned from the map's own scans, say): 1/k counts k beams as one.
    pub likelihood_exponent: f64,
    /// Adaptive annealing ([`annealing_exponent`](crate::annealing_exponent)): while on, each
    /// update's likelihood is tempered to keep the effective sample size at this share of the
    /// particles, until the first update that keeps it untempered. None (the default, and
    /// nav2's way) is the plain filter; 0.05 is what global localization wants
    /// (`sensor-models localize --init global` uses it unless told `--anneal off`).
    pub anneal_ess: Option<f64>,
    /// End adaptive annealing also once the cloud has converged in nav2's sense (every particle
    /// within 0.5 m of the mean in x and y, [`cloud_converged`](crate::cloud_converged)), not
    /// only at the first update that needs no tempering (false, the default). For a likelihood
    /// that always needs tempering (the beam model under nav2's motion noise), under which the
    /// tempered estimate lags along corridors.
    pub anneal_until_converged: bool,
    /// Heavy tails on the motion noise ([`MotionTail`]): a share of the draws with their noise
    /// scaled up. None (the default, nav2's and the book's way) is Table 5.6's Gaussian noise.
    pub motion_tail: Option<MotionTail>,
    /// Sensor resetting when the filter finds itself lost ([`Relocalization`]); it needs the
    /// map's [`ScanMatcher`](crate::ScanMatcher)
    /// ([`ParticleFilter::with_scan_matcher`](crate::ParticleFilter::with_scan_matcher)). None
    /// (the default, nav2's way) leaves recovery to augmented MCL's random particles.
    pub relocalize: Option<Relocalization>,
}

/// Heavy tails on Table 5.6's rotation noise, as a scale mixture of Gaussians: each draw's two
/// rotation normals (rot1's and rot2's) are, with probability `share`, multiplied by `scale`.
/// The rotations' noise is then `(1 - share) N(0, Sigma) + share N(0, scale^2 Sigma)`, the
/// translation's stays Table 5.6's: most draws keep the learned noise's precision, a few cover
/// the odometry's rare bad turns that a Gaussian fitted to the typical step cannot (a turn on
/// the spot whose direction of travel was a few centimetres' noise). Translation keeps its
/// Gaussian: wide draws along a corridor find its look-alikes, not the robot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotionTail {
    /// The share of draws from the wide component, in (0, 1).
    pub share: f64,
    /// How many times wider the wide component's standard deviations are, > 1.
    pub scale: f64,
}

impl Default for MotionTail {
    /// One draw in ten five times as wide.
    fn default() -> Self {
        Self {
            share: 0.1,
            scale: 5.0,
        }
    }
}

impl MotionTail {
    /// Checks the settings.
    ///
    /// # Errors
    /// `share` outside (0, 1) or `scale` not finite and above 1.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if !(self.share > 0.0 && self.share < 1.0) {
            return Err(InvalidValue::new(
                "motion tail share",
                self.share,
                "must be in (0, 1)",
            ));
        }
        if !(self.scale.is_finite() && self.scale > 1.0) {
            return Err(InvalidValue::new(
                "motion tail scale",
                self.scale,
                "must be finite and > 1",
            ));
        }
        Ok(())
    }

    /// `ln` of the noise-space prior density of a draw's normals `e` (rot1, trans, rot2), up to
    /// the constant `(2 pi)^(-3/2)` a standard normal triple's shares.
    pub(crate) fn log_density(&self, e: &[f64; 3]) -> f64 {
        let d2 = e[0] * e[0] + e[2] * e[2];
        let narrow = (1.0 - self.share).ln() - 0.5 * d2;
        let wide = self.share.ln() - 2.0 * self.scale.ln() - 0.5 * d2 / (self.scale * self.scale);
        log_sum_exp(&[narrow, wide]) - 0.5 * e[1] * e[1]
    }
}

impl Default for FilterConfig {
    fn default() -> Self {
        Self {
            min_particles: 500,
            max_particles: 2000,
            kld_err: 0.05,
            kld_z: 0.99,
            kld_cell: (0.5, 10f64.to_radians()),
            resample: ResamplePolicy::Every(1),
            update_min_d: 0.25,
            update_min_a: 0.2,
            recovery_alpha_slow: 0.0,
            recovery_alpha_fast: 0.0,
            motion: OdometryMotionModel::default(),
            refine: None,
            estimate_heaviest_cluster: true,
            likelihood_exponent: 1.0,
            anneal_ess: None,
            anneal_until_converged: false,
            motion_tail: None,
            relocalize: None,
        }
    }
}

sensor_models_core::option_setters!(FilterConfig {
    with_min_particles => min_particles: usize,
    with_max_particles => max_particles: usize,
    with_kld_err => kld_err: f64,
    with_kld_z => kld_z: f64,
    with_resample => resample: ResamplePolicy,
    with_update_min_d => update_min_d: f64,
    with_update_min_a => update_min_a: f64,
    with_recovery_alpha_slow => recovery_alpha_slow: f64,
    with_recovery_alpha_fast => recovery_alpha_fast: f64,
    with_motion => motion: OdometryMotionModel,
    with_refine => refine: Option<Refinement>,
    with_estimate_heaviest_cluster => estimate_heaviest_cluster: bool,
    with_likelihood_exponent => likelihood_exponent: f64,
    with_anneal_ess => anneal_ess: Option<f64>,
    with_anneal_until_converged => anneal_until_converged: bool,
    with_motion_tail => motion_tail: Option<MotionTail>,
    with_relocalize => relocalize: Option<Relocalization>,
});

impl FilterConfig {
    /// A fixed number of particles (no KLD adaptation).
    pub fn with_particles(self, n: usize) -> Self {
        Self {
            min_particles: n,
            max_particles: n,
            ..self
        }
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// The first setting out of range, named as nav2 names it.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.min_particles == 0 {
            return Err(InvalidValue::new("min_particles", 0, "must be at least 1"));
        }
        if self.max_particles < self.min_particles {
            return Err(InvalidValue::new(
                "max_particles",
                self.max_particles,
                format!("must be at least min_particles ({})", self.min_particles),
            ));
        }
        if self.max_particles > 10_000_000 {
            return Err(InvalidValue::new(
                "max_particles",
                self.max_particles,
                "at most 1e7",
            ));
        }
        if !(self.kld_err > 0.0 && self.kld_err < 1.0) {
            return Err(InvalidValue::new(
                "pf_err",
                self.kld_err,
                "must be in (0, 1)",
            ));
        }
        if !(self.kld_z > 0.5 && self.kld_z < 1.0) {
            return Err(InvalidValue::new("pf_z", self.kld_z, "must be in (0.5, 1)"));
        }
        for (name, v) in [
            ("update_min_d", self.update_min_d),
            ("update_min_a", self.update_min_a),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidValue::new(name, v, "must be finite and >= 0"));
            }
        }
        for (name, v) in [
            ("recovery_alpha_slow", self.recovery_alpha_slow),
            ("recovery_alpha_fast", self.recovery_alpha_fast),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(InvalidValue::new(name, v, "must be in [0, 1]"));
            }
        }
        if !(self.likelihood_exponent > 0.0 && self.likelihood_exponent <= 1.0) {
            return Err(InvalidValue::new(
                "likelihood_exponent",
                self.likelihood_exponent,
                "must be in (0, 1]",
            ));
        }
        if let Some(t) = self.anneal_ess
            && !(t > 0.0 && t < 1.0)
        {
            return Err(InvalidValue::new("anneal_ess", t, "must be in (0, 1)"));
        }
        match self.resample {
            ResamplePolicy::Every(0) => {
                return Err(InvalidValue::new(
                    "resample_interval",
                    0,
                    "must be at least 1",
                ));
            }
            ResamplePolicy::EffectiveSampleSize(s) if !(s > 0.0 && s <= 1.0) => {
                return Err(InvalidValue::new("ess_threshold", s, "must be in (0, 1]"));
            }
            _ => {}
        }
        if let Some(r) = &self.refine {
            r.validate()?;
        }
        if let Some(t) = &self.motion_tail {
            t.validate()?;
        }
        if let Some(r) = &self.relocalize {
            r.validate()?;
        }
        self.motion.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    #[test]
    fn the_tails_density_is_what_its_sampler_draws() {
        let tail = MotionTail {
            share: 0.2,
            scale: 4.0,
        };
        let mut rng = StdRng::seed_from_u64(1);
        let n = 200_000;
        let draws: Vec<[f64; 3]> = (0..n)
            .map(|_| crate::steps::motion_normals(Some(&tail), &mut rng))
            .collect();
        // Sampler: the rotations' variance is (1 - share) + share scale^2, the translation's 1.
        let var = |k: usize| draws.iter().map(|e| e[k] * e[k]).sum::<f64>() / n as f64;
        let want = 0.8 + 0.2 * 16.0;
        assert!((var(0) / want - 1.0).abs() < 0.03, "{}", var(0));
        assert!((var(2) / want - 1.0).abs() < 0.03, "{}", var(2));
        assert!((var(1) - 1.0).abs() < 0.02, "{}", var(1));
        // Density: integrates to 1 (numerically, over the rotations' plane: the translation's
        // factor is the standard normal's), and the sampler's draws land where it puts its
        // mass: the share of draws with |rot1| > 3 matches the density's.
        let h = 0.05;
        let mut total = 0.0;
        for i in -800..=800 {
            for j in -800..=800 {
                let e = [f64::from(i) * h, 0.0, f64::from(j) * h];
                total += tail.log_density(&e).exp() * h * h;
            }
        }
        total /= std::f64::consts::TAU;
        assert!((total - 1.0).abs() < 1e-6, "{total}");
        let beyond = draws.iter().filter(|e| e[0].abs() > 3.0).count() as f64 / n as f64;
        // Mass of |rot1| > 3: 0.8 P(|z| > 3) + 0.2 P(|z| > 3 / 4).
        let want = 0.8 * 0.0026998 + 0.2 * 0.4532547;
        assert!((beyond / want - 1.0).abs() < 0.05, "{beyond} vs {want}");
    }

    #[test]
    fn a_bad_tail_is_refused() {
        for (share, scale) in [(0.0, 5.0), (1.0, 5.0), (0.1, 1.0), (0.1, f64::NAN)] {
            let config =
                FilterConfig::default().with_motion_tail(Some(MotionTail { share, scale }));
            assert!(config.validate().is_err(), "{share} {scale}");
        }
    }
}
