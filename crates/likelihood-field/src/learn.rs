//! Learning z_hit, z_rand and sigma_hit by EM from endpoint distances: [`learn_from_distances`],
//! [`learn_from_scans`].

use sensor_models_core::{RangeScan, Reading};
use sensor_models_maps::{CellState, DistanceField, OccupancyGrid, Pose2};

use crate::error::LikelihoodFieldError;
use crate::field::bilinear;
use crate::params::LikelihoodFieldParams;

/// Options of the EM iteration.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub struct LearnOptions {
    /// Stop when the mean log-likelihood per reading changes by less than this.
    pub tolerance: f64,
    /// Stop after this many iterations.
    pub max_iterations: usize,
}

impl Default for LearnOptions {
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            max_iterations: 500,
        }
    }
}

/// What EM found.
#[derive(Clone, Debug, PartialEq)]
pub struct Learned {
    /// The learned parameters (`max_range` as given).
    pub params: LikelihoodFieldParams,
    /// Readings used.
    pub readings: usize,
    /// Iterations run.
    pub iterations: usize,
    /// The mean log-likelihood per reading after each iteration (non-decreasing).
    pub log_likelihood_trace: Vec<f64>,
    /// The largest distance of the uniform component, metres.
    pub max_distance: f64,
}

/// EM over endpoint distances `d` (metres from each valid endpoint to the nearest obstacle).
///
/// The distances are modelled as a mixture on `[0, d_max]`: a
/// half-normal `2 N(d; 0, sigma^2)` for hits, weight `z_hit`, and a uniform `1 / d_max` for random
/// readings, weight `z_rand = 1 - z_hit`. The E-step weights each component by its current
/// mixing weight; the M-step is closed-form (`sigma^2 = sum r d^2 / sum r`). The half-normal's
/// mass beyond `d_max` is neglected (it is `erfc(d_max / (sigma sqrt 2))`, below 1e-8 for
/// `d_max > 6 sigma`). `d_max` is the largest distance a random reading could show: for scans
/// in a map, the map's largest obstacle distance ([`learn_from_scans`] uses it); `None` takes the
/// largest distance in the data. Distances beyond `d_max` are dropped. docs/models.md explains
/// how this maps onto Table 6.3's `q`.
///
/// # Errors
/// Too few finite distances ([`LikelihoodFieldError::TooFewReadings`](crate::LikelihoodFieldError::TooFewReadings)), or options out of range.
pub fn learn_from_distances(
    distances: &[f64],
    d_max: Option<f64>,
    max_range: f64,
    options: LearnOptions,
) -> Result<Learned, LikelihoodFieldError> {
    let limit = d_max
        .filter(|m| m.is_finite() && *m > 0.0)
        .unwrap_or(f64::INFINITY);
    let d: Vec<f64> = distances
        .iter()
        .copied()
        .filter(|d| d.is_finite() && *d >= 0.0 && *d <= limit)
        .collect();
    if d.len() < 10 {
        return Err(LikelihoodFieldError::TooFewReadings {
            needed: 10,
            found: d.len(),
        });
    }
    let d_max = if limit.is_finite() {
        limit
    } else {
        d.iter().copied().fold(0.0, f64::max).max(1e-6)
    };
    let n = d.len() as f64;
    let mut w_hit = 0.5;
    let mut sigma = (d.iter().map(|x| x * x).sum::<f64>() / n).sqrt().max(1e-4) * 0.5;
    let mut trace = Vec::new();
    let mut iterations = 0;
    let norm = (2.0 / std::f64::consts::PI).sqrt();
    for _ in 0..options.max_iterations {
        iterations += 1;
        let (mut sum_r, mut sum_rd2, mut ll) = (0.0, 0.0, 0.0);
        for &x in &d {
            let a = w_hit * norm / sigma * (-0.5 * (x / sigma).powi(2)).exp();
            let b = (1.0 - w_hit) / d_max;
            let p = a + b;
            let r = if p > 0.0 { a / p } else { 0.0 };
            sum_r += r;
            sum_rd2 += r * x * x;
            ll += p.max(f64::MIN_POSITIVE).ln();
        }
        trace.push(ll / n);
        w_hit = (sum_r / n).clamp(0.0, 1.0);
        if sum_r > 0.0 {
            sigma = (sum_rd2 / sum_r).sqrt().max(1e-6);
        }
        if let [.., prev, last] = trace[..]
            && (last - prev).abs() < options.tolerance
        {
            break;
        }
    }
    let params = LikelihoodFieldParams {
        z_hit: w_hit,
        z_rand: 1.0 - w_hit,
        sigma_hit: sigma,
        max_range,
        distance_cap: None,
    };
    params.validate()?;
    Ok(Learned {
        params,
        readings: d.len(),
        iterations,
        log_likelihood_trace: trace,
        max_distance: d_max,
    })
}

/// The endpoint distances of scans taken at known poses: for every valid reading below
/// `max_range` whose endpoint lies on a known cell of the map, the distance to the nearest
/// obstacle, interpolated bilinearly between cell centres.
///
/// Interpolated, not read from the containing cell: with cell distances, every endpoint that
/// falls inside an obstacle cell has distance exactly 0, and on a map built from the same scans
/// that is most of them; EM then shrinks sigma_hit toward 0 around that point mass (a degenerate
/// maximum). Interpolated distances are continuous (an endpoint on a wall's face reads about
/// half a cell).
pub fn endpoint_distances(
    grid: &OccupancyGrid,
    scans: &[(Pose2, RangeScan)],
    max_range: f64,
) -> Vec<f64> {
    endpoint_distances_in(&DistanceField::new(grid), grid, scans, max_range)
}

fn endpoint_distances_in(
    field: &DistanceField,
    grid: &OccupancyGrid,
    scans: &[(Pose2, RangeScan)],
    max_range: f64,
) -> Vec<f64> {
    let mut out = Vec::new();
    for (pose, scan) in scans {
        let g = scan.geometry();
        for k in 0..g.beam_count() {
            if let Reading::Valid(z) = scan.reading(k)
                && !Reading::reaches(z, max_range)
            {
                let [x, y] = g.endpoint(pose, k, f64::from(z));
                if grid
                    .state_at_world(x, y)
                    .is_some_and(|s| s != CellState::Unknown)
                {
                    let [u, v] = grid.geometry().world_to_grid(x, y);
                    let d = bilinear(field, u, v);
                    if d.is_finite() {
                        out.push(d);
                    }
                }
            }
        }
    }
    out
}

/// Learns the parameters from scans at known poses (e.g. a CARMEN log with corrected poses);
/// the uniform component spans the map's obstacle distances.
///
/// # Errors
/// Too few valid endpoints on the map to learn from ([`LikelihoodFieldError::TooFewReadings`](crate::LikelihoodFieldError::TooFewReadings)), or a `max_range` out of range.
pub fn learn_from_scans(
    grid: &OccupancyGrid,
    scans: &[(Pose2, RangeScan)],
    max_range: f64,
    options: LearnOptions,
) -> Result<Learned, LikelihoodFieldError> {
    let field = DistanceField::new(grid);
    let d_max = f64::from(field.max_finite());
    let distances = endpoint_distances_in(&field, grid, scans, max_range);
    learn_from_distances(&distances, Some(d_max), max_range, options)
}

sensor_models_core::option_setters!(LearnOptions {
    with_tolerance => tolerance: f64,
    with_max_iterations => max_iterations: usize,
});
