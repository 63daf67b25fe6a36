//! The beam density evaluated per beam with tabulated normalisers: [`DirectDensity`].

use crate::density::BeamModel;
use crate::fastexp::{exp_nonpositive, one_minus_exp_neg, pow2_table, select};

/// Normaliser steps per sigma_hit: linear interpolation of `eta(z*)` at sigma / 64 is within
/// about 4e-5 relative of the exact value (the tests measure it).
const ETA_STEPS_PER_SIGMA: f64 = 64.0;
/// Beyond this many sigmas from both ends of `[0, max_range]` the hit normaliser is 1 to within
/// 1e-15 (the Gaussian's mass outside is below `2 Phi(-8)`).
const ETA_EDGE_SIGMAS: f64 = 8.0;
/// Entries of the short normaliser's table at most (64 KiB).
const SHORT_TABLE_ENTRIES: usize = 16_384;
/// The short normaliser's table starts this many steps above z* = 0; below, where
/// `1 / (1 - e^(-lambda z*))` grows like `1 / z*` and interpolates badly, it is computed.
const SHORT_TABLE_START_STEPS: f64 = 64.0;

/// `ln p(z | z*)` of Table 6.1 evaluated directly for each beam: `z_hit eta(z*) N(z; z*, sigma)`
/// plus the short exponential `z_short lambda e^(-lambda z) / (1 - e^(-lambda z*))` for
/// `z <= z*` plus `z_rand / max_range`, in f64 arithmetic, with
///
/// - `eta(z*)`, the truncated Gaussian's normaliser (two erfc in the exact model), read from two
///   small tables near the ends of `[0, max_range]` with linear interpolation (it is 1 to within
///   1e-15 elsewhere);
/// - `1 / (1 - e^(-lambda z*))`, the short exponential's normaliser, read from a table in z*
///   with linear interpolation (at most 16384 steps, fine enough for a relative error under
///   3e-5), computed where z* is within 64 steps of 0 and the table would not serve;
/// - `z_short lambda e^(-lambda z)` computed once per reading when the scan is prepared
///   ([`DirectDensity::short_numerator`]);
/// - the Gaussian's `exp` by a table-driven exponential that inlines (relative error 1e-10).
///
/// Against the exact f64 density ([`BeamModel::log_density`]) at the same f32 `z` and `z*` the
/// error is under 1e-4 nats (4e-5 measured, from the normalisers' interpolation) wherever the
/// density is a normal f64; below that (only possible with z_rand = 0)
/// [`DirectDensity::log_p`] falls back to the exact density. The tests measure the error over
/// grids of (z*, z) and random parameters.
#[derive(Clone, Debug)]
pub struct DirectDensity {
    model: BeamModel,
    max_range: f64,
    /// `0.5 / sigma^2`.
    half_inv_var: f64,
    /// `z_hit / (sigma sqrt(2 pi))`.
    hit_scale: f64,
    /// `lambda_short`.
    lambda: f64,
    /// `z_short lambda`.
    short_scale: f64,
    /// `z_rand / max_range`.
    rand: f64,
    /// `eta` on `[0, edge]` and on `[max_range - edge, max_range]` (the latter indexed from the
    /// top), `1 / inv_step` apart.
    edge: f64,
    inv_step: f64,
    eta_low: Vec<f32>,
    eta_high: Vec<f32>,
    /// `1 / (1 - e^(-lambda z*))` at `z* = i / short_inv_step` for `short_start <= z*`; 1 beyond
    /// the table's end.
    short_start: f64,
    short_inv_step: f64,
    short_norm: Vec<f32>,
}

