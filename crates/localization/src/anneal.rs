//! Adaptive annealing of the scan likelihood for global localization: each update's likelihood
//! is raised to the largest exponent in (0, 1] that keeps the update's (conditional) effective
//! sample size at a target share of the particles, until the first update whose whole
//! likelihood keeps it.
//!
//! Why: from a uniform start, the first scan's likelihood (60 beams, sigma 0.2 m) differs by
//! hundreds of nats between poses, so one update puts every particle on the few best of
//! thousands of scattered poses. When none of those lies near the truth (5000 particles over the
//! Intel lab's 580 m^2 of free space put 0.65 on average within 0.5 m and 17 degrees of a
//! pose), the filter then tracks a wrong place until recovery finds the right one, which
//! augmented MCL does late: w_slow learns the wrong cloud's likelihood as normal (on Intel the
//! wrong cloud scored 20-40 nats a scan below the true pose for hundreds of updates without an
//! injection). Tempering each update to a fixed effective sample size keeps many places alive
//! while the scans accumulate evidence, the
//! temperature schedule of sequential Monte Carlo samplers chosen by ESS (Jasra, Stephens,
//! Doucet and Tsagaris 2011; Zhou, Johansen and Aston 2016), with the exponents not made up to
//! one afterwards: the annealed updates are a search, not the Bayes filter, which starts at the
//! first update that no longer needs tempering (with thousands of particles spread by nav2's
//! motion noise that can be never; on the Intel log the lingering tempering helped).
//! docs/evaluation.md has the effect on the Intel log.

/// The conditional effective sample size of an update that raises the scan's likelihood to
/// `exponent` (Zhou, Johansen and Aston 2016): with `W` the normalised weights before and
/// `w = exp(exponent * log_likelihoods)`, `N (sum W w)^2 / sum W w^2`. It measures what this
/// update alone does to the cloud; with uniform weights before (resampling every update, the
/// default) it is the ordinary `(sum w)^2 / sum w^2`. NaN entries count as zero weight.
pub fn conditional_effective_sample_size(
    log_weights: &[f64],
    log_likelihoods: &[f64],
    exponent: f64,
) -> f64 {
    let scaled = |k: f64| {
        let terms = log_weights
            .iter()
            .zip(log_likelihoods)
            .map(move |(&w, &l)| {
                if l == f64::NEG_INFINITY {
                    f64::NEG_INFINITY
                } else {
                    w + k * l
                }
            });
        log_sum_exp_of(terms)
    };
    let (before, first, second) = (scaled(0.0), scaled(exponent), scaled(2.0 * exponent));
    if !(before.is_finite() && first.is_finite() && second.is_finite()) {
        return 0.0;
    }
    log_weights.len() as f64 * (2.0 * first - second - before).exp()
}

/// ln sum exp over an iterator that can be walked twice (NaN skipped).
fn log_sum_exp_of<I: Iterator<Item = f64> + Clone>(terms: I) -> f64 {
    let max = terms
        .clone()
        .filter(|a| !a.is_nan())
        .fold(f64::NEG_INFINITY, f64::max);
    if !max.is_finite() {
        return max;
    }
    max + terms
        .filter(|a| !a.is_nan())
        .map(|a| (a - max).exp())
        .sum::<f64>()
        .ln()
}

/// The smallest exponent the search goes down to (a scan counted as a millionth of one).
const MIN_EXPONENT: f64 = 1e-6;

/// The exponent for one annealed update: `full` when the likelihood tempered by `full` keeps a
/// conditional effective sample size of at least `target` times the particle count (then
/// annealing is over: the second value is true), else the largest exponent in `[1e-6, full]`
/// that keeps it, to within 0.1% (bisection on its logarithm; the CESS falls as the exponent
/// grows).
pub fn annealing_exponent(
    log_weights: &[f64],
    log_likelihoods: &[f64],
    full: f64,
    target: f64,
) -> (f64, bool) {
    let needed = target * log_weights.len() as f64;
    if conditional_effective_sample_size(log_weights, log_likelihoods, full) >= needed {
        return (full, true);
    }
    let (mut lo, mut hi) = (MIN_EXPONENT.ln(), full.ln());
    while hi - lo > 1e-3 {
        let mid = 0.5 * (lo + hi);
        if conditional_effective_sample_size(log_weights, log_likelihoods, mid.exp()) >= needed {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (lo.exp(), false)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use rand::SeedableRng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn the_cess_matches_the_definition() {
        let lw = [-1.0, -2.0, -0.5, f64::NEG_INFINITY];
        let ll = [-10.0, -3.0, -7.0, -1.0];
        let total: f64 = lw.iter().map(|w| w.exp()).sum();
        for e in [0.1f64, 0.5, 1.0] {
            let (mut s, mut s2) = (0.0, 0.0);
            for (w, l) in lw.iter().zip(&ll) {
                let (big_w, inc) = (w.exp() / total, (e * l).exp());
                s += big_w * inc;
                s2 += big_w * inc * inc;
            }
            assert_relative_eq!(
                conditional_effective_sample_size(&lw, &ll, e),
                4.0 * s * s / s2,
                max_relative = 1e-12
            );
        }
        // With uniform weights before, it is the plain ESS of the update's weights.
        let uniform = [-(4f64).ln(); 4];
        let w: Vec<f64> = ll.iter().map(|l: &f64| (0.3 * l).exp()).collect();
        let plain = w.iter().sum::<f64>().powi(2) / w.iter().map(|x| x * x).sum::<f64>();
        assert_relative_eq!(
            conditional_effective_sample_size(&uniform, &ll, 0.3),
            plain,
            max_relative = 1e-12
        );
    }

    #[test]
    fn the_exponent_is_the_largest_that_keeps_the_target() {
        // Log-likelihoods spread over hundreds of nats, as a first scan's over a uniform cloud.
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let normal = Normal::new(-300.0, 80.0).unwrap();
        let ll: Vec<f64> = (0..5000).map(|_| normal.sample(&mut rng)).collect();
        let lw = vec![-(5000f64).ln(); 5000];
        let (e, done) = annealing_exponent(&lw, &ll, 1.0, 0.05);
        assert!(!done && e < 0.1, "{e}");
        let ess = |e: f64| conditional_effective_sample_size(&lw, &ll, e);
        assert!(ess(e) >= 250.0, "{}", ess(e));
        // A brute-force scan of exponents: none 0.2% above e keeps the target.
        assert!(ess(e * 1.002) < 250.0, "{}", ess(e * 1.002));
        // A flat likelihood needs no tempering: annealing ends.
        let flat = vec![-40.0; 5000];
        assert_eq!(annealing_exponent(&lw, &flat, 1.0, 0.05), (1.0, true));
        // And a tempered filter's own exponent is the ceiling.
        assert_eq!(annealing_exponent(&lw, &flat, 0.5, 0.05), (0.5, true));
    }
}
