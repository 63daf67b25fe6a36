//! Ray marching (sphere tracing) on the exact distance field: [`MarchingCaster`].

use sensor_models_maps::{DistanceField, DistanceOptions, OccupancyGrid, Pose2, wrap_angle};

use crate::caster::{CastGrid, GridRay, OBSTACLE_CELL, RangeCaster, UnknownCells};
use crate::dda::{CellCodes, Stepper, traverse_table};
use crate::error::RaycastError;
use crate::method::CasterOptions;
use sensor_models_core::ScanGeometry;
use sensor_models_core::sin_cos;

/// Leaps shorter than this many cells are not worth it: the exact traversal takes over (a
/// quarter cell, the table's resolution: measured best on W1 and W2 against a half and one).
const LEAP_MIN: f64 = 0.25;
/// Length (cells) of each stretch the exact traversal covers near obstacles (6: measured best
/// on W1 and W2 among 3 to 10; shorter stretches hand back and forth too often along walls).
const NEAR_STRETCH: f64 = 6.0;
/// 1.5 * 2^52: adding it to an f64 below 2^31 in magnitude rounds that to a whole number, held
/// in the sum's low bits.
const ROUND_F64: f64 = 6_755_399_441_055_744.0;
/// Half a cell's diagonal twice: a point is within sqrt(2)/2 of its cell's centre, and an
/// obstacle cell's region within sqrt(2)/2 of its centre; plus a hair for rounding.
const CLEARANCE_SLACK: f32 = std::f32::consts::SQRT_2 + 1e-4;

/// Ray marching on the exact Euclidean distance field of the maps crate, made exact.
///
/// From a point `p` in cell `c`, no obstacle cell comes closer than `d(c) - sqrt(2)` cells, where
/// `d(c)` is the centre-to-centre distance field; so the march leaps that far along the ray
/// without missing anything. Where the bound drops below a quarter cell (near walls, grazing
/// rays) it hands a short stretch to the exact traversal, then resumes leaping. The result equals
/// [`crate::ExactCaster`]'s up to rounding: range_libc's ray marching (fixed `0.999 d` steps,
/// no exact finish) errs by 0.67 cells at the median; this one does not err.
///
/// Memory: the obstacle bytes plus one byte of clearance per cell.
///
/// Speed (docs/benchmarks.md measures it): a march is a chain of dependent reads, each a likely
/// cache miss on a map larger than the processor's L2, so rays are marched 16 at a time
/// and many scans as one stream of rays; a batch reads each start's cell once for both the
/// obstacle test and the first leap, and a scan's beams share their first leap.
#[derive(Clone, Debug)]
pub struct MarchingCaster {
    grid: CastGrid,
    /// One byte per cell in the cast grid's padded layout, read both by the leaps and by the
    /// exact stretches ([`MarchCodes`]): the cells a stretch walks are those whose clearance the
    /// leaps just read, already in cache. One byte a cell keeps the table small.
    table: Vec<u8>,
}

/// The bytes of [`MarchingCaster`]'s table: [`MarchCodes::OBSTACLE`], [`MarchCodes::OUTSIDE`]
/// (the border), or [`MarchCodes::FREE_FROM`] plus the level of a free cell's clearance lower
/// bound `max(0, d - sqrt(2))` cells, rounded down: quarter cells up to 40 cells, then steps of
/// 2 cells up to 226 ([`LEAPS`] holds each level's leap).
struct MarchCodes;

impl MarchCodes {
    const OBSTACLE: u8 = 0;
    const OUTSIDE: u8 = 1;
    const FREE_FROM: u8 = 2;

    /// The leap in cells a byte allows: negative for an obstacle or the border, so that the
    /// march hands them to the exact stretch (which stops there).
    #[inline(always)]
    fn leap(cell: u8) -> f64 {
        LEAPS[cell as usize]
    }

    /// The parameter a march from a cell of this byte starts at: its leap, or 0 where the cell
    /// allows none.
    #[inline(always)]
    fn start(cell: u8) -> f64 {
        let leap = Self::leap(cell);
        if leap >= LEAP_MIN { leap } else { 0.0 }
    }

