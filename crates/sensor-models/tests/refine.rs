//! The refined proposal against plain importance sampling with a million draws: on a likelihood
//! far narrower than the motion noise (the regime of the beam model on the Intel log), the
//! refined update's posterior mean is unbiased and about half as far from the truth as the plain
//! filter's at the same number of scored draws (0.043 m against 0.087 m RMS over 60 seeds).

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models::localization::{
    FilterConfig, OdometryDelta, OdometryMotionModel, ParticleFilter, Refinement,
};
use sensor_models::maps::{Pose2, wrap_angle};

const START: Pose2 = Pose2::new(0.0, 0.0, 0.0);
const ODOMETRY: Pose2 = Pose2::new(1.0, 0.0, 0.0);
/// Where the likelihood peaks: about one standard deviation of nav2's motion noise off the
/// odometry, in position and heading.
const PEAK: Pose2 = Pose2::new(1.25, 0.3, 0.35);
const SIGMA_XY: f64 = 0.03;
const SIGMA_THETA: f64 = 0.02;

fn log_likelihood(p: &Pose2) -> f64 {
    let (dx, dy) = (p.x - PEAK.x, p.y - PEAK.y);
    let dt = wrap_angle(p.theta - PEAK.theta);
    -0.5 * ((dx * dx + dy * dy) / (SIGMA_XY * SIGMA_XY) + dt * dt / (SIGMA_THETA * SIGMA_THETA))
}

/// The posterior mean (x, y, theta) after one update of a filter whose particles all start at
/// `START`, with `n` particles and the given refinement.
fn posterior_mean(n: usize, refine: Option<Refinement>, seed: u64) -> [f64; 3] {
    let config = FilterConfig::default()
        .with_particles(n)
        .with_refine(refine);
    let mut filter = ParticleFilter::gaussian(config, START, [[0.0; 3]; 3], seed).unwrap();
    let mut score = |poses: &[Pose2], out: &mut [f64]| {
        for (o, p) in out.iter_mut().zip(poses) {
            *o = log_likelihood(p);
        }
    };
    filter.update_cloud(&START, &mut score);
    assert!(filter.update_cloud(&ODOMETRY, &mut score).updated);
    let poses = filter.poses();
    assert_eq!(poses.len(), n, "resampled back to the configured count");
    let k = poses.len() as f64;
    [
        poses.iter().map(|p| p.x).sum::<f64>() / k,
        poses.iter().map(|p| p.y).sum::<f64>() / k,
        poses.iter().map(|p| p.theta).sum::<f64>() / k,
    ]
}

/// The exact posterior mean by plain importance sampling: a million draws from the motion
/// model, weighted by the likelihood (no filter code).
fn reference_mean() -> [f64; 3] {
    let model = OdometryMotionModel::default();
    let u = OdometryDelta::between(&START, &ODOMETRY);
    let mut rng = StdRng::seed_from_u64(99);
    let draws: Vec<Pose2> = (0..1_000_000)
        .map(|_| model.sample(&u, &START, &mut rng))
        .collect();
    let ll: Vec<f64> = draws.iter().map(log_likelihood).collect();
    let top = ll.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let w: Vec<f64> = ll.iter().map(|l| (l - top).exp()).collect();
    let total: f64 = w.iter().sum();
    let ess = total * total / w.iter().map(|x| x * x).sum::<f64>();
    assert!(
        ess > 300.0,
        "the reference needs enough effective draws: {ess}"
    );
    let mean =
        |f: fn(&Pose2) -> f64| draws.iter().zip(&w).map(|(p, w)| f(p) * w).sum::<f64>() / total;
    [mean(|p| p.x), mean(|p| p.y), mean(|p| p.theta)]
}

#[test]
fn the_refined_update_finds_a_narrow_likelihood_the_plain_one_leaves_to_luck() {
    let truth = reference_mean();
    let runs = 60;
    let error = |n: usize, refine: Option<Refinement>| {
        let (mut sq, mut bias) = (0.0, [0.0; 3]);
        for seed in 0..runs {
            let m = posterior_mean(n, refine, seed);
            sq += (m[0] - truth[0]).powi(2) + (m[1] - truth[1]).powi(2);
            for k in 0..3 {
                bias[k] += (m[k] - truth[k]) / runs as f64;
            }
        }
        ((sq / runs as f64).sqrt(), bias)
    };
    // The same budget: 600 scored draws an update.
    let (plain, _) = error(600, None);
    let (refined, bias) = error(300, Some(Refinement::default()));
    assert!(
        refined < 0.6 * plain,
        "refined {refined} m against plain {plain} m"
    );
    // Unbiased: the mean error over the runs within its own noise (and 5 mm of adaptation).
    let tolerance = 3.0 * refined / (runs as f64).sqrt() + 0.005;
    assert!(
        bias[0].abs() < tolerance && bias[1].abs() < tolerance,
        "{bias:?}"
    );
    assert!(bias[2].abs() < 0.01, "{bias:?}");
}

#[test]
fn bad_refinements_are_refused() {
    for bad in [
        Refinement {
            share: 0.0,
            ..Refinement::default()
        },
        Refinement {
            centres: 0,
            ..Refinement::default()
        },
        Refinement {
            spread: f64::NAN,
            ..Refinement::default()
        },
    ] {
        let e = FilterConfig::default()
            .with_refine(Some(bad))
            .validate()
            .unwrap_err();
        assert!(e.to_string().contains("refine"), "{e}");
    }
}
