//! The exact grid traversal of Amanatides & Woo (1987): [`ExactCaster`], the reference caster.

use crate::caster::{CastGrid, GridRay, RangeCaster, exit_distance};

/// Walks the cells a ray crosses from parameter `t0` to `t_limit` (cells), in order, and returns
/// the parameter at which it enters the first obstacle cell (`t0` itself when the point at `t0`
/// is in one), or `None` if it reaches `t_limit` or leaves the grid first.
///
/// Where the ray passes exactly through a cell corner it steps diagonally: the two side cells are
/// only touched at a point, never entered.
#[inline]
pub(crate) fn traverse(grid: &CastGrid, ray: &GridRay, t0: f64, t_limit: f64) -> Option<f64> {
    let g = grid.geometry();
    let (w, h) = (g.width(), g.height());
    let obstacles = grid.obstacles();
    let pu = ray.u + t0 * ray.cos;
    let pv = ray.v + t0 * ray.sin;
    if !(pu >= 0.0 && pv >= 0.0 && pu < w as f64 && pv < h as f64) {
        return None;
    }
    let mut cx = (pu as usize).min(w - 1);
    let mut cy = (pv as usize).min(h - 1);
    if obstacles[cy * w + cx] != 0 {
        return Some(t0);
    }
    let t_end = t_limit.min(exit_distance(ray, w as f64, h as f64));
    let (step_x, delta_x, mut next_x) = if ray.cos > 0.0 {
        (1isize, 1.0 / ray.cos, t0 + (cx as f64 + 1.0 - pu) / ray.cos)
    } else if ray.cos < 0.0 {
        (-1, -1.0 / ray.cos, t0 + (pu - cx as f64) / -ray.cos)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    };
    let (step_y, delta_y, mut next_y) = if ray.sin > 0.0 {
        (1isize, 1.0 / ray.sin, t0 + (cy as f64 + 1.0 - pv) / ray.sin)
    } else if ray.sin < 0.0 {
        (-1, -1.0 / ray.sin, t0 + (pv - cy as f64) / -ray.sin)
    } else {
        (0, f64::INFINITY, f64::INFINITY)
    };
    loop {
        let t = next_x.min(next_y);
        if t >= t_end {
            return None;
        }
        if next_x <= next_y {
            cx = cx.wrapping_add_signed(step_x);
            next_x += delta_x;
        }
        if next_y <= t {
            cy = cy.wrapping_add_signed(step_y);
            next_y += delta_y;
        }
        // Wrapping below zero makes the index huge: both checks catch leaving the grid.
        if cx >= w || cy >= h {
            return None;
        }
        if obstacles[cy * w + cx] != 0 {
            return Some(t);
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
    /// The exact caster over a cast grid.
    pub fn new(grid: CastGrid) -> Self {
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
        match traverse(&self.grid, ray, 0.0, max_t) {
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
