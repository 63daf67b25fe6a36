//! A giant lookup table over (cell, heading bin): [`LookupTableCaster`].

use std::f64::consts::TAU;

use sensor_models_core::ScanGeometry;
use sensor_models_maps::{OccupancyGrid, Pose2};

use crate::batch::{HeadingBins, ScanFrame};
use crate::caster::{CastGrid, GridRay, RangeCaster};
use crate::error::{RaycastError, invalid};
use crate::marching::MarchingCaster;
use crate::method::CasterOptions;
use crate::prefetch::prefetch;

/// The default memory budget of a lookup table: 1 GiB.
pub const DEFAULT_LUT_BUDGET: u64 = 1 << 30;

/// A table of ranges from every cell centre at every heading bin, u16 each: a query is one read.
///
/// Built with the (exact) [`MarchingCaster`] from each cell's centre at each bin's heading,
/// ranges quantized to `max_range / 65535`. Errors against the exact traversal: the start snaps
/// to its cell's centre (up to 0.71 cells), the heading to its bin (up to half a bin), and the
/// range rounds to the quantum. It states its size before building ([`LookupTableCaster::bytes_needed`])
/// and refuses with [`RaycastError::OverBudget`] past the caller's budget.
#[derive(Clone, Debug)]
pub struct LookupTableCaster {
    grid: CastGrid,
    bins: usize,
    /// Ranges, `[cell * bins + bin]`, in units of `quantum` metres.
    table: Vec<u16>,
    quantum: f32,
    headings: HeadingBins,
}

impl LookupTableCaster {
    /// Bytes a table for this grid and bin count needs.
    pub fn bytes_needed(grid: &OccupancyGrid, bins: usize) -> u64 {
        (grid.geometry().len() as u64)
            .saturating_mul(bins as u64)
            .saturating_mul(2)
    }

