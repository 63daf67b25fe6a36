//! Monte Carlo localization: the motion sampler against its own variances and its density's
//! normalisation, the low-variance sampler against its expected counts, the KLD bound and normal
//! quantile against closed forms, and the filter tracking a simulated run on the built-in map
//! with every model.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::likelihood_field::{
    AmclAggregation, AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams,
};
use sensor_models::localization::{
    FilterConfig, FreeSpace, OdometryDelta, OdometryMotionModel, ParticleFilter, ResamplePolicy,
    kld_bound, low_variance_indices, normal_quantile,
};
use sensor_models::maps::{Pose2, office, wrap_angle};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, RangeScan, ScanGeometry, ScanLayout, build_caster,
};
use sensor_models::{BeamScanModel, ScanModel};

#[test]
fn the_motion_sampler_has_table_5_6s_variances() {
    let model = OdometryMotionModel {
        alpha1: 0.05,
        alpha2: 0.02,
        // Small enough that a drawn translation never turns negative (which would flip the
        // recovered direction of travel by pi).
        alpha3: 0.02,
        alpha4: 0.03,
        ..OdometryMotionModel::default()
    };
    let u = OdometryDelta {
        rot1: 0.3,
        trans: 1.0,
        rot2: -0.2,
    };
    let x = Pose2::new(1.0, 2.0, 0.5);
    let mut rng = StdRng::seed_from_u64(1);
    let n = 200_000;
    let mut sums = [[0.0; 2]; 3];
    for _ in 0..n {
        let s = model.sample(&u, &x, &mut rng);
        let hat = OdometryDelta::between(&x, &s);
        let d = [
            wrap_angle(u.rot1 - hat.rot1),
            u.trans - hat.trans,
            wrap_angle(u.rot2 - hat.rot2),
        ];
        for k in 0..3 {
            sums[k][0] += d[k];
            sums[k][1] += d[k] * d[k];
        }
    }
    let t2 = u.trans * u.trans;
    let want = [
        model.alpha1 * u.rot1 * u.rot1 + model.alpha2 * t2,
        model.alpha3 * t2 + model.alpha4 * (u.rot1 * u.rot1 + u.rot2 * u.rot2),
        model.alpha1 * u.rot2 * u.rot2 + model.alpha2 * t2,
    ];
    for k in 0..3 {
        let mean = sums[k][0] / n as f64;
        let var = sums[k][1] / n as f64 - mean * mean;
        // Standard errors: sqrt(var / n) for the mean, var sqrt(2 / n) for the variance.
        assert!(
            mean.abs() < 4.0 * (want[k] / n as f64).sqrt(),
            "{k}: mean {mean}"
        );
        assert!(
            (var - want[k]).abs() < 4.0 * want[k] * (2.0 / n as f64).sqrt(),
            "{k}: var {var} vs {}",
            want[k]
        );
    }
}

#[test]
fn the_motion_density_integrates_to_one_over_the_motion() {
    // Table 5.5's density over (rot1, trans, rot2): Monte Carlo integration over a box wide
    // enough to hold all but a negligible share of the mass.
    let model = OdometryMotionModel {
        alpha1: 0.05,
        alpha2: 0.02,
        alpha3: 0.1,
        alpha4: 0.03,
        ..OdometryMotionModel::default()
    };
    let u = OdometryDelta {
        rot1: 0.3,
        trans: 1.0,
        rot2: -0.2,
    };
    let x = Pose2::new(0.0, 0.0, 0.0);
    let mut rng = StdRng::seed_from_u64(2);
    let (r, t) = (0.9, 1.5);
    let volume = (2.0 * r) * (2.0 * t) * (2.0 * r);
    let n = 400_000;
    let mut sum = 0.0;
    for _ in 0..n {
        let hat = OdometryDelta {
            rot1: u.rot1 + rng.random_range(-r..r),
            trans: u.trans + rng.random_range(-t..t),
            rot2: u.rot2 + rng.random_range(-r..r),
        };
        if hat.trans <= 0.02 {
            continue;
        }
        sum += model.density(&hat.apply(&x), &u, &x);
    }
    let integral = sum / n as f64 * volume;
    assert!((integral - 1.0).abs() < 0.03, "{integral}");
    // Highest at the noise-free motion.
    let at = model.density(&u.apply(&x), &u, &x);
    let off = model.density(&Pose2::new(0.3, -0.8, 1.0), &u, &x);
    assert!(at > 10.0 * off);
}

