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

use sensor_models_maps::{OccupancyGrid, Pose2};

use crate::batch::{HeadingBins, ScanFrame};
use crate::caster::{CastGrid, FREE_CELL, GridRay, OBSTACLE_CELL, RangeCaster};
use crate::error::{RaycastError, invalid};
use crate::method::CasterOptions;
use crate::prefetch::prefetch;
use sensor_models_core::ScanGeometry;

/// One heading direction's lanes.
#[derive(Clone, Debug)]
struct LaneSet {
    cos: f64,
    sin: f64,
    /// y' of the lowest lane's lower edge.
    y_min: f64,
    /// x' of the map's lowest corner: interval positions are stored relative to it.
    x_min: f64,
    /// The map's extent along x'.
    x_span: f64,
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
    /// Entry and exit of each interval, lane after lane, each lane sorted, as `(x' - x_min)
    /// quant` in u16 (entries rounded down, exits up: a conservative quarter-millimetre at 5 cm
    /// cells); side by side, so that a search reads one cache line per probe, and half the bytes
    /// of f32 pairs.
    intervals: Vec<[u16; 2]>,
    /// Interval units per cell (16, or fewer for maps wider than 4062 cells along a lane).
    quant: f32,
    headings: HeadingBins,
    /// Metres per interval unit: the cell size over `quant`.
    metres_per_unit: f32,
}

/// Default heading bins over the full circle (range_libc's benchmark setting).
pub const DEFAULT_HEADING_BINS: usize = 108;

