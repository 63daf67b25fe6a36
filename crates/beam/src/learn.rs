//! Learning the beam model's parameters by EM (Table 6.2, done right): [`learn`].

use crate::density::{BeamModel, phi_cdf, phi_pdf};
use crate::error::BeamError;
use crate::params::BeamParams;

/// Which E-step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EmVariant {
    /// True EM: each component's responsibility includes its current mixing weight, and the
    /// M-step accounts for the truncation of p_hit and p_short.
    #[default]
    Exact,
    /// The book's listing (Table 6.2) as printed: responsibilities without the mixing weights,
    /// sigma and lambda by the untruncated formulas. Biased; kept to show the bias
    /// (docs/models.md).
    Book,
}

/// Options of the EM iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct LearnOptions {
    /// The E-step.
    pub variant: EmVariant,
    /// Stop when the mean log-likelihood per pair changes by less than this.
    pub tolerance: f64,
    /// Stop after this many iterations.
    pub max_iterations: usize,
}

impl Default for LearnOptions {
    fn default() -> Self {
        Self {
            variant: EmVariant::Exact,
            tolerance: 1e-9,
            max_iterations: 300,
        }
    }
}

/// What EM found.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    /// The learned parameters.
    pub params: BeamParams,
    /// Iterations run.
    pub iterations: usize,
    /// Mean log-likelihood per pair after each iteration (under the mixed measure: densities
    /// for readings below max range, probabilities for max-range readings).
    pub log_likelihood_trace: Vec<f64>,
    /// Pairs used.
    pub pairs: usize,
}

/// The documented starting points of [`learn_from_pairs`]: the weights 0.7 / 0.1 / 0.1 / 0.1,
/// and each of sigma_hit 0.05 m, 1% of max range (at least 0.05 m) and 0.5 m crossed with
/// lambda_short 0.1 and 1 per metre.
pub fn default_starts(max_range: f64) -> Vec<BeamParams> {
    let mut starts = Vec::new();
    for sigma_hit in [0.05, (max_range / 100.0).max(0.05), 0.5] {
        for lambda_short in [0.1, 1.0] {
            starts.push(BeamParams {
                z_hit: 0.7,
                z_short: 0.1,
                z_max: 0.1,
                z_rand: 0.1,
                sigma_hit: sigma_hit.min(max_range / 2.0),
                lambda_short,
                max_range,
            });
        }
    }
    starts
}

/// EM from every [`default_starts`] point, keeping the result of highest final log-likelihood:
/// the one entry point the CLI's `beam learn` and `evaluate` share, so that the same pairs give
/// the same answer whichever command learns them.
///
/// # Errors
/// As [`learn`].
pub fn learn_from_pairs(
    pairs: &[[f64; 2]],
    max_range: f64,
    options: LearnOptions,
) -> Result<Learned, BeamError> {
    let starts = default_starts(max_range);
    // The starts are independent: on rayon's pool with the `parallel` feature. The best is
    // chosen in the starts' order either way, so the answer does not depend on the threads.
    #[cfg(feature = "parallel")]
    let runs: Vec<Result<Learned, BeamError>> = {
        use rayon::prelude::*;
        starts
            .par_iter()
            .map(|&start| learn(pairs, max_range, start, options))
            .collect()
    };
    #[cfg(not(feature = "parallel"))]
    let runs: Vec<Result<Learned, BeamError>> = starts
        .iter()
        .map(|&start| learn(pairs, max_range, start, options))
        .collect();
    let mut best: Option<Learned> = None;
    for learned in runs {
        let learned = learned?;
        let ll = learned.final_log_likelihood();
        if best.as_ref().is_none_or(|b| ll > b.final_log_likelihood()) {
            best = Some(learned);
        }
    }
    best.ok_or(BeamError::TooFewPairs {
        needed: 20,
        found: pairs.len(),
    })
}

impl Learned {
    /// The mean log-likelihood per pair at the end (`-inf` before any iteration).
    pub fn final_log_likelihood(&self) -> f64 {
        self.log_likelihood_trace
            .last()
            .copied()
            .unwrap_or(f64::NEG_INFINITY)
    }
}

