//! The exact grid traversal of Amanatides & Woo (1987): [`ExactCaster`], the reference caster.

use crate::caster::{CastGrid, FREE_CELL, GridRay, OBSTACLE_CELL, RangeCaster};
use crate::error::RaycastError;
use crate::method::CasterOptions;
use sensor_models_maps::OccupancyGrid;

/// Per-ray constants of the traversal: index strides and the parameter length of one cell.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stepper {
    stride_x: isize,
    stride_y: isize,
    /// t per cell along x and y (`1 / |cos|`, `1 / |sin|`; +inf along an axis).
    delta_x: f64,
    delta_y: f64,
}

impl Stepper {
    #[inline(always)]
    pub(crate) fn new(ray: &GridRay, stride: usize) -> Self {
        Self {
            stride_x: if ray.cos < 0.0 { -1 } else { 1 },
            stride_y: if ray.sin < 0.0 {
                -(stride as isize)
            } else {
                stride as isize
            },
            delta_x: 1.0 / ray.cos.abs(),
            delta_y: 1.0 / ray.sin.abs(),
        }
    }
}

/// Walks the cells a ray crosses from parameter `t0` to `t_limit` (cells), in order, and returns
/// the parameter at which it enters the first obstacle cell (`t0` itself when the point at `t0`
/// is in one), or `None` if it reaches `t_limit` or leaves the grid first.
///
/// Where the ray passes exactly through a cell corner it steps diagonally: the two side cells are
/// only touched at a point, never entered. The grid's border of outside cells ends the walk
/// at the map's edge, so the loop has no bounds test of its own.
#[inline]
pub(crate) fn traverse(
    grid: &CastGrid,
    ray: &GridRay,
    stepper: &Stepper,
    t0: f64,
    t_limit: f64,
) -> Option<f64> {
    traverse_table::<CastGridCodes>(grid.padded().0, grid, ray, stepper, t0, t_limit)
}

/// What a byte of a table laid out as the cast grid's padded cells means to a traversal.
pub(crate) trait CellCodes {
    /// Rays pass through.
    fn is_free(cell: u8) -> bool;
    /// Rays stop here and hit; a byte neither free nor an obstacle (the border) ends the walk
    /// without a hit.
    fn is_obstacle(cell: u8) -> bool;
}

/// The cast grid's own bytes: [`FREE_CELL`], [`OBSTACLE_CELL`], and the border.
pub(crate) struct CastGridCodes;

impl CellCodes for CastGridCodes {
    #[inline(always)]
    fn is_free(cell: u8) -> bool {
        cell == FREE_CELL
    }
    #[inline(always)]
    fn is_obstacle(cell: u8) -> bool {
        cell == OBSTACLE_CELL
    }
}

/// [`traverse`] over `cells`, a table with the cast grid's padded layout (same size and
/// stride, a border all round) whose bytes mean what `C` says: a caster that keeps more per
/// cell than the obstacle bit walks its own table and touches one table, not two.
#[inline]
pub(crate) fn traverse_table<C: CellCodes>(
    cells: &[u8],
    grid: &CastGrid,
    ray: &GridRay,
    stepper: &Stepper,
    t0: f64,
    t_limit: f64,
) -> Option<f64> {
    let g = grid.geometry();
    let (w, h) = (g.width(), g.height());
    debug_assert_eq!(cells.len(), grid.padded().0.len(), "the cast grid's layout");
    let pu = ray.u + t0 * ray.cos;
    let pv = ray.v + t0 * ray.sin;
    if !(pu >= 0.0 && pv >= 0.0 && pu < w as f64 && pv < h as f64) {
        return None;
    }
    // On the grid: i32 conversions are exact floors (and cheaper than to usize).
    let cx = ((pu as i32) as usize).min(w - 1);
    let cy = ((pv as i32) as usize).min(h - 1);
    let mut index = grid.padded_index(cx, cy);
    if C::is_obstacle(cells[index]) {
        return Some(t0);
    }
    // Parameter of the next vertical and horizontal cell boundaries.
    let frac_x = if ray.cos < 0.0 {
        pu - cx as f64
    } else {
        cx as f64 + 1.0 - pu
    };
    let frac_y = if ray.sin < 0.0 {
        pv - cy as f64
    } else {
        cy as f64 + 1.0 - pv
    };
    let mut next_x = if ray.cos == 0.0 {
        f64::INFINITY
    } else {
        t0 + frac_x * stepper.delta_x
    };
    let mut next_y = if ray.sin == 0.0 {
        f64::INFINITY
    } else {
        t0 + frac_y * stepper.delta_y
    };
    loop {
        let t;
        if next_x < next_y {
            t = next_x;
            next_x += stepper.delta_x;
            index = index.wrapping_add_signed(stepper.stride_x);
        } else if next_y < next_x {
            t = next_y;
            next_y += stepper.delta_y;
            index = index.wrapping_add_signed(stepper.stride_y);
        } else {
            // Exactly through a corner (or both infinite, which ends the walk below).
            t = next_x;
            next_x += stepper.delta_x;
            next_y += stepper.delta_y;
            index = index.wrapping_add_signed(stepper.stride_x + stepper.stride_y);
        }
        if t >= t_limit {
            return None;
        }
        let cell = cells[index];
        if !C::is_free(cell) {
            return C::is_obstacle(cell).then_some(t);
        }
    }
}

/// The exact caster: Amanatides & Woo's traversal visits every cell the ray crosses, in order,
/// and returns the distance to the entry face of the first obstacle cell. This is the reference
/// every other caster is measured against.
///
/// Cost: one step per cell crossed (about |dx| + |dy| cells for a ray of that extent); memory:
/// one byte per cell.
#[derive(Clone, Debug)]
pub struct ExactCaster {
    grid: CastGrid,
}

impl ExactCaster {
    /// The exact caster of a map, for rays of at most `max_range` metres.
    ///
    /// # Errors
    /// As [`CastGrid::new`].
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
    ) -> Result<Self, RaycastError> {
        Ok(Self::from_cast_grid(CastGrid::new(
            grid,
            max_range,
            options.unknown,
        )?))
    }

    /// The exact caster over a cast grid already built (one grid can serve several casters).
    pub fn from_cast_grid(grid: CastGrid) -> Self {
        Self { grid }
    }
}

impl RangeCaster for ExactCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    #[inline]
    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let max_t = self.grid.max_range_cells();
        let stepper = Stepper::new(ray, self.grid.padded().1);
        match traverse(&self.grid, ray, &stepper, 0.0, max_t) {
            Some(t) => ((t * self.grid.geometry().resolution()) as f32).min(self.grid.max_range()),
            None => self.grid.max_range(),
        }
    }

    fn name(&self) -> &'static str {
        "dda"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
    }
}
