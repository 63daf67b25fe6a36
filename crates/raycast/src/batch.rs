//! The arithmetic every batched cast starts with, written for throughput: a world pose's start
//! on the grid ([`StartFrame`]), a heading's bin ([`HeadingBins`]) and a scan's constants
//! ([`ScanFrame`]), without branches, libm calls, divisions or saturating float-to-integer
//! conversions (plain x86-64 has no instruction for those, and `f64 as usize` costs a dozen):
//! whole numbers come from adding 1.5 * 2^52, which leaves them in an f64's low bits.

use std::f64::consts::{PI, TAU};

use sensor_models_core::{ScanGeometry, sin_cos};
use sensor_models_maps::{GridGeometry, Pose2, wrap_angle};

/// A world pose to its grid start, as [`crate::CastGrid::start`] computes it, for poses whose
/// heading in the grid's frame lies in [-4 pi, 4 pi] (the rest go the general way).
#[derive(Clone, Copy, Debug)]
pub(crate) struct StartFrame {
    origin_x: f64,
    origin_y: f64,
    /// cos(yaw) / resolution and sin(yaw) / resolution.
    cos_per_cell: f64,
    sin_per_cell: f64,
    width: f64,
    height: f64,
    origin_theta: f64,
    /// The grid's width in cells, for cell indices.
    pub(crate) columns: usize,
}

/// A pose's start in grid coordinates, and whether it may take the fast path.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Start {
    /// The cell index `row * width + col`, 0 unless `fast`.
    pub(crate) cell: usize,
    /// The cell's row, 0 unless `fast`.
    pub(crate) row: usize,
    /// Start, x in cells (0 unless `fast`).
    pub(crate) u: f64,
    /// Start, y in cells (0 unless `fast`).
    pub(crate) v: f64,
    /// Heading in the grid's frame, in [-4 pi, 4 pi] when `fast`.
    pub(crate) heading: f64,
    /// True when the pose is finite, starts on the grid and its heading is within [-4 pi, 4 pi].
    pub(crate) fast: bool,
}

impl StartFrame {
    pub(crate) fn new(geometry: &GridGeometry) -> Self {
        let origin = geometry.origin();
        let (sin, cos) = origin.theta.sin_cos();
        let inv = 1.0 / geometry.resolution();
        Self {
            origin_x: origin.x,
            origin_y: origin.y,
            cos_per_cell: cos * inv,
            sin_per_cell: sin * inv,
            width: geometry.width() as f64,
            height: geometry.height() as f64,
            origin_theta: origin.theta,
            columns: geometry.width(),
        }
    }

    /// The grid point (u, v) of a world point.
    #[inline(always)]
    pub(crate) fn grid_point(&self, x: f64, y: f64) -> (f64, f64) {
        let (dx, dy) = (x - self.origin_x, y - self.origin_y);
        (
            self.cos_per_cell * dx + self.sin_per_cell * dy,
            -self.sin_per_cell * dx + self.cos_per_cell * dy,
        )
    }

    /// The start of `pose`. NaN anywhere fails every comparison, so a non-finite pose is not
    /// `fast` without a test of its own.
    #[inline(always)]
    pub(crate) fn start(&self, pose: &Pose2) -> Start {
        let (u, v) = self.grid_point(pose.x, pose.y);
        let heading = pose.theta - self.origin_theta;
        // `&`, not `&&`: five compares and no branch.
        let fast = (u >= 0.0)
            & (v >= 0.0)
            & (u < self.width)
            & (v < self.height)
            & (heading.abs() <= 4.0 * PI);
        let (u, v) = if fast { (u, v) } else { (0.0, 0.0) };
        let row = floor_small(v);
        let cell = row * self.columns + floor_small(u);
        Start {
            cell,
            row,
            u,
            v,
            heading,
            fast,
        }
    }
}

/// 1.5 * 2^52: adding it to an f64 below 2^31 in magnitude rounds that to a whole number, held
/// in the sum's low 32 bits (as two's complement for negative numbers).
const ROUND_F64: f64 = 6_755_399_441_055_744.0;

