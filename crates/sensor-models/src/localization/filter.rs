//! Monte Carlo localization over any [`ScanModel`]: [`ParticleFilter`].

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{
    InvalidValue, Pose2, RangeScan, ScanModel, add_log_likelihoods, effective_sample_size,
    log_sum_exp, normalize_log_weights, wrap_angle,
};
use sensor_models_maps::{CellState, OccupancyGrid};

use super::anneal::annealing_exponent;
use super::estimate::{Estimate, estimate_heaviest_cluster, estimate_whole_cloud};
use super::motion::{OdometryDelta, OdometryMotionModel};
use super::refine::{Pilot, Refinement, refine};
use super::resample::{KldHistogram, kld_bound, low_variance_indices, normal_quantile};

/// nav2's distance for a converged cloud (`pf_update_converged`), metres.
const NAV2_CONVERGED: f64 = 0.5;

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
    /// Adaptive annealing ([`annealing_exponent`](super::annealing_exponent)): while on, each
    /// update's likelihood is tempered to keep the effective sample size at this share of the
    /// particles, until the first update that keeps it untempered. None (the default, and
    /// nav2's way) is the plain filter; 0.05 is what global localization wants
    /// (`sensor-models localize --init global` uses it unless told `--anneal off`).
    pub anneal_ess: Option<f64>,
    /// End adaptive annealing also once the cloud has converged in nav2's sense (every particle
    /// within 0.5 m of the mean in x and y, [`cloud_converged`](super::cloud_converged)), not
    /// only at the first update that needs no tempering (false, the default). For a likelihood
    /// that always needs tempering (the beam model under nav2's motion noise), under which the
    /// tempered estimate lags along corridors.
    pub anneal_until_converged: bool,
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
        self.motion.validate()
    }
}

/// The free cells of a map, for uniform initialisation and augmented MCL's random particles.
#[derive(Clone, Debug)]
pub struct FreeSpace {
    centres: Vec<[f64; 2]>,
    half_cell: f64,
}

impl FreeSpace {
    /// The free cells of `grid`.
    pub fn new(grid: &OccupancyGrid) -> Self {
        let g = grid.geometry();
        let mut centres = Vec::new();
        for row in 0..g.height() {
            for col in 0..g.width() {
                if grid.state(col, row) == CellState::Free {
                    centres.push(g.cell_center(col, row));
                }
            }
        }
        Self {
            centres,
            half_cell: g.resolution() / 2.0,
        }
    }

    /// How many free cells.
    pub fn len(&self) -> usize {
        self.centres.len()
    }

    /// True when the map has no free cell.
    pub fn is_empty(&self) -> bool {
        self.centres.is_empty()
    }

    /// A pose uniform over the free cells and headings.
    fn sample(&self, rng: &mut StdRng) -> Pose2 {
        let [x, y] = self.centres[rng.random_range(0..self.centres.len())];
        Pose2::new(
            x + rng.random_range(-self.half_cell..self.half_cell),
            y + rng.random_range(-self.half_cell..self.half_cell),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        )
    }
}

/// What one call of [`ParticleFilter::update`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UpdateReport {
    /// Whether the odometry had moved enough for a sensor update.
    pub updated: bool,
    /// Whether the cloud was resampled.
    pub resampled: bool,
    /// Random particles injected (augmented MCL).
    pub injected: usize,
    /// Particles after the update.
    pub particles: usize,
    /// Seconds in the motion, sensor and resampling steps.
    pub seconds: [f64; 3],
    /// The exponent the scan's likelihood was raised to (below `likelihood_exponent` while
    /// annealing).
    pub exponent: f64,
}

