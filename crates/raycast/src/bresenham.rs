//! Bresenham's integer line walk: [`BresenhamCaster`].

use crate::caster::{CastGrid, FREE_CELL, GridRay, OBSTACLE_CELL, RangeCaster, floor_i64};
use crate::error::RaycastError;
use crate::method::CasterOptions;
use sensor_models_maps::OccupancyGrid;

/// Bresenham's line from the start cell to the cell at max range (clipped to the grid), in
/// integer steps; the first obstacle cell on the line is the hit.
///
/// The range it reports is the distance along the ray to the hit cell's centre, less half the
/// cell's extent along the ray (`0.5 (|cos| + |sin|)` cells): the entry distance of a ray through
/// the centre. Error against the exact traversal: Bresenham's cells are those nearest the line,
/// not those it crosses, so it can step past a corner the ray clips or stop at a cell the ray
/// misses; typically under a cell (see docs/benchmarks.md for the measured median and p90).
#[derive(Clone, Debug)]
pub struct BresenhamCaster {
    grid: CastGrid,
}

impl BresenhamCaster {
    /// The Bresenham caster of a map, for rays of at most `max_range` metres.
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

    /// The Bresenham caster over a cast grid already built (one grid can serve several casters).
    pub fn from_cast_grid(grid: CastGrid) -> Self {
        Self { grid }
    }
}

impl RangeCaster for BresenhamCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let g = self.grid.geometry();
        let (w, h) = (g.width(), g.height());
        let (cells, stride) = self.grid.padded();
        let x0 = (ray.u as i64).min(w as i64 - 1);
        let y0 = (ray.v as i64).min(h as i64 - 1);
        let mut index = self.grid.padded_index(x0 as usize, y0 as usize);
        if cells[index] == OBSTACLE_CELL {
            return 0.0;
        }
        // The line runs to the cell at max range; the border of outside cells stops it at the
        // map's edge.
        let t_end = self.grid.max_range_cells();
        let x1 = floor_i64(ray.u + t_end * ray.cos);
        let y1 = floor_i64(ray.v + t_end * ray.sin);
        let dx = (x1 - x0).abs();
        let dy = -(y1 - y0).abs();
        let step_x: isize = if x0 < x1 { 1 } else { -1 };
        let step_y: isize = if y0 < y1 {
            stride as isize
        } else {
            -(stride as isize)
        };
        let mut err = dx + dy;
        // Branch-free steps: which axes advance is as good as random to the branch predictor,
        // so both updates are computed and masked. The cell's column and row come back from
        // its index at the end.
        for _ in 0..dx.max(-dy) {
            let e2 = 2 * err;
            let (mx, my) = (i64::from(e2 >= dy), i64::from(e2 <= dx));
            err += mx * dy + my * dx;
            index = index.wrapping_add_signed(mx as isize * step_x + my as isize * step_y);
            match cells[index] {
                FREE_CELL => {}
                OBSTACLE_CELL => {
                    let (x, y) = ((index % stride) as f64 - 1.0, (index / stride) as f64 - 1.0);
                    let along = (x + 0.5 - ray.u) * ray.cos + (y + 0.5 - ray.v) * ray.sin;
                    let entry = (along - 0.5 * (ray.cos.abs() + ray.sin.abs())).max(0.0);
                    return ((entry * g.resolution()) as f32).min(self.grid.max_range());
                }
                _ => break,
            }
        }
        self.grid.max_range()
    }

    fn name(&self) -> &'static str {
        "bresenham"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
    }
}
