//! The measurement model a filter weighs particles with, chosen on the command line: shared by
//! `localize` and `likelihood-exponent`, so that an exponent is learned for exactly the model
//! the filter will run.

use std::path::{Path, PathBuf};

use sensor_models::ScanModel;
use sensor_models::beam::{BeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sensor_models::core::JsonDocument;
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams,
    UnknownSpace,
};
use sensor_models::maps::OccupancyGrid;
use sensor_models::raycast::{BeamSelection, CasterKind, CasterOptions, build_caster};

use crate::args;
use crate::commands::nav2_params::Nav2Amcl;
use crate::error::CliError;

/// The measurement model the filter weighs particles with.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum LocalizeModel {
    /// The beam model (Table 6.1) over `--method`'s caster.
    Beam,
    /// The book's likelihood field (Table 6.3, product of per-beam densities, in logs).
    LikelihoodField,
    /// nav2's `likelihood_field`: AMCL's cube sum.
    Amcl,
    /// nav2's `likelihood_field_prob`: AMCL's product (beam skipping with `--beam-skip`).
    AmclProb,
}

impl LocalizeModel {
    /// The model's name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            LocalizeModel::Beam => "beam",
            LocalizeModel::LikelihoodField => "likelihood-field",
            LocalizeModel::Amcl => "amcl",
            LocalizeModel::AmclProb => "amcl-prob",
        }
    }
}

/// What an endpoint in unknown space scores in the book's likelihood field.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum UnknownRule {
    /// Unknown cells are free space (nav2's rule).
    Free,
    /// The book's q = 1 / max_range.
    Book,
}

/// The model flags of `localize` and `likelihood-exponent`.
#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    /// The measurement model (default: `--nav2-params`' laser_model_type: beam -> beam,
    /// likelihood_field -> amcl, likelihood_field_prob -> amcl-prob).
    #[arg(long, value_enum)]
    pub model: Option<LocalizeModel>,
    /// The caster of the beam model.
    #[arg(long, default_value = "pcddt", value_parser = args::caster_kind)]
    pub method: CasterKind,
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
    #[arg(long, value_enum, default_value = "free")]
    pub unknown: UnknownRule,
    /// The beam model's rays at unknown cells: `occupied` (default: they stop there, as nav2's
    /// `map_calc_range` does) or `free` (they pass through).
    #[arg(long, value_enum, default_value = "occupied")]
    pub ray_unknown: args::UnknownArg,
}

impl ModelArgs {
    /// `--model`, or the nav2 YAML's laser_model_type (beam -> beam, likelihood_field -> amcl,
    /// likelihood_field_prob -> amcl-prob).
    ///
    /// # Errors
    /// Neither given.
    pub fn resolve(&self, nav2: Option<&Nav2Amcl>) -> Result<LocalizeModel, CliError> {
        match (self.model, nav2.and_then(|n| n.laser_model.as_deref())) {
            (Some(m), _) => Ok(m),
            (None, Some("beam")) => Ok(LocalizeModel::Beam),
            (None, Some("likelihood_field")) => Ok(LocalizeModel::Amcl),
            (None, Some(_)) => Ok(LocalizeModel::AmclProb),
            (None, None) => Err(CliError::Argument {
                flag: "--model".into(),
                message: "required (beam, likelihood-field, amcl or amcl-prob), unless --nav2-params sets laser_model_type".into(),
            }),
        }
    }
}

/// The beams a filter scores: `max_beams` evenly spaced over the scan (nav2's rule: every
/// `ceil(beam_count / max_beams)`-th beam).
pub fn filter_beams(beam_count: usize, max_beams: usize) -> Vec<usize> {
    let step = beam_count.div_ceil(max_beams.max(1)).max(1);
    BeamSelection::Every(step).indices(beam_count)
}

/// The model, built as the filter uses it.
///
/// # Errors
/// Unreadable or invalid parameters, or a caster that cannot be built on the map.
pub fn build_model<'g>(
    args: &ModelArgs,
    model: LocalizeModel,
    nav2: Option<(&Nav2Amcl, &Path)>,
    grid: &'g OccupancyGrid,
    max_range: f64,
) -> Result<Box<dyn ScanModel + 'g>, CliError> {
    let nav2_path = nav2;
    let nav2 = nav2.map(|(n, _)| n);
    let (z_hit, z_rand, sigma_hit) = nav2.map_or((0.5, 0.5, 0.2), |n| n.field);
    let max_dist = nav2.map_or(2.0, |n| n.max_dist);
    let field_default = LikelihoodFieldParams {
        z_hit,
        z_rand,
        sigma_hit,
        max_range,
        distance_cap: None,
    };
    let field_params = |cap: Option<f64>| -> Result<LikelihoodFieldParams, CliError> {
        Ok(match &args.params {
            Some(p) => LikelihoodFieldParams {
                max_range,
                distance_cap: cap,
                ..LikelihoodFieldParams::read(p)?
            },
            None => LikelihoodFieldParams {
                distance_cap: cap,
                ..field_default
            },
        })
    };
    Ok(match model {
        LocalizeModel::Beam => {
            let params = match (&args.params, nav2) {
                (Some(p), _) => BeamParams {
                    max_range,
                    ..BeamParams::read(p)?
                },
                (None, Some(n)) => {
                    let p = BeamParams {
                        max_range,
                        ..n.beam
                    };
                    let p = if args.renormalize {
                        p.renormalized()
                    } else {
                        p
                    };
                    p.validate().map_err(|source| CliError::Invalid {
                        context: format!(
                            "{}{}",
                            nav2_path.map_or(Path::new(""), |(_, path)| path).display(),
                            if args.renormalize {
                                ""
                            } else {
                                " (--renormalize divides the weights by their sum)"
                            }
                        ),
                        source,
                    })?;
                    p
                }
                // nav2's defaults, whose weights sum to 1.1, renormalised.
                (None, None) => BeamParams::nav2_defaults(max_range).renormalized(),
            };
            let caster = build_caster(
                args.method,
                grid,
                max_range,
                CasterOptions::default().with_unknown(args.ray_unknown.into()),
            )?;
            Box::new(BeamScanModel::new(
                BeamScorer::new(BeamModel::new(params)?, Evaluation::Direct),
                caster,
            ))
        }
        LocalizeModel::LikelihoodField => Box::new(LikelihoodField::new(
            grid,
            field_params(None)?,
            FieldOptions::default().with_unknown(match args.unknown {
                UnknownRule::Free => UnknownSpace::Amcl,
                UnknownRule::Book => UnknownSpace::Book,
            }),
        )?),
        LocalizeModel::Amcl => Box::new(AmclLikelihoodField::new(
            grid,
            field_params(Some(max_dist))?,
        )?),
        LocalizeModel::AmclProb => Box::new(
            AmclLikelihoodField::new(grid, field_params(Some(max_dist))?)?
                .with_aggregation(AmclAggregation::Product),
        ),
    })
}
