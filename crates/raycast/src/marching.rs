//! Ray marching (sphere tracing) on the exact distance field: [`MarchingCaster`].

use sensor_models_maps::{DistanceField, DistanceOptions, OccupancyGrid};

use crate::caster::{CastGrid, GridRay, RangeCaster, UnknownCells};
use crate::dda::{Stepper, traverse};
use crate::error::RaycastError;

/// Leaps shorter than this many cells are not worth it: the exact traversal takes over.
const LEAP_MIN: f64 = 1.0;
/// Length (cells) of each stretch the exact traversal covers near obstacles.
const NEAR_STRETCH: f64 = 3.0;
/// Half a cell's diagonal twice: a point is within sqrt(2)/2 of its cell's centre, and an
/// obstacle cell's region within sqrt(2)/2 of its centre; plus a hair for rounding.
const CLEARANCE_SLACK: f32 = std::f32::consts::SQRT_2 + 1e-4;

/// Ray marching on the exact Euclidean distance field of the maps crate, made exact.
///
/// From a point `p` in cell `c`, no obstacle cell comes closer than `d(c) - sqrt(2)` cells, where
/// `d(c)` is the centre-to-centre distance field; so the march leaps that far along the ray
/// without missing anything. Where the bound drops below one cell (near walls, grazing rays) it
/// hands a short stretch to the exact traversal, then resumes leaping. The result equals
/// [`crate::ExactCaster`]'s up to rounding: range_libc's ray marching (fixed `0.999 d` steps,
/// no exact finish) errs by 0.67 cells at the median; this one does not err.
///
/// Memory: the obstacle bytes plus one byte of clearance per cell.
#[derive(Clone, Debug)]
pub struct MarchingCaster {
    grid: CastGrid,
    /// Clearance lower bound per cell in quarter cells, rounded down and capped at 255:
    /// `floor(4 max(0, d - sqrt(2)))`. One byte a cell keeps the table in cache.
    clearance: Vec<u8>,
}

impl MarchingCaster {
    /// Builds the caster: the cast grid and the distance field of the same obstacles.
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f32,
        unknown: UnknownCells,
    ) -> Result<Self, RaycastError> {
        let cast = CastGrid::new(grid, max_range, unknown)?;
        let field = DistanceField::with_options(
            grid,
            DistanceOptions {
                cap: None,
                unknown_is_occupied: unknown == UnknownCells::Occupied,
            },
        );
        let inv = (1.0 / grid.geometry().resolution()) as f32;
        let clearance = field
            .distances()
            .iter()
            .map(|&d| {
                let quarters = 4.0 * (d * inv - CLEARANCE_SLACK);
                // An obstacle-free map has infinite clearance: the cap.
                if quarters.is_nan() {
                    0
                } else {
                    quarters.clamp(0.0, 255.0) as u8
                }
            })
            .collect();
        Ok(Self {
            grid: cast,
            clearance,
        })
    }
}

impl RangeCaster for MarchingCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let g = self.grid.geometry();
        let (w, h) = (g.width(), g.height());
        let (wf, hf) = (w as f64, h as f64);
        let t_end = self.grid.max_range_cells();
        let stepper = Stepper::new(ray, self.grid.padded().1);
        let mut t = 0.0f64;
        let hit = loop {
            if t >= t_end {
                break None;
            }
            let pu = ray.u + t * ray.cos;
            let pv = ray.v + t * ray.sin;
            if !(pu >= 0.0 && pv >= 0.0 && pu < wf && pv < hf) {
                break None;
            }
            let i = (pv as usize).min(h - 1) * w + (pu as usize).min(w - 1);
            let leap = f64::from(self.clearance[i]) * 0.25;
            if leap >= LEAP_MIN {
                t += leap;
                continue;
            }
            let stop = (t + NEAR_STRETCH).min(t_end);
            if let Some(te) = traverse(&self.grid, ray, &stepper, t, stop) {
                break Some(te);
            }
            t = stop;
        };
        match hit {
            Some(t) => ((t * g.resolution()) as f32).min(self.grid.max_range()),
            None => self.grid.max_range(),
        }
    }

    fn name(&self) -> &'static str {
        "ray-marching"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes() + self.clearance.len()
    }
}
