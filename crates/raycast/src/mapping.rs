//! Occupancy grids from scans at known poses (mapping with known poses, Probabilistic Robotics
//! Table 9.1): [`build_map`].

use sensor_models_maps::{GridGeometry, OccupancyGrid, Pose2};

use crate::error::{RaycastError, invalid};
use sensor_models_core::{RangeScan, Reading};

/// Settings of [`build_map`].
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct MapBuildOptions {
    /// Cell side, metres.
    pub resolution: f64,
    /// Log-odds added to the cell a beam ends in (the inverse sensor model's "occupied").
    pub log_odds_hit: f32,
    /// Log-odds added to each cell a beam passes through ("free").
    pub log_odds_miss: f32,
    /// Log-odds are clamped to +- this, so that the map can change its mind.
    pub log_odds_limit: f32,
    /// Max-range readings clear cells up to this many metres (they saw nothing that far).
    pub max_range_clearing: f64,
    /// A cell is occupied (100) above this probability, free (0) below `free_below`, else -1.
    pub occupied_above: f64,
    /// See `occupied_above`.
    pub free_below: f64,
    /// Space around the scans' extent, metres.
    pub margin: f64,
    /// Grids larger than this are refused before allocating.
    pub max_cells: u64,
}

impl Default for MapBuildOptions {
    fn default() -> Self {
        Self {
            resolution: 0.05,
            log_odds_hit: 0.85,
            log_odds_miss: -0.4,
            log_odds_limit: 8.0,
            max_range_clearing: 15.0,
            occupied_above: 0.65,
            free_below: 0.35,
            margin: 1.0,
            max_cells: sensor_models_maps::DEFAULT_MAX_CELLS,
        }
    }
}

/// Builds an occupancy grid from scans at known poses: log-odds per cell, each beam's cells up to
/// its endpoint updated as free and the endpoint's cell as occupied (Bresenham's cells), max-range
/// readings clearing up to `max_range_clearing`; cells no beam touched stay unknown. The grid
/// covers every sensor position and endpoint plus a margin (origin yaw 0).
///
/// # Errors
/// A resolution that is not finite and > 0, no valid reading in the scans, or a grid larger than the cell limit.
pub fn build_map(
    scans: &[(Pose2, RangeScan)],
    options: &MapBuildOptions,
) -> Result<OccupancyGrid, RaycastError> {
    let r = options.resolution;
    if !(r.is_finite() && r > 0.0) {
        return Err(invalid("resolution", r, "must be finite and > 0"));
    }
    // Rays: (sensor, end, hit).
    let mut rays: Vec<([f64; 2], [f64; 2], bool)> = Vec::new();
    for (pose, scan) in scans {
        let g = scan.geometry();
        let s = g.sensor_in_world(pose);
        for k in 0..g.beam_count() {
            let (range, hit) = match scan.reading(k) {
                Reading::Valid(z) => (f64::from(z), true),
                Reading::MaxRange => (options.max_range_clearing.min(g.range_max()), false),
                Reading::Invalid => continue,
            };
            rays.push(([s.x, s.y], g.endpoint(pose, k, range), hit));
        }
    }
    if rays.is_empty() {
        return Err(invalid("scans", 0, "no valid reading to build a map from"));
    }
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for (s, e, _) in &rays {
        for p in [s, e] {
            for d in 0..2 {
                lo[d] = lo[d].min(p[d]);
                hi[d] = hi[d].max(p[d]);
            }
        }
    }
    let origin = Pose2::new(lo[0] - options.margin, lo[1] - options.margin, 0.0);
    // Sizes in f64 first: extents of 1e30 m must give an error, not an overflow.
    let cols_f = ((hi[0] - lo[0] + 2.0 * options.margin) / r).ceil() + 1.0;
    let rows_f = ((hi[1] - lo[1] + 2.0 * options.margin) / r).ceil() + 1.0;
    let cells = cols_f * rows_f;
    if !(cells.is_finite() && cells <= options.max_cells as f64) {
        return Err(invalid(
            "resolution",
            r,
            &format!(
                "a {cols_f:.0} x {rows_f:.0} map exceeds the limit of {} cells",
                options.max_cells
            ),
        ));
    }
    let (cols, rows) = (cols_f as u64, rows_f as u64);
    let geometry =
        GridGeometry::with_limit(cols as usize, rows as usize, r, origin, options.max_cells)
            .map_err(|e| invalid("map", e, "cannot be made"))?;
    let (w, h) = (geometry.width(), geometry.height());
    let mut log_odds = vec![0.0f32; w * h];
    let mut seen = vec![false; w * h];
    let limit = options.log_odds_limit;
    let cell = |p: [f64; 2]| -> (i64, i64) {
        let [u, v] = geometry.world_to_grid(p[0], p[1]);
        (u.floor() as i64, v.floor() as i64)
    };
    for (s, e, hit) in rays {
        let (x0, y0) = cell(s);
        let (x1, y1) = cell(e);
        let (dx, dy) = ((x1 - x0).abs(), -(y1 - y0).abs());
        let (sx, sy) = (if x0 < x1 { 1 } else { -1 }, if y0 < y1 { 1 } else { -1 });
        let (mut x, mut y, mut err) = (x0, y0, dx + dy);
        loop {
            let at_end = x == x1 && y == y1;
            if x >= 0 && y >= 0 && (x as usize) < w && (y as usize) < h {
                let i = y as usize * w + x as usize;
                let delta = if at_end && hit {
                    options.log_odds_hit
                } else {
                    options.log_odds_miss
                };
                log_odds[i] = (log_odds[i] + delta).clamp(-limit, limit);
                seen[i] = true;
            }
            if at_end {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }
    let data = log_odds
        .iter()
        .zip(&seen)
        .map(|(&l, &s)| {
            if !s {
                return -1;
            }
            let p = 1.0 - 1.0 / (1.0 + f64::from(l).exp());
            if p > options.occupied_above {
                100
            } else if p < options.free_below {
                0
            } else {
                -1
            }
        })
        .collect();
    OccupancyGrid::new(geometry, data).map_err(|e| invalid("map", e, "cannot be made"))
}

sensor_models_core::option_setters!(MapBuildOptions {
    with_resolution => resolution: f64,
    with_log_odds_hit => log_odds_hit: f32,
    with_log_odds_miss => log_odds_miss: f32,
    with_log_odds_limit => log_odds_limit: f32,
    with_max_range_clearing => max_range_clearing: f64,
    with_occupied_above => occupied_above: f64,
    with_free_below => free_below: f64,
    with_margin => margin: f64,
    with_max_cells => max_cells: u64,
});
