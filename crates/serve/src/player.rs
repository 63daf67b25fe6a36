//! The real-log player: `POST /api/player/start` starts a filter on the served log (the log
//! `serve --carmen` was given, on its map; without one, simulated laps of the built-in office),
//! `POST /api/player/step` runs it a few updates further and answers with what the page draws:
//! the truth, the estimate, a subsample of the cloud and the update's reliability. A step may
//! first kidnap the robot: the log cut ahead to the first scan at least `kidnap_m` from the
//! robot, the odometry going on from where it was (as `sensor-models log cut` writes it), so
//! that the robot jumps while its odometry says it barely moved.
//!
//! The filter is the library's default for a log with ground truth: the model's defaults at
//! the log's range, the motion noise learned from the odometry against the log's corrected
//! poses (`learn_motion`, heavy-tailed rotations), the relocalization on. Sessions live in the
//! server, a few at a time (the oldest is dropped).

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use axum::Json;
use axum::body::Bytes;
use axum::extract::State;
use serde::Deserialize;
use serde_json::{Value, json};

use sensor_models::core::Pose2;
use sensor_models::localization::motion_learn::{MotionLearnOptions, learn_motion};
use sensor_models::localization::nav2::nav2_beams;
use sensor_models::localization::replay::{
    OdometryNoise, UpdateRecord, replay_log_odometry, unscale_odometry,
};
use sensor_models::localization::{
    FilterConfig, FilterModel, ModelKind, ModelSpec, MotionTail, ParticleFilter, Relocalization,
};
use sensor_models::raycast::LoggedScan;

use crate::App;
use crate::api::{blocking, parse};
use crate::error::{ApiError, check_count, check_range};
use crate::limits;

/// A log the player can play: its name and records (scans, corrected poses, raw odometry).
#[derive(Clone, Debug)]
pub struct PlayedLog {
    /// What the page calls it (the file's name).
    pub name: String,
    /// The records, at least two.
    pub records: Vec<LoggedScan>,
}

/// One filter running over the served log.
struct Session {
    filter: ParticleFilter,
    model: FilterModel<'static>,
    beams: Vec<usize>,
    /// The odometry, one pose a record, the learned scale taken out.
    odometry: Vec<Pose2>,
    /// What the filter sees at record `i`: `shift` composed with `odometry[i]` (identity until
    /// the first kidnap).
    shift: Pose2,
    /// The next record to feed.
    next: usize,
}

