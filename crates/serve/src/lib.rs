//! The interactive simulation of chapter 6: `sensor-models serve` starts a local HTTP server
//! with one self-contained page (HTML, CSS and JavaScript embedded in the binary: no CDN, no
//! network at run time) and a small JSON API over the project's crates. Every computation runs
//! in Rust; the page only draws.
//!
//! ```no_run
//! use sensor_models_serve::{App, serve};
//! let app = App::office();
//! let listener = std::net::TcpListener::bind("127.0.0.1:8017").unwrap();
//! // Blocks until Ctrl-C.
//! serve(app, listener, sensor_models_serve::ctrl_c()).unwrap();
//! ```
//!
//! The API (every body JSON; errors are `{"error": "one line"}` with a 4xx status, and no
//! request may ask for more than [`limits`] allow):
//!
//! | route | what |
//! |---|---|
//! | `GET /` | the page |
//! | `GET /api/info` | the map's geometry, the landmarks, the casters, the defaults and limits, the player's log (its name, its scans, the reliability below which an update is flagged) |
//! | `GET /api/map.png` | the map as a picture (free white, occupied black, unknown grey; row 0 at the top is the map's top) |
//! | `POST /api/beam/density` | Table 6.1's mixture and each weighted component on `[0, max_range)`, the max-range spike |
//! | `POST /api/scan` | the expected scan from a pose (any caster), a scan sampled from the beam model, its endpoints |
//! | `POST /api/field` | the likelihood field over the map (the book's `ln q`, or nav2's `pz`) |
//! | `POST /api/heatmap` | a scan's log-likelihood over the map, best heading per position, for any model |
//! | `POST /api/associate` | landmark measurements, the believed pose and its ellipse, the pairing of ml, nn, gnn, jcbb |
//! | `POST /api/localize` | Monte Carlo localization on a simulated drive through the office: frames to step or play |
//! | `POST /api/player/start` | a filter on the served log (`--carmen`, or simulated laps of the office): a session |
//! | `POST /api/player/step` | the session a few updates on, kidnapping the robot first if asked: the cloud, truth, estimate and reliability of each update |

#![deny(missing_docs)]

mod api;
mod error;
mod grids;
mod landmarks;
pub mod limits;
mod localize;
mod office_log;
mod player;
mod render;

use std::collections::HashMap;
use std::net::TcpListener;
use std::sync::{Arc, Mutex, OnceLock};

use axum::Router;
use axum::routing::{get, post};
use sensor_models::localization::{MatcherSettings, ScanMatcher};
use sensor_models::maps::{LandmarkMap, OccupancyGrid};
use sensor_models::raycast::{CasterKind, CasterOptions, LoggedScan, RangeCaster, build_caster};

pub use error::ApiError;
pub use player::PlayedLog;

/// What the server serves: a map, its landmarks, a log to play on it, and what was built from
/// them so far (casters, the scan matcher, the player's sessions).
pub struct App {
    grid: OccupancyGrid,
    landmarks: LandmarkMap,
    map_png: Vec<u8>,
    is_office: bool,
    casters: Mutex<HashMap<(CasterKind, u32), Arc<dyn RangeCaster>>>,
    log: OnceLock<Option<PlayedLog>>,
    matcher: OnceLock<Arc<ScanMatcher>>,
    sessions: Mutex<player::Sessions>,
}

impl App {
    /// The built-in office and its pillars.
    pub fn office() -> Self {
        let office = sensor_models::maps::office();
        Self::build(office.grid, office.pillars, true)
    }

    /// Any map, with landmarks (none: an empty map of landmarks).
    pub fn new(grid: OccupancyGrid, landmarks: LandmarkMap) -> Self {
        Self::build(grid, landmarks, false)
    }

    fn build(grid: OccupancyGrid, landmarks: LandmarkMap, is_office: bool) -> Self {
        let map_png = render::map_png(&grid);
        Self {
            grid,
            landmarks,
            map_png,
            is_office,
            casters: Mutex::new(HashMap::new()),
            log: OnceLock::new(),
            matcher: OnceLock::new(),
            sessions: Mutex::new(player::Sessions::default()),
        }
    }

    /// The app with `records` for the player (a log with corrected poses on this map), called
    /// `name`.
    ///
    /// # Errors
    /// Fewer than two records.
    pub fn with_log(self, name: &str, records: Vec<LoggedScan>) -> Result<Self, ApiError> {
        if records.len() < 2 {
            return Err(ApiError::bad(format!(
                "{name}: {} scans: the player needs at least two",
                records.len()
            )));
        }
        let log = PlayedLog {
            name: name.into(),
            records,
        };
        // A fresh app's cell is empty; a second log replaces nothing already played.
        let _ = self.log.set(Some(log));
        Ok(self)
    }