/// Monte Carlo localization (Table 8.2, with KLD-sampling and augmented MCL's recovery) over any
/// [`ScanModel`], with weights in log space so that no likelihood underflows.
///
/// Feed it odometry poses and scans in order ([`ParticleFilter::update`]): it moves the
/// particles by Table 5.6 with the odometry's change since its last sensor update, and only when
/// that change exceeds `update_min_d` or `update_min_a` (as nav2) weighs them by the scan and
/// resamples by the policy. Deterministic for a seed.
#[derive(Debug)]
pub struct ParticleFilter {
    config: FilterConfig,
    poses: Vec<Pose2>,
    log_weights: Vec<f64>,
    rng: StdRng,
    /// The odometry at the last sensor update.
    last_odometry: Option<Pose2>,
    updates_since_resample: usize,
    /// ln of augmented MCL's w_slow and w_fast (None before the first update).
    log_w_slow: Option<f64>,
    log_w_fast: Option<f64>,
    free: Option<FreeSpace>,
    /// Whether adaptive annealing is over (or was never asked for).
    annealed: bool,
}

impl ParticleFilter {
    fn with_poses(config: FilterConfig, poses: Vec<Pose2>, rng: StdRng) -> Self {
        let n = poses.len();
        Self {
            config,
            log_weights: vec![-(n as f64).ln(); n],
            poses,
            rng,
            last_odometry: None,
            updates_since_resample: 0,
            log_w_slow: None,
            log_w_fast: None,
            free: None,
            annealed: config.anneal_ess.is_none(),
        }
    }

    /// `max_particles` particles drawn from a Gaussian around `mean` with covariance
    /// `covariance` over (x, y, theta) (nav2's `initial_pose` and its covariance; the heading's
    /// variance in rad^2). The covariance is used through its Cholesky factor.
    ///
    /// # Errors
    /// A bad setting, or a covariance that is not symmetric positive semi-definite.
    pub fn gaussian(
        config: FilterConfig,
        mean: Pose2,
        covariance: [[f64; 3]; 3],
        seed: u64,
    ) -> Result<Self, InvalidValue> {
        config.validate()?;
        let l = cholesky3(&covariance).ok_or_else(|| {
            InvalidValue::new(
                "covariance",
                format!("{covariance:?}"),
                "is not positive semi-definite",
            )
        })?;
        let mut rng = StdRng::seed_from_u64(seed);
        let poses = (0..config.max_particles)
            .map(|_| {
                let n: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
                let d: [f64; 3] = std::array::from_fn(|i| (0..=i).map(|j| l[i][j] * n[j]).sum());
                Pose2::new(mean.x + d[0], mean.y + d[1], wrap_angle(mean.theta + d[2]))
            })
            .collect();
        Ok(Self::with_poses(config, poses, rng))
    }

    /// `max_particles` particles uniform over the map's free cells and all headings (global
    /// localization).
    ///
    /// # Errors
    /// A bad setting, or a map with no free cell.
    pub fn uniform(config: FilterConfig, free: FreeSpace, seed: u64) -> Result<Self, InvalidValue> {
        config.validate()?;
        if free.is_empty() {
            return Err(InvalidValue::new(
                "map",
                "no free cell",
                "global localization needs free space",
            ));
        }
        let mut rng = StdRng::seed_from_u64(seed);
        let poses = (0..config.max_particles)
            .map(|_| free.sample(&mut rng))
            .collect();
        let mut f = Self::with_poses(config, poses, rng);
        f.free = Some(free);
        Ok(f)
    }

    /// Gives the filter the map's free space for augmented MCL's random particles (needed only
    /// when `recovery_alpha_*` are set and the filter did not start uniform).
    pub fn with_free_space(mut self, free: FreeSpace) -> Self {
        self.free = Some(free);
        self
    }

    /// The particles' poses.
    pub fn poses(&self) -> &[Pose2] {
        &self.poses
    }

    /// Their normalised log-weights.
    pub fn log_weights(&self) -> &[f64] {
        &self.log_weights
    }

    /// The settings.
    pub fn config(&self) -> &FilterConfig {
        &self.config
    }

    /// The pose estimate: the weighted mean and covariance of the heaviest cluster (nav2's) or
    /// of the whole cloud, by the configuration.
    pub fn estimate(&self) -> Estimate {
        if self.config.estimate_heaviest_cluster {
            estimate_heaviest_cluster(&self.poses, &self.log_weights, self.config.kld_cell)
        } else {
            estimate_whole_cloud(&self.poses, &self.log_weights)
        }
    }