    /// The code of a free cell whose clearance lower bound is `cells` (rounded down to a level).
    fn of_clearance(cells: f32) -> u8 {
        let level = if cells.is_nan() {
            // An obstacle-free map has infinite clearance: the cap.
            253.0
        } else if cells < LINEAR_CELLS as f32 {
            (4.0 * cells.max(0.0)).floor()
        } else {
            (LINEAR_LEVELS as f32 + ((cells - LINEAR_CELLS as f32) / COARSE_STEP as f32).floor())
                .min(253.0)
        };
        Self::FREE_FROM + level as u8
    }
}

/// Free levels below this many cells are quarter cells apart; above, [`COARSE_STEP`] cells
/// (leaps in the open are long and lose little by the coarser step; 40 and 2 were within noise
/// of 16 to 40 cells and 1 to 4 on W1 and W2).
const LINEAR_CELLS: usize = 40;
const LINEAR_LEVELS: usize = 4 * LINEAR_CELLS;
const COARSE_STEP: usize = 2;

/// The leap of every code (negative for the obstacle and border codes). A read of this table
/// (in the L1 cache) is the shortest way from the byte to its leap: a march's steps form a chain
/// of dependent operations, and a shorter chain is a faster march.
const LEAPS: [f64; 256] = {
    let mut leaps = [-1.0; 256];
    let mut level = 0;
    while level < 254 {
        leaps[level + 2] = if level < LINEAR_LEVELS {
            level as f64 * 0.25
        } else {
            (LINEAR_CELLS + (level - LINEAR_LEVELS) * COARSE_STEP) as f64
        };
        level += 1;
    }
    leaps
};

impl CellCodes for MarchCodes {
    #[inline(always)]
    fn is_free(cell: u8) -> bool {
        cell >= Self::FREE_FROM
    }
    #[inline(always)]
    fn is_obstacle(cell: u8) -> bool {
        cell == Self::OBSTACLE
    }
}

impl MarchingCaster {
    /// Builds the caster: the cast grid and the distance field of the same obstacles.
    ///
    /// # Errors
    /// As [`CastGrid::new`].
    pub fn new(
        grid: &OccupancyGrid,
        max_range: f64,
        options: CasterOptions,
    ) -> Result<Self, RaycastError> {
        let unknown = options.unknown;
        let cast = CastGrid::new(grid, max_range, unknown)?;
        let field = DistanceField::with_options(
            grid,
            DistanceOptions::default()
                .with_cap(None)
                .with_unknown_is_occupied(unknown == UnknownCells::Occupied),
        );
        let inv = (1.0 / grid.geometry().resolution()) as f32;
        let (padded, stride) = cast.padded();
        let mut table = vec![MarchCodes::OUTSIDE; padded.len()];
        let width = grid.geometry().width();
        for (row, distances) in field.distances().chunks(width).enumerate() {
            let start = (row + 1) * stride + 1;
            let cells = &padded[start..start + width];
            for ((byte, &d), &cell) in table[start..start + width]
                .iter_mut()
                .zip(distances)
                .zip(cells)
            {
                *byte = if cell == OBSTACLE_CELL {
                    MarchCodes::OBSTACLE
                } else {
                    MarchCodes::of_clearance(d * inv - CLEARANCE_SLACK)
                };
            }
        }
        Ok(Self { grid: cast, table })
    }
}

/// Rays marched side by side (16: within 2% of the best on W1 and W2 among 4 to 32; each march
/// is a chain of dependent reads, and more chains in flight hide more of their latency).
const LANES: usize = 16;

/// One ray's march in progress.
#[derive(Clone, Copy)]
struct March {
    ray: GridRay,
    stepper: Stepper,
    t: f64,
    result: f32,
}

impl March {
    #[inline(always)]
    fn new(ray: GridRay, stride: usize) -> Self {
        Self {
            stepper: Stepper::new(&ray, stride),
            ray,
            t: 0.0,
            result: f32::NAN,
        }
    }
}

