//! Range-only and bearing-only sensors against independent checks: densities integrate to 1
//! (numeric integration), Jacobians match finite differences, the pose samplers reproduce
//! their measurement (Monte Carlo), and the robust fit recovers the parameters that generated
//! the residuals.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models_features::{BearingOnlyModel, RangeOnlyModel, RangeOnlyParams, learn_range_only};
use sensor_models_maps::{Landmark, Pose2, wrap_angle};

const BEACON: Landmark = Landmark {
    id: 3,
    x: 4.0,
    y: -2.5,
    signature: 0.0,
};

fn range_model() -> RangeOnlyModel {
    RangeOnlyModel::new(
        RangeOnlyParams {
            sigma_range: 0.4,
            bias: 2.8,
            outlier: 0.1,
            max_range: 60.0,
        },
        Pose2::new(0.2, -0.1, 0.3),
    )
    .unwrap()
}

#[test]
fn the_range_only_density_integrates_to_one() {
    let m = range_model();
    let pose = Pose2::new(-1.0, 2.0, 0.7);
    // Trapezoids on a fine grid over the Gaussian's support and the uniform's.
    let (lo, hi, n) = (-5.0, 60.0, 650_000);
    let h = (hi - lo) / n as f64;
    let mut sum = 0.0;
    for k in 0..=n {
        let z = lo + k as f64 * h;
        let w = if k == 0 || k == n { 0.5 } else { 1.0 };
        sum += w * m.log_likelihood(z, &pose, &BEACON).exp();
    }
    assert!((sum * h - 1.0).abs() < 1e-4, "{}", sum * h);
}

#[test]
fn the_bearing_only_density_integrates_to_one_over_the_circle() {
    let m = BearingOnlyModel::new(0.05, Pose2::new(0.1, 0.0, -0.2)).unwrap();
    let pose = Pose2::new(1.0, 1.0, 2.5);
    let n = 200_000;
    let h = std::f64::consts::TAU / n as f64;
    let sum: f64 = (0..n)
        .map(|k| {
            let z = -std::f64::consts::PI + (k as f64 + 0.5) * h;
            m.log_likelihood(z, &pose, &BEACON).exp()
        })
        .sum();
    assert!((sum * h - 1.0).abs() < 1e-9, "{}", sum * h);
}

#[test]
fn jacobians_match_finite_differences() {
    let r = range_model();
    let b = BearingOnlyModel::new(0.02, Pose2::new(0.2, -0.1, 0.3)).unwrap();
    let eps = 1e-6;
    for pose in [
        Pose2::new(-1.0, 2.0, 0.7),
        Pose2::new(3.0, 3.0, -2.9),
        Pose2::new(0.5, -4.0, 1.6),
    ] {
        let jr = r.jacobian_pose(&pose, &BEACON);
        let jb = b.jacobian_pose(&pose, &BEACON);
        for k in 0..3 {
            let mut d = [0.0; 3];
            d[k] = eps;
            let plus = Pose2::new(pose.x + d[0], pose.y + d[1], pose.theta + d[2]);
            let minus = Pose2::new(pose.x - d[0], pose.y - d[1], pose.theta - d[2]);
            let fr = (r.expected(&plus, &BEACON) - r.expected(&minus, &BEACON)) / (2.0 * eps);
            let fb =
                wrap_angle(b.expected(&plus, &BEACON) - b.expected(&minus, &BEACON)) / (2.0 * eps);
            assert!((fr - jr[k]).abs() < 1e-6, "range d/d{k}: {fr} vs {}", jr[k]);
            assert!(
                (fb - jb[k]).abs() < 1e-6,
                "bearing d/d{k}: {fb} vs {}",
                jb[k]
            );
        }
    }
}

