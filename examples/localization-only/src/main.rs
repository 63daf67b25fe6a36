//! A localization user with nothing else: Monte Carlo localization along a drive through the
//! built-in office, every scan sampled from the beam model at the true pose, the odometry
//! corrupted by Table 5.6's noise, the filter weighing particles with the model a
//! [`ModelSpec`] names (nav2's defaults for everything it leaves out).
//!
//! Depends on `sensor-models-localization` with default features off (no YAML, no images, no
//! gzip). `cargo run -p localization-only [MODEL]`, MODEL one of beam, likelihood-field, amcl,
//! amcl-prob.

use rand::SeedableRng;
use rand::rngs::StdRng;
use sensor_models_beam::{BeamModel, BeamParams};
use sensor_models_core::{BeamSelection, Pose2, ScanGeometry, ScanLayout};
use sensor_models_localization::replay::{OdometryNoise, UpdateRecord};
use sensor_models_localization::summary::RunSummary;
use sensor_models_localization::{
    FilterConfig, ModelKind, ModelSpec, OdometryDelta, ParticleFilter,
};
use sensor_models_maps::office;
use sensor_models_raycast::{CasterOptions, ExactCaster};

/// The drive: 0.2 m steps east along the office corridor.
fn drive() -> Vec<Pose2> {
    (0..60)
        .map(|i| Pose2::new(2.0 + 0.2 * i as f64, 7.0, 0.0))
        .collect()
}

/// Runs the filter with `model` along the drive; the summary of its updates.
fn track(model: ModelKind, seed: u64) -> RunSummary {
    let map = office();
    let spec = ModelSpec::new(model, 10.0);
    let built = spec
        .build(&map.grid)
        .expect("every model builds on the office");
    let truth_sensor = BeamModel::new(BeamParams {
        z_hit: 0.9,
        z_short: 0.04,
        z_max: 0.03,
        z_rand: 0.03,
        sigma_hit: 0.05,
        lambda_short: 0.5,
        max_range: 10.0,
    })
    .expect("valid parameters");
    let exact = ExactCaster::new(&map.grid, 10.0, CasterOptions::default()).expect("caster");
    let geometry = ScanGeometry::new(ScanLayout::full_circle(180, 10.0)).expect("geometry");
    let beams = BeamSelection::MaxBeams(60).indices(geometry.beam_count());
    let path = drive();
    let mut filter = ParticleFilter::gaussian(
        FilterConfig::default().with_particles(500),
        path[0],
        [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]],
        seed,
    )
    .expect("valid settings");
    let noise = OdometryNoise::default().noise;
    let mut rng = StdRng::seed_from_u64(seed + 1);
    let mut odometry = path[0];
    let mut records = Vec::new();
    for (k, truth) in path.iter().enumerate() {
        if k > 0 {
            odometry = noise.sample(
                &OdometryDelta::between(&path[k - 1], truth),
                &odometry,
                &mut rng,
            );
        }
        let scan = truth_sensor.sample_scan(&exact, &geometry, truth, &mut rng);
        let report = filter.update_with(&odometry, &scan, &beams, &built);
        if report.updated {
            records.push(UpdateRecord::new(
                k,
                k as f64,
                &filter,
                &report,
                *truth,
                0.2 * k as f64,
            ));
        }
    }
    RunSummary::of(&records, 1.0)
}

fn main() {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "likelihood-field".into());
    let model = match ModelKind::from_name(&name) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("localization-only: {e}");
            std::process::exit(2);
        }
    };
    let s = track(model, 3);
    println!(
        "{}: {} updates, position RMSE {:.3} m, {} over 1 m off, {:.2} ms per update",
        model.name(),
        s.updates,
        s.position_rmse_m,
        s.divergences,
        s.ms_per_update()
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_model_tracks_the_office_drive() {
        for model in ModelKind::ALL {
            let s = track(model, 3);
            assert!(s.updates >= 25, "{model:?}: {} updates", s.updates);
            assert_eq!(s.divergences, 0, "{model:?}");
            assert!(s.position_rmse_m < 0.3, "{model:?}: {}", s.position_rmse_m);
        }
    }
}