/// EM over pairs `(z, z*)` for a sensor of range `max_range`, from `start` (whose weights,
/// sigma_hit and lambda_short seed the iteration).
///
/// E-step (exact variant): for a reading below max range, the responsibilities of hit, short and
/// rand are `z_k p_k(z | z*)` normalized; a reading at or beyond max range belongs to the
/// max-range event alone (the continuous components put no mass there). M-step: each weight is
/// its mean responsibility; lambda_short solves its exact likelihood equation
/// `sum r (1/l - z - z* / (e^(l z*) - 1)) = 0` (safeguarded Newton); sigma_hit solves
/// `sigma^2 = sum r (z - z*)^2 / sum r (1 + (a phi(a) - b phi(b)) / (Phi(b) - Phi(a)))`,
/// `a = -z*/sigma`, `b = (max - z*)/sigma`, by fixed-point iteration (the truncated Gaussian's
/// likelihood equation).
///
/// # Errors
/// Fewer than 20 usable pairs ([`BeamError::TooFewPairs`](crate::BeamError::TooFewPairs)), a `max_range` that is not finite and > 0, or a starting point out of range.
pub fn learn(
    pairs: &[[f64; 2]],
    max_range: f64,
    start: BeamParams,
    options: LearnOptions,
) -> Result<Learned, BeamError> {
    let data: Vec<[f64; 2]> = pairs
        .iter()
        .copied()
        .filter(|[z, zs]| z.is_finite() && zs.is_finite() && *z >= 0.0)
        .map(|[z, zs]| [z.min(max_range), zs.clamp(0.0, max_range)])
        .collect();
    if data.len() < 20 {
        return Err(BeamError::TooFewPairs {
            needed: 20,
            found: data.len(),
        });
    }
    let mut params = BeamParams { max_range, ..start }.renormalized();
    params.validate()?;
    let n = data.len() as f64;
    let mut trace = Vec::new();
    let mut iterations = 0;
    let mut r_hit = vec![0.0; data.len()];
    let mut r_short = vec![0.0; data.len()];
    for _ in 0..options.max_iterations {
        iterations += 1;
        let model = BeamModel::new(params)?;
        let (mut s_hit, mut s_short, mut s_max, mut s_rand, mut ll) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, &[z, zs]) in data.iter().enumerate() {
            if z >= max_range {
                s_max += 1.0;
                r_hit[i] = 0.0;
                r_short[i] = 0.0;
                ll += params.z_max.max(f64::MIN_POSITIVE).ln();
                continue;
            }
            let (h, s, r) = match options.variant {
                EmVariant::Exact => {
                    let c = model.components(z, zs);
                    ll += c.total().max(f64::MIN_POSITIVE).ln();
                    (c.hit, c.short, c.rand)
                }
                EmVariant::Book => {
                    ll += model.density(z, zs).max(f64::MIN_POSITIVE).ln();
                    (model.p_hit(z, zs), model.p_short(z, zs), 1.0 / max_range)
                }
            };
            let total = h + s + r;
            let (h, s, r) = if total > 0.0 {
                (h / total, s / total, r / total)
            } else {
                (0.0, 0.0, 1.0)
            };
            r_hit[i] = h;
            r_short[i] = s;
            s_hit += h;
            s_short += s;
            s_rand += r;
        }
        trace.push(ll / n);
        params.z_hit = s_hit / n;
        params.z_short = s_short / n;
        params.z_max = s_max / n;
        params.z_rand = s_rand / n;
        match options.variant {
            EmVariant::Exact => {
                params.sigma_hit = truncated_sigma(&data, &r_hit, params.sigma_hit, max_range);
                params.lambda_short = truncated_lambda(&data, &r_short, params.lambda_short);
            }
            EmVariant::Book => {
                let (mut num, mut den, mut sz) = (0.0, 0.0, 0.0);
                for (i, &[z, zs]) in data.iter().enumerate() {
                    num += r_hit[i] * (z - zs) * (z - zs);
                    den += r_hit[i];
                    sz += r_short[i] * z;
                }
                if den > 0.0 {
                    params.sigma_hit = (num / den).sqrt().max(1e-6);
                }
                if sz > 0.0 {
                    params.lambda_short = s_short / sz;
                }
            }
        }
        params = params.renormalized();
        if let [.., prev, last] = trace[..]
            && (last - prev).abs() < options.tolerance
        {
            break;
        }
    }
    params.validate()?;
    Ok(Learned {
        params,
        iterations,
        log_likelihood_trace: trace,
        pairs: data.len(),
    })
}