    /// The log the player plays: the one given to [`App::with_log`], else on the office its
    /// simulated laps (made at first use), else none.
    pub fn played_log(&self) -> Option<&PlayedLog> {
        self.log
            .get_or_init(|| {
                self.is_office.then(|| PlayedLog {
                    name: office_log::OFFICE_LOG_NAME.into(),
                    records: office_log::office_log(&self.grid),
                })
            })
            .as_ref()
    }

    /// The map prepared for matching scans (built at first use).
    ///
    /// # Errors
    /// A map without free space to match in.
    pub fn scan_matcher(&self) -> Result<Arc<ScanMatcher>, ApiError> {
        if let Some(m) = self.matcher.get() {
            return Ok(Arc::clone(m));
        }
        let m = ScanMatcher::new(&self.grid, MatcherSettings::default())
            .map_err(|e| ApiError::bad(format!("the scan matcher: {e}")))?;
        Ok(Arc::clone(self.matcher.get_or_init(|| Arc::new(m))))
    }

    /// The map.
    pub fn grid(&self) -> &OccupancyGrid {
        &self.grid
    }

    /// The landmarks.
    pub fn landmarks(&self) -> &LandmarkMap {
        &self.landmarks
    }

    /// Whether the map is the built-in office (the localization panel drives through it).
    pub fn is_office(&self) -> bool {
        self.is_office
    }

    /// The caster of `kind` at `max_range` metres, built once (the lookup table within 256 MiB).
    ///
    /// # Errors
    /// A `max_range` the caster refuses, or a table over its budget.
    pub fn caster(
        &self,
        kind: CasterKind,
        max_range: f64,
    ) -> Result<Arc<dyn RangeCaster>, ApiError> {
        let key = (kind, (max_range * 1000.0).round() as u32);
        let mut cache = self.casters.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(c) = cache.get(&key) {
            return Ok(Arc::clone(c));
        }
        // Keep the cache small: casters are rebuilt rather than hoarded.
        if cache.len() >= 8 {
            cache.clear();
        }
        let options = CasterOptions::default().with_lut_budget(256 << 20);
        let caster: Arc<dyn RangeCaster> = Arc::from(
            build_caster(kind, &self.grid, max_range, options)
                .map_err(|e| ApiError::bad(e.to_string()))?,
        );
        cache.insert(key, Arc::clone(&caster));
        Ok(caster)
    }
}

/// The routes over `app`.
pub fn router(app: Arc<App>) -> Router {
    Router::new()
        .route("/", get(api::page))
        .route("/api/info", get(api::info))
        .route("/api/map.png", get(api::map_png))
        .route("/api/beam/density", post(api::beam_density))
        .route("/api/scan", post(api::scan))
        .route("/api/field", post(grids::field))
        .route("/api/heatmap", post(grids::heatmap))
        .route("/api/associate", post(landmarks::associate_landmarks))
        .route("/api/localize", post(localize::localize))
        .route("/api/player/start", post(player::start))
        .route("/api/player/step", post(player::step))
        .fallback(api::not_found)
        .with_state(app)
}

/// A future that resolves at Ctrl-C (SIGINT), for [`serve`].
pub async fn ctrl_c() {
    // If the signal cannot be listened for, the server runs until killed.
    if tokio::signal::ctrl_c().await.is_err() {
        std::future::pending::<()>().await;
    }
}

/// Serves `app` on `listener` until `shutdown` resolves, then finishes the requests in flight
/// (waiting at most [`SHUTDOWN_GRACE`] for them: a browser's idle keep-alive connections must
/// not hold the server open) and returns. Runs its own runtime (two worker threads; the heavy
/// requests run on the blocking pool).
///
/// # Errors
/// The runtime or the listener failing.
pub fn serve<F>(app: App, listener: TcpListener, shutdown: F) -> std::io::Result<()>
where
    F: std::future::Future<Output = ()> + Send + 'static,
{
    listener.set_nonblocking(true)?;
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()?;
    let result = runtime.block_on(async move {
        let listener = tokio::net::TcpListener::from_std(listener)?;
        let (stopping, stopped) = tokio::sync::oneshot::channel::<()>();
        let signal = async move {
            shutdown.await;
            let _ = stopping.send(());
        };
        let server = axum::serve(listener, router(Arc::new(app))).with_graceful_shutdown(signal);
        tokio::select! {
            r = server => r,
            () = async {
                if stopped.await.is_ok() {
                    tokio::time::sleep(SHUTDOWN_GRACE).await;
                } else {
                    std::future::pending::<()>().await;
                }
            } => Ok(()),
        }
    });
    // Requests still running on the blocking pool are not waited for.
    runtime.shutdown_timeout(std::time::Duration::from_millis(100));
    result
}

/// How long [`serve`] waits for requests in flight once told to stop.
pub const SHUTDOWN_GRACE: std::time::Duration = std::time::Duration::from_secs(2);
