//! Table 6.3 of *Probabilistic Robotics* with a precomputed per-cell table: [`LikelihoodField`].

use sensor_models_core::{
    PoseChunks, PreparedScan, RangeScan, Reading, ScanModel, assert_beams_in_scan,
    assert_one_output_per_pose, in_pose_chunks, sin_cos,
};
use sensor_models_maps::{
    CellState, DistanceField, DistanceOptions, GridGeometry, OccupancyGrid, Pose2,
};

use crate::error::LikelihoodFieldError;
use crate::lanes::{LaneEndpoints, sum_nearest};
use crate::params::LikelihoodFieldParams;

/// What an endpoint in unknown space, or off the map, scores. Named `book` and `free` (the
/// CLI's `--unknown`, JSON).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum UnknownSpace {
    /// `book`, the book's rule (Table 6.3 discussion): an endpoint off the map or in an unknown cell gets
    /// `q = 1 / max_range`, "no information".
    #[default]
    #[serde(rename = "book")]
    Book,
    /// `free`, nav2_amcl's rule: unknown cells are free space (their distance to the nearest obstacle counts),
    /// and an endpoint off the map scores as if at the distance cap (nav2's
    /// `laser_likelihood_max_dist`; 2 m when the parameters set no cap).
    #[serde(rename = "free")]
    Amcl,
}

impl UnknownSpace {
    /// The name: `book` or `free`.
    pub fn name(self) -> &'static str {
        match self {
            UnknownSpace::Book => "book",
            UnknownSpace::Amcl => "free",
        }
    }
}

impl std::str::FromStr for UnknownSpace {
    type Err = sensor_models_core::InvalidValue;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        [UnknownSpace::Book, UnknownSpace::Amcl]
            .into_iter()
            .find(|u| u.name() == s)
            .ok_or_else(|| {
                sensor_models_core::InvalidValue::new("unknown", s, "expected book or free")
            })
    }
}

/// How an endpoint reads the distance field.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum EndpointLookup {
    /// The cell that contains the endpoint (one table read per beam).
    #[default]
    Cell,
    /// The distance interpolated bilinearly between the four nearest cell centres, then the
    /// formula (an `exp` and a `ln` per beam): sub-cell accuracy, about 10x slower.
    Bilinear,
}

/// Options of a [`LikelihoodField`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[non_exhaustive]
pub struct FieldOptions {
    /// Unknown space and off-map endpoints.
    pub unknown: UnknownSpace,
    /// Endpoint lookup.
    pub lookup: EndpointLookup,
}

/// The distance cap nav2 uses when none is given (its `laser_likelihood_max_dist` default).
pub const AMCL_DEFAULT_DISTANCE_CAP: f64 = 2.0;

/// The likelihood field model (Table 6.3) of one map, in log space.
///
/// Built once per map: the exact distance field of the map's obstacles (the maps crate), then a
/// table of `ln q` per cell, `q = z_hit N(d; 0, sigma_hit^2) + z_rand / max_range` (f32). A beam
/// then costs one endpoint transform, one table read and one add; a scan's log-likelihood is the
/// sum over its valid readings (max-range and invalid readings are skipped, per docs/architecture.md and
/// REP 117).
///
/// ```
/// use sensor_models_maps::{office, Pose2};
/// use sensor_models_likelihood_field::{FieldOptions, LikelihoodField, LikelihoodFieldParams};
/// use sensor_models_raycast::{RangeScan, ScanGeometry, ScanLayout};
///
/// let map = office();
/// let params = LikelihoodFieldParams { z_hit: 0.9, z_rand: 0.1, sigma_hit: 0.1, max_range: 10.0, distance_cap: None };
/// let field = LikelihoodField::new(&map.grid, params, FieldOptions::default()).unwrap();
/// // One beam straight ahead from the corridor, seeing the wall 0.9 m to the left.
/// let geometry = ScanGeometry::new(ScanLayout { angle_min: std::f64::consts::FRAC_PI_2, angle_increment: 0.1, beam_count: 1, range_min: 0.05, range_max: 10.0, sensor_pose: Pose2::IDENTITY }).unwrap();
/// let scan = RangeScan::new(geometry, vec![0.85]).unwrap();
/// let at_truth = field.scan_log_likelihood(&scan, &[0], &Pose2::new(6.5, 7.5, 0.0));
/// let too_far = field.scan_log_likelihood(&scan, &[0], &Pose2::new(6.5, 7.0, 0.0));
/// assert!(at_truth > too_far);
/// ```
#[derive(Clone, Debug)]
pub struct LikelihoodField {
    params: LikelihoodFieldParams,
    options: FieldOptions,
    geometry: GridGeometry,
    /// ln q per cell, row-major.
    log_q: Vec<f32>,
    /// ln q of an endpoint off the map.
    off_map: f64,
    /// For bilinear lookup: the (capped) distances and which cells are unknown.
    bilinear: Option<(DistanceField, Vec<bool>)>,
}