#[test]
fn range_only_poses_lie_on_the_circle_the_reading_defines() {
    let m = range_model();
    let mut rng = StdRng::seed_from_u64(2);
    let z = 10.0;
    let n = 20_000;
    let d: Vec<f64> = (0..n)
        .map(|_| {
            let p = m.sample_pose(z, &BEACON, &mut rng);
            m.expected(&p, &BEACON)
        })
        .collect();
    let mean = d.iter().sum::<f64>() / n as f64;
    let sd = (d.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    // The unbiased range is z - bias = 7.2 m, spread by sigma 0.4 m.
    assert!((mean - 7.2).abs() < 4.0 * 0.4 / (n as f64).sqrt(), "{mean}");
    assert!((sd - 0.4).abs() < 0.02, "{sd}");
}

#[test]
fn bearing_only_poses_see_the_landmark_at_the_bearing() {
    let m = BearingOnlyModel::new(0.03, Pose2::new(0.2, 0.0, 0.1)).unwrap();
    let mut rng = StdRng::seed_from_u64(3);
    let z = 0.6;
    let n = 20_000;
    let (mut sum, mut sum2) = (0.0, 0.0);
    for _ in 0..n {
        let p = m.sample_pose(z, &BEACON, 1.0, 8.0, &mut rng);
        let e = wrap_angle(m.expected(&p, &BEACON) - z);
        sum += e;
        sum2 += e * e;
        let s = p.compose(&Pose2::new(0.2, 0.0, 0.1));
        let d = (BEACON.x - s.x).hypot(BEACON.y - s.y);
        assert!((1.0 - 1e-9..=8.0 + 1e-9).contains(&d), "{d}");
    }
    let mean = sum / n as f64;
    let sd = (sum2 / n as f64 - mean * mean).sqrt();
    assert!(mean.abs() < 4.0 * 0.03 / (n as f64).sqrt(), "{mean}");
    assert!((sd - 0.03).abs() < 0.0015, "{sd}");
}

#[test]
fn the_robust_fit_recovers_bias_spread_and_outliers() {
    let mut rng = StdRng::seed_from_u64(4);
    let noise = Normal::new(2.8, 0.5).unwrap();
    let residuals: Vec<f64> = (0..40_000)
        .map(|_| {
            if rng.random_range(0.0..1.0) < 0.15 {
                rng.random_range(-5.0..30.0)
            } else {
                noise.sample(&mut rng)
            }
        })
        .collect();
    let fit = learn_range_only(&residuals).unwrap();
    assert!((fit.bias - 2.8).abs() < 0.02, "{fit:?}");
    assert!((fit.sigma_range - 0.5).abs() < 0.02, "{fit:?}");
    // The uniform over the data's span also holds the outliers that fall under the Gaussian.
    assert!((fit.outlier - 0.15).abs() < 0.02, "{fit:?}");
    // A plain mean and standard deviation would be dragged far off by the outliers.
    let mean = residuals.iter().sum::<f64>() / residuals.len() as f64;
    assert!((mean - 2.8).abs() > 0.5);
    assert!(learn_range_only(&[1.0; 5]).is_err());
    assert!(learn_range_only(&[1.0; 50]).is_err());
}

#[test]
fn range_and_bearing_association_finds_the_beacons_that_answered() {
    let beacons: Vec<Landmark> = [(0.0, 0.0), (30.0, 0.0), (0.0, 30.0), (30.0, 30.0)]
        .iter()
        .enumerate()
        .map(|(id, &(x, y))| Landmark {
            id: id as u32,
            x,
            y,
            signature: 0.0,
        })
        .collect();
    let ranges = RangeOnlyModel::new(
        RangeOnlyParams {
            sigma_range: 0.3,
            bias: 1.0,
            outlier: 0.0,
            max_range: 100.0,
        },
        Pose2::IDENTITY,
    )
    .unwrap();
    let bearings = BearingOnlyModel::new(0.02, Pose2::IDENTITY).unwrap();
    let mut rng = StdRng::seed_from_u64(9);
    let rn = Normal::new(0.0, 0.3).unwrap();
    let bn = Normal::new(0.0, 0.02).unwrap();
    let cov = nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(0.04, 0.04, 0.001));
    let (mut right_r, mut right_b, mut total) = (0, 0, 0);
    for _ in 0..200 {
        let pose = Pose2::new(
            rng.random_range(5.0..12.0),
            rng.random_range(5.0..12.0),
            rng.random_range(-3.0..3.0),
        );
        let z_r: Vec<f64> = beacons
            .iter()
            .map(|b| ranges.expected(&pose, b) + 1.0 + rn.sample(&mut rng))
            .collect();
        let z_b: Vec<f64> = beacons
            .iter()
            .map(|b| wrap_angle(bearings.expected(&pose, b) + bn.sample(&mut rng)))
            .collect();
        let got_r = ranges.associate(&beacons, &pose, &cov, &z_r, 0.99);
        let got_b = bearings.associate(&beacons, &pose, &cov, &z_b, 0.99);
        for (k, b) in beacons.iter().enumerate() {
            total += 1;
            right_r += usize::from(got_r[k] == Some(b.id));
            right_b += usize::from(got_b[k] == Some(b.id));
        }
    }
    // The robot stays nearer the first beacon than the others, and the bearings are tens of
    // degrees apart: almost every reading finds its own beacon (the 99% gate loses about 1%).
    assert!(right_r as f64 > 0.9 * total as f64, "{right_r} of {total}");
    assert!(right_b as f64 > 0.97 * total as f64, "{right_b} of {total}");
    // Without the bias the ranges fall outside their gate far more often.
    let unbiased = RangeOnlyModel::new(
        RangeOnlyParams {
            bias: 0.0,
            ..*ranges.params()
        },
        Pose2::IDENTITY,
    )
    .unwrap();
    let z: Vec<f64> = beacons
        .iter()
        .map(|b| ranges.expected(&Pose2::new(8.0, 8.0, 0.0), b) + 1.0)
        .collect();
    let got = unbiased.associate(&beacons, &Pose2::new(8.0, 8.0, 0.0), &cov, &z, 0.99);
    assert!(got.iter().filter(|g| g.is_none()).count() >= 2, "{got:?}");
}
