//! Self-tuning from a log's scans and odometry alone, its true poses unused: the motion noise
//! learned by rounds of filter-then-fit ([`learn_motion_from_filter`]), and the candidate sensor
//! model (the beam model with rays stopping at unknown cells and passing through them, say)
//! whose tuned filter explains the log's scans best ([`tune_model_and_motion`]).
//!
//! Which rule for unknown cells suits a map depends on how it was built: a map from sparse scans
//! (the Orebro log's, one scan per 2-3 m) has unknown gaps inside its rooms, where rays that
//! stop there predict walls that are not; a map whose corridor walls were never seen (the Intel
//! log's even scans) needs rays to stop where the map does not know. The corrected poses cannot
//! say which (a user's recording has none); the scans can: the filter's marginal likelihood of
//! them ([`UpdateReport::log_evidence`](crate::UpdateReport::log_evidence)) is far lower for a
//! model that loses the robot than for one that keeps it.

use sensor_models_core::{InvalidValue, Pose2};
use sensor_models_maps::OccupancyGrid;

use crate::config::MotionTail;
use crate::error::LocalizationError;
use crate::filter::ParticleFilter;
use crate::motion::OdometryMotionModel;
use crate::motion_learn::{MotionFit, MotionLearnOptions, learn_motion_trusted};
use crate::replay::{LogRun, UpdateRecord, unscale_odometry};
use crate::spec::{FilterModel, ModelSpec};

/// How [`learn_motion_from_filter`] learns the motion model from a log without its true poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SelfTuning {
    /// The alphas (all four alike) of each start's first round: 0.02 and 0.05. Too narrow a
    /// start loses the robot on a sparse log's metre-long steps, too wide a start on a log with
    /// look-alike places; each start is tried and the one whose learned noise explains the
    /// scans best is kept.
    pub starts: [f64; 2],
    /// Rounds of filter-then-fit from each start.
    pub rounds: usize,
    /// Learn the odometry's scale too.
    pub learn_scale: bool,
    /// Steps shorter than this are scored by their whole turn ([`MotionLearnOptions`]): the
    /// estimates' position error (several centimetres) makes a short step's direction noise.
    pub short_step: f64,
    /// The filter's heavy tails, fitted with the alphas ([`MotionLearnOptions::tail`]).
    pub tail: Option<MotionTail>,
}

impl Default for SelfTuning {
    fn default() -> Self {
        Self {
            starts: [0.02, 0.05],
            rounds: 2,
            learn_scale: true,
            short_step: 1.0,
            tail: Some(MotionTail::default()),
        }
    }
}

/// What [`learn_motion_from_filter`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct SelfTuned {
    /// The kept start's fits, a round each (the last is the one to use).
    pub fits: Vec<MotionFit>,
    /// Each start's alphas and the mean `ln p(z_t | z_1..t-1)` per update of a run with its
    /// last fit ([`UpdateReport::log_evidence`](crate::UpdateReport::log_evidence)).
    pub evidence: Vec<(f64, f64)>,
    /// Which start was kept (an index into `evidence`).
    pub kept: usize,
}

impl SelfTuned {
    /// The fit to use: the kept start's last round.
    pub fn fit(&self) -> &MotionFit {
        &self.fits[self.fits.len() - 1]
    }
}

/// Whether an update's estimate may stand in for the truth in the fit: the filter judged it
/// reliable (not flagged, or had no scan matcher to judge by) and did not relocalize there.
fn trusted_update(step: &UpdateRecord) -> bool {
    (step.reliability.is_nan() || step.reliability >= crate::FLAGGED_BELOW) && step.relocalized == 0
}

/// The mean `ln p(z_t | z_1..t-1)` per update of a run.
fn mean_log_evidence(steps: &[UpdateRecord]) -> f64 {
    if steps.is_empty() {
        return f64::NEG_INFINITY;
    }
    steps.iter().map(|s| s.log_evidence).sum::<f64>() / steps.len() as f64
}

