//! Self-tuning over candidate models: the motion noise learned with each candidate sensor model
//! (the beam model with rays stopping at unknown cells and passing through them, say), and the
//! candidate whose tuned filter explains the log's scans best kept ([`tune_model_and_motion`]).
//!
//! Which rule for unknown cells suits a map depends on how it was built: a map from sparse scans
//! (the Orebro log's, one scan per 2-3 m) has unknown gaps inside its rooms, where rays that
//! stop there predict walls that are not; a map whose corridor walls were never seen (the Intel
//! log's even scans) needs rays to stop where the map does not know. The corrected poses cannot
//! say which (a user's recording has none); the scans can: the filter's marginal likelihood of
//! them ([`UpdateReport::log_evidence`](crate::UpdateReport::log_evidence)) is far lower for a
//! model that loses the robot than for one that keeps it.

use sensor_models_core::InvalidValue;
use sensor_models_maps::OccupancyGrid;

use crate::error::LocalizationError;
use crate::filter::ParticleFilter;
use crate::motion::OdometryMotionModel;
use crate::motion_learn::{SelfTuned, SelfTuning, learn_motion_from_filter};
use crate::replay::LogRun;
use crate::spec::{FilterModel, ModelSpec};

/// What [`tune_model_and_motion`] kept.
pub struct TunedModel {
    /// The kept candidate.
    pub spec: ModelSpec,
    /// It, built.
    pub model: FilterModel<'static>,
    /// Its learned motion noise.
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
/// evidence per update. One candidate's model is held at a time (a beam model's lookup table
/// can take most of the memory budget): a candidate that loses to an earlier one is dropped and
/// the winner built again at the end, so at most one more build than there are candidates.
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
        let better = best
            .as_ref()
            .is_none_or(|(b, _, _)| evidence > scored[*b].1);
        if better {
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