    /// One step: the odometry pose `odometry` (any fixed frame) and the scan taken there.
    /// The first call only records the odometry; later calls update when it has moved
    /// `update_min_d` or turned `update_min_a` since the last sensor update.
    pub fn update(
        &mut self,
        odometry: &Pose2,
        scan: &RangeScan,
        beams: &[usize],
        model: &dyn ScanModel,
    ) -> UpdateReport {
        self.update_cloud(odometry, &mut |poses, out| {
            model.scan_log_likelihoods(scan, beams, poses, out);
        })
    }

    /// [`ParticleFilter::update`] with a score of the whole cloud at once instead of a
    /// [`ScanModel`]: `score(poses, out)` writes each moved particle's log-likelihood of the
    /// scan taken at `odometry`. For models whose score of a particle depends on the others,
    /// as nav2's beam skipping does (`AmclLikelihoodField::prob_log_weights` of the
    /// likelihood-field crate, told whether the cloud has [`cloud_converged`](super::cloud_converged)).
    /// `score` is called only when the odometry has moved enough for an update.
    pub fn update_cloud(
        &mut self,
        odometry: &Pose2,
        score: &mut dyn FnMut(&[Pose2], &mut [f64]),
    ) -> UpdateReport {
        let mut report = UpdateReport {
            updated: false,
            resampled: false,
            injected: 0,
            particles: self.poses.len(),
            seconds: [0.0; 3],
            exponent: self.config.likelihood_exponent,
        };
        let Some(last) = self.last_odometry else {
            self.last_odometry = Some(*odometry);
            return report;
        };
        let u = OdometryDelta::between(&last, odometry);
        let turned = wrap_angle(odometry.theta - last.theta).abs();
        if u.trans < self.config.update_min_d && turned < self.config.update_min_a {
            return report;
        }
        self.last_odometry = Some(*odometry);
        report.updated = true;
        let t = std::time::Instant::now();
        let motion = self.config.motion;
        // With the refinement, the pilot keeps its ancestors and noise for the second stage.
        let mut pilot_state = None;
        match self.config.refine {
            None => {
                for p in &mut self.poses {
                    *p = motion.sample(&u, p, &mut self.rng);
                }
            }
            Some(_) => {
                let ancestors = self.poses.clone();
                let normals: Vec<[f64; 3]> = (0..ancestors.len())
                    .map(|_| std::array::from_fn(|_| StandardNormal.sample(&mut self.rng)))
                    .collect();
                for ((p, a), e) in self.poses.iter_mut().zip(&ancestors).zip(&normals) {
                    *p = motion.sample_with_normals(&u, a, *e);
                }
                pilot_state = Some((ancestors, normals, self.log_weights.clone()));
            }
        }
        report.seconds[0] = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let mut ll = vec![0.0; self.poses.len()];
        score(&self.poses, &mut ll);
        if let (false, Some(target)) = (self.annealed, self.config.anneal_ess) {
            let (exponent, done) = annealing_exponent(
                &self.log_weights,
                &ll,
                self.config.likelihood_exponent,
                target,
            );
            report.exponent = exponent;
            self.annealed = done;
        }
        add_log_likelihoods(&mut self.log_weights, &ll, report.exponent);
        // Augmented MCL's weighted average likelihood: the weights were normalised before (the
        // pilot's, with the refinement: its estimate needs no mixture weights).
        let log_w_avg = log_sum_exp(&self.log_weights);
        if let (Some(settings), Some((ancestors, normals, prior))) =
            (self.config.refine, pilot_state)
        {
            let tempered: Vec<f64> = ll.iter().map(|l| report.exponent * l).collect();
            let pilot = Pilot {
                motion: &motion,
                u: &u,
                ancestors: &ancestors,
                prior_log_weights: &prior,
                normals: &normals,
                log_likelihoods: &tempered,
            };
            let (poses, log_weights) = refine(
                &settings,
                &pilot,
                std::mem::take(&mut self.poses),
                report.exponent,
                score,
                &mut self.rng,
            );
            self.poses = poses;
            self.log_weights = log_weights;
        }
        normalize_log_weights(&mut self.log_weights);
        self.track_averages(log_w_avg);
        report.seconds[1] = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        self.updates_since_resample += 1;
        let due = self.poses.len() > self.config.max_particles
            || match self.config.resample {
                ResamplePolicy::Every(k) => self.updates_since_resample >= k,
                ResamplePolicy::EffectiveSampleSize(s) => {
                    effective_sample_size(&self.log_weights) < s * self.poses.len() as f64
                }
            };
        if due {
            report.injected = self.resample();
            report.resampled = true;
            self.updates_since_resample = 0;
        }
        report.seconds[2] = t.elapsed().as_secs_f64();
        if !self.annealed
            && self.config.anneal_until_converged
            && super::cloud_converged(&self.poses, NAV2_CONVERGED)
        {
            self.annealed = true;
        }
        report.particles = self.poses.len();
        report
    }

