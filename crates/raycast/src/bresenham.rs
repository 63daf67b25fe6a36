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
///
/// The walk visits the cells of the classic error-term loop (one step along the major axis per
/// cell, the minor coordinate rounded half up), but computes each cell's minor coordinate from
/// its step number in exact fixed point rather than from the previous cell's error term: the
/// cells of a line are independent of one another, so the processor reads several at once
/// instead of waiting on a chain of compares.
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

/// Fraction bits of the minor coordinate's fixed point: exact for lines of up to 2^19 cells
/// (see [`Line::new`]); rays are at most [`crate::MAX_RANGE_CELLS`] long.
const FRACTION_BITS: u32 = 40;
const CHUNK: usize = 8;

/// Bresenham's line from a start cell, as the padded grid's indices of its cells after the
/// first: cell k (from 1) is `k` steps along the major axis and `round_half_up(k minor /
/// major)` along the minor one.
#[derive(Clone, Copy, Debug)]
struct Line {
    /// Cells to visit: the line's, cut after the first cell of the grid's border.
    steps: usize,
    /// `minor / major` in fixed point, rounded down.
    slope: u64,
    /// The fixed-point minor coordinate before the first step: a half (rounding half up) plus
    /// a bias that lifts the accumulated rounding of `slope` above the exact value.
    start_minor: u64,
    major_stride: isize,
    minor_stride: isize,
}

impl Line {
    /// The line from cell (x0, y0) to (x1, y1) on a `w` x `h` grid padded by one cell (row
    /// stride `stride`).
    ///
    /// Exactness: after k steps the accumulator is `k * slope + 2^(F-1) + major`, which exceeds
    /// the exact `(k minor / major + 1/2) 2^F` by less than `major` (each step's rounding costs
    /// under one unit, and k <= major). The exact value's fraction is a multiple of
    /// `1 / (2 major)`, so it sits at least `2^F / (2 major)` units below the next whole number:
    /// more than `major` for every line shorter than 2^19 cells at F = 40. The floor is therefore
    /// the exact one, ties (exact halves) included.
    #[inline(always)]
    fn new(from: (i64, i64), to: (i64, i64), size: (i64, i64), stride: usize) -> Self {
        let ((x0, y0), (x1, y1), (w, h)) = (from, to, size);
        let (dx, dy) = ((x1 - x0).abs(), (y1 - y0).abs());
        let sx: isize = if x1 < x0 { -1 } else { 1 };
        let sy: isize = if y1 < y0 {
            -(stride as isize)
        } else {
            stride as isize
        };
        // Cells from the start to the border (padded coordinates: the border is at -1 and w).
        let to_border_x = if x1 < x0 { x0 + 1 } else { w - x0 };
        let to_border_y = if y1 < y0 { y0 + 1 } else { h - y0 };
        let (major, minor, major_stride, minor_stride, major_border, minor_border) = if dx >= dy {
            (dx, dy, sx, sy, to_border_x, to_border_y)
        } else {
            (dy, dx, sy, sx, to_border_y, to_border_x)
        };
        // The first step whose minor offset floor(k minor / major + 1/2) reaches the border:
        // the least k with 2 k minor >= (2 m - 1) major.
        let minor_steps = if minor == 0 {
            i64::MAX
        } else {
            (major * (2 * minor_border - 1) + 2 * minor - 1) / (2 * minor)
        };
        let steps = major.min(major_border).min(minor_steps).max(0) as usize;
        let slope = if major == 0 {
            0
        } else {
            ((minor as u64) << FRACTION_BITS) / major as u64
        };
        Self {
            steps,
            slope,
            start_minor: (1u64 << (FRACTION_BITS - 1)) + major as u64,
            major_stride,
            minor_stride,
        }
    }

    /// The index of the first cell after `start` that is not free, if any.
    #[inline(always)]
    fn first_stop(&self, cells: &[u8], start: usize) -> Option<usize> {
        let index_at = |k: usize| {
            let minor = (self.start_minor + k as u64 * self.slope) >> FRACTION_BITS;
            (start as isize + k as isize * self.major_stride + minor as isize * self.minor_stride)
                as usize
        };
        // [`CHUNK`] cells at a time while all of them are free (one test for the chunk), then
        // cell by cell from the chunk that holds the stop.
        let mut k = 1;
        while k + CHUNK <= self.steps + 1 {
            let any = (k..k + CHUNK).fold(FREE_CELL, |acc, j| acc | cells[index_at(j)]);
            if any != FREE_CELL {
                break;
            }
            k += CHUNK;
        }
        (k..=self.steps)
            .map(index_at)
            .find(|&index| cells[index] != FREE_CELL)
    }
}

