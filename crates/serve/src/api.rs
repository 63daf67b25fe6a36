//! The page, `GET /api/info`, `POST /api/beam/density`, `POST /api/scan`, and what every
//! handler shares. Each handler parses its body, checks it against [`crate::limits`], runs
//! the library on the blocking pool and answers with plain numbers for the page to draw.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use axum::http::header;
use axum::response::{Html, IntoResponse};
use rand::SeedableRng;
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::{Value, json};

use sensor_models::beam::{BeamModel, BeamParams};
use sensor_models::core::{Pose2, ScanGeometry, ScanLayout};
use sensor_models::localization::ModelKind;
use sensor_models::localization::spec::defaults;
use sensor_models::raycast::{BeamSelection, CasterKind};

use crate::App;
use crate::error::{ApiError, check_count, check_range};
use crate::limits;

/// The page.
pub async fn page() -> Html<&'static str> {
    Html(include_str!("page.html"))
}

/// Any other route.
pub async fn not_found() -> ApiError {
    ApiError::NotFound("no such route (GET / is the page, GET /api/info the API)".into())
}

/// The map picture.
pub async fn map_png(State(app): State<Arc<App>>) -> impl IntoResponse {
    ([(header::CONTENT_TYPE, "image/png")], app.map_png.clone())
}

/// Parses a JSON body, refusing unknown fields with serde's one line.
pub fn parse<T: DeserializeOwned>(body: &[u8]) -> Result<T, ApiError> {
    serde_json::from_slice(body).map_err(|e| ApiError::bad(format!("request body: {e}")))
}

/// Runs `f` on the blocking pool (the heavy requests must not stall the other connections).
pub async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| ApiError::bad(format!("the request failed: {e}")))?
}

pub fn caster_kind(name: &str) -> Result<CasterKind, ApiError> {
    name.parse::<CasterKind>()
        .map_err(|e| ApiError::bad(format!("method: {e}")))
}

/// A finite pose on the map, or a 400 naming `field`.
pub fn pose_on_map(app: &App, field: &str, p: [f64; 3]) -> Result<Pose2, ApiError> {
    let pose = Pose2::new(p[0], p[1], p[2]);
    if !(p.iter().all(|v| v.is_finite())) || app.grid.state_at_world(pose.x, pose.y).is_none() {
        return Err(ApiError::bad(format!(
            "{field} = [{}, {}, {}]: not a finite pose on the map",
            p[0], p[1], p[2]
        )));
    }
    Ok(pose)
}

pub fn beam_model(params: BeamParams) -> Result<BeamModel, ApiError> {
    check_range("params.max_range", params.max_range, 0.1, limits::MAX_RANGE)?;
    BeamModel::new(params).map_err(|e| ApiError::bad(format!("params: {e}")))
}

/// `GET /api/info`.
pub async fn info(State(app): State<Arc<App>>) -> Json<Value> {
    let g = app.grid.geometry();
    let landmarks: Vec<Value> = app
        .landmarks
        .iter()
        .map(|l| json!({"id": l.id, "x": l.x, "y": l.y, "signature": l.signature}))
        .collect();
    let casters: Vec<&str> = CasterKind::ALL.iter().map(|k| k.name()).collect();
    Json(json!({
        "map": {
            "width": g.width(), "height": g.height(), "resolution": g.resolution(),
            "origin": [g.origin().x, g.origin().y, g.origin().theta],
        },
        "office": app.is_office,
        "landmarks": landmarks,
        "casters": casters,
        "heatmap_models": ModelKind::ALL.iter().map(|m| m.name()).chain(["landmarks"]).collect::<Vec<_>>(),
        "association_methods": ["ml", "nn", "gnn", "jcbb"],
        "player": app.played_log().map(|l| json!({
            "log": l.name, "scans": l.records.len(),
            "flagged_below": sensor_models::localization::FLAGGED_BELOW,
        })),
        "limits": {
            "density_points": limits::DENSITY_POINTS, "scan_beams": limits::SCAN_BEAMS,
            "grid_cells": limits::GRID_CELLS, "headings": limits::HEADINGS,
            "heatmap_poses": limits::HEATMAP_POSES,
            "heatmap_beam_evaluations": limits::HEATMAP_BEAM_EVALUATIONS,
            "measurements": limits::MEASUREMENTS, "particles": limits::PARTICLES,
            "max_range": limits::MAX_RANGE, "player_updates": limits::PLAYER_UPDATES,
            "player_particles_per_frame": limits::PLAYER_PARTICLES_PER_FRAME,
            "player_sessions": limits::PLAYER_SESSIONS,
        },
    }))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DensityRequest {
    params: BeamParams,
    z_star: f64,
    #[serde(default = "default_points")]
    points: usize,
}

fn default_points() -> usize {
    400
}

/// `POST /api/beam/density`: `{params, z_star, points}` -> the mixture and its weighted
/// components at `points` readings evenly over `[0, max_range)`, the max-range probability
/// (the spike), and the density's peak.
pub async fn beam_density(body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: DensityRequest = parse(&body)?;
    let model = beam_model(r.params)?;
    let max_range = r.params.max_range;
    check_range("z_star", r.z_star, 0.0, max_range)?;
    let n = check_count("points", r.points, 2, limits::DENSITY_POINTS)?;
    let z: Vec<f64> = (0..n).map(|k| k as f64 * max_range / n as f64).collect();
    let c: Vec<_> = z.iter().map(|&z| model.components(z, r.z_star)).collect();
    let density: Vec<f64> = c.iter().map(|c| c.total()).collect();
    let (peak_at, peak) =
        density
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, &d)| {
                if d > best.1 { (i, d) } else { best }
            });
    Ok(Json(json!({
        "z": z,
        "density": density,
        "hit": c.iter().map(|c| c.hit).collect::<Vec<_>>(),
        "short": c.iter().map(|c| c.short).collect::<Vec<_>>(),
        "rand": c.iter().map(|c| c.rand).collect::<Vec<_>>(),
        "max_probability": model.density(max_range, r.z_star),
        "z_star": r.z_star,
        "density_at_z_star": model.density(r.z_star, r.z_star),
        "peak": {"z": z[peak_at], "density": peak},
        "max_range": max_range,
    })))
}

