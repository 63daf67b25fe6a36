//! The default evaluation ([`DirectDensity`]) against the exact f64 density of Table 6.1: under
//! 1e-4 nats a beam on dense (z*, z) grids, for typical, learned-looking and random parameters,
//! at the ends of the range where the hit normaliser matters, and through the scorer.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models_beam::{BeamModel, BeamParams, BeamScorer, DirectDensity, Evaluation};
use sensor_models_maps::{Pose2, office};
use sensor_models_raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, ScanGeometry, ScanLayout, build_caster,
};

const TOLERANCE: f64 = 1e-4;

/// The largest |direct - exact| over readings and expected ranges that are f32 values (what
/// scans and casters give), with z*'s on a grid denser than the normaliser tables and near both
/// ends.
fn worst_error(params: BeamParams, rng: &mut StdRng) -> (f64, f32, f32) {
    let model = BeamModel::new(params).unwrap();
    let direct = DirectDensity::new(&model);
    let max = params.max_range;
    let s = params.sigma_hit;
    let mut z_stars: Vec<f64> = (0..2000).map(|_| rng.random_range(0.0..max)).collect();
    for k in 0..400 {
        // Within 10 sigma of either end, where eta(z*) is interpolated.
        let offset = (k as f64 / 400.0 * 10.0 * s).min(max);
        z_stars.push(offset);
        z_stars.push(max - offset);
    }
    z_stars.extend([0.0, max, -1.0, 2.0 * max, f64::NAN]);
    let mut worst = (0.0, 0.0, 0.0);
    for &zs in &z_stars {
        let zs = zs as f32;
        let mut readings: Vec<f64> = (0..40).map(|_| rng.random_range(0.0..max)).collect();
        // Around the peak, the short component's edge at z*, and the ends.
        for k in -40..=40 {
            readings.push(f64::from(zs) + k as f64 * 0.1 * s);
        }
        readings.extend([0.0, 1e-6, max * (1.0 - 1e-6)]);
        for z in readings {
            let z = z as f32;
            if !(z >= 0.0 && f64::from(z) < max) {
                continue;
            }
            let exact_zs = if zs.is_nan() { max } else { f64::from(zs) };
            let exact = model.log_density(f64::from(z), exact_zs);
            let got = direct.log_p(z, direct.short_numerator(z), zs);
            let err = if exact == got {
                0.0
            } else {
                (got - exact).abs()
            };
            assert!(!err.is_nan(), "NaN at z {z}, z* {zs} for {params:?}");
            if err > worst.0 {
                worst = (err, z, zs);
            }
        }
    }
    worst
}

#[test]
fn direct_matches_the_exact_density_for_typical_parameters() {
    let mut rng = StdRng::seed_from_u64(11);
    let sets = [
        BeamParams::default(),
        // nav2's defaults renormalized, 30 m.
        BeamParams {
            z_hit: 0.5,
            z_short: 0.05,
            z_max: 0.05,
            z_rand: 0.5,
            sigma_hit: 0.2,
            lambda_short: 0.1,
            max_range: 30.0,
        }
        .renormalized(),
        // Learned on a CARMEN log: small sigma, long range, strong short component.
        BeamParams {
            z_hit: 0.62,
            z_short: 0.3,
            z_max: 0.03,
            z_rand: 0.05,
            sigma_hit: 0.04,
            lambda_short: 0.08,
            max_range: 81.83,
        },
        // No random component at all: densities far below f32's range occur.
        BeamParams {
            z_hit: 0.9,
            z_short: 0.0,
            z_max: 0.1,
            z_rand: 0.0,
            sigma_hit: 0.05,
            lambda_short: 1.0,
            max_range: 10.0,
        },
    ];
    for params in sets {
        let (err, z, zs) = worst_error(params, &mut rng);
        eprintln!("{params:?}: worst {err:.2e} at z {z}, z* {zs}");
        assert!(err < TOLERANCE, "{err} at z {z}, z* {zs} for {params:?}");
    }
}