impl MarchingCaster {
    /// One leap (or one exact stretch near obstacles) of a march; false once it has ended, with
    /// `m.result` set.
    #[inline(always)]
    fn step(&self, m: &mut March) -> bool {
        let g = self.grid.geometry();
        let (w, h) = (g.width(), g.height());
        let t_end = self.grid.max_range_cells();
        let max = self.grid.max_range();
        if m.t >= t_end {
            m.result = max;
            return false;
        }
        let pu = m.ray.u + m.t * m.ray.cos;
        let pv = m.ray.v + m.t * m.ray.sin;
        if !(pu >= 0.0 && pv >= 0.0 && pu < w as f64 && pv < h as f64) {
            m.result = max;
            return false;
        }
        let leap = MarchCodes::leap(self.table[self.table_index(pu, pv)]);
        if leap >= LEAP_MIN {
            m.t += leap;
            return true;
        }
        let stop = (m.t + NEAR_STRETCH).min(t_end);
        let found =
            traverse_table::<MarchCodes>(&self.table, &self.grid, &m.ray, &m.stepper, m.t, stop);
        if let Some(te) = found {
            m.result = ((te * g.resolution()) as f32).min(max);
            return false;
        }
        m.t = stop;
        true
    }

    /// The parameter a march from grid point (u, v) starts at: its first leap, which depends
    /// on the point alone (rays from one point share it), or 0.
    #[inline(always)]
    fn first_leap(&self, u: f64, v: f64) -> f64 {
        MarchCodes::start(self.table[self.table_index(u, v)])
    }

    /// The table index of the cell of grid point (pu, pv), which must be on the grid: pu + 0.5
    /// rounded to nearest (adding 1.5 * 2^52 leaves the whole number in the low bits: three
    /// instructions, where a saturating conversion takes a dozen). On a cell edge this may pick
    /// the neighbour below, which is as good: the clearance bound of a cell holds on its closed
    /// square.
    #[inline(always)]
    fn table_index(&self, pu: f64, pv: f64) -> usize {
        let round = |x: f64| ((x + 0.5) + ROUND_F64).to_bits() as u32 as usize;
        round(pv) * self.grid.padded().1 + round(pu)
    }

    /// Marches rays `ray_of(0..n)` (`Ok((ray, t))`: marched from parameter `t`, a first leap
    /// already taken; `Err(range)`: answered without a march) into `out`, [`LANES`] at a time.
    fn march_many(
        &self,
        n: usize,
        ray_of: impl Fn(usize) -> Result<(GridRay, f64), f32>,
        out: &mut [f32],
    ) {
        let stride = self.grid.padded().1;
        let mut lanes: [(usize, March); LANES] = [(
            usize::MAX,
            March::new(
                GridRay {
                    u: 0.0,
                    v: 0.0,
                    cos: 1.0,
                    sin: 0.0,
                    heading: 0.0,
                },
                stride,
            ),
        ); LANES];
        let mut next = 0;
        // Loads the next ray that has one into a lane; false when none is left.
        let refill = |slot: &mut (usize, March), next: &mut usize, out: &mut [f32]| -> bool {
            while *next < n {
                let i = *next;
                *next += 1;
                match ray_of(i) {
                    Ok((ray, t)) => {
                        let mut march = March::new(ray, stride);
                        march.t = t;
                        *slot = (i, march);
                        return true;
                    }
                    Err(range) => out[i] = range,
                }
            }
            slot.0 = usize::MAX;
            false
        };
        let mut active = 0;
        for slot in lanes.iter_mut() {
            if refill(slot, &mut next, out) {
                active += 1;
            }
        }
        while active > 0 {
            for slot in lanes.iter_mut() {
                if slot.0 == usize::MAX || self.step(&mut slot.1) {
                    continue;
                }
                out[slot.0] = slot.1.result;
                if !refill(slot, &mut next, out) {
                    active -= 1;
                }
            }
        }
    }

