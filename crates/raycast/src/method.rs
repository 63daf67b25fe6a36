//! Choosing a caster by name: [`CasterKind`], [`CasterOptions`], [`build_caster`].

use std::str::FromStr;

use sensor_models_maps::OccupancyGrid;

use crate::bresenham::BresenhamCaster;
use crate::caster::{RangeCaster, UnknownCells};
use crate::cddt::{CddtCaster, DEFAULT_HEADING_BINS};
use crate::dda::ExactCaster;
use crate::error::RaycastError;
use crate::lut::{DEFAULT_LUT_BUDGET, LookupTableCaster};
use crate::marching::MarchingCaster;
use sensor_models_core::InvalidValue;

/// The six casters, by the names the CLI uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum CasterKind {
    /// `bresenham`: [`BresenhamCaster`].
    Bresenham,
    /// `dda`: [`ExactCaster`], the exact traversal.
    Dda,
    /// `ray-marching`: [`MarchingCaster`].
    RayMarching,
    /// `cddt`: [`CddtCaster`], plain.
    Cddt,
    /// `pcddt`: [`CddtCaster`], pruned.
    PrunedCddt,
    /// `lut`: [`LookupTableCaster`].
    Lut,
}

impl CasterKind {
    /// Every kind, in the order the CLI lists them.
    pub const ALL: [CasterKind; 6] = [
        CasterKind::Bresenham,
        CasterKind::Dda,
        CasterKind::RayMarching,
        CasterKind::Cddt,
        CasterKind::PrunedCddt,
        CasterKind::Lut,
    ];

    /// The CLI name.
    pub fn name(&self) -> &'static str {
        match self {
            CasterKind::Bresenham => "bresenham",
            CasterKind::Dda => "dda",
            CasterKind::RayMarching => "ray-marching",
            CasterKind::Cddt => "cddt",
            CasterKind::PrunedCddt => "pcddt",
            CasterKind::Lut => "lut",
        }
    }
}

impl FromStr for CasterKind {
    type Err = InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CasterKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                InvalidValue::new(
                    "method",
                    s,
                    "expected bresenham, dda, ray-marching, cddt, pcddt or lut",
                )
            })
    }
}

impl std::fmt::Display for CasterKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of the casters: how unknown cells stop rays, and for those that discretize heading
/// or need a table, how finely and within what memory.
///
/// ```
/// use sensor_models_raycast::{CasterOptions, UnknownCells};
/// let amcl_like = CasterOptions::default().with_unknown(UnknownCells::Occupied).with_heading_bins(216);
/// assert_eq!(amcl_like.heading_bins, 216);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub struct CasterOptions {
    /// How unknown cells stop rays.
    pub unknown: UnknownCells,
    /// Heading bins over the full circle (CDDT, pruned CDDT, LUT).
    pub heading_bins: usize,
    /// The lookup table's memory budget in bytes.
    pub lut_budget: u64,
}

sensor_models_core::option_setters!(CasterOptions {
    with_unknown => unknown: UnknownCells,
    with_heading_bins => heading_bins: usize,
    with_lut_budget => lut_budget: u64,
});

impl Default for CasterOptions {
    fn default() -> Self {
        Self {
            unknown: UnknownCells::Free,
            heading_bins: DEFAULT_HEADING_BINS,
            lut_budget: DEFAULT_LUT_BUDGET,
        }
    }
}

/// Builds a caster of the given kind.
///
/// ```
/// use sensor_models_maps::{office, Pose2};
/// use sensor_models_raycast::{build_caster, CasterKind, CasterOptions};
/// let map = office();
/// let caster = build_caster(CasterKind::PrunedCddt, &map.grid, 10.0, CasterOptions::default()).unwrap();
/// assert_eq!(caster.name(), "pcddt");
/// assert!(caster.cast(&Pose2::new(6.5, 7.5, 0.0)) > 0.0);
/// ```
///
/// # Errors
/// As the chosen caster's constructor: a `max_range` out of range, a bad heading bin count, or a lookup table over its budget.
pub fn build_caster(
    kind: CasterKind,
    grid: &OccupancyGrid,
    max_range: f64,
    options: CasterOptions,
) -> Result<Box<dyn RangeCaster>, RaycastError> {
    Ok(match kind {
        CasterKind::Bresenham => Box::new(BresenhamCaster::new(grid, max_range, options)?),
        CasterKind::Dda => Box::new(ExactCaster::new(grid, max_range, options)?),
        CasterKind::RayMarching => Box::new(MarchingCaster::new(grid, max_range, options)?),
        CasterKind::Cddt => Box::new(CddtCaster::new(grid, max_range, options)?),
        CasterKind::PrunedCddt => Box::new(CddtCaster::new_pruned(grid, max_range, options)?),
        CasterKind::Lut => Box::new(LookupTableCaster::new(grid, max_range, options)?),
    })
}
