//! `e^x` for the direct evaluation's hot loop, without a libm call or a branch: the classic
//! table-driven reduction `x = (64 m + j) ln 2 / 64 + r`, `|r| <= ln 2 / 128`, so that
//! `e^x = 2^m 2^(j/64) e^r` with a 64-entry table and a quartic for `e^r`. Relative error under
//! 1e-10 on the whole range (the tests compare it with `f64::exp` and `f64::exp_m1`); faster
//! than the system's `exp` on a baseline x86-64 target, and it inlines.

const STEPS: f64 = 64.0;
const STEPS_PER_LN2: f64 = STEPS * std::f64::consts::LOG2_E;
/// ln 2 / 64 in two parts: the high part has trailing zero bits, so `k * LN2_HI` is exact for
/// the `k` that occur here (|k| < 2^16).
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000) / STEPS;
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76) / STEPS;
/// Adding and subtracting this rounds an f64 of magnitude below 2^51 to the nearest integer,
/// and leaves that integer in the low bits of the sum.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// The smallest argument kept: below it `e^x` leaves f64's normal range.
const MIN_ARG: f64 = -708.0;

/// `2^(j/64)`, j = 0..64, computed at compile time (Taylor series of `e^(j ln 2 / 64)` to 30
/// terms: exact to the last bit or so; the tests check it against `exp2`).
const POW2: [f64; 64] = {
    let mut table = [0.0; 64];
    let mut j = 0;
    while j < 64 {
        let x = j as f64 * std::f64::consts::LN_2 / STEPS;
        let (mut term, mut sum, mut n) = (1.0, 1.0, 1);
        while n < 30 {
            term = term * x / n as f64;
            sum += term;
            n += 1;
        }
        table[j] = sum;
        j += 1;
    }
    table
};

/// Zero `x` unless `keep` (without a branch: these conditions flip from beam to beam).
#[inline(always)]
pub(crate) fn select(keep: bool, x: f64) -> f64 {
    f64::from_bits(x.to_bits() & u64::from(keep).wrapping_neg())
}

/// `(2^m 2^(j/64), r)` with `x = k ln 2 / 64 + r`, `k = 64 m + j`, for `MIN_ARG <= x <= 0`.
#[inline(always)]
fn reduce(x: f64, pow2: &[f64; 64]) -> (f64, f64) {
    let t = x * STEPS_PER_LN2 + ROUND;
    let k = t - ROUND;
    let r = (x - k * LN2_HI) - k * LN2_LO;
    // k as an integer, from the low bits of t (two's complement within the mantissa).
    let bits = t.to_bits().wrapping_sub(ROUND.to_bits()) as i64;
    let j = (bits & 63) as usize;
    let m = bits >> 6;
    let scale = f64::from_bits(((m + 1023) as u64) << 52) * pow2[j];
    (scale, r)
}

/// `e^r - 1` for `|r| <= ln 2 / 128` (Taylor to degree 4: relative error 1e-12).
#[inline(always)]
fn expm1_small(r: f64) -> f64 {
    let r2 = r * r;
    r + r2 * (0.5 + r * (1.0 / 6.0) + r2 * (1.0 / 24.0))
}

/// The table.
#[inline(always)]
pub(crate) fn pow2_table() -> &'static [f64; 64] {
    &POW2
}

/// `e^x` for `x <= 0`: 0 below -708 (where f64 leaves its normal range) and for NaN.
#[inline(always)]
pub(crate) fn exp_nonpositive(x: f64, pow2: &[f64; 64]) -> f64 {
    let (scale, r) = reduce(x.clamp(MIN_ARG, 0.0), pow2);
    select(x >= MIN_ARG, scale + scale * expm1_small(r))
}

/// `1 - e^(-y)` for `y >= 0`, accurate in relative terms also for small `y`: with
/// `e^(-y) = s e^r`, `1 - e^(-y) = (1 - s) - s (e^r - 1)`, which cancels nothing (s = 1
/// leaves `-(e^r - 1)`; otherwise `1 - s >= 1 - 2^(-1/64)` dominates `s |e^r - 1| <= 0.006`).
#[inline(always)]
pub(crate) fn one_minus_exp_neg(y: f64, pow2: &[f64; 64]) -> f64 {
    let x = -y;
    let (scale, r) = reduce(x.clamp(MIN_ARG, 0.0), pow2);
    let kept = (1.0 - scale) - scale * expm1_small(r);
    // Below -708, e^x is 0 to f64 precision.
    if x >= MIN_ARG { kept } else { 1.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_is_exp2() {
        for (j, &v) in POW2.iter().enumerate() {
            let exact = (j as f64 / STEPS).exp2();
            assert!(
                (v / exact - 1.0).abs() < 4.0 * f64::EPSILON,
                "{j}: {v} vs {exact}"
            );
        }
    }

    #[test]
    fn exp_matches_std_to_1e_10() {
        let pow2 = pow2_table();
        let mut worst: f64 = 0.0;
        let n = 400_000;
        for i in 0..=n {
            let x = -708.0 * (i as f64 / n as f64).powi(3);
            let rel = (exp_nonpositive(x, pow2) / x.exp() - 1.0).abs();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-10, "{worst}");
        assert_eq!(exp_nonpositive(0.0, pow2), 1.0);
        assert_eq!(exp_nonpositive(-800.0, pow2), 0.0);
        assert_eq!(exp_nonpositive(f64::NAN, pow2), 0.0);
        assert_eq!(exp_nonpositive(f64::NEG_INFINITY, pow2), 0.0);
    }

    #[test]
    fn one_minus_exp_matches_exp_m1_to_1e_10() {
        let pow2 = pow2_table();
        let mut worst: f64 = 0.0;
        for i in 0..=200_000 {
            let y = 1e-12 * 10f64.powf(i as f64 / 200_000.0 * 15.0);
            let exact = -(-y).exp_m1();
            worst = worst.max((one_minus_exp_neg(y, pow2) / exact - 1.0).abs());
        }
        assert!(worst < 1e-10, "{worst}");
        assert_eq!(one_minus_exp_neg(0.0, pow2), 0.0);
        assert_eq!(one_minus_exp_neg(1e4, pow2), 1.0);
    }
}