impl LikelihoodField {
    /// Builds the field of a grid: validates the parameters, computes the exact distance field
    /// (capped if the parameters say so) and the table.
    ///
    /// # Errors
    /// A parameter out of range ([`LikelihoodFieldParams::validate`](crate::LikelihoodFieldParams::validate)).
    pub fn new(
        grid: &OccupancyGrid,
        params: LikelihoodFieldParams,
        options: FieldOptions,
    ) -> Result<Self, LikelihoodFieldError> {
        params.validate()?;
        let cap = match options.unknown {
            UnknownSpace::Book => params.distance_cap,
            UnknownSpace::Amcl => Some(params.distance_cap.unwrap_or(AMCL_DEFAULT_DISTANCE_CAP)),
        };
        let field = DistanceField::with_options(
            grid,
            DistanceOptions::default()
                .with_cap(cap)
                .with_unknown_is_occupied(false),
        );
        let no_info = (1.0 / params.max_range).ln();
        let book = options.unknown == UnknownSpace::Book;
        let mut log_q = log_q_table(grid, &field, &params, book, no_info);
        // One entry more: 0, read by the nearest-cell score's lanes for an endpoint off the map
        // (which it counts and scores as `off_map`).
        log_q.push(0.0);
        let off_map = match options.unknown {
            UnknownSpace::Book => no_info,
            UnknownSpace::Amcl => params.q(cap.unwrap_or(AMCL_DEFAULT_DISTANCE_CAP)).ln(),
        };
        let bilinear = (options.lookup == EndpointLookup::Bilinear).then(|| {
            let unknown = grid
                .data()
                .iter()
                .map(|&v| book && CellState::of(v) == CellState::Unknown)
                .collect();
            (field, unknown)
        });
        Ok(Self {
            params,
            options,
            geometry: *grid.geometry(),
            log_q,
            off_map,
            bilinear,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &LikelihoodFieldParams {
        &self.params
    }

    /// The options.
    pub fn options(&self) -> &FieldOptions {
        &self.options
    }

    /// The table: ln q per cell, row-major, row 0 at the bottom.
    pub fn table(&self) -> &[f32] {
        &self.log_q[..self.log_q.len() - 1]
    }

    /// ln q of an endpoint off the map.
    pub fn off_map_log_q(&self) -> f64 {
        self.off_map
    }

    /// Heap memory in bytes.
    pub fn memory_bytes(&self) -> usize {
        self.log_q.len() * 4
            + self
                .bilinear
                .as_ref()
                .map_or(0, |(f, u)| f.memory_bytes() + u.len())
    }

    /// ln q of a beam endpoint at world point (x, y).
    pub fn log_q_at(&self, x: f64, y: f64) -> f64 {
        let [u, v] = self.geometry.world_to_grid(x, y);
        self.log_q_grid(u, v)
    }

    #[inline(always)]
    fn log_q_grid(&self, u: f64, v: f64) -> f64 {
        let (w, h) = (self.geometry.width(), self.geometry.height());
        if !(u >= 0.0 && v >= 0.0 && u < w as f64 && v < h as f64) {
            return self.off_map;
        }
        let (col, row) = ((u as usize).min(w - 1), (v as usize).min(h - 1));
        match &self.bilinear {
            None => f64::from(self.log_q[row * w + col]),
            Some((field, unknown)) => {
                if unknown[row * w + col] {
                    return f64::from(self.log_q[row * w + col]);
                }
                self.params.q(bilinear(field, u, v)).ln()
            }
        }
    }

    /// The endpoints (in the robot frame, in cells) of the beams that count: valid readings
    /// below `max_range`.
    fn endpoints(&self, scan: &RangeScan, beams: &[usize]) -> LaneEndpoints {
        assert_beams_in_scan(scan, beams);
        let g = scan.geometry();
        let inv = 1.0 / self.geometry.resolution();
        let all: Vec<[f64; 2]> = beams
            .iter()
            .filter_map(|&k| match scan.reading(k) {
                Reading::Valid(z) if !Reading::reaches(z, self.params.max_range) => {
                    let [x, y] = g.endpoint_in_robot(k, f64::from(z));
                    Some([x * inv, y * inv])
                }
                _ => None,
            })
            .collect();
        LaneEndpoints::new(all)
    }

    #[inline]
    fn score(&self, endpoints: &LaneEndpoints, pose: &Pose2) -> f64 {
        if !pose.is_finite() {
            return f64::NEG_INFINITY;
        }
        let [pu, pv] = self.geometry.world_to_grid(pose.x, pose.y);
        let (s, c) = sin_cos(pose.theta - self.geometry.origin().theta);
        let (w, h) = (self.geometry.width(), self.geometry.height());
        if self.bilinear.is_some() {
            return endpoints
                .all()
                .iter()
                .map(|&[ex, ey]| self.log_q_grid(pu + c * ex - s * ey, pv + s * ex + c * ey))
                .sum();
        }
        let table = &self.log_q[..];
        let off_map = self.off_map;
        // Shift by one cell so that truncation toward zero floors every point that matters:
        // a point left of (or below) the map truncates to a negative index, caught by one
        // unsigned comparison.
        let (pu1, pv1) = (pu + 1.0, pv + 1.0);
        let lookup = |[ex, ey]: [f64; 2]| -> f64 {
            let col = ((pu1 + c * ex - s * ey) as i64).wrapping_sub(1);
            let row = ((pv1 + s * ex + c * ey) as i64).wrapping_sub(1);
            if (col as u64) < w as u64 && (row as u64) < h as u64 {
                let index = row as usize * w + col as usize;
                table.get(index).map_or(off_map, |&q| f64::from(q))
            } else {
                off_map
            }
        };
        match sum_nearest(table, w, h, (pu, pv), (c, s), endpoints) {
            Some((sum, outside)) => sum + outside as f64 * off_map,
            // A pose off the map (or a map too large for the lanes): the f64 way.
            None => endpoints.all().iter().map(|&e| lookup(e)).sum(),
        }
    }

    /// Prepares beams `beams` of a scan for scoring at many poses: the endpoints of the valid
    /// readings below `max_range`, in the robot frame, computed once (Beluga's shape: prepare
    /// once per scan, then a cheap call per pose that allocates nothing).
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    pub fn prepare_scan(&self, scan: &RangeScan, beams: &[usize]) -> FieldScan<'_> {
        FieldScan {
            field: self,
            endpoints: self.endpoints(scan, beams),
        }
    }

    /// The log-likelihood `sum ln q` of the beams `beams` of a scan taken from robot pose
    /// `pose` (the scan's sensor mounting pose applied). Max-range and invalid readings are
    /// skipped; a non-finite pose gives `-inf`. To score one scan at many poses, prepare it
    /// once ([`LikelihoodField::prepare_scan`]).
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    pub fn scan_log_likelihood(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> f64 {
        self.prepare_scan(scan, beams).log_likelihood(pose)
    }

    /// The log-likelihood of one scan for each pose of a particle cloud, into `out` (same
    /// length); in parallel with the `parallel` feature.
    ///
    /// # Panics
    /// If `out` and `poses` differ in length, or a beam index is not a beam of the scan.
    pub fn scan_log_likelihoods(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        out: &mut [f64],
    ) {
        self.prepare_scan(scan, beams).log_likelihoods(poses, out);
    }
}

/// A scan prepared by [`LikelihoodField::prepare_scan`]: its endpoints in the robot frame, ready
/// to be scored at any number of poses without allocating.
#[derive(Clone, Debug)]
pub struct FieldScan<'a> {
    field: &'a LikelihoodField,
    /// Robot-frame endpoints of the beams that count, in cells.
    endpoints: LaneEndpoints,
}

impl FieldScan<'_> {
    /// How many beams count (valid readings below max range).
    pub fn beams_used(&self) -> usize {
        self.endpoints.all().len()
    }
}

impl PreparedScan for FieldScan<'_> {
    #[inline]
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        self.field.score(&self.endpoints, pose)
    }

    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        assert_one_output_per_pose(poses, out);
        in_pose_chunks(
            poses,
            out,
            endpoint_chunks(self.endpoints.all().len()),
            || (),
            |(), p, o| {
                for (o, p) in o.iter_mut().zip(p) {
                    *o = self.field.score(&self.endpoints, p);
                }
            },
        );
    }
}

