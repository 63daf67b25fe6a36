//! Monte Carlo localization over any [`ScanModel`]: [`ParticleFilter`].

use std::sync::Arc;
use std::time::Instant;

use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use sensor_models_core::{
    InvalidValue, Pose2, RangeScan, ScanModel, add_log_likelihoods, log_sum_exp,
    normalize_log_weights, wrap_angle,
};

use crate::config::FilterConfig;
use crate::estimate::{Estimate, cholesky3, estimate_heaviest_cluster, estimate_whole_cloud};
use crate::free_space::FreeSpace;
use crate::motion::OdometryDelta;
use crate::refine::{Pilot, Refinement, refine};
use crate::reliability::{Reliability, ReliabilityFeatures};
use crate::relocalize::{Challenger, draw_near};
use crate::scan_matcher::ScanMatcher;
use crate::steps::{
    Annealing, OdometryGate, PilotDraws, Recovery, predict, resample, resample_due,
};

/// A challenger whose estimate is within this many metres of the cloud's found the place the
/// cloud already is, and is dropped.
const SAME_PLACE_M: f64 = 1.0;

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
    /// `ln` of the cloud's weighted mean of the (tempered) likelihood of the scan: the filter's
    /// estimate of `ln p(z_t | z_1..t-1, u_1..t)`, whose sum over a run is the log's marginal
    /// likelihood under the filter's models (the pilot's, with the refinement). `-inf` when
    /// no particle explains the scan; 0 without an update.
    pub log_evidence: f64,
    /// What the filter saw of its estimate after the update (None without a
    /// [`ScanMatcher`], or without an update).
    pub features: Option<ReliabilityFeatures>,
    /// The probability that the estimate after the update is within 0.5 m of the truth
    /// ([`Reliability`]); NaN without a [`ScanMatcher`] or an update.
    pub reliability: f64,
    /// Particles swapped in from the scan's matches on the map
    /// ([`Relocalization`](crate::Relocalization)); 0 when the filter did not relocalize.
    pub relocalized: usize,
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
    recovery: Recovery,
    free: Option<FreeSpace>,
    annealing: Annealing,
    matcher: Option<Arc<ScanMatcher>>,
    reliability: Reliability,
    /// Started uniform and not yet updated: the first relocalization replaces the cloud.
    uniform_start: bool,
    /// The kidnapped-robot hypothesis on trial ([`Relocalization`](crate::Relocalization)).
    challenger: Option<Challenger>,
    /// The relocalization's own random numbers: a run in which no challenger wins is the run
    /// without relocalization, draw for draw.
    relocalize_rng: StdRng,
}

/// Mixed into the seed of the relocalization's random numbers.
const RELOCALIZE_SEED: u64 = 0x0005_eed0_f7e1_0ca1;