impl CddtCaster {
    /// Builds a plain CDDT with `options.heading_bins` heading bins over the full circle (an
    /// even number >= 2).
    ///
    /// # Errors
    /// A bin count out of range, or as [`CastGrid::new`].
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
    ) -> Result<Self, RaycastError> {
        Self::build(grid, max_range, options, false)
    }

    /// Builds a pruned CDDT (touching intervals merged: less memory, same ranges).
    ///
    /// # Errors
    /// As [`CddtCaster::new`].
    pub fn new_pruned(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
    ) -> Result<Self, RaycastError> {
        Self::build(grid, max_range, options, true)
    }

    fn build(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
        pruned: bool,
    ) -> Result<Self, RaycastError> {
        let (unknown, bins) = (options.unknown, options.heading_bins);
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
        let span = built.iter().map(|b| b.0.x_span).fold(0.0, f64::max);
        let quant = (65_000.0 / (span + 2.0)).min(16.0);
        let mut sets = Vec::with_capacity(set_count);
        let mut offsets = vec![0u32];
        let mut intervals = Vec::new();
        for (mut set, lane_counts, e, x) in built {
            set.first_lane = offsets.len() - 1;
            let base = intervals.len();
            if base + e.len() > u32::MAX as usize {
                return Err(invalid("map", base + e.len(), "too many CDDT intervals"));
            }
            for c in lane_counts {
                offsets.push((base + c as usize) as u32);
            }
            let q = |v: f32, up: bool| {
                let t = (f64::from(v) - set.x_min) * quant;
                (if up { t.ceil() } else { t.floor() }).clamp(0.0, f64::from(u16::MAX)) as u16
            };
            intervals.extend(e.iter().zip(&x).map(|(&a, &b)| [q(a, false), q(b, true)]));
            sets.push(set);
        }
        Ok(Self {
            grid: cast,
            bins,
            pruned,
            sets,
            offsets,
            intervals,
            quant: quant as f32,
            headings: HeadingBins::new(bins),
            metres_per_unit: (grid.geometry().resolution() / quant) as f32,
        })
    }

    /// Heading bins over the full circle.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// Number of stored intervals.
    pub fn intervals(&self) -> usize {
        self.intervals.len()
    }

    /// The interval index range of a lane.
    #[inline(always)]
    fn lane_bounds(&self, lane: usize) -> (u32, u32) {
        (self.offsets[lane], self.offsets[lane + 1])
    }

    /// Where a ray from grid point (u, v) at `heading` runs: its bin's lane and x'.
    #[inline(always)]
    fn locate(&self, u: f64, v: f64, heading: f64) -> LaneQuery {
        self.locate_in_bin(u, v, self.headings.bin(heading))
    }

    /// As [`CddtCaster::locate`], the heading's bin given.
    #[inline(always)]
    fn locate_in_bin(&self, u: f64, v: f64, b: usize) -> LaneQuery {
        let half = self.bins / 2;
        // Without a branch: bins >= half search their opposite bin's lanes backwards.
        let forward = b < half;
        let set = &self.sets[if forward { b } else { b - half }];
        let x = u * set.cos + v * set.sin;
        let y = -u * set.sin + v * set.cos - set.y_min;
        // i32 conversions (saturating, NaN to 0): far cheaper than a float-to-usize.
        let lane = (y as i32).clamp(0, set.lanes as i32 - 1) as usize;
        LaneQuery {
            lane: set.first_lane + lane,
            // The neighbouring lane on the far side of the start from this lane's centre line,
            // found only when needed (`CddtCaster::other_lane`).
            upper: y - lane as f64 >= 0.5,
            set: if forward { b } else { b - half },
            x: ((x - set.x_min) * f64::from(self.quant)) as f32,
            forward,
        }
    }

    /// The lane beside a query's on the far side of its start from the lane's centre line, if
    /// the set has one.
    #[cold]
    fn other_lane(&self, q: &LaneQuery) -> Option<usize> {
        let set = &self.sets[q.set];
        let local = q.lane - set.first_lane;
        let other = if q.upper {
            local + 1
        } else {
            local.wrapping_sub(1)
        };
        (other < set.lanes).then_some(set.first_lane + other)
    }

    /// The range in metres of a located ray, given its lane's interval bounds.
    #[inline(always)]
    fn answer(&self, q: &LaneQuery, bounds: (u32, u32)) -> f32 {
        let mut range = self.along_lane(bounds, q.x, q.forward);
        if range.is_none()
            && let Some(other) = self.other_lane(q)
        {
            // The centre line is blocked beside the (free) start: the other side answers.
            range = self.along_lane(self.lane_bounds(other), q.x, q.forward);
        }
        (range.unwrap_or(0.0) * self.metres_per_unit).min(self.grid.max_range())
    }

    /// Range in interval units along a lane (its interval bounds) from `x` (in those units),
    /// forward or backward;
    /// `None` when the lane's centre line is inside an obstacle at `x`.
    #[inline(always)]
    fn along_lane(&self, (a, b): (u32, u32), x: f32, forward: bool) -> Option<f32> {
        let (a, b) = (a as usize, b as usize);
        let lane = &self.intervals[a..b];
        // The searches compare integers: for x >= 0 and whole-number positions p,
        // p <= x exactly when p <= floor(x), and p < x exactly when p < ceil(x).
        // x >= 0 (the start is on the map): the i32 conversion is a floor.
        let floor = x as i32 as u32;
        if forward {
            let i = lane.partition_point(|&[_, exit]| u32::from(exit) <= floor);
            match lane.get(i) {
                None => Some(f32::INFINITY),
                Some(&[enter, _]) if f32::from(enter) <= x => None,
                Some(&[enter, _]) => Some(f32::from(enter) - x),
            }
        } else {
            let ceil = floor + u32::from((floor as f32) < x);
            let i = lane.partition_point(|&[enter, _]| u32::from(enter) < ceil);
            if i == 0 {
                return Some(f32::INFINITY);
            }
            let exit = f32::from(lane[i - 1][1]);
            if exit >= x { None } else { Some(x - exit) }
        }
    }
}

