//! One description of the measurement model a filter weighs particles with: [`ModelSpec`].
//!
//! Every front-end (the CLI's flags, the interactive page's JSON, Python's keywords, a nav2
//! parameters file) parses into a `ModelSpec`; [`ModelSpec::build`] turns it into the model. The
//! names ([`ModelKind::name`], the casters' `CasterKind::name`) and the defaults
//! ([`defaults`]) are written here once.
//!
//! ```
//! use sensor_models_localization::{ModelKind, ModelSpec};
//! use sensor_models_maps::office;
//!
//! let office = office();
//! // nav2's likelihood_field_prob with nav2's parameters, from JSON:
//! let spec = ModelSpec::from_json_str(r#"{"model": "amcl-prob", "max_range": 10.0}"#).unwrap();
//! assert_eq!(spec.model, ModelKind::AmclProb);
//! let model = spec.build(&office.grid).unwrap();
//! assert_eq!(model.kind(), ModelKind::AmclProb);
//! ```

use sensor_models_beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sensor_models_core::{InvalidValue, Pose2, RangeScan, ScanModel};
use sensor_models_likelihood_field::{
    AmclAggregation, AmclLikelihoodField, BeamSkip, FieldOptions, LikelihoodField,
    LikelihoodFieldParams, UnknownSpace,
};
use sensor_models_maps::{CellState, OccupancyGrid};
use sensor_models_raycast::{CasterKind, CasterOptions, RangeCaster, UnknownCells, build_caster};
use serde::{Deserialize, Serialize};

use crate::LocalizationError;
use crate::estimate::cloud_converged;

/// The default of every model setting a spec leaves out: nav2_amcl's value where nav2 has the
/// setting (so that a spec with only a model name is nav2's model), this project's otherwise.
pub mod defaults {
    use sensor_models_beam::BeamParams;
    use sensor_models_likelihood_field::UnknownSpace;
    use sensor_models_raycast::{CasterKind, UnknownCells};

    /// The likelihood fields' `z_hit` (nav2's 0.5).
    pub const Z_HIT: f64 = 0.5;
    /// The likelihood fields' `z_rand` (nav2's 0.5).
    pub const Z_RAND: f64 = 0.5;
    /// The likelihood fields' `sigma_hit`, metres (nav2's 0.2).
    pub const SIGMA_HIT: f64 = 0.2;
    /// nav2's fields' distance cap, `laser_likelihood_max_dist` (2 m).
    pub const MAX_DIST: f64 = 2.0;
    /// The caster under the beam model: the pruned CDDT (small, fast, exact enough on every
    /// map size).
    pub const CASTER: CasterKind = CasterKind::PrunedCddt;
    /// The beam model's rays stop at unknown cells, as nav2's `map_calc_range` does.
    pub const RAY_UNKNOWN: UnknownCells = UnknownCells::Occupied;
    /// The book's likelihood field reads unknown cells as free space, nav2's rule.
    pub const UNKNOWN: UnknownSpace = UnknownSpace::Amcl;
    /// Beams per scan, nav2's `max_beams` (60).
    pub const MAX_BEAMS: usize = 60;

    /// The beam model's parameters: nav2's (z_hit 0.5, z_short 0.05, z_max 0.05, z_rand 0.5,
    /// sigma_hit 0.2, lambda_short 0.1), whose weights sum to 1.1, divided by their sum.
    pub fn beam(max_range: f64) -> BeamParams {
        BeamParams::nav2_defaults(max_range).renormalized()
    }
}

/// Rays a lookup table may cast while it is built before [`fastest_caster`] passes it over:
/// about 9 s on one core of the project's 2-core test machine (Orebro's table, 27 million
/// rays, made the whole command take 4.7 s there; docs/evaluation.md).
pub const LUT_BUILD_RAYS: u64 = 50_000_000;

/// What [`fastest_caster`] chose, and the figures it chose by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CasterChoice {
    /// The caster.
    pub kind: CasterKind,
    /// Bytes the lookup table would need.
    pub table_bytes: u64,
    /// Rays its build would cast: one per heading bin from every cell a ray can start in (not
    /// an obstacle under the rule for unknown cells).
    pub table_rays: u64,
}

