//! Chi-square quantiles for gates: [`chi_square_quantile`].

/// The regularized lower incomplete gamma function P(a, x), by its series (x < a + 1) or its
/// continued fraction (Numerical Recipes' split), to about 1e-14.
fn gamma_p(a: f64, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let ln_gamma_a = ln_gamma(a);
    if x < a + 1.0 {
        let (mut sum, mut term, mut n) = (1.0 / a, 1.0 / a, a);
        for _ in 0..1000 {
            n += 1.0;
            term *= x / n;
            sum += term;
            if term.abs() < sum.abs() * 1e-16 {
                break;
            }
        }
        (sum.ln() - x + a * x.ln() - ln_gamma_a).exp()
    } else {
        // Lentz's continued fraction for Q(a, x).
        let tiny = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / tiny;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..1000 {
            let an = -(i as f64) * (i as f64 - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < tiny {
                d = tiny;
            }
            c = b + an / c;
            if c.abs() < tiny {
                c = tiny;
            }
            d = 1.0 / d;
            let delta = d * c;
            h *= delta;
            if (delta - 1.0).abs() < 1e-16 {
                break;
            }
        }
        1.0 - (-x + a * x.ln() - ln_gamma_a).exp() * h
    }
}

/// ln Gamma(a) by Lanczos' approximation (g = 7, n = 9), accurate to about 1e-15 for a > 0.
fn ln_gamma(a: f64) -> f64 {
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let x = a - 1.0;
    let mut s = C[0];
    for (i, &c) in C.iter().enumerate().skip(1) {
        s += c / (x + i as f64);
    }
    let t = x + 7.5;
    0.5 * (2.0 * std::f64::consts::PI).ln() + (x + 0.5) * t.ln() - t + s.ln()
}

/// The chi-square CDF with `dof` degrees of freedom.
pub fn chi_square_cdf(x: f64, dof: usize) -> f64 {
    gamma_p(dof as f64 / 2.0, x / 2.0)
}

/// The `p` quantile of the chi-square distribution with `dof` degrees of freedom (e.g. the 95%
/// gate for a 3-D innovation is `chi_square_quantile(0.95, 3)` = 7.815), by bisection on the CDF.
///
/// ```
/// let g = sensor_models_features::chi_square_quantile(0.95, 3);
/// assert!((g - 7.814727903).abs() < 1e-6);
/// ```
pub fn chi_square_quantile(p: f64, dof: usize) -> f64 {
    if !(p > 0.0 && p < 1.0) || dof == 0 {
        return f64::NAN;
    }
    let (mut lo, mut hi) = (0.0, (dof as f64 + 10.0 * (2.0 * dof as f64).sqrt() + 50.0));
    while chi_square_cdf(hi, dof) < p {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if chi_square_cdf(mid, dof) < p {
            lo = mid
        } else {
            hi = mid
        }
        if hi - lo < 1e-12 * hi {
            break;
        }
    }
    0.5 * (lo + hi)
}

/// The joint gates `chi2_q(p, 3k)` for k pairings, for a search that asks for them at every
/// node: exact (bisection on the CDF) up to 99 degrees of freedom, cached; beyond, the
/// Wilson-Hilferty approximation `k (1 - 2/(9k) + z sqrt(2/(9k)))^3` (relative error below 1e-4
/// there; the normal quantile z computed once, exactly).
#[derive(Clone, Debug)]
pub(crate) struct JointGates {
    exact: Vec<f64>,
    z: f64,
}

impl JointGates {
    const EXACT_PAIRS: usize = 33;

    pub(crate) fn new(p: f64) -> Self {
        let exact = (0..=Self::EXACT_PAIRS)
            .map(|k| chi_square_quantile(p, 3 * k.max(1)))
            .collect();
        // Phi^-1(p)^2 is the chi-square(1) quantile of 2p - 1 (p > 1/2).
        let z = if p > 0.5 {
            chi_square_quantile(2.0 * p - 1.0, 1).sqrt()
        } else {
            -chi_square_quantile(1.0 - 2.0 * p, 1).sqrt()
        };
        Self { exact, z }
    }

    /// The gate for a hypothesis of `pairs` pairings (3 degrees of freedom each).
    #[inline]
    pub(crate) fn gate(&self, pairs: usize) -> f64 {
        if let Some(&g) = self.exact.get(pairs) {
            return g;
        }
        let k = 3.0 * pairs as f64;
        let c = 2.0 / (9.0 * k);
        k * (1.0 - c + self.z * c.sqrt()).powi(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_gates_agree_with_the_exact_quantiles() {
        for p in [0.9, 0.95, 0.99] {
            let gates = JointGates::new(p);
            for pairs in [1, 5, 33, 34, 50, 200, 700] {
                let exact = chi_square_quantile(p, 3 * pairs);
                let fast = gates.gate(pairs);
                assert!(
                    (fast - exact).abs() <= 1e-4 * exact,
                    "{p} {pairs}: {fast} vs {exact}"
                );
            }
        }
    }
}