    /// Builds the table with `options.heading_bins` heading bins over the full circle, unless it
    /// would need more than `options.lut_budget` bytes.
    ///
    /// # Errors
    /// [`RaycastError::OverBudget`] past the budget (nothing allocated), a bin count out of
    /// range, or as [`CastGrid::new`].
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
    ) -> Result<Self, RaycastError> {
        let bins = options.heading_bins;
        let budget_bytes = options.lut_budget;
        if bins == 0 || bins > 1 << 16 {
            return Err(invalid("heading_bins", bins, "must be from 1 to 65536"));
        }
        let bytes = Self::bytes_needed(grid, bins);
        if bytes > budget_bytes {
            return Err(RaycastError::OverBudget {
                width: grid.width(),
                height: grid.height(),
                bins,
                bytes,
                budget: budget_bytes,
            });
        }
        let marcher = MarchingCaster::new(grid, max_range, options)?;
        let cast = marcher.cast_grid().clone();
        let quantum = max_range as f32 / f32::from(u16::MAX);
        let directions: Vec<(f64, f64, f64)> = (0..bins)
            .map(|b| {
                let phi = b as f64 * TAU / bins as f64;
                let (s, c) = phi.sin_cos();
                (c, s, phi)
            })
            .collect();
        let w = grid.width();
        let fill_cell = |cell: usize, out: &mut [u16]| {
            let (col, row) = (cell % w, cell / w);
            if cast.is_obstacle(col, row) {
                out.fill(0);
                return;
            }
            for (o, &(cos, sin, heading)) in out.iter_mut().zip(&directions) {
                let ray = GridRay {
                    u: col as f64 + 0.5,
                    v: row as f64 + 0.5,
                    cos,
                    sin,
                    heading,
                };
                let r = marcher.cast_ray(&ray);
                *o = (r / quantum).round().min(f32::from(u16::MAX)) as u16;
            }
        };
        let mut table = vec![0u16; grid.geometry().len() * bins];
        #[cfg(feature = "parallel")]
        {
            use rayon::prelude::*;
            table
                .par_chunks_mut(bins)
                .enumerate()
                .for_each(|(cell, out)| fill_cell(cell, out));
        }
        #[cfg(not(feature = "parallel"))]
        for (cell, out) in table.chunks_mut(bins).enumerate() {
            fill_cell(cell, out);
        }
        Ok(Self {
            grid: cast,
            bins,
            table,
            quantum,
            headings: HeadingBins::new(bins),
        })
    }

    /// Heading bins over the full circle.
    pub fn bins(&self) -> usize {
        self.bins
    }

    /// Expected scans of `robots`, in chunks: first each pose's table row (prefetched), then
    /// the beams of each row.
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
        const CHUNK: usize = 16;
        let mut rows = [(usize::MAX, 0.0f64); CHUNK];
        for (rs, os) in robots.chunks(CHUNK).zip(out.chunks_mut(n * CHUNK)) {
            for (row, robot) in rows.iter_mut().zip(rs) {
                let (start, base) = scan_frame.sensor(frame, robot);
                *row = if start.fast {
                    let first = start.cell * self.bins;
                    // A row is bins * 2 bytes: a line every 32 entries.
                    for line in (0..self.bins).step_by(32) {
                        prefetch(&self.table, first + line);
                    }
                    (first, base * per_radian)
                } else {
                    (usize::MAX, 0.0)
                };
            }
            for (&(first, position), o) in rows.iter().zip(os.chunks_mut(n)) {
                if first == usize::MAX {
                    o.fill(max);
                    continue;
                }
                let row = &self.table[first..first + self.bins];
                for (o, &k) in o.iter_mut().zip(beams) {
                    let b = self.headings.bin_of_position(position + k as f64 * step);
                    *o = (f32::from(row[b]) * self.quantum).min(max);
                }
            }
        }
    }

    /// Two passes per chunk: first every table index (branch-free arithmetic, see
    /// `batch.rs`), then the reads, which the processor can overlap (the table is far larger
    /// than the caches, so each read may miss). Poses off the fast path (off the grid, not
    /// finite, headings beyond four turns) take [`RangeCaster::cast`].
    fn cast_batch_serial(&self, poses: &[Pose2], out: &mut [f32]) {
        let frame = self.grid.frame();
        let max = self.grid.max_range();
        const CHUNK: usize = 256;
        let mut index = [0usize; CHUNK];
        for (p, o) in poses.chunks(CHUNK).zip(out.chunks_mut(CHUNK)) {
            for (i, pose) in index.iter_mut().zip(p) {
                let s = frame.start(pose);
                let at = s.cell * self.bins + self.headings.bin(s.heading);
                *i = if s.fast { at } else { usize::MAX };
                prefetch(&self.table, *i);
            }
            for ((o, &i), pose) in o.iter_mut().zip(&index).zip(p) {
                *o = match self.table.get(i) {
                    Some(&q) => (f32::from(q) * self.quantum).min(max),
                    None => self.cast(pose),
                };
            }
        }
    }
}

impl RangeCaster for LookupTableCaster {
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
        let g = self.grid.geometry();
        let (w, h) = (g.width(), g.height());
        let cell = (v as usize).min(h - 1) * w + (u as usize).min(w - 1);
        let b = self.headings.bin(heading);
        (f32::from(self.table[cell * self.bins + b]) * self.quantum).min(self.grid.max_range())
    }

    // One cell for the whole scan; each beam is then a bin and a read from the cell's row of
    // the table (heading-fastest: the scan's reads fall in a few cache lines), the next poses'
    // rows prefetched while the current ones are read. Beams of work, not poses: a LUT beam is
    // a few ns, and below ~30,000 of them the threads' hand-off costs more than it saves
    // (measured: 100 particles x 61 beams took twice as long on two threads).
    crate::caster::batched_caster_methods!(32_768, 64);

    fn name(&self) -> &'static str {
        "lut"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes() + self.table.len() * 2
    }
}