/// The truncated Gaussian's M-step for sigma: a few fixed-point steps from the current value.
fn truncated_sigma(data: &[[f64; 2]], r: &[f64], sigma: f64, max_range: f64) -> f64 {
    let mut s = sigma;
    for _ in 0..5 {
        let (mut num, mut den) = (0.0, 0.0);
        for (&[z, zs], &w) in data.iter().zip(r) {
            if w <= 0.0 {
                continue;
            }
            let a = -zs / s;
            let b = (max_range - zs) / s;
            let mass = phi_cdf(b) - phi_cdf(a);
            let correction = if mass > 0.0 {
                (a * phi_pdf(a) - b * phi_pdf(b)) / mass
            } else {
                0.0
            };
            num += w * (z - zs) * (z - zs);
            den += w * (1.0 + correction);
        }
        if !(num > 0.0 && den > 0.0) {
            return s;
        }
        let next = (num / den).sqrt().max(1e-6);
        let done = (next - s).abs() < 1e-10 * s;
        s = next;
        if done {
            break;
        }
    }
    s
}

/// `x^2 e^x / (e^x - 1)^2 - 1 = (x / (2 sinh(x/2)))^2 - 1` for `x >= 0`, without the
/// cancellation of the direct form near 0 or its overflow for large x.
fn slope_term(x: f64) -> f64 {
    if x < 1e-2 {
        let x2 = x * x;
        -x2 / 12.0 + x2 * x2 / 240.0
    } else {
        let r = 0.5 * x / (0.5 * x).sinh();
        r * r - 1.0
    }
}

/// The truncated exponential's M-step for lambda: the maximiser of
/// `sum r (ln l - l z - ln(1 - e^(-l z*)))`, the root of
/// `g(l) = sum r (1/l - z - z* / (e^(l z*) - 1))` (decreasing in l), by Newton steps kept inside
/// a bracket in [1e-6, 1e4]; a start already at the root is returned as it is.
fn truncated_lambda(data: &[[f64; 2]], r: &[f64], lambda: f64) -> f64 {
    let g = |l: f64| -> (f64, f64, f64) {
        let (mut value, mut slope, mut scale) = (0.0, 0.0, 0.0);
        for (&[z, zs], &w) in data.iter().zip(r) {
            if w <= 0.0 || zs <= 0.0 {
                continue;
            }
            let x = l * zs;
            let e = x.exp_m1(); // e^(l z*) - 1
            value += w * (1.0 / l - z - zs / e);
            slope += w * slope_term(x) / (l * l);
            scale += w * (1.0 / l + z);
        }
        (value, slope, scale)
    };
    // g > 0 below the root, < 0 above. Bracket it.
    let (mut lo, mut hi) = (1e-6, 1e4);
    if g(lo).0 <= 0.0 {
        return lo;
    }
    if g(hi).0 >= 0.0 {
        return hi;
    }
    let mut l = lambda.clamp(lo, hi);
    for _ in 0..200 {
        let (v, d, scale) = g(l);
        // Converged where g vanishes relative to the size of its terms: return this l, the one
        // g was evaluated at (not the next step).
        if v.abs() <= 1e-12 * scale {
            return l;
        }
        if v > 0.0 {
            lo = l
        } else {
            hi = l
        }
        if hi - lo <= 1e-13 * hi {
            break;
        }
        let newton = l - v / d;
        l = if d < 0.0 && newton > lo && newton < hi {
            newton
        } else {
            0.5 * (lo + hi)
        };
    }
    0.5 * (lo + hi)
}

/// The `(z, z*)` pairs of scans taken at known poses: `z*` from `caster` for every beam, `z` the
/// reading (a max-range reading as `max_range`); invalid readings are left out. Feed them to
/// [`learn`].
pub fn pairs_from_scans(
    caster: &dyn sensor_models_raycast::RangeCaster,
    scans: &[(sensor_models_maps::Pose2, sensor_models_raycast::RangeScan)],
    max_range: f64,
) -> Vec<[f64; 2]> {
    use sensor_models_raycast::{BeamSelection, Reading};
    let mut pairs = Vec::new();
    for (pose, scan) in scans {
        let g = scan.geometry();
        let beams = BeamSelection::All.indices(g.beam_count());
        let mut expected = vec![0.0f32; beams.len()];
        caster.expected_scan(pose, g, &beams, &mut expected);
        for (&k, &zs) in beams.iter().zip(&expected) {
            let z = match scan.reading(k) {
                Reading::Valid(z) => f64::from(z).min(max_range),
                Reading::MaxRange => max_range,
                Reading::Invalid => continue,
            };
            pairs.push([z, f64::from(zs).min(max_range)]);
        }
    }
    pairs
}