/// The sessions, newest last.
#[derive(Default)]
pub(crate) struct Sessions {
    next_id: u64,
    open: VecDeque<(u64, Arc<Mutex<Session>>)>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartRequest {
    #[serde(default = "default_model")]
    model: String,
    #[serde(default)]
    seed: u64,
}

fn default_model() -> String {
    "likelihood-field".into()
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StepRequest {
    session: u64,
    #[serde(default = "default_updates")]
    updates: usize,
    #[serde(default)]
    kidnap: bool,
    #[serde(default = "default_kidnap_m")]
    kidnap_m: f64,
}

fn default_updates() -> usize {
    5
}

fn default_kidnap_m() -> f64 {
    10.0
}

/// `POST /api/player/start`: `{model: likelihood-field|amcl-prob, seed}` -> `{session, log,
/// scans, alphas, scale}`.
pub async fn start(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: StartRequest = parse(&body)?;
    blocking(move || {
        let (session, facts) = new_session(&app, &r)?;
        let mut sessions = app.sessions.lock().unwrap_or_else(|e| e.into_inner());
        let id = sessions.next_id;
        sessions.next_id += 1;
        sessions.open.push_back((id, Arc::new(Mutex::new(session))));
        while sessions.open.len() > limits::PLAYER_SESSIONS {
            sessions.open.pop_front();
        }
        let mut answer = facts;
        answer["session"] = json!(id);
        Ok(Json(answer))
    })
    .await
}

fn no_log() -> ApiError {
    ApiError::bad("the player needs a log: run serve with --carmen LOG (and its --map)")
}

/// The session for `r` and what the page shows of it.
fn new_session(app: &App, r: &StartRequest) -> Result<(Session, Value), ApiError> {
    let log = app.played_log().ok_or_else(no_log)?;
    let kind = match ModelKind::from_name(&r.model) {
        Ok(k @ (ModelKind::LikelihoodField | ModelKind::AmclProb)) => k,
        _ => {
            return Err(ApiError::bad(format!(
                "model = {:?}: expected likelihood-field or amcl-prob",
                r.model
            )));
        }
    };
    let first = &log.records[0];
    let geometry = first.scan.geometry();
    let model = ModelSpec::new(kind, geometry.range_max())
        .build(app.grid())
        .map_err(|e| ApiError::bad(e.to_string()))?;
    let (odometry, _) = replay_log_odometry(&log.records, &OdometryNoise::default(), r.seed);
    let truth: Vec<Pose2> = log.records.iter().map(|l| l.pose).collect();
    let tail = MotionTail::default();
    let options = MotionLearnOptions {
        tail: Some(tail),
        ..MotionLearnOptions::default()
    };
    let fit = learn_motion(&truth, &odometry, &options)
        .map_err(|e| ApiError::bad(format!("{}: the motion noise: {e}", log.name)))?;
    let defaults = FilterConfig::default();
    let config = defaults
        .with_motion(sensor_models::localization::OdometryMotionModel {
            kind: defaults.motion.kind,
            alpha5: defaults.motion.alpha5,
            ..fit.motion
        })
        .with_motion_tail(Some(tail))
        .with_relocalize(Some(Relocalization::default()));
    // nav2's initial_cov around the first corrected pose.
    let cov = [[0.25, 0.0, 0.0], [0.0, 0.25, 0.0], [0.0, 0.0, 0.068]];
    let filter = ParticleFilter::gaussian(config, first.pose, cov, r.seed)
        .map_err(|e| ApiError::bad(e.to_string()))?
        .with_scan_matcher(app.scan_matcher()?);
    let facts = json!({
        "log": log.name,
        "scans": log.records.len(),
        "model": kind.name(),
        "alphas": fit.alphas(),
        "scale": [fit.scale.0, fit.scale.1],
        "path": truth.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>(),
    });
    let session = Session {
        filter,
        model,
        beams: nav2_beams(geometry.beam_count(), 60),
        odometry: unscale_odometry(&odometry, fit.scale),
        shift: Pose2::IDENTITY,
        next: 0,
    };
    Ok((session, facts))
}

/// `POST /api/player/step`: `{session, updates, kidnap, kidnap_m}` -> `{frames: [{scan,
/// truth, estimate, error_m, reliability, relocalized, particles}], next, done, kidnapped:
/// {from, to, jump_m} | null}`.
pub async fn step(State(app): State<Arc<App>>, body: Bytes) -> Result<Json<Value>, ApiError> {
    let r: StepRequest = parse(&body)?;
    let updates = check_count("updates", r.updates, 1, limits::PLAYER_UPDATES)?;
    let kidnap_m = check_range("kidnap_m", r.kidnap_m, 1.0, 1000.0)?;
    let session = {
        let sessions = app.sessions.lock().unwrap_or_else(|e| e.into_inner());
        sessions
            .open
            .iter()
            .find(|(id, _)| *id == r.session)
            .map(|(_, s)| Arc::clone(s))
            .ok_or_else(|| {
                ApiError::bad(format!(
                    "session = {}: no such session (start one; only the newest {} are kept)",
                    r.session,
                    limits::PLAYER_SESSIONS
                ))
            })?
    };
    blocking(move || {
        let mut s = session.lock().unwrap_or_else(|e| e.into_inner());
        let records = &app.played_log().ok_or_else(no_log)?.records;
        let kidnapped = if r.kidnap {
            Some(s.kidnap(records, kidnap_m)?)
        } else {
            None
        };
        let frames = s.run(records, updates);
        Ok(Json(json!({
            "frames": frames,
            "next": s.next,
            "done": s.next >= records.len(),
            "kidnapped": kidnapped,
        })))
    })
    .await
}

impl Session {
    /// Cuts the log ahead: the next record fed is the first at least `metres` from the robot's
    /// last true pose; the odometry takes the log's own step into it from where it was.
    fn kidnap(&mut self, records: &[LoggedScan], metres: f64) -> Result<Value, ApiError> {
        if self.next == 0 || self.next >= records.len() {
            return Err(ApiError::bad(
                "kidnap: play at least one scan first, and not past the end",
            ));
        }
        let here = records[self.next - 1].pose;
        let to = (self.next + 1..records.len())
            .find(|&k| records[k].pose.distance(&here) >= metres)
            .ok_or_else(|| {
                ApiError::bad(format!(
                    "kidnap: no scan ahead in the log is {metres} m from the robot"
                ))
            })?;
        // shift' o odometry[to - 1] = shift o odometry[next - 1].
        let seen = self.shift.compose(&self.odometry[self.next - 1]);
        self.shift = seen.compose(&self.odometry[to - 1].inverse());
        let from = self.next;
        self.next = to;
        Ok(json!({
            "from": from,
            "to": to,
            "jump_m": records[to].pose.distance(&here),
        }))
    }

    /// Feeds records until `updates` sensor updates have run or the log ends; a frame per
    /// update.
    fn run(&mut self, records: &[LoggedScan], updates: usize) -> Vec<Value> {
        let mut frames = Vec::with_capacity(updates);
        while frames.len() < updates && self.next < records.len() {
            let i = self.next;
            self.next += 1;
            let odometry = self.shift.compose(&self.odometry[i]);
            let r = &records[i];
            let report = self
                .filter
                .update_with(&odometry, &r.scan, &self.beams, &self.model);
            if report.updated {
                let record = UpdateRecord::new(i, r.timestamp, &self.filter, &report, r.pose, 0.0);
                frames.push(frame(&record, self.filter.poses()));
            }
        }
        frames
    }
}

/// What the page draws of one update.
fn frame(record: &UpdateRecord, poses: &[Pose2]) -> Value {
    let cloud = crate::localize::subsample(poses, limits::PLAYER_PARTICLES_PER_FRAME);
    let (t, e) = (record.truth, record.estimate);
    json!({
        "scan": record.index,
        "truth": [t.x, t.y, t.theta],
        "estimate": [e.x, e.y, e.theta],
        "error_m": record.error,
        "reliability": record.reliability,
        "relocalized": record.relocalized,
        "particles": cloud,
    })
}