/// The motion model learned from a log's scans and odometry alone, its true poses unused: from
/// each of `settings.starts`, rounds that run the filter with the motion model so far and fit
/// [`learn_motion`] to the odometry against the filter's own estimates at its updates (the
/// steps between updates), the next round seeing the odometry with the learned scale taken
/// out; then one run with the last fit, scored by the marginal likelihood of the scans it gave
/// (per update). The start whose fit explains the scans best is kept: a round that lost the
/// robot fits its own wandering and scores far below one that kept it. The estimates' own
/// errors enter the fit, so the alphas come out wider than the odometry's true noise: by the
/// noise of the estimate over a step, which is the uncertainty the filter has to bridge.
///
/// # Errors
/// A filter that cannot be made with a round's motion model, or a round with too few updates
/// to fit.
pub fn learn_motion_from_filter(
    log: &LogRun<'_>,
    model: &FilterModel<'_>,
    make_filter: &dyn Fn(OdometryMotionModel) -> Result<ParticleFilter, InvalidValue>,
    settings: &SelfTuning,
) -> Result<SelfTuned, LocalizationError> {
    let options = MotionLearnOptions {
        learn_scale: settings.learn_scale,
        short_step: settings.short_step,
        tail: settings.tail,
        ..MotionLearnOptions::default()
    };
    let run = |motion: OdometryMotionModel, scale: (f64, f64)| {
        let odometry = unscale_odometry(log.odometry, scale);
        let round = LogRun {
            odometry: &odometry,
            ..*log
        };
        let mut filter = make_filter(motion)
            .map_err(|source| LocalizationError::invalid("self-tuned motion", source))?;
        Ok::<_, LocalizationError>(round.run(&mut filter, model, &mut |_, _, _| {}))
    };
    let mut kept: Option<(usize, Vec<MotionFit>)> = None;
    let mut evidence = Vec::with_capacity(settings.starts.len());
    for (k, &start) in settings.starts.iter().enumerate() {
        let mut motion = OdometryMotionModel {
            alpha1: start,
            alpha2: start,
            alpha3: start,
            alpha4: start,
            ..OdometryMotionModel::default()
        };
        let mut scale = (1.0, 1.0);
        let mut fits = Vec::with_capacity(settings.rounds);
        for _ in 0..settings.rounds.max(1) {
            let steps = run(motion, scale)?;
            let estimates: Vec<Pose2> = steps.iter().map(|s| s.estimate).collect();
            let seen: Vec<Pose2> = steps.iter().map(|s| log.odometry[s.index]).collect();
            let trusted: Vec<bool> = steps.iter().map(trusted_update).collect();
            let fit = learn_motion_trusted(&estimates, &seen, &trusted, &options)?;
            motion = OdometryMotionModel {
                kind: motion.kind,
                alpha5: motion.alpha5,
                ..fit.motion
            };
            scale = fit.scale;
            fits.push(fit);
        }
        let score = mean_log_evidence(&run(motion, scale)?);
        evidence.push((start, score));
        if kept.as_ref().is_none_or(|(b, _)| score > evidence[*b].1) {
            kept = Some((k, fits));
        }
    }
    // `starts` is never empty, so a start was kept.
    let (kept, fits) = kept.expect("two starts");
    Ok(SelfTuned {
        fits,
        evidence,
        kept,
    })
}

/// What [`tune_model_and_motion`] kept.
pub struct TunedModel {
    /// The kept candidate.
    pub spec: ModelSpec,
    /// It, built.
    pub model: FilterModel<'static>,
    /// The kept candidate's learned motion noise.
    pub motion: SelfTuned,
    /// Every candidate with the mean log evidence per update of its tuned run.
    pub candidates: Vec<(ModelSpec, f64)>,
}

impl std::fmt::Debug for TunedModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TunedModel")
            .field("spec", &self.spec)
            .field("motion", &self.motion)
            .field("candidates", &self.candidates)
            .finish_non_exhaustive()
    }
}

/// The motion noise learned from the log ([`learn_motion_from_filter`]) with each of
/// `candidates` built on `grid`, and the candidate whose tuned run has the highest mean log
/// evidence per update kept. Each candidate learns its own noise: the noise a filter has to
/// bridge includes its estimates' errors, which are the model's (the beam model's, learned
/// with the likelihood field's sharper estimates, comes out too narrow and loses the robot on
/// one run in seven). One candidate's model is held at a time (a beam model's lookup table can
/// take most of the memory budget): a candidate that loses to an earlier one is dropped and the
/// winner built again at the end, so at most one more build than there are candidates.
///
/// # Errors
/// No candidate, a candidate that does not build, or a self-tuning that fails.
pub fn tune_model_and_motion(
    grid: &OccupancyGrid,
    candidates: &[ModelSpec],
    log: &LogRun<'_>,
    make_filter: &dyn Fn(OdometryMotionModel) -> Result<ParticleFilter, InvalidValue>,
    settings: &SelfTuning,
) -> Result<TunedModel, LocalizationError> {
    let mut best: Option<(usize, SelfTuned, Option<FilterModel<'static>>)> = None;
    let mut scored = Vec::with_capacity(candidates.len());
    for (k, spec) in candidates.iter().enumerate() {
        // One model at a time: the best so far is built again at the end if it stays best.
        if let Some((_, _, held)) = best.as_mut() {
            *held = None;
        }
        let model = spec.build(grid)?;
        let tuned = learn_motion_from_filter(log, &model, make_filter, settings)?;
        let evidence = tuned.evidence[tuned.kept].1;
        scored.push((spec.clone(), evidence));
        if best
            .as_ref()
            .is_none_or(|(b, _, _)| evidence > scored[*b].1)
        {
            best = Some((k, tuned, Some(model)));
        }
    }
    let Some((k, motion, held)) = best else {
        return Err(LocalizationError::invalid(
            "self-tuning",
            InvalidValue::new("candidates", "none", "at least one model is needed"),
        ));
    };
    let model = match held {
        Some(m) => m,
        None => candidates[k].build(grid)?,
    };
    Ok(TunedModel {
        spec: candidates[k].clone(),
        model,
        motion,
        candidates: scored,
    })
}
