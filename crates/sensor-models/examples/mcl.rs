//! Monte Carlo localization on the built-in office map: a robot drives along the corridor and
//! into a room, scans are sampled from the beam model at its true poses, and a particle filter
//! (odometry motion with noise, low-variance resampling) tracks it with each scan model.
//!
//! `cargo run --release --example mcl` (from `crates/sensor-models`, or with `-p sensor-models`).

use rand::rngs::StdRng;
use rand::{Rng, RngExt, SeedableRng};
use rand_distr::{Distribution, Normal};
use sensor_models::beam::{BeamModel, BeamParams, BeamScorer, Evaluation};
use sensor_models::likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
use sensor_models::maps::{Pose2, office};
use sensor_models::raycast::{
    BeamSelection, CasterKind, CasterOptions, ScanGeometry, ScanLayout, build_caster,
};
use sensor_models::{
    BeamScanModel, ScanModel, add_log_likelihoods, effective_sample_size, normalize_log_weights,
};

/// The scan models the example runs.
#[derive(Clone, Copy, Debug)]
pub enum Model {
    /// The beam model over the pruned CDDT.
    Beam,
    /// The likelihood field.
    LikelihoodField,
}

/// The true path: along the corridor, then north through a door into the meeting room.
fn path() -> Vec<Pose2> {
    let mut poses = Vec::new();
    for i in 0..40 {
        poses.push(Pose2::new(2.0 + 0.2 * i as f64, 7.5, 0.0));
    }
    for i in 0..15 {
        poses.push(Pose2::new(
            10.0,
            7.5 + 0.2 * i as f64,
            std::f64::consts::FRAC_PI_2,
        ));
    }
    poses
}

fn low_variance_resample<R: Rng>(
    particles: &[Pose2],
    log_weights: &[f64],
    rng: &mut R,
) -> Vec<Pose2> {
    let n = particles.len();
    let step = 1.0 / n as f64;
    let mut u = rng.random_range(0.0..step);
    let mut cumulative = log_weights[0].exp();
    let mut i = 0;
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        while u > cumulative && i + 1 < n {
            i += 1;
            cumulative += log_weights[i].exp();
        }
        out.push(particles[i]);
        u += step;
    }
    out
}

/// Runs the filter; returns the position error of the weighted mean at each step.
pub fn run(model: Model, particles: usize, seed: u64) -> Vec<f64> {
    let map = office();
    let mut rng = StdRng::seed_from_u64(seed);
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -std::f64::consts::PI,
        angle_increment: std::f64::consts::TAU / 360.0,
        beam_count: 360,
        range_min: 0.05,
        range_max: 10.0,
        sensor_pose: Pose2::new(0.1, 0.0, 0.0),
    })
    .expect("a valid geometry");
    let beams = BeamSelection::Every(6).indices(360);
    let beam_params = BeamParams {
        z_hit: 0.8,
        z_short: 0.1,
        z_max: 0.05,
        z_rand: 0.05,
        sigma_hit: 0.1,
        lambda_short: 0.5,
        max_range: 10.0,
    };
    let simulator = BeamModel::new(beam_params).expect("valid parameters");
    let exact =
        build_caster(CasterKind::Dda, &map.grid, 10.0, CasterOptions::default()).expect("caster");
    let scan_model: Box<dyn ScanModel> = match model {
        Model::Beam => Box::new(BeamScanModel {
            scorer: BeamScorer::new(
                BeamModel::new(BeamParams {
                    sigma_hit: 0.2,
                    ..beam_params
                })
                .expect("valid"),
                Evaluation::Table,
            ),
            caster: build_caster(
                CasterKind::PrunedCddt,
                &map.grid,
                10.0,
                CasterOptions::default(),
            )
            .expect("caster"),
        }),
        Model::LikelihoodField => Box::new(
            LikelihoodField::new(
                &map.grid,
                LikelihoodFieldParams {
                    z_hit: 0.9,
                    z_rand: 0.1,
                    sigma_hit: 0.2,
                    max_range: 10.0,
                    distance_cap: None,
                },
                FieldOptions::default(),
            )
            .expect("valid parameters"),
        ),
    };
    let truth = path();
    let n01 = Normal::new(0.0, 1.0).expect("valid");
    // The initial belief: a guess 0.7 m and 0.15 rad off the truth, spread 1 m and 0.3 rad.
    let guess = Pose2::new(truth[0].x + 0.6, truth[0].y - 0.35, truth[0].theta + 0.15);
    let mut cloud: Vec<Pose2> = (0..particles)
        .map(|_| {
            Pose2::new(
                guess.x + 1.0 * n01.sample(&mut rng),
                guess.y + 1.0 * n01.sample(&mut rng),
                guess.theta + 0.3 * n01.sample(&mut rng),
            )
        })
        .collect();
    let mut log_weights = vec![-(particles as f64).ln(); particles];
    let mut lls = vec![0.0; particles];
    let mut errors = Vec::new();
    for (k, pose) in truth.iter().enumerate() {
        if k > 0 {
            // Odometry: the true motion in the previous pose's frame, applied with noise.
            let delta = truth[k - 1].inverse() * *pose;
            for p in cloud.iter_mut() {
                let noisy = Pose2::new(
                    delta.x
                        + 0.05 * n01.sample(&mut rng)
                        + 0.1 * delta.x.abs() * n01.sample(&mut rng),
                    delta.y + 0.05 * n01.sample(&mut rng),
                    delta.theta + 0.03 * n01.sample(&mut rng),
                );
                *p = *p * noisy;
            }
        }
        let scan = simulator.sample_scan(exact.as_ref(), &geometry, pose, &mut rng);
        scan_model.scan_log_likelihoods(&scan, &beams, &cloud, &mut lls);
        // Tempered: the 60 beams are not independent.
        add_log_likelihoods(&mut log_weights, &lls, 0.3);
        normalize_log_weights(&mut log_weights);
        let (mut mx, mut my) = (0.0, 0.0);
        for (p, w) in cloud.iter().zip(&log_weights) {
            mx += w.exp() * p.x;
            my += w.exp() * p.y;
        }
        errors.push((mx - pose.x).hypot(my - pose.y));
        if effective_sample_size(&log_weights) < particles as f64 / 2.0 {
            cloud = low_variance_resample(&cloud, &log_weights, &mut rng);
            log_weights.fill(-(particles as f64).ln());
        }
    }
    errors
}

#[allow(dead_code)]
fn main() {
    for model in [Model::Beam, Model::LikelihoodField] {
        let started = std::time::Instant::now();
        let errors = run(model, 1000, 7);
        let last = errors.last().copied().unwrap_or(f64::NAN);
        println!(
            "{model:?}: initial guess 0.70 m off, error {:.2} m after the first scan, {:.3} m after {} scans ({:.2} s)",
            errors[0],
            last,
            errors.len(),
            started.elapsed().as_secs_f64()
        );
    }
}
