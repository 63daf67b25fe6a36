//! `POST /api/field` and `POST /api/heatmap`: values over a grid of the map.

use std::sync::Arc;

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use serde::Deserialize;
use serde_json::{Value, json};

use sensor_models::beam::BeamParams;
use sensor_models::core::{Pose2, RangeScan, ScanGeometry, ScanLayout};
use sensor_models::features::{FeatureModel, LandmarkParams, Measurement};
use sensor_models::likelihood_field::{
    AmclLikelihoodField, FieldOptions, LikelihoodField, LikelihoodFieldParams, UnknownSpace,
};
use sensor_models::localization::spec::defaults;
use sensor_models::localization::{FilterModel, ModelKind, ModelSpec};
use sensor_models::maps::CellState;
use sensor_models::raycast::BeamSelection;

use crate::App;
use crate::api::{beam_model, blocking, caster_kind, default_method, parse};
use crate::error::{ApiError, check_count, check_range};
use crate::limits;

/// A grid of values over the map: cell centres from `(x0, y0)` in steps of `cell` metres,
/// row-major from the bottom row; `null` where there is no value.
struct Grid {
    cols: usize,
    rows: usize,
    x0: f64,
    y0: f64,
    cell: f64,
}

impl Grid {
    /// Cells of `cell` metres over the map, refused above `max_cells`.
    fn over(app: &App, cell: f64, max_cells: usize) -> Result<Self, ApiError> {
        let g = app.grid.geometry();
        let (w, h) = (
            g.width() as f64 * g.resolution(),
            g.height() as f64 * g.resolution(),
        );
        let cell = check_range("cell", cell, g.resolution(), w.max(h))?;
        let cols = (w / cell).floor().max(1.0) as usize;
        let rows = (h / cell).floor().max(1.0) as usize;
        check_count("cells", cols * rows, 1, max_cells)?;
        Ok(Self {
            cols,
            rows,
            x0: g.origin().x + cell / 2.0,
            y0: g.origin().y + cell / 2.0,
            cell,
        })
    }

    /// The same cells shifted (by less than one) so that one centre lies on `(x, y)`.
    fn anchored(mut self, x: f64, y: f64) -> Self {
        let shift = |v0: f64, v: f64| {
            let k = ((v - v0) / self.cell).floor();
            v - k * self.cell
        };
        self.x0 = shift(self.x0 - self.cell / 2.0, x);
        self.y0 = shift(self.y0 - self.cell / 2.0, y);
        // A last column or row shifted past the map scores nothing: off-map centres are not
        // free space.
        self
    }

    fn centre(&self, i: usize) -> (f64, f64) {
        let (c, r) = (i % self.cols, i / self.cols);
        (
            self.x0 + c as f64 * self.cell,
            self.y0 + r as f64 * self.cell,
        )
    }

