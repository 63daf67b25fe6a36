//! `POST /api/localize`: Monte Carlo localization on a simulated drive through the office (the
//! corridor west to east, a quarter turn, south into a room), every scan sampled from the beam
//! model and the odometry corrupted by Table 5.6's noise, both seeded. The answer is the whole
//! run as frames (truth, odometry, estimate, a subsample of the particles) for the page to
//! step through or play.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use rand::SeedableRng;
use serde::Deserialize;
use serde_json::{Value, json};

use sensor_models::beam::{BeamModel, BeamParams};
use sensor_models::core::{Pose2, ScanGeometry, ScanLayout};
use sensor_models::localization::replay::{OdometryNoise, UpdateRecord};
use sensor_models::localization::{
    FilterConfig, FilterModel, FreeSpace, GLOBAL_ANNEAL_ESS, ModelKind, ModelSpec, OdometryDelta,
    ParticleFilter,
};
use sensor_models::raycast::{BeamSelection, CasterKind};

use crate::App;
use crate::api::{blocking, parse};
use crate::error::{ApiError, check_count};
use crate::limits;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LocalizeRequest {
    #[serde(default = "default_model")]
    model: String,
    #[serde(default = "default_particles")]
    particles: usize,
    /// `tracking` (a Gaussian around the first pose) or `global` (uniform, annealed).
    #[serde(default = "default_init")]
    init: String,
    #[serde(default)]
    seed: u64,
}

fn default_model() -> String {
    "likelihood-field".into()
}

fn default_particles() -> usize {
    1000
}

fn default_init() -> String {
    "tracking".into()
}

/// The drive: 0.15 m steps along the corridor, a quarter turn on the spot, south into the room.
pub fn office_drive() -> Vec<Pose2> {
    let mut path: Vec<Pose2> = (0..107)
        .map(|i| Pose2::new(1.5 + 0.15 * i as f64, 7.0, 0.0))
        .collect();
    let end = path[path.len() - 1];
    for i in 1..=10 {
        let theta = -(i as f64) / 10.0 * std::f64::consts::FRAC_PI_2;
        path.push(Pose2::new(end.x, end.y, theta));
    }
    let turned = path[path.len() - 1];
    for i in 1..=25 {
        path.push(Pose2::new(
            turned.x,
            turned.y - 0.15 * i as f64,
            turned.theta,
        ));
    }
    path
}

/// The simulated sensor: 181 beams over 270 degrees, 10 m, the beam model's mixture.
const TRUE_BEAM: BeamParams = BeamParams {
    z_hit: 0.8,
    z_short: 0.1,
    z_max: 0.05,
    z_rand: 0.05,
    sigma_hit: 0.05,
    lambda_short: 0.5,
    max_range: 10.0,
};

/// `POST /api/localize`: `{model: likelihood-field|amcl-prob|beam, particles, init:
/// tracking|global, seed}` -> `{frames: [{truth, odometry, estimate, updated, particles}],
/// path}` (the office only).
pub async fn localize(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: LocalizeRequest = parse(&body)?;
    if !app.is_office() {
        return Err(ApiError::bad(
            "the localization panel drives through the built-in office: run serve without --map",
        ));
    }
    blocking(move || run(&app, &r)).await
}

/// The filter's model: the spec's defaults (nav2's) at the simulated sensor's range, the beam
/// model over the app's cached caster.
fn filter_model<'a>(app: &'a App, name: &str) -> Result<FilterModel<'a>, ApiError> {
    let refuse = || {
        ApiError::bad(format!(
            "model = {name:?}: expected likelihood-field, amcl-prob or beam"
        ))
    };
    let kind = ModelKind::from_name(name).map_err(|_| refuse())?;
    let spec = ModelSpec::new(kind, TRUE_BEAM.max_range);
    let grid = app.grid();
    match kind {
        ModelKind::Beam => {
            spec.build_with_caster(grid, Box::new(app.caster(spec.caster, spec.max_range)?))
        }
        ModelKind::LikelihoodField | ModelKind::AmclProb => spec.build(grid),
        _ => return Err(refuse()),
    }
    .map_err(|e| ApiError::bad(e.to_string()))
}

