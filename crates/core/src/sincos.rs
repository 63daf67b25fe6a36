//! `sin` and `cos` of an angle together, without a libm call: [`sin_cos`].
//!
//! Every ray cast from a pose and every pose a scan is scored at needs the heading's sine and
//! cosine; libm's `sincos` (argument checks, slow paths for huge angles) cost ray marching a
//! fifth of its time per ray on W1. Here: the angle reduced by the nearest multiple of pi/2 (Cody-Waite, pi/2 in
//! three parts, so the remainder is exact to about 1e-19 for the headings the casters take),
//! then the Taylor series of sin and cos on [-pi/4, pi/4] in Horner form (the first omitted
//! terms are below 1e-17), and the quadrant applied without a branch. Within 2.5e-16 of libm
//! for |x| <= 1e5 (tested); larger or non-finite angles go to libm.

use std::f64::consts::FRAC_2_PI;

/// pi/2 in three parts (computed from 80 digits of pi): the first two of 33 significant bits,
/// so that `k * part` is exact for |k| < 2^20.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;
/// 1.5 * 2^52: adding it rounds an f64 below 2^51 in magnitude to a whole number.
const ROUND_F64: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`, within 2.5e-16 of libm's for |x| <= 1e5 (libm's own beyond, and for NaN
/// and infinities).
///
/// ```
/// let (s, c) = sensor_models_core::sin_cos(1.0);
/// assert!((s - 1f64.sin()).abs() < 1e-15 && (c - 1f64.cos()).abs() < 1e-15);
/// ```
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // Beyond 1e5 or not finite (NaN fails the first test too): libm.
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    let t = x * FRAC_2_PI + ROUND_F64;
    let k = t.to_bits() as u32;
    let kf = t - ROUND_F64;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let r2 = r * r;
    // sin r = r (1 - r^2/3! + r^4/5! - ...), cos r = 1 - r^2/2! + r^4/4! - ..., to r^15 and r^16.
    let s = r
        * (1.0
            + r2 * (-1.0 / 6.0
                + r2 * (1.0 / 120.0
                    + r2 * (-1.0 / 5040.0
                        + r2 * (1.0 / 362_880.0
                            + r2 * (-1.0 / 39_916_800.0
                                + r2 * (1.0 / 6_227_020_800.0
                                    + r2 * (-1.0 / 1_307_674_368_000.0))))))));
    let c = 1.0
        + r2 * (-0.5
            + r2 * (1.0 / 24.0
                + r2 * (-1.0 / 720.0
                    + r2 * (1.0 / 40_320.0
                        + r2 * (-1.0 / 3_628_800.0
                            + r2 * (1.0 / 479_001_600.0
                                + r2 * (-1.0 / 87_178_291_200.0
                                    + r2 * (1.0 / 20_922_789_888_000.0))))))));
    // x = k pi/2 + r: quadrant k mod 4 swaps and negates.
    let (sin, cos) = if k & 1 == 0 { (s, c) } else { (c, -s) };
    let negate = k & 2 != 0;
    if negate { (-sin, -cos) } else { (sin, cos) }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm() {
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            worst = worst.max((s - ls).abs()).max((c - lc).abs());
        };
        for i in -200_000..=200_000 {
            check(i as f64 * 1e-4 * std::f64::consts::PI);
        }
        for i in 0..10_000 {
            check(-1e5 + 20.0 * i as f64 + 0.123_456_789);
        }
        for k in -8..=8 {
            let q = k as f64 * std::f64::consts::FRAC_PI_4;
            for x in [q, q.next_up(), q.next_down()] {
                check(x);
            }
        }
        assert!(worst <= 2.5e-16, "worst {worst:e}");
        for x in [f64::NAN, f64::INFINITY, 1e300] {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            assert!(s.to_bits() == ls.to_bits() || (s.is_nan() && ls.is_nan()));
            assert!(c.to_bits() == lc.to_bits() || (c.is_nan() && lc.is_nan()));
        }
    }
}
