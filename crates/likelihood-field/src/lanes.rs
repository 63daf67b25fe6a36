//! The nearest-cell sum both likelihood fields score with: `sum table[cell(endpoint)]` over a
//! scan's endpoints for one pose, in f32 lanes the compiler vectorizes ([`sum_nearest`]).
//!
//! The pose is split into its cell (whole numbers, exact) and its offset within the cell, so
//! that f32 carries only an endpoint's reach from the pose (hundreds of cells: rounding near
//! 1e-4 cells). Floors and the cell index come from adding 1.5 * 2^23, which leaves an f32's
//! whole number in its low mantissa bits: no float-to-integer conversion, which Rust's
//! saturating casts keep out of vector registers on plain x86-64. An endpoint off the map
//! reads the table's extra last entry (0) and is counted, so the loop has no branch. The cost:
//! an endpoint within rounding of a cell edge may land in the neighbouring cell
//! (docs/models.md; the tests measure none in 270,000 beams).

/// Endpoints per pass of the vector loop.
const LANES: usize = 64;
/// 1.5 * 2^23: adding it to an f32 of magnitude below 2^22 rounds that to a whole number, held
/// in the sum's low mantissa bits.
const ROUNDING: f32 = 12_582_912.0;
/// The bits of [`ROUNDING`]: a sum's bits minus these are its whole number as an i32.
const ROUNDING_BITS: i32 = 0x4B40_0000;
/// The lanes' cell offsets stay below 2^22 in magnitude (reach x row length).
const INDEX_LIMIT: f64 = (1u32 << 22) as f64;

/// A scan's endpoints in the robot frame, in cells: f64 pairs, and the f32 arrays of the lanes.
#[derive(Clone, Debug)]
pub(crate) struct LaneEndpoints {
    all: Vec<[f64; 2]>,
    xs: Vec<f32>,
    ys: Vec<f32>,
    /// The largest endpoint coordinate in magnitude, in cells, plus two.
    reach: f64,
}

impl LaneEndpoints {
    pub(crate) fn new(all: Vec<[f64; 2]>) -> Self {
        Self {
            xs: all.iter().map(|e| e[0] as f32).collect(),
            ys: all.iter().map(|e| e[1] as f32).collect(),
            reach: all
                .iter()
                .fold(0.0f64, |r, e| r.max(e[0].abs()).max(e[1].abs()))
                + 2.0,
            all,
        }
    }

    /// The endpoints as f64 pairs (cells).
    pub(crate) fn all(&self) -> &[[f64; 2]] {
        &self.all
    }
}

/// `(sum of table[cell], endpoints off the map)` for the endpoints turned by (cos, sin) and
/// moved to grid point (pu, pv), each endpoint's cell `(floor(u), floor(v))` of a `w` x `h`
/// table, row-major, that holds one more entry, 0, at its end. `None` when the lanes cannot
/// answer exactly (the pose off the map, or a map too large for their whole numbers): the
/// caller's f64 path then does.
#[inline]
#[allow(clippy::too_many_arguments)]
pub(crate) fn sum_nearest(
    table: &[f32],
    w: usize,
    h: usize,
    (pu, pv): (f64, f64),
    (cos, sin): (f64, f64),
    endpoints: &LaneEndpoints,
) -> Option<(f64, usize)> {
    debug_assert_eq!(table.len(), w * h + 1);
    let (iu, iv) = (pu.floor(), pv.floor());
    let fits = endpoints.reach * (w as f64 + 1.0) < INDEX_LIMIT && w * h < 1 << 31;
    if !(iu >= 0.0 && iv >= 0.0 && iu < w as f64 && iv < h as f64 && fits) {
        return None;
    }
    // floor(t) is round-to-nearest of t - 0.5; the 0.5 is folded into the offsets.
    let (fu, fv) = ((pu - iu) as f32 - 0.5, (pv - iv) as f32 - 0.5);
    let (c, s) = (cos as f32, sin as f32);
    let (lo_u, lo_v) = (-iu as f32, -iv as f32);
    let (hi_u, hi_v) = ((w as f64 - iu) as f32, (h as f64 - iv) as f32);
    let wf = w as f32;
    let base = iv as i32 * w as i32 + iu as i32;
    let outside = (table.len() - 1) as i32;
    let mut sums = [0.0f64; 4];
    let mut off_map = 0usize;
    let mut at = [0i32; LANES];
    for (xs, ys) in endpoints.xs.chunks(LANES).zip(endpoints.ys.chunks(LANES)) {
        let at = &mut at[..xs.len()];
        // One simple loop over the chunk, the endpoints off the map counted in it: the
        // compiler vectorizes it.
        let mut outside_here = 0u32;
        for ((a, &x), &y) in at.iter_mut().zip(xs).zip(ys) {
            let du = ((fu + c * x - s * y) + ROUNDING) - ROUNDING;
            let dv = ((fv + s * x + c * y) + ROUNDING) - ROUNDING;
            let inside = (du >= lo_u) & (du < hi_u) & (dv >= lo_v) & (dv < hi_v);
            let offset = ((dv * wf + du) + ROUNDING).to_bits() as i32 - ROUNDING_BITS;
            *a = if inside { base + offset } else { outside };
            outside_here += u32::from(!inside);
        }
        off_map += outside_here as usize;
        // The reads, into four sums (shorter chains of dependent additions).
        let mut quads = at.chunks_exact(4);
        for quad in &mut quads {
            for (sum, &a) in sums.iter_mut().zip(quad) {
                *sum += f64::from(table[a as usize]);
            }
        }
        for &a in quads.remainder() {
            sums[0] += f64::from(table[a as usize]);
        }
    }
    Some(((sums[0] + sums[1]) + (sums[2] + sums[3]), off_map))
}