    fn track_averages(&mut self, log_w_avg: f64) {
        let (slow, fast) = (
            self.config.recovery_alpha_slow,
            self.config.recovery_alpha_fast,
        );
        if slow <= 0.0 || fast <= 0.0 || !log_w_avg.is_finite() {
            return;
        }
        let ema = |prev: Option<f64>, a: f64| match prev {
            None => log_w_avg,
            Some(p) => log_sum_exp(&[(1.0 - a).ln() + p, a.ln() + log_w_avg]),
        };
        self.log_w_slow = Some(ema(self.log_w_slow, slow));
        self.log_w_fast = Some(ema(self.log_w_fast, fast));
    }

    /// Probability of a random particle at resampling: `max(0, 1 - w_fast / w_slow)`.
    pub fn random_particle_probability(&self) -> f64 {
        match (self.log_w_slow, self.log_w_fast, &self.free) {
            (Some(s), Some(f), Some(_)) => (1.0 - (f - s).exp()).max(0.0),
            _ => 0.0,
        }
    }

    /// Resamples; returns how many random particles were injected.
    fn resample(&mut self) -> usize {
        let weights: Vec<f64> = self.log_weights.iter().map(|w| w.exp()).collect();
        let p_random = self.random_particle_probability();
        let (min, max) = (self.config.min_particles, self.config.max_particles);
        let mut injected = 0;
        let new: Vec<Pose2> = if min == max && p_random == 0.0 {
            low_variance_indices(&weights, max, &mut self.rng)
                .into_iter()
                .map(|i| self.poses[i])
                .collect()
        } else {
            // KLD-sampling (Fox 2003, as nav2's pf_update_resample): draw until the count
            // reaches the bound for the histogram cells occupied so far.
            let mut cumulative = Vec::with_capacity(weights.len());
            let mut c = 0.0;
            for w in &weights {
                c += w;
                cumulative.push(c);
            }
            let z = normal_quantile(self.config.kld_z);
            let mut histogram = KldHistogram::new(self.config.kld_cell.0, self.config.kld_cell.1);
            let mut out = Vec::with_capacity(max);
            while out.len() < max {
                let pose = if p_random > 0.0 && self.rng.random_range(0.0..1.0) < p_random {
                    injected += 1;
                    self.free
                        .as_ref()
                        .map_or(self.poses[0], |f| f.sample(&mut self.rng))
                } else {
                    let u = self.rng.random_range(0.0..c);
                    let i = cumulative
                        .partition_point(|&x| x < u)
                        .min(weights.len() - 1);
                    self.poses[i]
                };
                histogram.insert(&pose);
                out.push(pose);
                let bound = kld_bound(histogram.occupied(), self.config.kld_err, z).max(min);
                if out.len() >= bound {
                    break;
                }
            }
            out
        };
        let n = new.len();
        self.poses = new;
        self.log_weights = vec![-(n as f64).ln(); n];
        if injected > 0 {
            // nav2 resets the averages after injecting, so that recovery does not persist.
            self.log_w_slow = None;
            self.log_w_fast = None;
        }
        injected
    }
}

/// The lower-triangular Cholesky factor of a symmetric positive semi-definite 3 x 3 matrix.
fn cholesky3(a: &[[f64; 3]; 3]) -> Option<[[f64; 3]; 3]> {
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