#[test]
fn low_variance_resampling_draws_floor_or_ceil_of_the_expected_counts() {
    let weights = [0.05, 0.5, 0.0, 0.2, 0.25];
    let mut rng = StdRng::seed_from_u64(3);
    let n = 37;
    let mut mean = [0.0; 5];
    let trials = 2000;
    for _ in 0..trials {
        let idx = low_variance_indices(&weights, n, &mut rng);
        assert_eq!(idx.len(), n);
        for (i, w) in weights.iter().enumerate() {
            let count = idx.iter().filter(|&&k| k == i).count() as f64;
            let expected = w * n as f64;
            assert!(
                count >= expected.floor() && count <= expected.ceil(),
                "{i}: {count} vs {expected}"
            );
            mean[i] += count / trials as f64;
        }
    }
    for (i, w) in weights.iter().enumerate() {
        assert!(
            (mean[i] - w * n as f64).abs() < 0.1,
            "{i}: mean {}",
            mean[i]
        );
    }
}

#[test]
fn kld_bound_and_quantiles_match_closed_forms() {
    assert!((normal_quantile(0.99) - 2.326_347_874).abs() < 1e-6);
    assert!((normal_quantile(0.975) - 1.959_963_985).abs() < 1e-6);
    assert!(normal_quantile(0.5).abs() < 1e-9);
    assert!((normal_quantile(0.999_9) - 3.719_016_485).abs() < 1e-5);
    // Fox (2003): for large k the bound tends to the chi-square quantile / (2 eps).
    let (eps, z) = (0.05, normal_quantile(0.99));
    assert_eq!(kld_bound(1, eps, z), 1);
    let k = 100;
    let km1 = (k - 1) as f64;
    let a = 2.0 / (9.0 * km1);
    let want = km1 / (2.0 * eps) * (1.0 - a + a.sqrt() * z).powi(3);
    assert_eq!(kld_bound(k, eps, z), want.ceil() as usize);
    assert!(kld_bound(200, eps, z) > kld_bound(100, eps, z));
}

/// A run down the corridor and into a room: poses every 0.1 m, scans sampled from the beam model
/// at each, odometry with known noise.
struct SimulatedRun {
    truth: Vec<Pose2>,
    odometry: Vec<Pose2>,
    scans: Vec<RangeScan>,
}

fn simulated_run(seed: u64) -> SimulatedRun {
    let map = office();
    let caster = build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).unwrap();
    let model = BeamModel::new(BeamParams {
        sigma_hit: 0.03,
        ..BeamParams::default()
    })
    .unwrap();
    let geometry = ScanGeometry::new(ScanLayout::full_circle(180, 10.0)).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut truth = Vec::new();
    // East along the corridor from (2, 7.5), then north through the door at x = 10.
    let mut p = Pose2::new(2.0, 7.5, 0.0);
    for _ in 0..75 {
        truth.push(p);
        p = Pose2::new(p.x + 0.1, p.y, 0.0);
    }
    for k in 0..16 {
        let t = (k as f64 + 1.0) / 16.0 * std::f64::consts::FRAC_PI_2;
        truth.push(Pose2::new(
            p.x + 0.5 * t.sin(),
            p.y + 0.5 * (1.0 - t.cos()),
            t,
        ));
    }
    let last = *truth.last().unwrap();
    for k in 1..25 {
        truth.push(Pose2::new(last.x, last.y + 0.1 * k as f64, last.theta));
    }
    // Odometry: the true motions with Table 5.6 noise, integrated from the first pose.
    let noise = OdometryMotionModel {
        alpha1: 0.02,
        alpha2: 0.01,
        alpha3: 0.02,
        alpha4: 0.01,
        ..OdometryMotionModel::default()
    };
    let mut odometry = vec![truth[0]];
    for w in truth.windows(2) {
        let u = OdometryDelta::between(&w[0], &w[1]);
        let prev = *odometry.last().unwrap();
        odometry.push(noise.sample(&u, &prev, &mut rng));
    }
    let scans = truth
        .iter()
        .map(|t| model.sample_scan(caster.as_ref(), &geometry, t, &mut rng))
        .collect();
    SimulatedRun {
        truth,
        odometry,
        scans,
    }
}