/// `floor(x)` for 0 <= x < 2^31, exactly: round to nearest by adding 1.5 * 2^52, one less where
/// that rounded up. Five instructions and no branch, where a saturating `x as i32` needs more.
#[inline(always)]
pub(crate) fn floor_small(x: f64) -> usize {
    let t = x + ROUND_F64;
    let nearest = t.to_bits() as u32;
    (nearest - u32::from(t - ROUND_F64 > x)) as usize
}

/// Headings to the nearest of `bins` bins over the full circle, bin `b` centred on `b 2 pi / bins`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct HeadingBins {
    /// bins / (2 pi).
    scale: f64,
    /// 0.5 + 4 bins: rounds to nearest and keeps every heading of [-4 pi, 4 pi] positive.
    offset: f64,
    inv_bins: f64,
    bins: i32,
}

impl HeadingBins {
    /// `bins` from 1 to 65536 (the casters check before building).
    pub(crate) fn new(bins: usize) -> Self {
        debug_assert!((1..=1 << 16).contains(&bins));
        Self {
            scale: bins as f64 / TAU,
            offset: 0.5 + 4.0 * bins as f64,
            inv_bins: 1.0 / bins as f64,
            bins: bins as i32,
        }
    }

    /// Bins per radian.
    #[inline(always)]
    pub(crate) fn per_radian(&self) -> f64 {
        self.scale
    }

    /// The bin of a heading in [-4 pi, 4 pi] (any other heading gives some bin in range).
    #[inline(always)]
    pub(crate) fn bin(&self, heading: f64) -> usize {
        self.bin_of_position(heading * self.scale)
    }

    /// The bin of a heading given in bins (`heading * bins / (2 pi)`), within [-4, 4] turns.
    #[inline(always)]
    pub(crate) fn bin_of_position(&self, position: f64) -> usize {
        // The common case, headings within [-1, 2) turns: round to nearest by adding 1.5 * 2^52
        // (the whole number lands in the low bits; ties go to even, and either bin is nearest
        // there), then at most one turn added or taken off, without a branch.
        let r = ((position + ROUND_F64).to_bits() as u32) as i32;
        let n = self.bins;
        let b = r + (n & -i32::from(r < 0)) - (n & -i32::from(r >= n));
        if (b as u32) < n as u32 {
            return b as usize;
        }
        self.bin_far(position)
    }

    /// [`HeadingBins::bin_of_position`] for headings more than a turn out.
    #[cold]
    fn bin_far(&self, position: f64) -> usize {
        let x = position + self.offset;
        // x >= 0 here; saturating conversions keep any other input in range below.
        let whole = x as i32;
        let turns = (x * self.inv_bins) as i32;
        let mut b = whole.wrapping_sub(turns.wrapping_mul(self.bins));
        // The turn count may be one off where x * (1 / bins) rounds across an integer.
        if b < 0 {
            b += self.bins;
        }
        if b >= self.bins {
            b -= self.bins;
        }
        b.clamp(0, self.bins - 1) as usize
    }
}

/// A scan's constants for many robot poses: the sensor's mounting and the first beam's angle,
/// so that each pose costs a few multiplies (and a `sin_cos` only when the sensor sits off the
/// robot's centre).
#[derive(Clone, Copy, Debug)]
pub(crate) struct ScanFrame {
    offset_x: f64,
    offset_y: f64,
    centred: bool,
    /// The first beam's angle in the robot frame, in [-pi, pi).
    first_beam: f64,
    origin_theta: f64,
}

impl ScanFrame {
    pub(crate) fn new(geometry: &GridGeometry, scan: &ScanGeometry) -> Self {
        let sensor = scan.sensor_pose();
        Self {
            offset_x: sensor.x,
            offset_y: sensor.y,
            centred: sensor.x == 0.0 && sensor.y == 0.0,
            first_beam: wrap_angle(sensor.theta + scan.angle_min()),
            origin_theta: geometry.origin().theta,
        }
    }