/// The fastest caster for the beam model on `grid` with rays at unknown cells treated as
/// `ray_unknown`: the lookup table (a table read per beam) when its table fits in `budget`
/// bytes and builds in at most [`LUT_BUILD_RAYS`] rays, else the pruned CDDT (a few MiB on any
/// map, built in a fraction of a second). Rays passing through unknown cells make every unknown
/// cell of a map a start to tabulate: on a map mostly unknown around its rooms the table then
/// takes a minute to build for a few hundred updates that save a second.
pub fn fastest_caster(
    grid: &OccupancyGrid,
    budget: u64,
    ray_unknown: UnknownCells,
) -> CasterChoice {
    let bins = sensor_models_raycast::DEFAULT_HEADING_BINS;
    let table_bytes = sensor_models_raycast::LookupTableCaster::bytes_needed(grid, bins);
    let starts = grid
        .data()
        .iter()
        .filter(|&&v| match CellState::of(v) {
            CellState::Occupied => false,
            CellState::Unknown => ray_unknown == UnknownCells::Free,
            CellState::Free => true,
        })
        .count() as u64;
    let table_rays = starts.saturating_mul(bins as u64);
    let kind = if table_bytes <= budget && table_rays <= LUT_BUILD_RAYS {
        CasterKind::Lut
    } else {
        CasterKind::PrunedCddt
    };
    CasterChoice {
        kind,
        table_bytes,
        table_rays,
    }
}

/// The measurement models a filter can weigh particles with. Each has one name, used by the CLI,
/// the JSON documents, the interactive page's API and Python.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[non_exhaustive]
pub enum ModelKind {
    /// `beam`: the beam model (Table 6.1) over a caster.
    Beam,
    /// `likelihood-field`: the book's likelihood field (Table 6.3, a product of per-beam
    /// densities, in logs).
    LikelihoodField,
    /// `amcl`: nav2's `likelihood_field`, AMCL's cube sum `ln(1 + sum pz^3)`.
    Amcl,
    /// `amcl-prob`: nav2's `likelihood_field_prob`, AMCL's product (with beam skipping when
    /// asked).
    AmclProb,
}

impl ModelKind {
    /// Every model, in the order the documentation lists them.
    pub const ALL: [ModelKind; 4] = [
        ModelKind::Beam,
        ModelKind::LikelihoodField,
        ModelKind::Amcl,
        ModelKind::AmclProb,
    ];

    /// The model's one name.
    pub fn name(self) -> &'static str {
        match self {
            ModelKind::Beam => "beam",
            ModelKind::LikelihoodField => "likelihood-field",
            ModelKind::Amcl => "amcl",
            ModelKind::AmclProb => "amcl-prob",
        }
    }

    /// The model named `name`.
    ///
    /// # Errors
    /// No model has that name.
    pub fn from_name(name: &str) -> Result<Self, InvalidValue> {
        Self::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                InvalidValue::new(
                    "model",
                    name,
                    "expected beam, likelihood-field, amcl or amcl-prob",
                )
            })
    }

    /// The model nav2 runs for its `laser_model_type` (`beam`, `likelihood_field`,
    /// `likelihood_field_prob`).
    pub fn from_nav2(laser_model_type: &str) -> Option<Self> {
        match laser_model_type {
            "beam" => Some(ModelKind::Beam),
            "likelihood_field" => Some(ModelKind::Amcl),
            "likelihood_field_prob" => Some(ModelKind::AmclProb),
            _ => None,
        }
    }
}

impl std::str::FromStr for ModelKind {
    type Err = InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::from_name(s)
    }
}

/// The likelihood fields' three parameters (every field model: the book's and nav2's two).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FieldParams {
    /// Weight of the Gaussian around the nearest obstacle.
    pub z_hit: f64,
    /// Weight of the uniform term.
    pub z_rand: f64,
    /// The Gaussian's standard deviation, metres.
    pub sigma_hit: f64,
}

impl Default for FieldParams {
    /// nav2's (0.5, 0.5, 0.2), [`defaults`].
    fn default() -> Self {
        Self {
            z_hit: defaults::Z_HIT,
            z_rand: defaults::Z_RAND,
            sigma_hit: defaults::SIGMA_HIT,
        }
    }
}

impl From<LikelihoodFieldParams> for FieldParams {
    fn from(p: LikelihoodFieldParams) -> Self {
        Self {
            z_hit: p.z_hit,
            z_rand: p.z_rand,
            sigma_hit: p.sigma_hit,
        }
    }
}

/// nav2's beam-skipping thresholds in a spec (`do_beamskip`'s three numbers).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BeamSkipSpec {
    /// `beam_skip_distance`, metres (0.5).
    pub distance: f64,
    /// `beam_skip_threshold` (0.3).
    pub threshold: f64,
    /// `beam_skip_error_threshold` (0.9).
    pub error_threshold: f64,
}

