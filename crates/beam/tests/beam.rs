//! The beam model against independent references: numeric integration (the density integrates
//! to 1), a chi-square test of the sampler against the density, and sample-and-recover for EM.

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models_beam::{BeamModel, BeamParams, EmVariant, LearnOptions, learn};

/// Simpson's rule on [a, b] with n (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}

fn params_set() -> Vec<BeamParams> {
    vec![
        BeamParams::default(),
        BeamParams {
            z_hit: 0.6,
            z_short: 0.25,
            z_max: 0.1,
            z_rand: 0.05,
            sigma_hit: 0.5,
            lambda_short: 0.2,
            max_range: 30.0,
        },
        BeamParams {
            z_hit: 0.97,
            z_short: 0.01,
            z_max: 0.01,
            z_rand: 0.01,
            sigma_hit: 0.02,
            lambda_short: 5.0,
            max_range: 5.0,
        },
        BeamParams {
            z_hit: 0.3,
            z_short: 0.3,
            z_max: 0.2,
            z_rand: 0.2,
            sigma_hit: 2.0,
            lambda_short: 0.05,
            max_range: 12.0,
        },
    ]
}

#[test]
fn density_integrates_to_one_with_the_max_range_mass() {
    for p in params_set() {
        let model = BeamModel::new(p).unwrap();
        let z_max = p.max_range;
        for frac in [0.001, 0.05, 0.3, 0.5, 0.9, 0.999, 1.0] {
            let zs = frac * z_max;
            // Split at z* (p_short's edge and p_hit's peak): the lower piece includes z*, the
            // upper one starts just past it; the upper one ends just below max range.
            let f = |z: f64| model.density(z, zs);
            let below = simpson(f, 0.0, zs.min(z_max * (1.0 - 1e-12)), 40_000);
            let above = if zs < z_max {
                simpson(
                    f,
                    zs * (1.0 + 1e-12) + 1e-300,
                    z_max * (1.0 - 1e-12),
                    40_000,
                )
            } else {
                0.0
            };
            let total = below + above + model.density(z_max, zs);
            assert!((total - 1.0).abs() < 1e-5, "{p:?} z* = {zs}: {total}");
        }
        // At z* = 0, p_short vanishes (docs/models.md): 1 - z_short.
        let f = |z: f64| model.density(z, 0.0);
        let total = simpson(f, 0.0, z_max * (1.0 - 1e-12), 200_000) + p.z_max;
        assert!((total - (1.0 - p.z_short)).abs() < 1e-4, "{p:?}: {total}");
    }
}

#[test]
fn components_match_the_formulas() {
    let p = BeamParams::default();
    let m = BeamModel::new(p).unwrap();
    let (z, zs) = (4.9, 5.0);
    let c = m.components(z, zs);
    let gauss = (-0.5 * ((z - zs) / p.sigma_hit).powi(2)).exp()
        / (p.sigma_hit * (2.0 * std::f64::consts::PI).sqrt());
    // z* in the middle: the Gaussian's mass on [0, 10] is 1 to double precision.
    assert!((c.hit - p.z_hit * gauss).abs() < 1e-12);
    let short = p.lambda_short * (-p.lambda_short * z).exp() / (1.0 - (-p.lambda_short * zs).exp());
    assert!((c.short - p.z_short * short).abs() < 1e-12);
    assert!((c.rand - p.z_rand / p.max_range).abs() < 1e-15);
    assert_eq!(c.max, 0.0);
    // At z* = max range the Gaussian keeps half its mass: normalizer 2.
    assert!((m.hit_normalizer(p.max_range) - 2.0).abs() < 1e-12);
    assert_eq!(m.p_short(6.0, 5.0), 0.0);
    assert_eq!(m.density(-0.1, 5.0), 0.0);
    assert_eq!(m.density(f64::NAN, 5.0), 0.0);
}

