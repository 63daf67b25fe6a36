//! Compressed directional distance transforms (Walsh & Karaman, ICRA 2018): [`CddtCaster`].
//!
//! For each heading bin the map is cut into lanes of one cell's width, parallel to the bin's
//! direction. Along each lane's centre line the obstacles form a sorted list of intervals,
//! computed exactly by clipping the line against every obstacle cell that a ray from free space
//! could hit first (those with a non-obstacle 8-neighbour). A query rotates its start into the
//! bin's frame, picks the lane, and binary-searches the next interval ahead. Opposite headings
//! share lanes (searching backwards), so `bins` headings need `bins / 2` lane sets.
//!
//! The plain variant keeps one interval per (lane, cell), like the paper's zero points per
//! obstacle pixel; the pruned variant merges touching intervals, which drops every interval a
//! query from free space can never return (the paper's pruning) and shrinks the table several
//! times over, for the same answers.
//!
//! Errors against the exact traversal come from two approximations: the heading snaps to the
//! bin's centre (at most half a bin; at range r the lateral miss is up to r sin(pi / bins)), and
//! the start moves sideways onto the lane's centre line (at most half a cell). Where the centre
//! line is inside an obstacle at the start (a start within half a cell of an obstacle), the
//! neighbouring lane on the other side answers; if that too is blocked, the range is 0.

use std::f64::consts::TAU;

use sensor_models_maps::OccupancyGrid;

use crate::caster::{
    CastGrid, FREE_CELL, GridRay, OBSTACLE_CELL, RangeCaster, UnknownCells, heading_bin,
};
use crate::error::{RaycastError, invalid};

/// One heading direction's lanes.
#[derive(Clone, Debug)]
struct LaneSet {
    cos: f64,
    sin: f64,
    /// y' of the lowest lane's lower edge.
    y_min: f64,
    /// Index of this set's first lane in `CddtCaster::offsets`.
    first_lane: usize,
    lanes: usize,
}

/// The CDDT caster, plain or pruned (see the module documentation).
#[derive(Clone, Debug)]
pub struct CddtCaster {
    grid: CastGrid,
    bins: usize,
    pruned: bool,
    sets: Vec<LaneSet>,
    /// Interval index range of each lane: lane l holds `offsets[l]..offsets[l + 1]`.
    offsets: Vec<u32>,
    /// Entry and exit x' of each interval, lane after lane, each lane sorted.
    enters: Vec<f32>,
    exits: Vec<f32>,
    /// bins / (2 pi).
    scale: f64,
    /// Metres per cell.
    resolution: f32,
}

/// Default heading bins over the full circle (range_libc's benchmark setting).
pub const DEFAULT_HEADING_BINS: usize = 108;