impl Default for BeamSkipSpec {
    /// nav2's thresholds.
    fn default() -> Self {
        let d = BeamSkip::default();
        Self {
            distance: d.distance,
            threshold: d.threshold,
            error_threshold: d.error_threshold,
        }
    }
}

impl From<BeamSkipSpec> for BeamSkip {
    fn from(s: BeamSkipSpec) -> Self {
        BeamSkip {
            distance: s.distance,
            threshold: s.threshold,
            error_threshold: s.error_threshold,
        }
    }
}

/// The measurement model of a filter, every setting named; what a setting leaves out is
/// [`defaults`]'. The JSON form has the same field names (`{"model": "beam", "max_range": 30,
/// "caster": "lut"}`); unknown keys are refused.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// Which model.
    pub model: ModelKind,
    /// The sensor's maximum range, metres (a log's no-return value).
    pub max_range: f64,
    /// The beam model's caster, by name (`pcddt` by default).
    #[serde(default = "default_caster", with = "caster_name")]
    pub caster: CasterKind,
    /// The beam model's rays at unknown cells: `occupied` by default (they stop there, as
    /// nav2's `map_calc_range` does) or `free`.
    #[serde(default = "default_ray_unknown")]
    pub ray_unknown: UnknownCells,
    /// The beam model's parameters (their `max_range` is replaced by the spec's); default
    /// [`defaults::beam`].
    #[serde(default)]
    pub beam: Option<BeamParams>,
    /// Divide the beam model's four weights by their sum before checking them (nav2's own
    /// weights sum to 1.1).
    #[serde(default)]
    pub renormalize: bool,
    /// The likelihood fields' parameters; default nav2's.
    #[serde(default)]
    pub field: FieldParams,
    /// The book's likelihood field: an endpoint in an unknown cell. `free` by default (the
    /// cell is free space and its distance to the nearest obstacle counts, nav2's rule) or
    /// `book` (q = 1 / max_range, Table 6.3's discussion).
    #[serde(default = "default_unknown")]
    pub unknown: UnknownSpace,
    /// nav2's fields' distance cap (`laser_likelihood_max_dist`), metres.
    #[serde(default = "default_max_dist")]
    pub max_dist: f64,
    /// nav2's beam skipping, `amcl-prob` only.
    #[serde(default)]
    pub beam_skip: Option<BeamSkipSpec>,
}

fn default_caster() -> CasterKind {
    defaults::CASTER
}

fn default_ray_unknown() -> UnknownCells {
    defaults::RAY_UNKNOWN
}

fn default_unknown() -> UnknownSpace {
    defaults::UNKNOWN
}

fn default_max_dist() -> f64 {
    defaults::MAX_DIST
}