    /// The sensor's start for a robot pose (`fast` when on the grid and finite), and the first
    /// beam's heading in the grid's frame, in [-2 pi, 2 pi): beam `k` of a scan of at most one
    /// turn then heads within [-2 pi, 4 pi], inside the bins' four turns.
    #[inline(always)]
    pub(crate) fn sensor(&self, frame: &StartFrame, robot: &Pose2) -> (Start, f64) {
        let (x, y) = if self.centred {
            (robot.x, robot.y)
        } else {
            let (sin, cos) = sin_cos(robot.theta);
            (
                robot.x + cos * self.offset_x - sin * self.offset_y,
                robot.y + sin * self.offset_x + cos * self.offset_y,
            )
        };
        let mut turn = robot.theta - self.origin_theta;
        if turn.abs() > 3.0 * PI {
            turn = wrap_angle(turn);
        } else if turn >= PI {
            turn -= TAU;
        } else if turn < -PI {
            turn += TAU;
        }
        let base = turn + self.first_beam;
        let mut start = frame.start(&Pose2::new(x, y, self.origin_theta));
        start.fast &= base.is_finite();
        (start, base)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bin by the definition: round(heading / bin width) mod bins, in f64 with libm.
    fn bin_by_definition(heading: f64, bins: usize) -> usize {
        let k = (heading * bins as f64 / TAU).round();
        k.rem_euclid(bins as f64) as usize % bins
    }

    #[test]
    fn heading_bins_match_the_definition_over_four_turns() {
        for bins in [1usize, 2, 3, 7, 108, 112, 360, 1000, 65536] {
            let h = HeadingBins::new(bins);
            for i in 0..20_011 {
                let heading = -4.0 * PI + 8.0 * PI * i as f64 / 20_010.0;
                let width = TAU / bins as f64;
                // Away from the rounding boundaries, where both answers are right.
                let frac = (heading / width).fract().abs();
                if (frac - 0.5).abs() < 1e-9 {
                    continue;
                }
                assert_eq!(
                    h.bin(heading),
                    bin_by_definition(heading, bins),
                    "{bins} {heading}"
                );
            }
            for heading in [f64::NAN, f64::INFINITY, -1e300, 1e300] {
                assert!(h.bin(heading) < bins);
            }
        }
    }

    #[test]
    fn floor_small_is_floor() {
        let mut x = 0.0f64;
        while x < 5.0 {
            assert_eq!(floor_small(x), x.floor() as usize, "{x}");
            // Whole numbers, halves and their neighbours included.
            for y in [
                x,
                x.next_up(),
                (x + 0.5).next_down(),
                x + 0.5,
                (x + 0.5).next_up(),
            ] {
                assert_eq!(floor_small(y), y.floor() as usize, "{y}");
            }
            x += 0.125;
        }
        for x in [1e6 + 0.999_999, 2_147_483_647.5, 123_456.0, 0.0] {
            assert_eq!(floor_small(x), x.floor() as usize, "{x}");
        }
    }

    #[test]
    fn start_matches_the_grid_geometry() {
        let geometry = GridGeometry::new(37, 23, 0.05, Pose2::new(-1.0, 2.0, 0.4)).unwrap();
        let frame = StartFrame::new(&geometry);
        for i in 0..400 {
            let (x, y) = (-2.0 + 0.011 * i as f64, 1.0 + 0.007 * i as f64);
            let pose = Pose2::new(x, y, 0.3 * i as f64 - 20.0);
            let s = frame.start(&pose);
            let [u, v] = geometry.world_to_grid(x, y);
            let on_grid = u >= 0.0 && v >= 0.0 && u < 37.0 && v < 23.0;
            let heading = pose.theta - 0.4;
            assert_eq!(s.fast, on_grid && heading.abs() <= 4.0 * PI);
            if s.fast {
                assert!((s.u - u).abs() < 1e-9 && (s.v - v).abs() < 1e-9);
                assert_eq!(s.cell, v.floor() as usize * 37 + u.floor() as usize);
            }
        }
        let nan = frame.start(&Pose2::new(f64::NAN, 0.0, 0.0));
        assert!(!nan.fast);
    }
}