#[test]
fn direct_matches_the_exact_density_for_random_parameters() {
    let mut rng = StdRng::seed_from_u64(12);
    for _ in 0..60 {
        let mut w: [f64; 4] = std::array::from_fn(|_| rng.random_range(0.0..1.0));
        w[0] += 0.05;
        let sum: f64 = w.iter().sum();
        let max_range = 10f64.powf(rng.random_range(-0.5..2.0));
        let params = BeamParams {
            z_hit: w[0] / sum,
            z_short: w[1] / sum,
            z_max: w[2] / sum,
            z_rand: w[3] / sum,
            sigma_hit: max_range * 10f64.powf(rng.random_range(-3.5..-0.5)),
            lambda_short: 10f64.powf(rng.random_range(-2.0..1.5)),
            max_range,
        };
        let (err, z, zs) = worst_error(params, &mut rng);
        assert!(err < TOLERANCE, "{err} at z {z}, z* {zs} for {params:?}");
    }
}

#[test]
fn the_default_scorer_is_direct_and_within_tolerance_of_exact_on_whole_scans() {
    assert_eq!(Evaluation::default(), Evaluation::Direct);
    let map = office();
    let caster = build_caster(
        CasterKind::RayMarching,
        &map.grid,
        10.0,
        CasterOptions::default(),
    )
    .unwrap();
    let model = BeamModel::new(BeamParams::default()).unwrap();
    let direct = BeamScorer::new(model, Evaluation::default());
    let exact = BeamScorer::new(model, Evaluation::Exact);
    let geometry = ScanGeometry::new(ScanLayout::full_circle(360, 10.0)).unwrap();
    let truth = Pose2::new(6.5, 7.5, 0.3);
    let mut rng = StdRng::seed_from_u64(13);
    let mut expected = vec![0.0f32; 360];
    let all = BeamSelection::All.indices(360);
    caster.expected_scan(&truth, &geometry, &all, &mut expected);
    let ranges: Vec<f32> = expected
        .iter()
        .map(|&zs| model.sample(f64::from(zs), &mut rng) as f32)
        .collect();
    let scan = RangeScan::new(geometry, ranges).unwrap();
    let poses: Vec<Pose2> = (0..200)
        .map(|_| {
            Pose2::new(
                truth.x + rng.random_range(-0.5..0.5),
                truth.y + rng.random_range(-0.5..0.5),
                truth.theta + rng.random_range(-0.3..0.3),
            )
        })
        .collect();
    let mut a = vec![0.0; poses.len()];
    let mut b = vec![0.0; poses.len()];
    direct.scan_log_likelihoods(caster.as_ref(), &scan, &all, &poses, &mut a);
    exact.scan_log_likelihoods(caster.as_ref(), &scan, &all, &poses, &mut b);
    for (x, y) in a.iter().zip(&b) {
        assert!(
            (x - y).abs() < 360.0 * TOLERANCE,
            "scan: direct {x}, exact {y}"
        );
    }
}

#[test]
fn direct_scans_without_a_random_component_agree_with_exact_even_far_off() {
    // With z_rand = z_short = 0 a beam far from z* has a density that underflows f64: the
    // chunked product must fall back beam by beam and agree with the exact scorer (-inf where
    // it is -inf).
    let map = office();
    let caster = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let params = BeamParams {
        z_hit: 0.9,
        z_short: 0.0,
        z_max: 0.1,
        z_rand: 0.0,
        sigma_hit: 0.02,
        lambda_short: 1.0,
        max_range: 10.0,
    };
    let model = BeamModel::new(params).unwrap();
    let direct = BeamScorer::new(model, Evaluation::Direct);
    let exact = BeamScorer::new(model, Evaluation::Exact);
    let geometry = ScanGeometry::new(ScanLayout::full_circle(90, 10.0)).unwrap();
    let all = BeamSelection::All.indices(90);
    let mut expected = vec![0.0f32; 90];
    caster.expected_scan(&Pose2::new(6.5, 7.5, 0.0), &geometry, &all, &mut expected);
    let scan = RangeScan::new(geometry, expected).unwrap();
    let mut finite = 0;
    for dx in [0.0, 0.01, 0.05, 0.3, 2.0] {
        let pose = Pose2::new(6.5 + dx, 7.5, 0.0);
        let a = direct.scan_log_likelihood(caster.as_ref(), &scan, &all, &pose);
        let b = exact.scan_log_likelihood(caster.as_ref(), &scan, &all, &pose);
        if b.is_finite() {
            finite += 1;
            assert!((a - b).abs() < 90.0 * TOLERANCE, "dx {dx}: {a} vs {b}");
        } else {
            assert_eq!(a, b, "dx {dx}");
        }
    }
    assert!(finite >= 2, "the test should cover finite scores too");
}