mod caster_name {
    use sensor_models_raycast::CasterKind;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(kind: &CasterKind, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(kind.name())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<CasterKind, D::Error> {
        let name = String::deserialize(d)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

impl ModelSpec {
    /// `model` with every other setting at its default.
    pub fn new(model: ModelKind, max_range: f64) -> Self {
        Self {
            model,
            max_range,
            caster: defaults::CASTER,
            ray_unknown: defaults::RAY_UNKNOWN,
            beam: None,
            renormalize: false,
            field: FieldParams::default(),
            unknown: defaults::UNKNOWN,
            max_dist: defaults::MAX_DIST,
            beam_skip: None,
        }
    }

    /// A spec from its JSON form.
    ///
    /// # Errors
    /// Not JSON, an unknown key or model name, or a value of the wrong type.
    pub fn from_json_str(text: &str) -> Result<Self, LocalizationError> {
        serde_json::from_str(text).map_err(|e| {
            LocalizationError::invalid(
                "model spec",
                InvalidValue::new("json", e.to_string(), "is not a model spec"),
            )
        })
    }

    /// The JSON form.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// The beam model's parameters as the spec builds them: given or default, at the spec's
    /// range, renormalised when asked.
    ///
    /// # Errors
    /// Parameters that do not validate (with a hint to renormalise when the weights do not sum
    /// to 1).
    pub fn beam_params(&self) -> Result<BeamParams, LocalizationError> {
        let p = match self.beam {
            Some(p) => BeamParams {
                max_range: self.max_range,
                ..p
            },
            None => defaults::beam(self.max_range),
        };
        let p = if self.renormalize {
            p.renormalized()
        } else {
            p
        };
        p.validate().map_err(|source| {
            let hint = if self.renormalize {
                "beam"
            } else {
                "beam (renormalize divides the weights by their sum)"
            };
            LocalizationError::invalid(hint, source)
        })?;
        Ok(p)
    }

    /// The likelihood fields' parameters as the spec builds them (nav2's two capped at
    /// `max_dist`).
    pub fn field_params(&self) -> LikelihoodFieldParams {
        let capped = matches!(self.model, ModelKind::Amcl | ModelKind::AmclProb);
        LikelihoodFieldParams {
            z_hit: self.field.z_hit,
            z_rand: self.field.z_rand,
            sigma_hit: self.field.sigma_hit,
            max_range: self.max_range,
            distance_cap: capped.then_some(self.max_dist),
        }
    }

    /// Checks the settings that do not need the map.
    ///
    /// # Errors
    /// A range or cap that is not positive and finite, beam skipping on a model other than
    /// `amcl-prob`, or thresholds out of range.
    pub fn validate(&self) -> Result<(), LocalizationError> {
        for (field, v) in [("max_range", self.max_range), ("max_dist", self.max_dist)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(LocalizationError::invalid(
                    "model spec",
                    InvalidValue::new(field, v, "must be positive and finite"),
                ));
            }
        }
        if let Some(s) = self.beam_skip {
            if self.model != ModelKind::AmclProb {
                return Err(LocalizationError::invalid(
                    "model spec",
                    InvalidValue::new(
                        "beam_skip",
                        self.model.name(),
                        "beam skipping is nav2's likelihood_field_prob's: use model amcl-prob",
                    ),
                ));
            }
            let bad = |field: &'static str, v: f64, reason: &'static str| {
                LocalizationError::invalid("beam_skip", InvalidValue::new(field, v, reason))
            };
            if !(s.distance > 0.0 && s.distance.is_finite()) {
                return Err(bad("distance", s.distance, "must be positive"));
            }
            for (field, v) in [
                ("threshold", s.threshold),
                ("error_threshold", s.error_threshold),
            ] {
                if !(0.0..=1.0).contains(&v) {
                    return Err(bad(field, v, "must be in [0, 1]"));
                }
            }
        }
        Ok(())
    }

    /// The model on `grid`, its caster (for the beam model) built from the spec.
    ///
    /// # Errors
    /// A bad setting, or a model or caster that cannot be built on the map (a lookup table over
    /// the memory budget).
    pub fn build(&self, grid: &OccupancyGrid) -> Result<FilterModel<'static>, LocalizationError> {
        self.build_inner(grid, None)
    }

    /// [`ModelSpec::build`] with the beam model over a caster the caller already has (one
    /// cached across requests, say); other models ignore it.
    ///
    /// # Errors
    /// As [`ModelSpec::build`].
    pub fn build_with_caster<'c>(
        &self,
        grid: &OccupancyGrid,
        caster: Box<dyn RangeCaster + 'c>,
    ) -> Result<FilterModel<'c>, LocalizationError> {
        self.build_inner(grid, Some(caster))
    }

    /// The options the beam model's caster is built with.
    pub fn caster_options(&self) -> CasterOptions {
        CasterOptions::default().with_unknown(self.ray_unknown)
    }

    fn build_inner<'c>(
        &self,
        grid: &OccupancyGrid,
        caster: Option<Box<dyn RangeCaster + 'c>>,
    ) -> Result<FilterModel<'c>, LocalizationError> {
        self.validate()?;
        let scorer = match self.model {
            ModelKind::Beam => {
                let params = self.beam_params()?;
                let caster = match caster {
                    Some(c) => c,
                    None => build_caster(self.caster, grid, self.max_range, self.caster_options())?,
                };
                Scorer::PerPose(Box::new(BeamScanModel::new(
                    BeamScorer::new(BeamModel::new(params)?, Evaluation::Direct),
                    caster,
                )))
            }
            ModelKind::LikelihoodField => Scorer::PerPose(Box::new(LikelihoodField::new(
                grid,
                self.field_params(),
                FieldOptions::default().with_unknown(self.unknown),
            )?)),
            ModelKind::Amcl => Scorer::PerPose(Box::new(AmclLikelihoodField::new(
                grid,
                self.field_params(),
            )?)),
            ModelKind::AmclProb => {
                let field = AmclLikelihoodField::new(grid, self.field_params())?
                    .with_aggregation(AmclAggregation::Product);
                match self.beam_skip {
                    Some(skip) => Scorer::BeamSkipping(Box::new(field), skip.into()),
                    None => Scorer::PerPose(Box::new(field)),
                }
            }
        };
        Ok(FilterModel {
            kind: self.model,
            scorer,
        })
    }
}