#[test]
fn sampler_matches_the_density() {
    let mut rng = StdRng::seed_from_u64(99);
    for p in params_set() {
        let model = BeamModel::new(p).unwrap();
        let zs = 0.4 * p.max_range;
        let n = 200_000usize;
        let bins = 60usize;
        let width = p.max_range / bins as f64;
        let mut counts = vec![0usize; bins + 1];
        for _ in 0..n {
            let z = model.sample(zs, &mut rng);
            assert!((0.0..=p.max_range).contains(&z));
            let b = if z >= p.max_range {
                bins
            } else {
                ((z / width) as usize).min(bins - 1)
            };
            counts[b] += 1;
        }
        let mut chi2 = 0.0;
        let mut dof = 0;
        for (b, &c) in counts.iter().enumerate() {
            let prob = if b == bins {
                p.z_max
            } else {
                let (a, e) = (b as f64 * width, (b + 1) as f64 * width);
                // Split bins that contain z*, where p_short stops.
                if a < zs && zs < e {
                    simpson(|z| model.density(z, zs), a, zs, 2000)
                        + simpson(|z| model.density(z, zs), zs * (1.0 + 1e-12), e, 2000)
                } else {
                    simpson(|z| model.density(z, zs), a, e, 2000)
                }
            };
            let expected = prob * n as f64;
            if expected >= 5.0 {
                chi2 += (c as f64 - expected).powi(2) / expected;
                dof += 1;
            }
        }
        // The 0.999 quantile of chi-square with dof - 1 degrees of freedom is below
        // dof + 3.3 sqrt(2 dof) + 10 for these sizes.
        let bound = dof as f64 + 3.3 * (2.0 * dof as f64).sqrt() + 10.0;
        assert!(
            chi2 < bound,
            "{p:?}: chi2 {chi2} with {dof} bins (bound {bound})"
        );
    }
}

fn sampled_pairs(truth: BeamParams, n: usize, seed: u64) -> Vec<[f64; 2]> {
    let model = BeamModel::new(truth).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let zs = rng.random_range(0.05..1.0) * truth.max_range;
            [model.sample(zs, &mut rng), zs]
        })
        .collect()
}

#[test]
fn em_recovers_the_generating_parameters_and_the_book_variant_does_not() {
    let truth = BeamParams {
        z_hit: 0.7,
        z_short: 0.15,
        z_max: 0.05,
        z_rand: 0.1,
        sigma_hit: 0.2,
        lambda_short: 0.5,
        max_range: 10.0,
    };
    let pairs = sampled_pairs(truth, 200_000, 7);
    let start = BeamParams {
        z_hit: 0.25,
        z_short: 0.25,
        z_max: 0.25,
        z_rand: 0.25,
        sigma_hit: 1.0,
        lambda_short: 2.0,
        max_range: 10.0,
    };
    let exact = learn(&pairs, 10.0, start, LearnOptions::default()).unwrap();
    let p = exact.params;
    for (name, got, want) in [
        ("z_hit", p.z_hit, truth.z_hit),
        ("z_short", p.z_short, truth.z_short),
        ("z_max", p.z_max, truth.z_max),
        ("z_rand", p.z_rand, truth.z_rand),
    ] {
        assert!((got - want).abs() < 0.01, "{name}: {got} vs {want}");
    }
    assert!(
        (p.sigma_hit / truth.sigma_hit - 1.0).abs() < 0.05,
        "sigma {}",
        p.sigma_hit
    );
    assert!(
        (p.lambda_short / truth.lambda_short - 1.0).abs() < 0.05,
        "lambda {}",
        p.lambda_short
    );
    for w in exact.log_likelihood_trace.windows(2) {
        assert!(w[1] >= w[0] - 1e-9, "EM decreased the likelihood: {w:?}");
    }
    let book = learn(
        &pairs,
        10.0,
        start,
        LearnOptions::default().with_variant(EmVariant::Book),
    )
    .unwrap();
    let err = |q: &BeamParams| {
        (q.z_hit - truth.z_hit).abs()
            + (q.z_short - truth.z_short).abs()
            + (q.z_rand - truth.z_rand).abs()
    };
    eprintln!("exact: {:?}\nbook:  {:?}", exact.params, book.params);
    assert!(
        err(&book.params) > 0.05,
        "the book's listing is biased: {:?}",
        book.params
    );
    assert!(err(&book.params) > 5.0 * err(&exact.params));
}