    fn json(&self, values: &[Option<f64>]) -> Value {
        json!({
            "cols": self.cols, "rows": self.rows, "x0": self.x0, "y0": self.y0,
            "cell": self.cell, "values": values,
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldRequest {
    params: LikelihoodFieldParams,
    /// `book` (Table 6.3's ln q) or `amcl` (nav2's pz).
    #[serde(default = "default_field_model")]
    model: String,
    /// The book's field: `book` (unknown cells score 1 / max_range) or `free`.
    #[serde(default = "default_unknown")]
    unknown: String,
    cell: Option<f64>,
}

fn default_field_model() -> String {
    "book".into()
}

fn default_unknown() -> String {
    "free".into()
}

fn unknown_space(name: &str) -> Result<UnknownSpace, ApiError> {
    match name {
        "book" => Ok(UnknownSpace::Book),
        "free" => Ok(UnknownSpace::Amcl),
        other => Err(ApiError::bad(format!(
            "unknown = {other:?}: expected \"book\" or \"free\""
        ))),
    }
}

/// `POST /api/field`: `{params, model: book|amcl, unknown, cell}` -> the field at each cell
/// centre: `ln q` (Table 6.3: `z_hit N(d; 0, sigma) + z_rand / max_range`) or nav2's `pz`
/// (unnormalised Gaussian), on the map's cells or on coarser ones of `cell` metres.
pub async fn field(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: FieldRequest = parse(&body)?;
    blocking(move || {
        let g = app.grid.geometry();
        let cell = r.cell.unwrap_or(g.resolution());
        let grid = Grid::over(&app, cell, limits::GRID_CELLS)?;
        check_range(
            "params.max_range",
            r.params.max_range,
            0.1,
            limits::MAX_RANGE,
        )?;
        let n = grid.cols * grid.rows;
        let values: Vec<Option<f64>> = match r.model.as_str() {
            "book" => {
                let field = LikelihoodField::new(
                    &app.grid,
                    r.params,
                    FieldOptions::default().with_unknown(unknown_space(&r.unknown)?),
                )
                .map_err(|e| ApiError::bad(format!("params: {e}")))?;
                (0..n)
                    .map(|i| {
                        let (x, y) = grid.centre(i);
                        Some(field.log_q_at(x, y))
                    })
                    .collect()
            }
            "amcl" => {
                let field = AmclLikelihoodField::new(&app.grid, r.params)
                    .map_err(|e| ApiError::bad(format!("params: {e}")))?;
                (0..n)
                    .map(|i| {
                        let (x, y) = grid.centre(i);
                        Some(field.pz(x, y).0)
                    })
                    .collect()
            }
            other => {
                return Err(ApiError::bad(format!(
                    "model = {other:?}: expected \"book\" or \"amcl\""
                )));
            }
        };
        Ok(Json(grid.json(&values)))
    })
    .await
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanReadings {
    angle_min: f64,
    angle_increment: f64,
    ranges: Vec<f32>,
    max_range: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct LandmarkReading {
    range: f64,
    bearing: f64,
    signature: f64,
    id: u32,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct HeatmapRequest {
    model: String,
    #[serde(default)]
    scan: Option<ScanReadings>,
    #[serde(default = "one")]
    beam_step: usize,
    #[serde(default = "default_method")]
    method: String,
    beam_params: Option<BeamParams>,
    field_params: Option<LikelihoodFieldParams>,
    landmark_params: Option<LandmarkParams>,
    #[serde(default)]
    measurements: Vec<LandmarkReading>,
    #[serde(default = "default_cell")]
    cell: f64,
    #[serde(default = "default_headings")]
    headings: usize,
    /// A pose the grid passes through: one cell centre at its position, one heading its
    /// heading (so that the pose the scan came from is among those scored).
    #[serde(default)]
    anchor: Option<[f64; 3]>,
}

fn one() -> usize {
    1
}

fn default_cell() -> f64 {
    0.25
}

fn default_headings() -> usize {
    24
}

fn scan_of(s: &ScanReadings) -> Result<RangeScan, ApiError> {
    check_count("scan.ranges", s.ranges.len(), 1, limits::SCAN_BEAMS)?;
    check_range("scan.max_range", s.max_range, 0.1, limits::MAX_RANGE)?;
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min: s.angle_min,
        angle_increment: s.angle_increment,
        beam_count: s.ranges.len(),
        range_min: 0.0,
        range_max: s.max_range,
        sensor_pose: Pose2::IDENTITY,
    })
    .map_err(|e| ApiError::bad(format!("scan: {e}")))?;
    RangeScan::new(geometry, s.ranges.clone()).map_err(|e| ApiError::bad(format!("scan: {e}")))
}

fn required<T>(v: Option<T>, field: &str, model: &str) -> Result<T, ApiError> {
    v.ok_or_else(|| ApiError::bad(format!("{field} is required with model {model:?}")))
}

/// The model a heatmap scores with: the request's model name and parameters as a
/// [`ModelSpec`], the beam model over the app's cached caster `method`.
fn heatmap_model<'a>(app: &'a App, r: &HeatmapRequest) -> Result<FilterModel<'a>, ApiError> {
    let kind = ModelKind::from_name(&r.model).map_err(|_| {
        ApiError::bad(format!(
            "model = {:?}: expected beam, likelihood-field, amcl, amcl-prob or landmarks",
            r.model
        ))
    })?;
    let built = if kind == ModelKind::Beam {
        let params = required(r.beam_params, "beam_params", &r.model)?;
        beam_model(params)?;
        let caster = app.caster(caster_kind(&r.method)?, params.max_range)?;
        let spec = ModelSpec {
            beam: Some(params),
            ..ModelSpec::new(kind, params.max_range)
        };
        spec.build_with_caster(&app.grid, Box::new(caster))
    } else {
        let p = required(r.field_params, "field_params", &r.model)?;
        check_range(
            "field_params.max_range",
            p.max_range,
            0.1,
            limits::MAX_RANGE,
        )?;
        let spec = ModelSpec {
            field: p.into(),
            max_dist: p.distance_cap.unwrap_or(defaults::MAX_DIST),
            ..ModelSpec::new(kind, p.max_range)
        };
        spec.build(&app.grid)
    };
    built.map_err(|e| ApiError::bad(format!("{}: {e}", r.model)))
}

/// `POST /api/heatmap`: the log-likelihood of one scan (or of landmark measurements with
/// their ids) at every free position of a grid of `cell` metres, the best of `headings`
/// evenly spaced headings: `model` beam (over `method`), likelihood-field (the book's,
/// unknown free), amcl, amcl-prob, or landmarks (Table 6.4). Answers the grid (`null`
/// off free space), the best heading per position, and the best pose.
pub async fn heatmap(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: HeatmapRequest = parse(&body)?;
    blocking(move || {
        let cloud = HeatmapPoses::over(&app, &r)?;
        let step = check_count("beam_step", r.beam_step, 1, limits::SCAN_BEAMS)?;
        let mut scores = vec![f64::NEG_INFINITY; cloud.poses.len()];
        if r.model == "landmarks" {
            score_landmarks(&app, &r, &cloud.poses, &mut scores)?;
        } else {
            let scan = scan_of(required(r.scan.as_ref(), "scan", &r.model)?)?;
            let beams = BeamSelection::Every(step).indices(scan.geometry().beam_count());
            check_count(
                "positions x headings x beams",
                cloud.poses.len() * beams.len(),
                0,
                limits::HEATMAP_BEAM_EVALUATIONS,
            )?;
            let model = heatmap_model(&app, &r)?;
            model.score_cloud(&scan, &beams, &cloud.poses, &mut scores);
        }
        let mut out = cloud.answer(&scores);
        out["model"] = json!(r.model);
        Ok(Json(out))
    })
    .await
}

/// The poses a heatmap scores: `headings` headings at each free cell centre of the grid.
struct HeatmapPoses {
    grid: Grid,
    /// The grid cells on free space.
    free: Vec<usize>,
    headings: usize,
    poses: Vec<Pose2>,
}

impl HeatmapPoses {
    fn over(app: &App, r: &HeatmapRequest) -> Result<Self, ApiError> {
        let mut grid = Grid::over(app, r.cell, limits::GRID_CELLS)?;
        let mut heading0 = 0.0;
        if let Some(a) = r.anchor {
            let p = crate::api::pose_on_map(app, "anchor", a)?;
            grid = grid.anchored(p.x, p.y);
            heading0 = p.theta;
        }
        let headings = check_count("headings", r.headings, 1, limits::HEADINGS)?;
        let free: Vec<usize> = (0..grid.cols * grid.rows)
            .filter(|&i| {
                let (x, y) = grid.centre(i);
                app.grid.state_at_world(x, y) == Some(CellState::Free)
            })
            .collect();
        check_count(
            "positions x headings",
            free.len() * headings,
            0,
            limits::HEATMAP_POSES,
        )?;
        let poses: Vec<Pose2> = free
            .iter()
            .flat_map(|&i| {
                let (x, y) = grid.centre(i);
                (0..headings).map(move |h| {
                    let theta = heading0 + h as f64 * std::f64::consts::TAU / headings as f64;
                    Pose2::new(x, y, sensor_models::core::wrap_angle(theta))
                })
            })
            .collect();
        Ok(Self {
            grid,
            free,
            headings,
            poses,
        })
    }

    /// The best score over headings at each position, its heading, and the best pose.
    fn answer(&self, scores: &[f64]) -> Value {
        let cells = self.grid.cols * self.grid.rows;
        let mut values = vec![None; cells];
        let mut best_heading = vec![None; cells];
        let mut best: Option<(f64, Pose2)> = None;
        let n = self.headings;
        for (k, &i) in self.free.iter().enumerate() {
            let row = &scores[k * n..(k + 1) * n];
            let (h, s) = row
                .iter()
                .enumerate()
                .fold(
                    (0, f64::NEG_INFINITY),
                    |b, (h, &s)| if s > b.1 { (h, s) } else { b },
                );
            if s.is_finite() {
                values[i] = Some(s);
                let pose = self.poses[k * n + h];
                best_heading[i] = Some(pose.theta);
                if best.is_none_or(|(b, _)| s > b) {
                    best = Some((s, pose));
                }
            }
        }
        let mut out = self.grid.json(&values);
        out["best_heading"] = json!(best_heading);
        out["best"] = match best {
            Some((s, p)) => json!({"pose": [p.x, p.y, p.theta], "log_likelihood": s}),
            None => Value::Null,
        };
        out
    }
}

/// The landmark model's log-likelihood of the request's measurements (with their ids) at each
/// pose.
fn score_landmarks(
    app: &App,
    r: &HeatmapRequest,
    poses: &[Pose2],
    scores: &mut [f64],
) -> Result<(), ApiError> {
    let params = required(r.landmark_params, "landmark_params", &r.model)?;
    check_count(
        "measurements",
        r.measurements.len(),
        0,
        limits::MEASUREMENTS,
    )?;
    let model = FeatureModel::new(params, Pose2::IDENTITY)
        .map_err(|e| ApiError::bad(format!("landmark_params: {e}")))?;
    let mut seen = Vec::new();
    for (i, m) in r.measurements.iter().enumerate() {
        let l = app.landmarks.get(m.id).ok_or_else(|| {
            ApiError::bad(format!("measurements[{i}].id = {}: no such landmark", m.id))
        })?;
        let field = |name: &str| format!("measurements[{i}].{name}");
        let z = Measurement {
            range: check_range(&field("range"), m.range, 0.0, 1e6)?,
            bearing: check_range(&field("bearing"), m.bearing, -10.0, 10.0)?,
            signature: check_range(&field("signature"), m.signature, -1e6, 1e6)?,
        };
        seen.push((z, *l));
    }
    for (s, p) in scores.iter_mut().zip(poses) {
        *s = seen
            .iter()
            .map(|(z, l)| model.log_likelihood(z, p, l))
            .sum();
    }
    Ok(())
}