impl CddtCaster {
    /// Expected scans of `robots` (`beams.len()` ranges each), one robot after another.
    fn scans_serial(
        &self,
        robots: &[Pose2],
        scan: &ScanGeometry,
        beams: &[usize],
        out: &mut [f32],
    ) {
        let n = beams.len();
        let max = self.grid.max_range();
        let frame = self.grid.frame();
        let scan_frame = ScanFrame::new(self.grid.geometry(), scan);
        let per_radian = self.headings.per_radian();
        let step = scan.angle_increment() * per_radian;
        const CHUNK: usize = 64;
        let mut queries = [LaneQuery::default(); CHUNK];
        let mut bounds = [(0u32, 0u32); CHUNK];
        for (robot, o) in robots.iter().zip(out.chunks_mut(n)) {
            let (start, base) = scan_frame.sensor(frame, robot);
            if !start.fast {
                o.fill(max);
                continue;
            }
            if self.grid.is_obstacle_start(&start) {
                o.fill(0.0);
                continue;
            }
            let (u, v, position) = (start.u, start.v, base * per_radian);
            for (bs, os) in beams.chunks(CHUNK).zip(o.chunks_mut(CHUNK)) {
                for (q, &k) in queries.iter_mut().zip(bs) {
                    let bin = self.headings.bin_of_position(position + k as f64 * step);
                    *q = self.locate_in_bin(u, v, bin);
                    prefetch(&self.offsets, q.lane);
                }
                for (q, b) in queries.iter().zip(bounds.iter_mut()).take(bs.len()) {
                    *b = self.lane_bounds(q.lane);
                    prefetch(&self.intervals, ((b.0 + b.1) / 2) as usize);
                }
                for ((o, q), &b) in os.iter_mut().zip(&queries).zip(&bounds) {
                    *o = self.answer(q, b);
                }
            }
        }
    }
}

/// A ray located in the CDDT: its lane, x' and direction (and what finds the fallback lane).
#[derive(Clone, Copy, Debug, Default)]
struct LaneQuery {
    lane: usize,
    set: usize,
    x: f32,
    forward: bool,
    /// The start lies in the upper half of its lane (the fallback is the lane above).
    upper: bool,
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
    let xs = corners.map(|(u, v)| u * cos + v * sin);
    let x_min = xs.iter().copied().fold(f64::INFINITY, f64::min);
    let x_span = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max) - x_min;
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
            x_min,
            x_span,
            first_lane: 0,
            lanes,
        },
        counts,
        enters,
        exits,
    )
}

impl CddtCaster {
    /// Two passes per chunk of rays: locate each (lane, interval bounds, a prefetch of the
    /// search's first probe), then search, so that the memory reads of many rays overlap.
    fn cast_batch_serial(&self, poses: &[Pose2], out: &mut [f32]) {
        let frame = self.grid.frame();
        const CHUNK: usize = 64;
        let mut queries = [LaneQuery::default(); CHUNK];
        let mut bounds = [(0u32, 0u32); CHUNK];
        let mut fast = [false; CHUNK];
        for (ps, os) in poses.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            for (((q, b), f), pose) in queries.iter_mut().zip(&mut bounds).zip(&mut fast).zip(ps) {
                let s = frame.start(pose);
                *f = s.fast & !self.grid.is_obstacle_start(&s);
                *q = self.locate(s.u, s.v, if s.fast { s.heading } else { 0.0 });
                prefetch(&self.offsets, q.lane);
                *b = (0, 0);
            }
            for (q, b) in queries.iter().zip(&mut bounds).take(ps.len()) {
                *b = self.lane_bounds(q.lane);
                prefetch(&self.intervals, ((b.0 + b.1) / 2) as usize);
            }
            for ((((o, q), &b), &f), pose) in
                os.iter_mut().zip(&queries).zip(&bounds).zip(&fast).zip(ps)
            {
                *o = if f {
                    self.answer(q, b)
                } else {
                    self.cast(pose)
                };
            }
        }
    }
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
        let q = self.locate(u, v, heading);
        self.answer(&q, self.lane_bounds(q.lane))
    }

    // All beams share the sensor's start: its obstacle test runs once, and the beams go in two
    // passes (find every lane and its bounds, prefetching the search's first probe, then
    // search), so that the processor overlaps the memory reads of different beams. Beams of
    // work, not poses: below ~16,000 beams (10-20 ns each) the threads' hand-off costs about
    // what it saves (measured at 100 particles x 61 beams).
    crate::caster::batched_caster_methods!(16_384, 32);

    fn name(&self) -> &'static str {
        if self.pruned { "pcddt" } else { "cddt" }
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes()
            + self.offsets.len() * 4
            + self.intervals.len() * 4
            + self.sets.len() * std::mem::size_of::<LaneSet>()
    }
}
