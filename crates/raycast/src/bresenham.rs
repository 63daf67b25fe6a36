//! Bresenham's integer line walk: [`BresenhamCaster`].

use crate::caster::{CastGrid, GridRay, RangeCaster, exit_distance};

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
    /// The Bresenham caster over a cast grid.
    pub fn new(grid: CastGrid) -> Self {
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
        let obstacles = self.grid.obstacles();
        let x0 = (ray.u as i64).min(w as i64 - 1);
        let y0 = (ray.v as i64).min(h as i64 - 1);
        if obstacles[y0 as usize * w + x0 as usize] != 0 {
            return 0.0;
        }
        // End at max range, pulled back inside the grid.
        let t_end = self
            .grid
            .max_range_cells()
            .min(exit_distance(ray, w as f64, h as f64) - 1e-9)
            .max(0.0);
        let x1 = ((ray.u + t_end * ray.cos).floor() as i64).clamp(0, w as i64 - 1);
        let y1 = ((ray.v + t_end * ray.sin).floor() as i64).clamp(0, h as i64 - 1);
        let dx = (x1 - x0).abs();
        let dy = -(y1 - y0).abs();
        let sx = if x0 < x1 { 1 } else { -1 };
        let sy = if y0 < y1 { 1 } else { -1 };
        let mut err = dx + dy;
        let (mut x, mut y) = (x0, y0);
        while x != x1 || y != y1 {
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
            if obstacles[y as usize * w + x as usize] != 0 {
                let along = (x as f64 + 0.5 - ray.u) * ray.cos + (y as f64 + 0.5 - ray.v) * ray.sin;
                let entry = (along - 0.5 * (ray.cos.abs() + ray.sin.abs())).max(0.0);
                return ((entry * g.resolution()) as f32).min(self.grid.max_range());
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