    /// Marches [`LANES`] rays in lockstep, refilling each lane as its ray ends, so that
    /// the leaps of different rays (each a chain of dependent reads) overlap.
    fn cast_batch_serial(&self, poses: &[Pose2], out: &mut [f32]) {
        let frame = self.grid.frame();
        let max = self.grid.max_range();
        // A start in an obstacle (half the grid workload's rays on a map with wide walls)
        // answers 0 before its direction is even computed.
        self.march_many(
            poses.len(),
            |i| {
                let start = frame.start(&poses[i]);
                if !start.fast {
                    let ray = self.grid.ray(&poses[i]).ok_or(max)?;
                    return Ok((ray, self.first_leap(ray.u, ray.v)));
                }
                // One read of the start's own cell (its column and row by floor, as the
                // exact traversal takes them) answers both: an obstacle, or the first leap.
                let code = self.table[start.cell + 2 * start.row + frame.columns + 3];
                if code == MarchCodes::OBSTACLE {
                    return Err(0.0);
                }
                let (sin, cos) = sin_cos(start.heading);
                let ray = GridRay {
                    u: start.u,
                    v: start.v,
                    cos,
                    sin,
                    heading: start.heading,
                };
                Ok((ray, MarchCodes::start(code)))
            },
            out,
        );
    }
}

/// Where every beam of one robot's scan starts: the sensor's grid point, the rotation of the
/// scan's directions into the grid's frame, and the first leap (the same for all of them).
#[derive(Clone, Copy)]
struct ScanStart {
    u: f64,
    v: f64,
    cos: f64,
    sin: f64,
    first: f64,
}

impl MarchingCaster {
    /// Expected scans of `robots` (`beams.len()` ranges each, robot after robot) marched as one
    /// stream of rays, so that the lanes stay full across robots rather than draining at the
    /// end of each scan.
    fn scans_serial(
        &self,
        robots: &[Pose2],
        scan: &ScanGeometry,
        beams: &[usize],
        out: &mut [f32],
    ) {
        let n = beams.len();
        if n == 0 {
            return;
        }
        let origin_theta = self.grid.geometry().origin().theta;
        // Per robot: the sensor's grid point, the rotation of the scan's directions, and the
        // first leap (the same for every beam from one point).
        let starts: Vec<Option<ScanStart>> = robots
            .iter()
            .map(|robot| {
                let (u, v, _) = self.grid.start(&scan.sensor_in_world(robot))?;
                let (sin, cos) = sin_cos(wrap_angle(robot.theta - origin_theta));
                let first = self.first_leap(u, v);
                Some(ScanStart {
                    u,
                    v,
                    cos,
                    sin,
                    first,
                })
            })
            .collect();
        let directions = scan.directions();
        let max = self.grid.max_range();
        self.march_many(
            robots.len() * n,
            |i| {
                let (robot, beam) = (i / n, i % n);
                let start = starts[robot].ok_or(max)?;
                let [c, s] = directions[beams[beam]];
                let ray = GridRay {
                    u: start.u,
                    v: start.v,
                    cos: start.cos * c - start.sin * s,
                    sin: start.sin * c + start.cos * s,
                    heading: 0.0,
                };
                Ok((ray, start.first))
            },
            out,
        );
    }
}

impl RangeCaster for MarchingCaster {
    #[inline]
    fn cast_grid(&self) -> &CastGrid {
        &self.grid
    }

    fn cast_ray(&self, ray: &GridRay) -> f32 {
        let mut m = March::new(*ray, self.grid.padded().1);
        while self.step(&mut m) {}
        m.result
    }

    crate::caster::batched_caster_methods!(4096, 32);

    fn name(&self) -> &'static str {
        "ray-marching"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes() + self.table.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_code_never_leaps_past_its_clearance_and_loses_at_most_a_level() {
        for k in 0..=30_000 {
            let clearance = k as f32 * 0.01;
            let leap = MarchCodes::leap(MarchCodes::of_clearance(clearance));
            let step = if clearance < LINEAR_CELLS as f32 {
                0.25
            } else {
                COARSE_STEP as f64
            };
            let cap = LEAPS[255];
            assert!(
                leap <= f64::from(clearance) + 1e-9,
                "{clearance}: leap {leap}"
            );
            assert!(
                leap > f64::from(clearance).min(cap) - step - 1e-6,
                "{clearance}: leap {leap}, a level is {step}"
            );
        }
        assert_eq!(MarchCodes::leap(MarchCodes::of_clearance(-0.3)), 0.0);
        assert_eq!(
            MarchCodes::leap(MarchCodes::of_clearance(f32::NAN)),
            LEAPS[255]
        );
        assert!(MarchCodes::leap(MarchCodes::OBSTACLE) < 0.0);
        assert!(MarchCodes::leap(MarchCodes::OUTSIDE) < 0.0);
    }
}