impl DirectDensity {
    /// The direct evaluation of `model`.
    pub fn new(model: &BeamModel) -> Self {
        let p = model.params();
        let sigma = p.sigma_hit;
        // The tables cover at most half the range each and never more than 2^16 steps.
        let edge = (ETA_EDGE_SIGMAS * sigma).min(p.max_range / 2.0);
        let step = (sigma / ETA_STEPS_PER_SIGMA).max(edge / 65_536.0);
        let points = (edge / step).ceil() as usize + 2;
        let eta_low = (0..points)
            .map(|i| model.hit_normalizer((i as f64 * step).min(p.max_range)) as f32)
            .collect();
        let eta_high = (0..points)
            .map(|i| model.hit_normalizer((p.max_range - i as f64 * step).max(0.0)) as f32)
            .collect();
        // The short normaliser differs from 1 by e^(-lambda z*): below 1e-16 past 37 / lambda.
        let lambda = p.lambda_short;
        let short_end = p.max_range.min(37.0 / lambda);
        // Linear interpolation of c(x) = 1 / (1 - e^-x) errs by h^2 c'' / 8 c, at most
        // h^2 (lambda^2 / 8 + 1 / (4 z*^2)): a step of lambda / 40 and a start 64 steps up keep
        // it under 3e-5, within the entry cap.
        let short_step = (0.025 / lambda)
            .min(short_end / 256.0)
            .max(short_end / (SHORT_TABLE_ENTRIES - 2) as f64);
        let short_norm = (0..=(short_end / short_step).ceil() as usize + 1)
            .map(|i| (1.0 / -(-lambda * i as f64 * short_step).exp_m1()) as f32)
            .collect();
        Self {
            model: *model,
            max_range: p.max_range,
            half_inv_var: 0.5 / (sigma * sigma),
            hit_scale: p.z_hit / (sigma * (2.0 * std::f64::consts::PI).sqrt()),
            lambda,
            short_scale: p.z_short * p.lambda_short,
            rand: p.z_rand / p.max_range,
            edge,
            inv_step: 1.0 / step,
            eta_low,
            eta_high,
            short_start: SHORT_TABLE_START_STEPS * short_step,
            short_inv_step: 1.0 / short_step,
            short_norm,
        }
    }

    /// `z_short lambda e^(-lambda z)` of a reading below max range: the part of the short
    /// component that does not depend on z*, computed once per reading.
    #[inline]
    pub fn short_numerator(&self, z: f32) -> f64 {
        self.short_scale * (-self.lambda * f64::from(z)).exp()
    }

    #[inline(always)]
    fn interpolate(table: &[f32], x: f64) -> f64 {
        // Through i32 (saturating, NaN to 0): a float-to-usize costs several instructions more.
        let i = ((x as i32).max(0) as usize).min(table.len() - 2);
        let t = (x - i as f64).min(1.0);
        let (a, b) = (f64::from(table[i]), f64::from(table[i + 1]));
        a + t * (b - a)
    }

    /// `eta(z*)` for `z*` in `[0, max_range]`: one comparison away from the ends.
    #[inline(always)]
    fn eta(&self, z_star: f64) -> f64 {
        let half = 0.5 * self.max_range;
        if (z_star - half).abs() <= half - self.edge {
            1.0
        } else if z_star < half {
            Self::interpolate(&self.eta_low, z_star * self.inv_step)
        } else {
            Self::interpolate(&self.eta_high, (self.max_range - z_star) * self.inv_step)
        }
    }

    /// `1 / (1 - e^(-lambda z*))` for `z* > 0`.
    #[inline(always)]
    fn short_normalizer(&self, z_star: f64) -> f64 {
        if z_star >= self.short_start {
            Self::interpolate(&self.short_norm, z_star * self.short_inv_step)
        } else {
            1.0 / one_minus_exp_neg(self.lambda * z_star, pow2_table())
        }
    }

    /// `p(z | z*)` of a reading `0 <= z < max_range` whose [`DirectDensity::short_numerator`]
    /// is `short_numerator`; `z*` is clamped to `[0, max_range]` (NaN counts as max range).
    /// The arithmetic is f64 (f32 cannot hold `max_range` itself, and at 80 m its rounding
    /// alone moves ln p by 1e-4 with a 4 cm sigma); the tables are f32.
    #[inline(always)]
    pub fn density(&self, z: f32, short_numerator: f64, z_star: f32) -> f64 {
        let z = f64::from(z);
        // min first: NaN becomes max_range, then negatives 0.
        let z_star = f64::from(z_star).min(self.max_range).max(0.0);
        let d = z - z_star;
        let hit = self.hit_scale
            * self.eta(z_star)
            * exp_nonpositive(-d * d * self.half_inv_var, pow2_table());
        // Kept where z <= z* without a branch (it would mispredict half the time); the
        // normaliser is infinite at z* = 0, where the term is not kept.
        let short = select(
            z <= z_star && z_star > 0.0,
            short_numerator * self.short_normalizer(z_star),
        );
        hit + short + self.rand
    }

    /// `ln p(z | z*)`: the log of [`DirectDensity::density`], or the exact model's where that
    /// density is not a normal f64 (only possible without a random component, far from z*).
    #[inline]
    pub fn log_p(&self, z: f32, short_numerator: f64, z_star: f32) -> f64 {
        let p = self.density(z, short_numerator, z_star);
        if p.is_normal() {
            p.ln()
        } else {
            let z_star = if z_star.is_nan() {
                self.max_range
            } else {
                f64::from(z_star)
            };
            self.model.log_density(f64::from(z), z_star)
        }
    }
}
