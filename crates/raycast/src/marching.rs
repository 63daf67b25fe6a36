//! Ray marching (sphere tracing) on the exact distance field: [`MarchingCaster`].

use sensor_models_maps::{DistanceField, DistanceOptions, OccupancyGrid, Pose2, wrap_angle};

use crate::caster::{CastGrid, GridRay, RangeCaster, UnknownCells, batch_in_chunks};
use crate::dda::{Stepper, traverse};
use crate::error::RaycastError;
use crate::method::CasterOptions;
use sensor_models_core::ScanGeometry;
use sensor_models_core::sin_cos;

/// Leaps shorter than this many cells are not worth it: the exact traversal takes over.
const LEAP_MIN: f64 = 1.0;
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

/// Rays marched side by side (16: measured best on W1 among 4 to 32; each march is a chain of
/// dependent reads, and more chains in flight hide more of their latency).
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
        // The cell by rounding pu - 0.5 to nearest (adding 1.5 * 2^52 leaves the whole number
        // in the low bits: three instructions, where a saturating conversion takes a dozen). On
        // a cell edge this may pick the neighbour below, which is as good: the clearance bound
        // of a cell holds on its closed square.
        let round = |x: f64| ((x - 0.5) + ROUND_F64).to_bits() as u32 as usize;
        let i = round(pv) * w + round(pu);
        let leap = f64::from(self.clearance[i]) * 0.25;
        if leap >= LEAP_MIN {
            m.t += leap;
            return true;
        }
        let stop = (m.t + NEAR_STRETCH).min(t_end);
        if let Some(te) = traverse(&self.grid, &m.ray, &m.stepper, m.t, stop) {
            m.result = ((te * g.resolution()) as f32).min(max);
            return false;
        }
        m.t = stop;
        true
    }

    /// Marches rays `ray_of(0..n)` (`Err(range)`: answered without a march) into `out`,
    /// [`LANES`] at a time.
    fn march_many(
        &self,
        n: usize,
        ray_of: impl Fn(usize) -> Result<GridRay, f32>,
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
                    Ok(ray) => {
                        *slot = (i, March::new(ray, stride));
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
                if self.grid.is_obstacle_start(&start) {
                    return Err(0.0);
                }
                self.grid.ray(&poses[i]).ok_or(max)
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

    /// Chunks of [`Self::cast_batch_serial`], in parallel with the `parallel` feature.
    fn cast_batch(&self, poses: &[Pose2], out: &mut [f32]) {
        batch_in_chunks(poses, out, |p, o| self.cast_batch_serial(p, o));
    }

    fn expected_scan(&self, robot: &Pose2, scan: &ScanGeometry, beams: &[usize], out: &mut [f32]) {
        assert_eq!(beams.len(), out.len(), "one output per beam");
        let sensor = scan.sensor_in_world(robot);
        let Some((u, v, _)) = self.grid.start(&sensor) else {
            out.fill(self.grid.max_range());
            return;
        };
        let turn = wrap_angle(robot.theta - self.grid.geometry().origin().theta);
        let (st, ct) = sin_cos(turn);
        let directions = scan.directions();
        self.march_many(
            beams.len(),
            |i| {
                let [c, s] = directions[beams[i]];
                Ok(GridRay {
                    u,
                    v,
                    cos: ct * c - st * s,
                    sin: st * c + ct * s,
                    heading: 0.0,
                })
            },
            out,
        );
    }

    fn name(&self) -> &'static str {
        "ray-marching"
    }

    fn memory_bytes(&self) -> usize {
        self.grid.memory_bytes() + self.clearance.len()
    }
}
