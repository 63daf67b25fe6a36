//! The rotation centre learned from logged poses, by sample and recover: a differential drive
//! simulated by integrating wheel speeds, its laser a known distance ahead of (or behind) the
//! axle, the logged laser poses jittered as a SLAM correction leaves them.

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::localization::estimate_rotation_centre;
use sensor_models::maps::Pose2;

/// The laser's logged poses along a drive of `steps` logged intervals: in each, the robot
/// either turns on the spot or drives with a turn rate that changes within the interval (so
/// the path between two logged poses is not one arc), integrated in 50 substeps; positions
/// jittered by `jitter` metres, headings by a tenth of that in radians.
fn logged_path(offset: f64, steps: usize, jitter: f64, seed: u64) -> Vec<Pose2> {
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let (mut x, mut y, mut theta) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut out = Vec::with_capacity(steps + 1);
    let log = |x: f64, y: f64, theta: f64, rng: &mut StdRng| {
        Pose2::new(
            x + offset * theta.cos() + jitter * noise.sample(rng),
            y + offset * theta.sin() + jitter * noise.sample(rng),
            theta + 0.1 * jitter * noise.sample(rng),
        )
    };
    out.push(log(x, y, theta, &mut rng));
    for _ in 0..steps {
        let in_place = rng.random_bool(0.4);
        let v = if in_place {
            0.0
        } else {
            rng.random_range(-0.2..1.0)
        };
        let (w0, w1) = (rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0));
        for s in 0..50 {
            let f = (s as f64 + 0.5) / 50.0;
            let w = w0 + (w1 - w0) * f;
            let (dt_v, dt_w) = (v / 50.0, w / 50.0);
            x += dt_v * (theta + 0.5 * dt_w).cos();
            y += dt_v * (theta + 0.5 * dt_w).sin();
            theta += dt_w;
        }
        out.push(log(x, y, theta, &mut rng));
    }
    out
}

#[test]
fn turns_on_the_spot_without_noise_give_the_offset_exactly() {
    let poses: Vec<Pose2> = [0.0, 0.4, -0.3, 1.2, 2.9, -2.5]
        .iter()
        .map(|&t: &f64| Pose2::new(3.0 - 0.07 * t.cos(), -1.0 - 0.07 * t.sin(), t))
        .collect();
    let e = estimate_rotation_centre(&poses).unwrap();
    assert!((e.offset + 0.07).abs() < 1e-12, "{e:?}");
    assert!(e.lateral_rms_after < 1e-12 && e.lateral_rms_before > 0.01);
    assert_eq!(e.steps, 5);
}

#[test]
fn sample_and_recover_the_offset_ahead_and_behind() {
    for (offset, seed) in [(0.085, 1), (-0.04, 2), (0.0, 3), (0.3, 4)] {
        let poses = logged_path(offset, 600, 0.01, seed);
        let e = estimate_rotation_centre(&poses).unwrap();
        assert!(
            (e.offset - offset).abs() < 4.0 * e.standard_error + 0.002,
            "offset {offset}: {e:?}"
        );
        assert!(e.standard_error < 0.005, "{e:?}");
        assert!(e.lateral_rms_after <= e.lateral_rms_before, "{e:?}");
    }
}

#[test]
fn the_standard_error_is_honest_over_repeated_logs() {
    // Exact arcs (a constant turn rate in each interval: the model's own assumption) so that
    // the residual is the jitter alone; the share of logs whose estimate lies within two
    // standard errors of the truth is then about 95%.
    let within = (0..200)
        .filter(|&seed| {
            let poses = logged_path_arcs(0.1, 80, 0.02, 1000 + seed);
            let e = estimate_rotation_centre(&poses).unwrap();
            (e.offset - 0.1).abs() < 2.0 * e.standard_error
        })
        .count();
    assert!((176..=199).contains(&within), "{within} of 200 within 2 se");
}

/// As [`logged_path`], with a constant turn rate in each interval (exact arcs).
fn logged_path_arcs(offset: f64, steps: usize, jitter: f64, seed: u64) -> Vec<Pose2> {
    let mut rng = StdRng::seed_from_u64(seed);
    let noise = Normal::new(0.0, 1.0).unwrap();
    let (mut x, mut y, mut theta) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut out = Vec::with_capacity(steps + 1);
    for i in 0..=steps {
        if i > 0 {
            let v: f64 = rng.random_range(0.0..1.0);
            let w: f64 = rng.random_range(-1.0..1.0);
            x += v * (theta + 0.5 * w).cos();
            y += v * (theta + 0.5 * w).sin();
            theta += w;
        }
        out.push(Pose2::new(
            x + offset * theta.cos() + jitter * noise.sample(&mut rng),
            y + offset * theta.sin() + jitter * noise.sample(&mut rng),
            theta,
        ));
    }
    out
}

#[test]
fn a_path_that_never_turns_says_nothing() {
    let straight: Vec<Pose2> = (0..10)
        .map(|i| Pose2::new(0.5 * i as f64, 1.0, 0.0))
        .collect();
    assert!(estimate_rotation_centre(&straight).is_none());
    assert!(estimate_rotation_centre(&[Pose2::new(0.0, 0.0, 0.0)]).is_none());
    assert!(estimate_rotation_centre(&[]).is_none());
}