impl CddtCaster {
    /// Builds a CDDT with `bins` heading bins over the full circle (an even number >= 2);
    /// `pruned` merges touching intervals.
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f32,
        unknown: UnknownCells,
        bins: usize,
        pruned: bool,
    ) -> Result<Self, RaycastError> {
        if bins < 2 || !bins.is_multiple_of(2) || bins > 1 << 16 {
            return Err(invalid(
                "heading_bins",
                bins,
                "must be an even number from 2 to 65536",
            ));
        }
        let cast = CastGrid::new(grid, max_range, unknown)?;
        let (w, h) = (grid.width(), grid.height());
        let edge = edge_cells(&cast);
        let set_count = bins / 2;
        let build_set = |b: usize| build_lane_set(b, bins, w, h, &edge, pruned);
        #[cfg(feature = "parallel")]
        let built: Vec<BuiltSet> = {
            use rayon::prelude::*;
            (0..set_count).into_par_iter().map(build_set).collect()
        };
        #[cfg(not(feature = "parallel"))]
        let built: Vec<BuiltSet> = (0..set_count).map(build_set).collect();
        let mut sets = Vec::with_capacity(set_count);
        let mut offsets = vec![0u32];
        let (mut enters, mut exits) = (Vec::new(), Vec::new());
        for (mut set, lane_counts, e, x) in built {
            set.first_lane = offsets.len() - 1;
            let base = enters.len();
            for c in lane_counts {
                offsets.push((base + c as usize) as u32);
            }
            enters.extend_from_slice(&e);
            exits.extend_from_slice(&x);
            sets.push(set);
        }
        if enters.len() > u32::MAX as usize {
            return Err(invalid("map", enters.len(), "too many CDDT intervals"));
        }
        Ok(Self {
            grid: cast,
            bins,
            pruned,
            sets,
            offsets,
            enters,
            exits,
            scale: bins as f64 / TAU,
            resolution: grid.geometry().resolution() as f32,
        })
    }

    /// Heading bins over the full circle.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// Number of stored intervals.
    pub fn intervals(&self) -> usize {
        self.enters.len()
    }

    #[inline]
    fn lane(&self, lane: usize) -> (&[f32], &[f32]) {
        let a = self.offsets[lane] as usize;
        let b = self.offsets[lane + 1] as usize;
        (&self.enters[a..b], &self.exits[a..b])
    }

    /// Range in cells along lane `lane` from x' = `x`, forward or backward; `None` when the lane's
    /// centre line is inside an obstacle at `x`.
    #[inline]
    fn along_lane(&self, lane: usize, x: f32, forward: bool) -> Option<f32> {
        let (enters, exits) = self.lane(lane);
        if forward {
            let i = exits.partition_point(|&e| e <= x);
            match enters.get(i) {
                None => Some(f32::INFINITY),
                Some(&a) if a <= x => None,
                Some(&a) => Some(a - x),
            }
        } else {
            let i = enters.partition_point(|&a| a < x);
            if i == 0 {
                return Some(f32::INFINITY);
            }
            let b = exits[i - 1];
            if b >= x { None } else { Some(x - b) }
        }
    }
}

/// The obstacle cells with a free 8-neighbour: the only cells a ray from free space can enter
/// first (the ray comes from the cell it crossed before, through a side or a corner).
fn edge_cells(grid: &CastGrid) -> Vec<(u32, u32)> {
    let (cells, stride) = grid.padded();
    let (w, h) = (grid.geometry().width(), grid.geometry().height());
    let mut out = Vec::new();
    for row in 0..h {
        for col in 0..w {
            let i = grid.padded_index(col, row);
            if cells[i] != OBSTACLE_CELL {
                continue;
            }
            // The border holds OUTSIDE_CELL, so every neighbour index exists.
            let exposed = [
                i - stride - 1,
                i - stride,
                i - stride + 1,
                i - 1,
                i + 1,
                i + stride - 1,
                i + stride,
                i + stride + 1,
            ]
            .iter()
            .any(|&n| cells[n] == FREE_CELL);
            if exposed {
                out.push((col as u32, row as u32));
            }
        }
    }
    out
}

/// The x' interval where the line y' = `c` crosses cell (col, row), or `None`.
#[inline]
fn clip(col: f64, row: f64, c: f64, cos: f64, sin: f64) -> Option<(f64, f64)> {
    // Points on the line: (u, v) = x' (cos, sin) + c (-sin, cos).
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    let u0 = -c * sin;
    let v0 = c * cos;
    for (start, dir, cell) in [(u0, cos, col), (v0, sin, row)] {
        if dir.abs() < 1e-12 {
            if start < cell || start >= cell + 1.0 {
                return None;
            }
        } else {
            let t1 = (cell - start) / dir;
            let t2 = (cell + 1.0 - start) / dir;
            lo = lo.max(t1.min(t2));
            hi = hi.min(t1.max(t2));
        }
    }
    (hi > lo).then_some((lo, hi))
}

type BuiltSet = (LaneSet, Vec<u32>, Vec<f32>, Vec<f32>);