enum Scorer<'g> {
    PerPose(Box<dyn ScanModel + 'g>),
    BeamSkipping(Box<AmclLikelihoodField>, BeamSkip),
}

/// A built model as a filter scores with it: a [`ScanModel`] for a pose at a time, or nav2's
/// beam skipping, which looks at the whole cloud.
pub struct FilterModel<'g> {
    kind: ModelKind,
    scorer: Scorer<'g>,
}

impl std::fmt::Debug for FilterModel<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FilterModel")
            .field("kind", &self.kind)
            .field("beam_skipping", &self.beam_skipping())
            .finish()
    }
}

impl FilterModel<'_> {
    /// Which model.
    pub fn kind(&self) -> ModelKind {
        self.kind
    }

    /// Whether nav2's beam skipping is on.
    pub fn beam_skipping(&self) -> bool {
        matches!(self.scorer, Scorer::BeamSkipping(..))
    }

    /// The model as a per-pose [`ScanModel`] (with beam skipping: the product field without
    /// it).
    pub fn scan_model(&self) -> &dyn ScanModel {
        match &self.scorer {
            Scorer::PerPose(m) => m.as_ref(),
            Scorer::BeamSkipping(field, _) => field.as_ref(),
        }
    }

    /// Writes each pose's log-likelihood of `scan`'s `beams` into `out`. With beam skipping,
    /// beams that too few particles explain are left out once the cloud has converged in nav2's
    /// sense ([`cloud_converged`] at [`NAV2_CONVERGED_DISTANCE`](crate::NAV2_CONVERGED_DISTANCE)).
    pub fn score_cloud(&self, scan: &RangeScan, beams: &[usize], poses: &[Pose2], out: &mut [f64]) {
        match &self.scorer {
            Scorer::PerPose(m) => m.scan_log_likelihoods(scan, beams, poses, out),
            Scorer::BeamSkipping(field, skip) => {
                score_with_beam_skipping(field, *skip, scan, beams, poses, out);
            }
        }
    }
}

/// nav2's `likelihood_field_prob` with beam skipping over a whole cloud: once the cloud has
/// converged in nav2's sense ([`cloud_converged`] at
/// [`NAV2_CONVERGED_DISTANCE`](crate::NAV2_CONVERGED_DISTANCE)), beams that fewer than
/// `skip.threshold` of the particles explain are left out of every particle's weight.
///
/// # Panics
/// If `out` does not have one entry per pose.
pub fn score_with_beam_skipping(
    field: &AmclLikelihoodField,
    skip: BeamSkip,
    scan: &RangeScan,
    beams: &[usize],
    poses: &[Pose2],
    out: &mut [f64],
) {
    let converged = cloud_converged(poses, crate::NAV2_CONVERGED_DISTANCE);
    let w = field.prob_log_weights(scan, beams, poses, Some(skip), converged);
    out.copy_from_slice(&w);
}

#[cfg(test)]
mod tests {
    use super::*;
    use sensor_models_maps::office;

    #[test]
    fn every_model_name_reads_back_and_unknown_names_are_refused() {
        for m in ModelKind::ALL {
            assert_eq!(ModelKind::from_name(m.name()).unwrap(), m);
            let json = serde_json::to_string(&m).unwrap();
            assert_eq!(json, format!("\"{}\"", m.name()));
        }
        assert!(ModelKind::from_name("amcl-cube").is_err());
        assert_eq!(
            ModelKind::from_nav2("likelihood_field"),
            Some(ModelKind::Amcl)
        );
    }