fn track(run: &SimulatedRun, model: &dyn ScanModel, seed: u64) -> (f64, f64) {
    let config = FilterConfig::default()
        .with_particles(500)
        .with_update_min_d(0.2)
        .with_motion(OdometryMotionModel {
            alpha1: 0.05,
            alpha2: 0.05,
            alpha3: 0.05,
            alpha4: 0.05,
            ..OdometryMotionModel::default()
        });
    let mut filter = ParticleFilter::gaussian(
        config,
        run.truth[0],
        [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.003]],
        seed,
    )
    .unwrap();
    let beams = BeamSelection::Every(3).indices(180);
    let (mut sq, mut n, mut worst) = (0.0, 0, 0.0f64);
    for ((odom, scan), truth) in run.odometry.iter().zip(&run.scans).zip(&run.truth) {
        let report = filter.update(odom, scan, &beams, model);
        if report.updated {
            let e = filter.estimate().pose;
            let err = (e.x - truth.x).hypot(e.y - truth.y);
            sq += err * err;
            n += 1;
            worst = worst.max(err);
        }
    }
    assert!(n >= 20, "only {n} updates");
    ((sq / n as f64).sqrt(), worst)
}

#[test]
fn the_filter_tracks_a_simulated_run_with_every_model() {
    let run = simulated_run(4);
    let map = office();
    let field_params = LikelihoodFieldParams {
        z_hit: 0.9,
        z_rand: 0.1,
        sigma_hit: 0.1,
        max_range: 10.0,
        distance_cap: None,
    };
    let amcl_params = LikelihoodFieldParams {
        z_hit: 0.5,
        z_rand: 0.5,
        sigma_hit: 0.2,
        max_range: 10.0,
        distance_cap: Some(2.0),
    };
    let beam = BeamScanModel::new(
        BeamScorer::new(
            BeamModel::new(BeamParams {
                sigma_hit: 0.1,
                ..BeamParams::default()
            })
            .unwrap(),
            Evaluation::Direct,
        ),
        build_caster(
            CasterKind::PrunedCddt,
            &map.grid,
            10.0,
            CasterOptions::default(),
        )
        .unwrap(),
    );
    let models: Vec<(&str, Box<dyn ScanModel>)> = vec![
        ("beam (pcddt)", Box::new(beam)),
        (
            "likelihood field",
            Box::new(
                LikelihoodField::new(&map.grid, field_params, FieldOptions::default()).unwrap(),
            ),
        ),
        (
            "amcl cube sum",
            Box::new(AmclLikelihoodField::new(&map.grid, amcl_params).unwrap()),
        ),
        (
            "amcl product",
            Box::new(
                AmclLikelihoodField::new(&map.grid, amcl_params)
                    .unwrap()
                    .with_aggregation(AmclAggregation::Product),
            ),
        ),
    ];
    for (name, model) in &models {
        let (rmse, worst) = track(&run, model.as_ref(), 5);
        eprintln!("{name}: rmse {rmse:.3} m, worst {worst:.3} m");
        assert!(rmse < 0.15, "{name}: rmse {rmse}");
    }
}

/// The book's likelihood field on the office (z_hit 0.9, sigma 0.1 m, 10 m).
fn office_field(map: &sensor_models::maps::OfficeMap) -> LikelihoodField {
    LikelihoodField::new(
        &map.grid,
        LikelihoodFieldParams {
            z_hit: 0.9,
            z_rand: 0.1,
            sigma_hit: 0.1,
            max_range: 10.0,
            distance_cap: None,
        },
        FieldOptions::default(),
    )
    .unwrap()
}

