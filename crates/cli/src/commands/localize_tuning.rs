//! `localize`'s self-tuning: the motion noise learned from the log, and the beam model's rule for
//! unknown cells chosen by the scans' evidence (`localization::tuning`).

use std::sync::Arc;

use sensor_models::localization::replay::{LogRun, unscale_odometry};
use sensor_models::localization::spec::fastest_caster;
use sensor_models::localization::tuning::{SelfTuning, TunedModel, tune_model_and_motion};
use sensor_models::localization::{
    FilterConfig, FreeSpace, ModelKind, ModelSpec, OdometryMotionModel, ScanMatcher,
};
use sensor_models::maps::{OccupancyGrid, Pose2};
use sensor_models::raycast::{DEFAULT_LUT_BUDGET, UnknownCells};

use crate::commands::filter_model::Method;
use crate::commands::localize::{LocalizeArgs, Replay};
use crate::commands::localize_settings::Init;
use crate::commands::localize_settings::initial_filter;
use crate::error::CliError;

/// What the self-tuning's runs start from.
pub(super) struct SelfTuningRun<'a> {
    pub(super) init: &'a Init,
    pub(super) config: FilterConfig,
    pub(super) free: &'a FreeSpace,
    pub(super) beams: &'a [usize],
    pub(super) seed: u64,
    pub(super) matcher: &'a Arc<ScanMatcher>,
}

impl SelfTuningRun<'_> {
    /// The filter's settings with the motion noise learned from the log's scans and odometry
    /// with each candidate model (`tune_model_and_motion`), the odometry with the learned scale
    /// taken out, and the model kept.
    pub(super) fn learn(
        &self,
        replay: &Replay,
        grid: &OccupancyGrid,
        candidates: &[ModelSpec],
    ) -> Result<(FilterConfig, Vec<Pose2>, TunedModel), CliError> {
        let log = LogRun {
            records: &replay.records,
            odometry: &replay.odometry,
            beams: self.beams,
        };
        let first = replay.records[0].pose;
        // The tuning's runs are the filter's own, seed included, but never relocalize: a swap
        // moves the estimates the noise is fitted to (a look-alike swapped in and out again on
        // Freiburg 079 taught one run alpha4 = 2.6). The run `localize` reports, with the kept
        // noise and the relocalization, is then the scoring run the scans' evidence chose until
        // its first swap, and on a log where it never swaps, the run without relocalization.
        let make = |motion| {
            initial_filter(
                self.init,
                self.config.with_motion(motion).with_relocalize(None),
                first,
                self.free,
                self.seed,
            )
            .map(|f| f.with_scan_matcher(Arc::clone(self.matcher)))
            .map_err(|e| {
                sensor_models::core::InvalidValue::new(
                    "motion",
                    "learned",
                    crate::error::one_line(&e),
                )
            })
        };
        let tuning = SelfTuning {
            tail: self.config.motion_tail,
            ..SelfTuning::default()
        };
        let tuned = tune_model_and_motion(grid, candidates, &log, &make, &tuning)?;
        let last = *tuned.motion.fit();
        let motion = OdometryMotionModel {
            kind: self.config.motion.kind,
            alpha5: self.config.motion.alpha5,
            ..last.motion
        };
        let odometry = unscale_odometry(&replay.odometry, last.scale);
        Ok((self.config.with_motion(motion), odometry, tuned))
    }
}

/// The models the self-tuning chooses among: the beam model with rays stopping at unknown cells
/// and passing through them when `--ray-unknown` is not given, else the one spec. With
/// `--method auto` each candidate's caster is chosen for its rule (a table whose rays pass
/// through unknown cells can take far longer to build).
pub(super) fn model_candidates(
    args: &LocalizeArgs,
    model: ModelKind,
    spec: &ModelSpec,
    grid: &OccupancyGrid,
) -> Vec<ModelSpec> {
    if model != ModelKind::Beam || args.model_args.ray_unknown.is_some() || args.nav2_preset() {
        return vec![spec.clone()];
    }
    let auto = args.model_args.method_or_default(false) == Method::Auto;
    [UnknownCells::Occupied, UnknownCells::Free]
        .into_iter()
        .map(|rule| ModelSpec {
            ray_unknown: rule,
            caster: if auto {
                fastest_caster(grid, DEFAULT_LUT_BUDGET, rule).kind
            } else {
                spec.caster
            },
            ..spec.clone()
        })
        .collect()
}

/// Says on stderr which candidate the self-tuning kept, when there was a choice.
pub(super) fn note_kept_model(scored: &[(ModelSpec, f64)], kept: &ModelSpec) {
    if scored.len() < 2 {
        return;
    }
    let others: Vec<String> = scored
        .iter()
        .filter(|(s, _)| s.ray_unknown != kept.ray_unknown)
        .map(|(s, e)| format!("{e:.1} for {}", s.ray_unknown.name()))
        .collect();
    let own = scored
        .iter()
        .find(|(s, _)| s.ray_unknown == kept.ray_unknown)
        .map_or(f64::NAN, |(_, e)| *e);
    eprintln!(
        "sensor-models: the beam model's rays at unknown cells: {} over {} (the scans' log evidence {own:.1} per update against {}; --ray-unknown sets it)",
        kept.ray_unknown.name(),
        kept.caster.name(),
        others.join(", ")
    );
}