impl ParticleFilter {
    fn with_poses(config: FilterConfig, poses: Vec<Pose2>, rng: StdRng, seed: u64) -> Self {
        let n = poses.len();
        Self {
            config,
            log_weights: vec![-(n as f64).ln(); n],
            poses,
            rng,
            last_odometry: None,
            updates_since_resample: 0,
            recovery: Recovery::of(&config),
            free: None,
            annealing: Annealing::of(&config),
            matcher: None,
            reliability: Reliability::default(),
            uniform_start: false,
            challenger: None,
            relocalize_rng: StdRng::seed_from_u64(seed ^ RELOCALIZE_SEED),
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
        Ok(Self::with_poses(config, poses, rng, seed))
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
        let mut f = Self::with_poses(config, poses, rng, seed);
        f.free = Some(free);
        f.uniform_start = true;
        Ok(f)
    }

    /// Gives the filter the map's free space for augmented MCL's random particles (needed only
    /// when `recovery_alpha_*` are set and the filter did not start uniform).
    pub fn with_free_space(mut self, free: FreeSpace) -> Self {
        self.free = Some(free);
        self
    }

    /// Gives the filter the map's [`ScanMatcher`]: each update then reports its reliability,
    /// and relocalizes when the configuration asks for it (`relocalize`).
    pub fn with_scan_matcher(mut self, matcher: Arc<ScanMatcher>) -> Self {
        self.matcher = Some(matcher);
        self
    }

    /// The coefficients of the reliability (default: [`Reliability::default`]).
    pub fn with_reliability(mut self, reliability: Reliability) -> Self {
        self.reliability = reliability;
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
        self.cloud_estimate(&self.poses, &self.log_weights)
    }

    /// The estimate of a cloud by the configuration's rule.
    fn cloud_estimate(&self, poses: &[Pose2], log_weights: &[f64]) -> Estimate {
        if self.config.estimate_heaviest_cluster {
            estimate_heaviest_cluster(poses, log_weights, self.config.kld_cell)
        } else {
            estimate_whole_cloud(poses, log_weights)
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
        self.update_steps(
            odometry,
            &mut |poses, out| {
                model.scan_log_likelihoods(scan, beams, poses, out);
            },
            Some((scan, beams)),
        )
    }

    /// One step scored by a model a [`ModelSpec`](crate::ModelSpec) built (nav2's beam
    /// skipping included).
    pub fn update_with(
        &mut self,
        odometry: &Pose2,
        scan: &RangeScan,
        beams: &[usize],
        model: &crate::FilterModel<'_>,
    ) -> UpdateReport {
        self.update_steps(
            odometry,
            &mut |poses, out| {
                model.score_cloud(scan, beams, poses, out);
            },
            Some((scan, beams)),
        )
    }

    /// [`ParticleFilter::update`] with a score of the whole cloud at once instead of a
    /// [`ScanModel`]: `score(poses, out)` writes each moved particle's log-likelihood of the
    /// scan taken at `odometry`. For models whose score of a particle depends on the others,
    /// as nav2's beam skipping does ([`score_with_beam_skipping`](crate::spec::score_with_beam_skipping)).
    /// `score` is called only when the odometry has moved enough for an update.
    ///
    /// The update is the steps of [`steps`](crate::steps) in order: gate, predict, score,
    /// temper, reweight, refine, recover, relocalize, resample. Without the scan this update
    /// neither reports its reliability nor relocalizes ([`ParticleFilter::update_with`] does
    /// both).
    pub fn update_cloud(
        &mut self,
        odometry: &Pose2,
        score: &mut dyn FnMut(&[Pose2], &mut [f64]),
    ) -> UpdateReport {
        self.update_steps(odometry, score, None)
    }

    fn update_steps(
        &mut self,
        odometry: &Pose2,
        score: &mut dyn FnMut(&[Pose2], &mut [f64]),
        scan: Option<(&RangeScan, &[usize])>,
    ) -> UpdateReport {
        let mut report = UpdateReport {
            updated: false,
            resampled: false,
            injected: 0,
            particles: self.poses.len(),
            seconds: [0.0; 3],
            exponent: self.config.likelihood_exponent,
            log_evidence: 0.0,
            features: None,
            reliability: f64::NAN,
            relocalized: 0,
        };
        let Some(u) = self.gate(odometry) else {
            return report;
        };
        report.updated = true;
        let t = Instant::now();
        let motion = self.config.motion;
        let keep_draws = self.config.refine.is_some();
        let pilot = predict(
            &motion,
            self.config.motion_tail.as_ref(),
            &u,
            &mut self.poses,
            &self.log_weights,
            keep_draws,
            &mut self.rng,
        );
        if let Some(c) = self.challenger.as_mut() {
            predict(
                &motion,
                self.config.motion_tail.as_ref(),
                &u,
                &mut c.poses,
                &c.log_weights,
                false,
                &mut self.relocalize_rng,
            );
        }
        report.seconds[0] = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let mut ll = vec![0.0; self.poses.len()];
        score(&self.poses, &mut ll);
        report.exponent = self
            .annealing
            .exponent(&self.log_weights, &ll, report.exponent);
        add_log_likelihoods(&mut self.log_weights, &ll, report.exponent);
        // Augmented MCL's weighted average likelihood: the weights were normalised before (the
        // pilot's, with the refinement: its estimate needs no mixture weights).
        let log_w_avg = log_sum_exp(&self.log_weights);
        report.log_evidence = log_w_avg;
        if let (Some(settings), Some(draws)) = (self.config.refine, pilot) {
            self.refine(&settings, &u, &draws, &ll, report.exponent, score);
        }
        normalize_log_weights(&mut self.log_weights);
        self.recovery.track(log_w_avg);
        if let Some((scan, beams)) = scan {
            report.relocalized = self.relocalize(scan, beams, log_w_avg, report.exponent, score);
        }
        report.seconds[1] = t.elapsed().as_secs_f64();

        let t = Instant::now();
        self.updates_since_resample += 1;
        if resample_due(
            &self.config,
            self.poses.len(),
            self.updates_since_resample,
            &self.log_weights,
        ) {
            report.injected = self.resample();
            report.resampled = true;
            self.updates_since_resample = 0;
        }
        report.seconds[2] = t.elapsed().as_secs_f64();
        self.annealing.after_resampling(&self.poses);
        report.particles = self.poses.len();
        if let Some((scan, beams)) = scan {
            report.features = self.reliability_features(scan, beams);
            report.reliability = report
                .features
                .map_or(f64::NAN, |f| self.reliability.probability(&f));
        }
        self.uniform_start = false;
        report
    }

    /// What the filter sees of its estimate with `scan` (None without a scan matcher).
    pub fn reliability_features(
        &self,
        scan: &RangeScan,
        beams: &[usize],
    ) -> Option<ReliabilityFeatures> {
        let matcher = self.matcher.as_ref()?;
        Some(features_of(matcher, scan, beams, &self.estimate()))
    }

    /// The reliability of a cloud's estimate `e` with `scan`.
    fn reliability_of(
        &self,
        matcher: &ScanMatcher,
        scan: &RangeScan,
        beams: &[usize],
        e: &Estimate,
    ) -> f64 {
        self.reliability
            .probability(&features_of(matcher, scan, beams, e))
    }

    /// The relocalization step ([`Relocalization`](crate::Relocalization)): a challenger
    /// running beside the cloud is weighed by this scan and, at the end of its trial, replaces
    /// the cloud when the odds favour it and it looks found; without one, an update whose reliability is below the threshold starts one
    /// from the scan's matches on the map (a uniform start's first update swaps it in at once:
    /// both are samples of the same posterior). `log_evidence` is the cloud's
    /// `ln p(z_t | z_1..t-1)`; returns the particles swapped in.
    fn relocalize(
        &mut self,
        scan: &RangeScan,
        beams: &[usize],
        log_evidence: f64,
        exponent: f64,
        score: &mut dyn FnMut(&[Pose2], &mut [f64]),
    ) -> usize {
        let (Some(settings), Some(matcher)) = (self.config.relocalize, self.matcher.clone()) else {
            return 0;
        };
        let mut tempered = |poses: &[Pose2]| {
            let mut ll = vec![0.0; poses.len()];
            score(poses, &mut ll);
            ll.iter_mut().for_each(|l| *l *= exponent);
            ll
        };
        let cloud_lost = !self.uniform_start
            && self
                .reliability_features(scan, beams)
                .is_some_and(|f| self.reliability.probability(&f) < settings.below);
        if let Some(mut challenger) = self.challenger.take() {
            let ll = tempered(&challenger.poses);
            challenger.weigh(&ll, log_evidence, &mut self.relocalize_rng);
            let estimate = self.cloud_estimate(&challenger.poses, &challenger.log_weights);
            // Both flagged (a challenger started just before the robot was carried off is as
            // lost as the cloud): it cannot win, and the scan is searched again now.
            let both_lost = cloud_lost
                && self.reliability_of(&matcher, scan, beams, &estimate) < settings.below;
            if !both_lost {
                if challenger.updates < settings.trial {
                    self.challenger = Some(challenger);
                    return 0;
                }
                return self.decide(challenger, &matcher, scan, beams, settings.found);
            }
        } else if !self.uniform_start && !cloud_lost {
            return 0;
        }
        let candidates = matcher.search(scan, beams);
        if candidates.is_empty() {
            return 0;
        }
        let (poses, ln_q) = draw_near(&candidates, &settings, &mut self.relocalize_rng);
        let ll = tempered(&poses);
        let challenger = Challenger::new(
            poses,
            &ln_q,
            &ll,
            matcher.free_area(),
            log_evidence,
            &settings,
        );
        if self.uniform_start || !log_evidence.is_finite() {
            let n = challenger.poses.len();
            self.poses = challenger.poses;
            self.log_weights = challenger.log_weights;
            return n;
        }
        if settings.trial == 1 {
            return self.decide(challenger, &matcher, scan, beams, settings.found);
        }
        self.challenger = Some(challenger);
        0
    }

    /// The end of a challenger's trial: it becomes the cloud when its estimate is elsewhere
    /// (at least [`SAME_PLACE_M`] from the cloud's), the odds favour it, and its own estimate's
    /// reliability with `scan` is at least `found` and above the cloud's; returns its particles
    /// (0: it was dropped).
    fn decide(
        &mut self,
        challenger: Challenger,
        matcher: &ScanMatcher,
        scan: &RangeScan,
        beams: &[usize],
        found: f64,
    ) -> usize {
        let estimate = self.cloud_estimate(&challenger.poses, &challenger.log_weights);
        let cloud = self.estimate();
        // A challenger that found the place the cloud already is would change nothing but the
        // particles' draws.
        if estimate.pose.distance(&cloud.pose) < SAME_PLACE_M {
            return 0;
        }
        let challenger_reliability = self.reliability_of(matcher, scan, beams, &estimate);
        let cloud_reliability = self.reliability_of(matcher, scan, beams, &cloud);
        let looks_found =
            challenger_reliability >= found && challenger_reliability > cloud_reliability;
        if !looks_found || challenger.log_odds.is_nan() || challenger.log_odds <= 0.0 {
            return 0;
        }
        let n = challenger.poses.len();
        self.poses = challenger.poses;
        self.log_weights = challenger.log_weights;
        self.recovery.reset();
        n
    }

    /// Step 1: the odometry motion since the last sensor update when it is enough for one (the
    /// first call only records the odometry).
    fn gate(&mut self, odometry: &Pose2) -> Option<OdometryDelta> {
        let Some(last) = self.last_odometry else {
            self.last_odometry = Some(*odometry);
            return None;
        };
        let u = OdometryGate::of(&self.config).pass(&last, odometry)?;
        self.last_odometry = Some(*odometry);
        Some(u)
    }

    /// Step 6: the refinement's second stage around the first stage's best particles.
    fn refine(
        &mut self,
        settings: &Refinement,
        u: &OdometryDelta,
        draws: &PilotDraws,
        ll: &[f64],
        exponent: f64,
        score: &mut dyn FnMut(&[Pose2], &mut [f64]),
    ) {
        let tempered: Vec<f64> = ll.iter().map(|l| exponent * l).collect();
        let pilot = Pilot {
            motion: &self.config.motion,
            tail: self.config.motion_tail.as_ref(),
            u,
            ancestors: &draws.ancestors,
            prior_log_weights: &draws.prior_log_weights,
            normals: &draws.normals,
            log_likelihoods: &tempered,
        };
        let (poses, log_weights) = refine(
            settings,
            &pilot,
            std::mem::take(&mut self.poses),
            exponent,
            score,
            &mut self.rng,
        );
        self.poses = poses;
        self.log_weights = log_weights;
    }

    /// Probability of a random particle at resampling: `max(0, 1 - w_fast / w_slow)` (0 without
    /// the map's free space to draw them from).
    pub fn random_particle_probability(&self) -> f64 {
        match self.free {
            Some(_) => self.recovery.random_particle_probability(),
            None => 0.0,
        }
    }

    /// Step 9; returns how many random particles were injected.
    fn resample(&mut self) -> usize {
        let p_random = self.random_particle_probability();
        let (cloud, injected) = resample(
            &self.config,
            &self.poses,
            &self.log_weights,
            p_random,
            self.free.as_ref(),
            &mut self.rng,
        );
        let n = cloud.len();
        self.poses = cloud;
        self.log_weights = vec![-(n as f64).ln(); n];
        if injected > 0 {
            self.recovery.reset();
        }
        injected
    }
}

/// What the filter sees of the estimate `e` with `scan`.
fn features_of(
    matcher: &ScanMatcher,
    scan: &RangeScan,
    beams: &[usize],
    e: &Estimate,
) -> ReliabilityFeatures {
    ReliabilityFeatures {
        agreement: matcher.agreement(scan, beams, &e.pose),
        spread: (e.covariance[0][0] + e.covariance[1][1]).max(0.0).sqrt(),
        cluster_weight: e.weight,
    }
}