/// How the fields' batch scores are cut: endpoints of work (about 1.5 ns each), not poses; the
/// threads pay from about 65,000 of them, 128 poses a task.
pub(crate) fn endpoint_chunks(endpoints: usize) -> PoseChunks {
    PoseChunks {
        work_per_pose: endpoints,
        ..PoseChunks::per_pose(128, 65_536)
    }
}

/// Table 6.3 as a [`ScanModel`]: the contract's off-map rule is [`UnknownSpace`]'s (the book's
/// `ln(1 / max_range)` per endpoint off the map, or the cap's value under AMCL's rule).
impl ScanModel for LikelihoodField {
    fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
        Box::new(self.prepare_scan(scan, beams))
    }
}

/// ln q per cell. Below the cap, distances are whole numbers of cells squared
/// (`k = (d / r)^2`), far fewer distinct than cells, so ln q is computed once per distinct `k`
/// (an `exp` and a `ln`), cached in a dense array, and read for each cell. Capped cells share the
/// cap's value, and beyond 40 sigma (where the Gaussian is 0 in f64) every cell shares
/// `ln(z_rand / max_range)`.
fn log_q_table(
    grid: &OccupancyGrid,
    field: &DistanceField,
    params: &LikelihoodFieldParams,
    book: bool,
    no_info: f64,
) -> Vec<f32> {
    let res = grid.geometry().resolution();
    let inv = 1.0 / res;
    let far = 40.0 * params.sigma_hit * inv;
    let k_far = (far * far).ceil().min(1e8) as usize;
    let far_value = (params.z_rand / params.max_range).ln() as f32;
    let cap = field.cap().unwrap_or(f32::INFINITY);
    let cap_value = params.q(f64::from(cap)).ln() as f32;
    let mut cache = vec![f32::NAN; k_far];
    grid.data()
        .iter()
        .zip(field.distances())
        .map(|(&v, &d)| {
            if book && CellState::of(v) == CellState::Unknown {
                return no_info as f32;
            }
            if d >= cap {
                return cap_value;
            }
            let cells = f64::from(d) * inv;
            // Whole numbers: rounding by truncation of k + 0.5 (no libm call).
            let k = (cells * cells + 0.5) as usize;
            match cache.get_mut(k) {
                Some(slot) => {
                    if slot.is_nan() {
                        *slot = params.q((k as f64).sqrt() * res).ln() as f32;
                    }
                    *slot
                }
                None => far_value,
            }
        })
        .collect()
}

/// The distance at grid point (u, v), interpolated between the centres of the four nearest
/// cells (clamped at the map's edge).
pub(crate) fn bilinear(field: &DistanceField, u: f64, v: f64) -> f64 {
    let g = field.geometry();
    let (w, h) = (g.width() as f64, g.height() as f64);
    let x = (u - 0.5).clamp(0.0, w - 1.0);
    let y = (v - 0.5).clamp(0.0, h - 1.0);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (c0, r0) = (x0 as usize, y0 as usize);
    let c1 = (c0 + 1).min(g.width() - 1);
    let r1 = (r0 + 1).min(g.height() - 1);
    let d = |c: usize, r: usize| f64::from(field.get(c, r));
    let (a, b, cc, dd) = (d(c0, r0), d(c1, r0), d(c0, r1), d(c1, r1));
    if !(a.is_finite() && b.is_finite() && cc.is_finite() && dd.is_finite()) {
        return f64::INFINITY;
    }
    (a * (1.0 - fx) + b * fx) * (1.0 - fy) + (cc * (1.0 - fx) + dd * fx) * fy
}

sensor_models_core::option_setters!(FieldOptions {
    with_unknown => unknown: UnknownSpace,
    with_lookup => lookup: EndpointLookup,
});
