//! The model flags of `localize` and `likelihood-exponent`, parsed into the localization
//! crate's [`ModelSpec`] (so that an exponent is learned for exactly the model the filter will
//! run). The names and defaults are the spec's.

use std::path::{Path, PathBuf};

use sensor_models::beam::BeamParams;
use sensor_models::core::JsonDocument;
use sensor_models::likelihood_field::{LikelihoodFieldParams, UnknownSpace};
use sensor_models::localization::nav2::Nav2Amcl;
use sensor_models::localization::spec::{
    CasterChoice, FieldParams, LUT_BUILD_RAYS, defaults, fastest_caster,
};
use sensor_models::localization::{ModelKind, ModelSpec};
use sensor_models::maps::OccupancyGrid;
use sensor_models::raycast::{CasterKind, DEFAULT_LUT_BUDGET, UnknownCells};

use crate::args;
use crate::error::CliError;

/// `--method`: a caster, or `auto`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// This caster.
    Caster(CasterKind),
    /// The fastest that fits ([`fastest_caster`]).
    Auto,
}

fn method(text: &str) -> Result<Method, String> {
    if text == "auto" {
        return Ok(Method::Auto);
    }
    args::caster_kind(text).map(Method::Caster)
}

fn model_kind(text: &str) -> Result<ModelKind, String> {
    text.parse()
        .map_err(|e: sensor_models::core::InvalidValue| e.reason)
}

fn unknown_space(text: &str) -> Result<UnknownSpace, String> {
    text.parse()
        .map_err(|e: sensor_models::core::InvalidValue| e.reason)
}

fn unknown_cells(text: &str) -> Result<UnknownCells, String> {
    text.parse()
        .map_err(|e: sensor_models::core::InvalidValue| e.reason)
}

/// The model flags of `localize` and `likelihood-exponent`.
#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    /// The measurement model: beam, likelihood-field, amcl (nav2's likelihood_field) or
    /// amcl-prob (nav2's likelihood_field_prob); default `--nav2-params`' laser_model_type.
    #[arg(long, value_parser = model_kind)]
    pub model: Option<ModelKind>,
    /// The caster of the beam model, or `auto` (the default; `pcddt` with `--nav2`): the
    /// lookup table when it fits in 1 GiB on the map and its build casts at most 50 million
    /// rays, else the pruned CDDT (said on stderr).
    #[arg(long, value_parser = method)]
    pub method: Option<Method>,
    /// Model parameters JSON (beam: `beam learn`'s; the likelihood fields: `likelihood-field
    /// learn`'s); default nav2's (the beam weights, which sum to 1.1, renormalised).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Divide the beam model's four weights by their sum (nav2's defaults sum to 1.1, which is
    /// refused otherwise).
    #[arg(long)]
    pub renormalize: bool,
    /// The book's likelihood field: what an endpoint in an unknown cell scores. `free` (default):
    /// the cell is free space and its distance to the nearest obstacle counts (nav2's rule);
    /// `book`: q = 1 / max_range, "no information" (Table 6.3's discussion), which on maps built
    /// from scans (thin walls, unknown behind them) pulls the estimate back along corridors.
    #[arg(long, default_value = defaults::UNKNOWN.name(), value_parser = unknown_space)]
    pub unknown: UnknownSpace,
    /// The beam model's rays at unknown cells: `occupied` (they stop there, as nav2's
    /// `map_calc_range` does) or `free` (they pass through). Default: `localize` tries both
    /// while it learns its motion noise and keeps the one whose filter explains the scans best;
    /// `occupied` otherwise.
    #[arg(long, value_parser = unknown_cells)]
    pub ray_unknown: Option<UnknownCells>,
}

/// Why `--method auto` chose its caster, for a person.
pub fn caster_choice_text(choice: &CasterChoice) -> String {
    format!(
        "{} (the lookup table needs {} MiB of the {} MiB budget and {:.0} million rays of the {:.0} million its build may cast)",
        choice.kind.name(),
        choice.table_bytes >> 20,
        DEFAULT_LUT_BUDGET >> 20,
        choice.table_rays as f64 / 1e6,
        LUT_BUILD_RAYS as f64 / 1e6
    )
}

impl ModelArgs {
    /// `--method`, or its default: `auto`, nav2's caster for nav2's filter.
    pub fn method_or_default(&self, nav2_preset: bool) -> Method {
        self.method.unwrap_or(if nav2_preset {
            Method::Caster(defaults::CASTER)
        } else {
            Method::Auto
        })
    }

    /// `--model`, or the nav2 YAML's laser_model_type.
    ///
    /// # Errors
    /// Neither given.
    pub fn resolve(&self, nav2: Option<&Nav2Amcl>) -> Result<ModelKind, CliError> {
        self.model
            .or_else(|| nav2.and_then(Nav2Amcl::model_kind))
            .ok_or_else(|| CliError::Argument {
                flag: "--model".into(),
                message: "required (beam, likelihood-field, amcl or amcl-prob), unless --nav2-params sets laser_model_type".into(),
            })
    }

    /// The spec of `model` at `max_range` from the flags, over the nav2 file's laser
    /// parameters when one is given (`nav2` with its path, for errors); `nav2_preset` makes
    /// the caster nav2's (`spec::defaults::CASTER`) unless `--method` names one.
    ///
    /// # Errors
    /// An unreadable parameters file, or beam weights that do not sum to 1 without
    /// `--renormalize`.
    pub fn spec(
        &self,
        model: ModelKind,
        nav2: Option<(&Nav2Amcl, &Path)>,
        grid: &OccupancyGrid,
        max_range: f64,
        nav2_preset: bool,
    ) -> Result<ModelSpec, CliError> {
        let mut spec = match nav2 {
            Some((n, _)) => n.model_spec(model, max_range, self.renormalize),
            None => ModelSpec {
                renormalize: self.renormalize,
                ..ModelSpec::new(model, max_range)
            },
        };
        spec.unknown = self.unknown;
        spec.ray_unknown = self.ray_unknown.unwrap_or(defaults::RAY_UNKNOWN);
        spec.caster = match self.method_or_default(nav2_preset) {
            Method::Caster(kind) => kind,
            Method::Auto => {
                let choice = fastest_caster(grid, DEFAULT_LUT_BUDGET, spec.ray_unknown);
                if model == ModelKind::Beam {
                    eprintln!(
                        "sensor-models: --method auto: {}",
                        caster_choice_text(&choice)
                    );
                }
                choice.kind
            }
        };
        if let Some(p) = &self.params {
            match model {
                ModelKind::Beam => spec.beam = Some(BeamParams::read(p)?),
                _ => spec.field = FieldParams::from(LikelihoodFieldParams::read(p)?),
            }
        }
        if model == ModelKind::Beam
            && let Err(e) = spec.beam_params()
        {
            let source = match e {
                sensor_models::localization::LocalizationError::Invalid { source, .. } => source,
                other => return Err(other.into()),
            };
            let file = nav2.map_or(Path::new(""), |(_, path)| path).display();
            let hint = if self.renormalize {
                ""
            } else {
                " (--renormalize divides the weights by their sum)"
            };
            return Err(CliError::Invalid {
                context: format!("{file}{hint}"),
                source,
            });
        }
        Ok(spec)
    }
}