impl RangeCaster for BresenhamCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let g = self.grid.geometry();
        let (w, h) = (g.width() as i64, g.height() as i64);
        let (cells, stride) = self.grid.padded();
        let x0 = (ray.u as i64).min(w - 1);
        let y0 = (ray.v as i64).min(h - 1);
        let start = self.grid.padded_index(x0 as usize, y0 as usize);
        if cells[start] == OBSTACLE_CELL {
            return 0.0;
        }
        // The line runs to the cell at max range; the border of outside cells stops it at the
        // map's edge.
        let t_end = self.grid.max_range_cells();
        let x1 = floor_i64(ray.u + t_end * ray.cos);
        let y1 = floor_i64(ray.v + t_end * ray.sin);
        let line = Line::new((x0, y0), (x1, y1), (w, h), stride);
        match line.first_stop(cells, start) {
            Some(index) if cells[index] == OBSTACLE_CELL => {
                let (x, y) = ((index % stride) as f64 - 1.0, (index / stride) as f64 - 1.0);
                let along = (x + 0.5 - ray.u) * ray.cos + (y + 0.5 - ray.v) * ray.sin;
                let entry = (along - 0.5 * (ray.cos.abs() + ray.sin.abs())).max(0.0);
                ((entry * g.resolution()) as f32).min(self.grid.max_range())
            }
            _ => self.grid.max_range(),
        }
    }

    fn name(&self) -> &'static str {
        "bresenham"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::caster::UnknownCells;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};
    use sensor_models_maps::{GridGeometry, Pose2};

    /// The textbook all-octant Bresenham (the error term e = dx + dy, both axes tested each
    /// step), cell by cell with the grid's bounds tested: the walk the fixed-point line must
    /// reproduce.
    fn textbook(grid: &CastGrid, ray: &GridRay) -> f32 {
        let g = grid.geometry();
        let (w, h) = (g.width() as i64, g.height() as i64);
        let (mut x, mut y) = ((ray.u as i64).min(w - 1), (ray.v as i64).min(h - 1));
        let t_end = grid.max_range_cells();
        let x1 = (ray.u + t_end * ray.cos).floor() as i64;
        let y1 = (ray.v + t_end * ray.sin).floor() as i64;
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
        let mut err = dx + dy;
        loop {
            if !(0..w).contains(&x) || !(0..h).contains(&y) {
                return grid.max_range();
            }
            if grid.is_obstacle(x as usize, y as usize) {
                let along = (x as f64 + 0.5 - ray.u) * ray.cos + (y as f64 + 0.5 - ray.v) * ray.sin;
                let entry = (along - 0.5 * (ray.cos.abs() + ray.sin.abs())).max(0.0);
                return ((entry * g.resolution()) as f32).min(grid.max_range());
            }
            if x == x1 && y == y1 {
                return grid.max_range();
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    #[test]
    fn the_fixed_point_line_visits_the_textbook_cells() {
        let mut rng = StdRng::seed_from_u64(31);
        for trial in 0..40 {
            let (w, h) = (rng.random_range(3..60), rng.random_range(3..60));
            let geometry = GridGeometry::new(w, h, 0.1, Pose2::IDENTITY).unwrap();
            let mut map = OccupancyGrid::filled(geometry, 0);
            // Sparse grids let most rays run to the border; dense ones stop them early.
            let blocks = [0, w * h / 200, w * h / 30][trial % 3];
            for _ in 0..blocks {
                let (c, r) = (rng.random_range(0..w), rng.random_range(0..h));
                map.set(c, r, 100);
            }
            // Rays shorter than the map, and far longer (the line runs off the grid).
            let max_range = [0.35, 2.0, 40.0][trial % 3];
            let grid = CastGrid::new(&map, max_range, UnknownCells::Free).unwrap();
            let caster = BresenhamCaster::from_cast_grid(grid.clone());
            for k in 0..500 {
                // Some rays along the axes and diagonals, where ties and empty axes live.
                let heading = if k % 5 == 0 {
                    f64::from(rng.random_range(0..8)) * std::f64::consts::FRAC_PI_4
                } else {
                    rng.random_range(-3.2..3.2)
                };
                let (sin, cos) = heading.sin_cos();
                let ray = GridRay {
                    u: rng.random_range(0.0..w as f64),
                    v: rng.random_range(0.0..h as f64),
                    cos,
                    sin,
                    heading,
                };
                assert_eq!(
                    caster.cast_ray(&ray),
                    textbook(&grid, &ray),
                    "trial {trial}, {w} x {h}, ray {ray:?}"
                );
            }
        }
    }
}