fn build_lane_set(
    b: usize,
    bins: usize,
    w: usize,
    h: usize,
    edge: &[(u32, u32)],
    pruned: bool,
) -> BuiltSet {
    let phi = b as f64 * TAU / bins as f64;
    let (sin, cos) = phi.sin_cos();
    // y' = -u sin + v cos over the map's corners.
    let corners = [
        (0.0, 0.0),
        (w as f64, 0.0),
        (0.0, h as f64),
        (w as f64, h as f64),
    ];
    let ys = corners.map(|(u, v)| -u * sin + v * cos);
    let y_min = ys.iter().copied().fold(f64::INFINITY, f64::min);
    let y_max = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let lanes = ((y_max - y_min).ceil() as usize).max(1);
    let mut per_lane: Vec<Vec<(f32, f32)>> = vec![Vec::new(); lanes];
    // A cell's y' extent is its centre's y' +- half (|sin| + |cos|).
    let half = 0.5 * (sin.abs() + cos.abs());
    for &(col, row) in edge {
        let (colf, rowf) = (f64::from(col), f64::from(row));
        let yc = -(colf + 0.5) * sin + (rowf + 0.5) * cos - y_min;
        let first = (yc - half - 0.5).ceil().max(0.0) as usize;
        let last = ((yc + half - 0.5).floor().max(0.0) as usize).min(lanes - 1);
        for (j, lane) in per_lane.iter_mut().enumerate().take(last + 1).skip(first) {
            let c = y_min + j as f64 + 0.5;
            if let Some((lo, hi)) = clip(colf, rowf, c, cos, sin) {
                lane.push((lo as f32, hi as f32));
            }
        }
    }
    let mut counts = Vec::with_capacity(lanes);
    let (mut enters, mut exits) = (Vec::new(), Vec::new());
    for lane in &mut per_lane {
        lane.sort_by(|a, b| a.0.total_cmp(&b.0));
        let start = enters.len();
        for &(lo, hi) in lane.iter() {
            if pruned && enters.len() > start {
                let last: &mut f32 = exits.last_mut().unwrap_or_else(|| unreachable!());
                if lo <= *last {
                    *last = last.max(hi);
                    continue;
                }
            }
            enters.push(lo);
            exits.push(hi);
        }
        counts.push(enters.len() as u32);
    }
    (
        LaneSet {
            cos,
            sin,
            y_min,
            first_lane: 0,
            lanes,
        },
        counts,
        enters,
        exits,
    )
}

impl RangeCaster for CddtCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    #[inline]
    fn cast_ray(&self, ray: &GridRay) -> f32 {
        self.cast_heading(ray.u, ray.v, ray.heading)
    }

    #[inline]
    fn cast_heading(&self, u: f64, v: f64, heading: f64) -> f32 {
        if self.grid.is_obstacle_at(u, v) {
            return 0.0;
        }
        let b = heading_bin(heading, self.scale, self.bins);
        let half = self.bins / 2;
        let (set, forward) = if b < half {
            (&self.sets[b], true)
        } else {
            (&self.sets[b - half], false)
        };
        let x = u * set.cos + v * set.sin;
        let y = -u * set.sin + v * set.cos - set.y_min;
        let lane = if y > 0.0 {
            (y as usize).min(set.lanes - 1)
        } else {
            0
        };
        let x = x as f32;
        let mut range = self.along_lane(set.first_lane + lane, x, forward);
        if range.is_none() {
            // The centre line is blocked beside the (free) start: try the lane on the other side.
            let other = if y - lane as f64 >= 0.5 {
                lane + 1
            } else {
                lane.wrapping_sub(1)
            };
            if other < set.lanes {
                range = self.along_lane(set.first_lane + other, x, forward);
            }
        }
        let cells = range.unwrap_or(0.0);
        (cells * self.resolution).min(self.grid.max_range())
    }

    fn name(&self) -> &'static str {
        if self.pruned { "pcddt" } else { "cddt" }
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
            + self.offsets.len() * 4
            + (self.enters.len() + self.exits.len()) * 4
            + self.sets.len() * std::mem::size_of::<LaneSet>()
    }
}