sensor_models_core::option_setters!(LearnOptions {
    with_variant => variant: EmVariant,
    with_tolerance => tolerance: f64,
    with_max_iterations => max_iterations: usize,
});

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The M-step's objective for lambda, maximised by brute force: a fine log grid, then golden
    /// section around the best point.
    fn brute_force_lambda(data: &[[f64; 2]], r: &[f64]) -> f64 {
        let f = |l: f64| -> f64 {
            data.iter()
                .zip(r)
                .filter(|(p, w)| **w > 0.0 && p[1] > 0.0)
                .map(|(&[z, zs], &w)| w * (l.ln() - l * z - (-(-l * zs).exp_m1()).ln()))
                .sum()
        };
        let grid: Vec<f64> = (0..=4000)
            .map(|i| 1e-6 * 1e10f64.powf(i as f64 / 4000.0))
            .collect();
        let best = (0..grid.len())
            .max_by(|&a, &b| f(grid[a]).total_cmp(&f(grid[b])))
            .unwrap();
        let (mut a, mut b) = (
            grid[best.saturating_sub(1)],
            grid[(best + 1).min(grid.len() - 1)],
        );
        let phi = (5f64.sqrt() - 1.0) / 2.0;
        for _ in 0..200 {
            let (c, d) = (b - phi * (b - a), a + phi * (b - a));
            if f(c) > f(d) { b = d } else { a = c }
        }
        0.5 * (a + b)
    }

    #[test]
    fn the_lambda_solver_finds_the_maximum_wherever_it_starts() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(9);
        for (true_lambda, spread) in [(0.0763, 80.0), (1.0, 10.0), (5.0, 8.0), (0.01, 30.0)] {
            // Short readings: truncated exponential below z*, drawn by inversion.
            let data: Vec<[f64; 2]> = (0..4000)
                .map(|_| {
                    let zs: f64 = rng.random_range(0.5..spread);
                    let u: f64 = rng.random_range(0.0..1.0);
                    let z = -(1.0 - u * (1.0 - (-true_lambda * zs).exp())).ln() / true_lambda;
                    [z, zs]
                })
                .collect();
            let r: Vec<f64> = (0..data.len())
                .map(|i| 0.2 + 0.8 * ((i % 7) as f64 / 6.0))
                .collect();
            let want = brute_force_lambda(&data, &r);
            for start in [1e-6, want, want * (1.0 + 1e-12), 0.5, 5000.0, 1e4] {
                let got = truncated_lambda(&data, &r, start);
                assert!(
                    (got - want).abs() <= 1e-6 * want,
                    "lambda {true_lambda}, start {start}: {got} vs brute force {want}"
                );
            }
        }
    }

    #[test]
    fn learning_from_the_documented_starts_keeps_the_best_and_recovers_the_truth() {
        let truth = BeamParams {
            z_hit: 0.7,
            z_short: 0.15,
            z_max: 0.05,
            z_rand: 0.1,
            sigma_hit: 0.08,
            lambda_short: 0.5,
            max_range: 20.0,
        };
        let model = crate::BeamModel::new(truth).unwrap();
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let pairs: Vec<[f64; 2]> = (0..40_000)
            .map(|i| {
                let z_star = 1.0 + 17.0 * (i as f64 / 40_000.0);
                [model.sample(z_star, &mut rng), z_star]
            })
            .collect();
        let best = learn_from_pairs(&pairs, 20.0, LearnOptions::default()).unwrap();
        for start in default_starts(20.0) {
            let one = learn(&pairs, 20.0, start, LearnOptions::default()).unwrap();
            assert!(best.final_log_likelihood() >= one.final_log_likelihood() - 1e-12);
        }
        let p = best.params;
        assert!((p.z_hit - truth.z_hit).abs() < 0.02, "{p:?}");
        assert!((p.sigma_hit - truth.sigma_hit).abs() < 0.01, "{p:?}");
        assert!((p.lambda_short - truth.lambda_short).abs() < 0.1, "{p:?}");
    }
}