/// The filter at the drive's start: `tracking` (a Gaussian around it) or `global` (uniform
/// over the free cells, annealed).
fn initial_filter(
    app: &App,
    r: &LocalizeRequest,
    start: Pose2,
) -> Result<ParticleFilter, ApiError> {
    let particles = check_count("particles", r.particles, 10, limits::PARTICLES)?;
    let config = FilterConfig::default()
        .with_particles(particles)
        .with_update_min_d(0.2)
        .with_update_min_a(0.2);
    match r.init.as_str() {
        "tracking" => ParticleFilter::gaussian(
            config,
            start,
            [[0.04, 0.0, 0.0], [0.0, 0.04, 0.0], [0.0, 0.0, 0.01]],
            r.seed,
        ),
        "global" => ParticleFilter::uniform(
            config.with_anneal_ess(Some(GLOBAL_ANNEAL_ESS)),
            FreeSpace::new(app.grid()),
            r.seed,
        ),
        other => {
            return Err(ApiError::bad(format!(
                "init = {other:?}: expected tracking or global"
            )));
        }
    }
    .map_err(|e| ApiError::bad(e.to_string()))
}

/// At most about `max` of `poses`, evenly strided, as `[x, y, theta]`.
pub fn subsample(poses: &[Pose2], max: usize) -> Vec<[f64; 3]> {
    let stride = poses.len().div_ceil(max).max(1);
    poses
        .iter()
        .step_by(stride)
        .map(|p| [p.x, p.y, p.theta])
        .collect()
}

/// One frame of the answer: the poses, and a subsample of the particles.
fn frame(
    truth: &Pose2,
    odometry: &Pose2,
    record: &UpdateRecord,
    updated: bool,
    poses: &[Pose2],
) -> Value {
    let cloud = subsample(poses, limits::PARTICLES_PER_FRAME);
    let e = record.estimate;
    json!({
        "truth": [truth.x, truth.y, truth.theta],
        "odometry": [odometry.x, odometry.y, odometry.theta],
        "estimate": [e.x, e.y, e.theta],
        "error_m": record.error,
        "updated": updated,
        "particles": cloud,
        "particle_count": poses.len(),
    })
}

fn run(app: &App, r: &LocalizeRequest) -> Result<Json<Value>, ApiError> {
    let exact = app.caster(CasterKind::Dda, 10.0)?;
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: -135f64.to_radians(),
        angle_increment: 1.5f64.to_radians(),
        beam_count: 181,
        range_min: 0.0,
        range_max: 10.0,
        sensor_pose: Pose2::IDENTITY,
    })
    .map_err(|e| ApiError::bad(e.to_string()))?;
    let truth_model = BeamModel::new(TRUE_BEAM).map_err(|e| ApiError::bad(e.to_string()))?;
    let model = filter_model(app, &r.model)?;
    let path = office_drive();
    let mut filter = initial_filter(app, r, path[0])?;
    // The simulated odometry's noise: the replay's default, without its drift.
    let noise = OdometryNoise::default().noise;
    let mut rng = rand::rngs::StdRng::seed_from_u64(r.seed.wrapping_add(17));
    let beams = BeamSelection::Every(3).indices(geometry.beam_count());
    let mut odometry = path[0];
    let mut frames = Vec::with_capacity(path.len());
    for (k, truth) in path.iter().enumerate() {
        if k > 0 {
            let u = OdometryDelta::between(&path[k - 1], truth);
            odometry = noise.sample(&u, &odometry, &mut rng);
        }
        let scan = truth_model.sample_scan(exact.as_ref(), &geometry, truth, &mut rng);
        let report = filter.update_with(&odometry, &scan, &beams, &model);
        let record = UpdateRecord::new(k, k as f64, &filter, &report, *truth, 0.0);
        frames.push(frame(
            truth,
            &odometry,
            &record,
            report.updated,
            filter.poses(),
        ));
    }
    Ok(Json(json!({
        "model": r.model,
        "init": r.init,
        "frames": frames,
        "path": path.iter().map(|p| [p.x, p.y, p.theta]).collect::<Vec<_>>(),
    })))
}