#[derive(Deserialize, Clone, Copy)]
#[serde(deny_unknown_fields)]
struct ScanShape {
    #[serde(default = "default_beams")]
    beams: usize,
    #[serde(default = "default_fov")]
    fov: f64,
}

fn default_beams() -> usize {
    180
}

fn default_fov() -> f64 {
    std::f64::consts::TAU
}

impl ScanShape {
    fn geometry(&self, max_range: f64) -> Result<ScanGeometry, ApiError> {
        let n = check_count("beams", self.beams, 1, limits::SCAN_BEAMS)?;
        let fov = check_range("fov", self.fov, 0.01, std::f64::consts::TAU)?;
        // A full circle has no repeated beam at +pi.
        let full = (fov - std::f64::consts::TAU).abs() < 1e-9;
        let step = if full || n == 1 {
            fov / n as f64
        } else {
            fov / (n - 1) as f64
        };
        ScanGeometry::new(ScanLayout {
            angle_min: -fov / 2.0,
            angle_increment: step,
            beam_count: n,
            range_min: 0.0,
            range_max: max_range,
            sensor_pose: Pose2::IDENTITY,
        })
        .map_err(|e| ApiError::bad(format!("scan: {e}")))
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanRequest {
    pose: [f64; 3],
    #[serde(default = "default_method")]
    method: String,
    params: BeamParams,
    #[serde(flatten)]
    shape: ScanShape,
    #[serde(default)]
    seed: u64,
}

pub fn default_method() -> String {
    defaults::CASTER.name().into()
}

/// `POST /api/scan`: `{pose, method, params, beams, fov, seed}` -> the angles, the expected
/// ranges from the caster `method`, a scan sampled from the beam model (Table 6.1's mixture,
/// seeded) and the sampled readings' endpoints (`null` at max range).
pub async fn scan(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: ScanRequest = parse(&body)?;
    blocking(move || {
        let pose = pose_on_map(&app, "pose", r.pose)?;
        let model = beam_model(r.params)?;
        let max_range = r.params.max_range;
        let geometry = r.shape.geometry(max_range)?;
        let caster = app.caster(caster_kind(&r.method)?, max_range)?;
        let beams = BeamSelection::All.indices(geometry.beam_count());
        let mut expected = vec![0.0f32; beams.len()];
        caster.expected_scan(&pose, &geometry, &beams, &mut expected);
        let mut rng = rand::rngs::StdRng::seed_from_u64(r.seed);
        let sampled: Vec<f64> = expected
            .iter()
            .map(|&zs| model.sample(f64::from(zs), &mut rng))
            .collect();
        let endpoints: Vec<Option<[f64; 2]>> = sampled
            .iter()
            .enumerate()
            .map(|(k, &z)| (z < max_range).then(|| geometry.endpoint(&pose, k, z)))
            .collect();
        let angles: Vec<f64> = (0..geometry.beam_count())
            .map(|k| geometry.angle_min() + k as f64 * geometry.angle_increment())
            .collect();
        Ok(Json(json!({
            "pose": [pose.x, pose.y, pose.theta],
            "angle_min": geometry.angle_min(),
            "angle_increment": geometry.angle_increment(),
            "angles": angles,
            "expected": expected,
            "sampled": sampled,
            "endpoints": endpoints,
            "max_range": max_range,
            "method": caster.name(),
        })))
    })
    .await
}