#[test]
fn annealing_keeps_the_target_sample_size_then_ends() {
    // A global start in the office: 3000 particles uniform over the free cells. Resampling only
    // when the ESS falls under 1%, so the weights after each annealed update can be read. (That
    // annealing finds the robot is the CLI's test, on a longer drive: this one is a corridor.)
    let run = simulated_run(4);
    let map = office();
    let field = office_field(&map);
    let config = FilterConfig::default()
        .with_particles(3000)
        .with_resample(ResamplePolicy::EffectiveSampleSize(0.01))
        .with_anneal_ess(Some(0.05));
    let mut filter = ParticleFilter::uniform(config, FreeSpace::new(&map.grid), 3).unwrap();
    let beams = BeamSelection::Every(3).indices(180);
    let (mut exponents, mut checked) = (Vec::new(), 0);
    for (odom, scan) in run.odometry.iter().zip(&run.scans) {
        let before = filter.log_weights().to_vec();
        let report = filter.update(odom, scan, &beams, &field);
        if !report.updated {
            continue;
        }
        exponents.push(report.exponent);
        if report.exponent < 1.0 && !report.resampled {
            checked += 1;
            // This update's conditional ESS, from the weights before and after it:
            // N / sum(after^2 / before), both normalised.
            let sum: f64 = before
                .iter()
                .zip(filter.log_weights())
                .map(|(b, a)| (2.0 * a - b).exp())
                .sum();
            let cess = 3000.0 / sum;
            assert!(cess >= 0.05 * 3000.0 * (1.0 - 1e-9), "CESS {cess}");
        }
    }
    // The first update from a uniform cloud needs tempering; once an update needs none,
    // annealing is over for good.
    assert!(exponents[0] < 0.2, "{exponents:?}");
    assert!(
        checked >= 2,
        "{checked} annealed updates without resampling"
    );
    let end = exponents
        .iter()
        .position(|&e| e == 1.0)
        .expect("annealing ends");
    assert!(exponents[end..].iter().all(|&e| e == 1.0), "{exponents:?}");
    // Without annealing the same run's first update leaves fewer than 1% (30) effective
    // particles: the filter resamples at once.
    let mut plain =
        ParticleFilter::uniform(config.with_anneal_ess(None), FreeSpace::new(&map.grid), 3)
            .unwrap();
    let first = run
        .odometry
        .iter()
        .zip(&run.scans)
        .map(|(odom, scan)| plain.update(odom, scan, &beams, &field))
        .find(|r| r.updated)
        .unwrap();
    assert!(first.resampled && first.exponent == 1.0);
}

#[test]
fn the_filter_is_deterministic_for_a_seed() {
    let run = simulated_run(6);
    let field = office_field(&office());
    let a = track(&run, &field, 9);
    let b = track(&run, &field, 9);
    assert_eq!(a, b);
}

#[test]
fn bad_settings_are_refused_with_nav2_names() {
    let e = FilterConfig::default()
        .with_particles(0)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("min_particles"), "{e}");
    let e = FilterConfig::default()
        .with_min_particles(100)
        .with_max_particles(50)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("max_particles"), "{e}");
    let e = FilterConfig::default()
        .with_likelihood_exponent(0.0)
        .validate()
        .unwrap_err();
    assert!(e.to_string().contains("likelihood_exponent"), "{e}");
    let bad = ParticleFilter::gaussian(
        FilterConfig::default(),
        Pose2::new(0.0, 0.0, 0.0),
        [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        1,
    );
    assert!(bad.unwrap_err().to_string().contains("covariance"));
}

#[test]
fn given_normals_reproduce_the_sampler() {
    let model = OdometryMotionModel::default();
    let u = OdometryDelta {
        rot1: 0.3,
        trans: 0.8,
        rot2: -0.2,
    };
    let x = Pose2::new(1.0, 2.0, 0.5);
    let mut a = StdRng::seed_from_u64(5);
    let mut b = StdRng::seed_from_u64(5);
    let normals: [f64; 3] = std::array::from_fn(|_| {
        rand_distr::Distribution::sample(&rand_distr::StandardNormal, &mut b)
    });
    assert_eq!(
        model.sample(&u, &x, &mut a),
        model.sample_with_normals(&u, &x, normals)
    );
}

#[test]
fn annealing_can_end_once_the_cloud_has_converged() {
    // A likelihood 1 cm wide always needs tempering; the cloud starts within 0.5 m.
    let exponents = |until_converged: bool| {
        let config = FilterConfig::default()
            .with_particles(500)
            .with_anneal_ess(Some(0.05))
            .with_anneal_until_converged(until_converged);
        let start = Pose2::new(1.0, 1.0, 0.0);
        let mut filter = ParticleFilter::gaussian(
            config,
            start,
            [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.003]],
            4,
        )
        .unwrap();
        let mut out = Vec::new();
        for k in 0..4 {
            let odometry = Pose2::new(1.0 + 0.3 * k as f64, 1.0, 0.0);
            let mut score = |poses: &[Pose2], ll: &mut [f64]| {
                for (l, p) in ll.iter_mut().zip(poses) {
                    *l = -0.5 * ((p.x - odometry.x).powi(2) + (p.y - 1.0).powi(2)) / 1e-4;
                }
            };
            let report = filter.update_cloud(&odometry, &mut score);
            if report.updated {
                out.push(report.exponent);
            }
        }
        out
    };
    let plain = exponents(false);
    let ending = exponents(true);
    assert_eq!(plain.len(), 3);
    assert!(plain.iter().all(|&e| e < 1.0), "{plain:?}");
    assert!(
        ending[0] < 1.0 && ending[1..].iter().all(|&e| e == 1.0),
        "{ending:?}"
    );
}