    #[test]
    fn a_spec_round_trips_through_json_and_refuses_unknown_keys() {
        let mut spec = ModelSpec::new(ModelKind::Beam, 12.0);
        spec.caster = CasterKind::Lut;
        spec.beam_skip = None;
        let back = ModelSpec::from_json_str(&spec.to_json_string()).unwrap();
        assert_eq!(back, spec);
        assert!(ModelSpec::from_json_str(r#"{"model": "beam", "max_range": 1, "x": 1}"#).is_err());
        assert!(
            ModelSpec::from_json_str(r#"{"model": "beam", "max_range": 1, "caster": "z"}"#)
                .is_err()
        );
    }

    #[test]
    fn the_defaults_are_nav2s() {
        let spec = ModelSpec::new(ModelKind::Amcl, 10.0);
        let p = spec.field_params();
        assert_eq!((p.z_hit, p.z_rand, p.sigma_hit), (0.5, 0.5, 0.2));
        assert_eq!(p.distance_cap, Some(2.0));
        let beam = ModelSpec::new(ModelKind::Beam, 10.0).beam_params().unwrap();
        let sum: f64 = beam.weights().iter().sum();
        assert!((sum - 1.0).abs() < 1e-12);
        assert!((beam.z_hit - 0.5 / 1.1).abs() < 1e-12);
    }

    #[test]
    fn the_fastest_caster_is_the_table_when_it_fits_and_builds_quickly() {
        let grid = office().grid;
        let choice = fastest_caster(&grid, u64::MAX, UnknownCells::Occupied);
        assert_eq!(choice.kind, CasterKind::Lut);
        // 400 x 300 cells x 108 bins of u16.
        let bytes = choice.table_bytes;
        assert_eq!(bytes, 400 * 300 * 108 * 2);
        let go = |budget, rule| fastest_caster(&grid, budget, rule).kind;
        assert_eq!(
            go(bytes - 1, UnknownCells::Occupied),
            CasterKind::PrunedCddt
        );
        assert_eq!(go(bytes, UnknownCells::Occupied), CasterKind::Lut);
        // Rays: a bin's worth from every cell that is not an obstacle under the rule.
        let free = grid
            .data()
            .iter()
            .filter(|&&v| CellState::of(v) == CellState::Free)
            .count();
        let unknown = grid.data().iter().filter(|&&v| v < 0).count();
        assert_eq!(choice.table_rays, free as u64 * 108);
        let passing = fastest_caster(&grid, u64::MAX, UnknownCells::Free);
        assert_eq!(passing.table_rays, (free + unknown) as u64 * 108);
        // A map of a million unknown cells around a small room: passing rays would tabulate
        // them all (108 million rays), so the pruned CDDT; stopping rays tabulate the room.
        let geometry =
            sensor_models_maps::GridGeometry::new(1000, 1000, 0.05, Pose2::IDENTITY).unwrap();
        let mut big = OccupancyGrid::new(geometry, vec![-1; 1_000_000]).unwrap();
        big.fill_rect(400, 400, 499, 499, 0);
        assert_eq!(
            fastest_caster(&big, u64::MAX, UnknownCells::Free).kind,
            CasterKind::PrunedCddt
        );
        assert_eq!(
            fastest_caster(&big, u64::MAX, UnknownCells::Occupied).kind,
            CasterKind::Lut
        );
    }

    #[test]
    fn beam_skipping_is_amcl_probs_alone() {
        let mut spec = ModelSpec::new(ModelKind::LikelihoodField, 10.0);
        spec.beam_skip = Some(BeamSkipSpec::default());
        assert!(spec.validate().is_err());
        spec.model = ModelKind::AmclProb;
        let grid = office().grid;
        let model = spec.build(&grid).unwrap();
        assert!(model.beam_skipping());
    }

    #[test]
    fn a_built_model_scores_as_the_model_built_by_hand() {
        let grid = office().grid;
        let scan = RangeScan::new(
            sensor_models_core::ScanGeometry::new(sensor_models_core::ScanLayout::full_circle(
                36, 10.0,
            ))
            .unwrap(),
            (0..36).map(|k| 1.0 + 0.1 * k as f32).collect(),
        )
        .unwrap();
        let beams: Vec<usize> = (0..36).collect();
        let poses = [Pose2::new(6.5, 7.5, 0.1), Pose2::new(3.0, 7.0, 1.0)];
        let spec = ModelSpec::new(ModelKind::LikelihoodField, 10.0);
        let built = spec.build(&grid).unwrap();
        let by_hand = LikelihoodField::new(
            &grid,
            LikelihoodFieldParams {
                z_hit: 0.5,
                z_rand: 0.5,
                sigma_hit: 0.2,
                max_range: 10.0,
                distance_cap: None,
            },
            FieldOptions::default().with_unknown(UnknownSpace::Amcl),
        )
        .unwrap();
        let mut a = [0.0; 2];
        let mut b = [0.0; 2];
        built.score_cloud(&scan, &beams, &poses, &mut a);
        by_hand.scan_log_likelihoods(&scan, &beams, &poses, &mut b);
        assert_eq!(a, b);
    }
}
