//! nav2_amcl's likelihood field models, reproduced for users who migrate:
//! [`AmclLikelihoodField`].
//!
//! Not the default, and not the book's model (docs/models.md says why):
//! - the Gaussian is unnormalized: `pz = z_hit exp(-d^2 / (2 sigma^2)) + z_rand / max_range`;
//! - `LikelihoodFieldModel` aggregates by `1 + sum pz^3` (not a likelihood);
//! - `LikelihoodFieldModelProb` multiplies (`sum ln pz` here) and can skip beams that too few
//!   particles explain once the cloud has converged;
//! - only cells of value exactly 100 are obstacles (values 1..99 and -1 are not), distances are
//!   capped at `laser_likelihood_max_dist`, and an endpoint off the map scores as at the cap;
//! - endpoints map to cells by `floor((x - origin_x) / resolution + 0.5)`, half a cell off the
//!   ROS convention, and the map's origin yaw is ignored (as nav2's `MAP_GXWX` does).

use sensor_models_core::{
    PreparedScan, RangeScan, Reading, ScanModel, assert_beams_in_scan, assert_one_output_per_pose,
    in_pose_chunks, sin_cos,
};
use sensor_models_maps::{DistanceField, OccupancyGrid, Pose2};

use crate::error::LikelihoodFieldError;
use crate::field::{AMCL_DEFAULT_DISTANCE_CAP, endpoint_chunks};
use crate::lanes::{LaneEndpoints, sum_nearest};
use crate::params::LikelihoodFieldParams;

/// nav2's beam-skipping thresholds (`do_beamskip` and friends), with nav2's defaults.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BeamSkip {
    /// An endpoint closer than this (metres) to an obstacle "agrees with the map"
    /// (`beam_skip_distance`, 0.5).
    pub distance: f64,
    /// A beam counts when more than this share of particles agree on it
    /// (`beam_skip_threshold`, 0.3).
    pub threshold: f64,
    /// If at least this share of beams is skipped, none is (`beam_skip_error_threshold`, 0.9).
    pub error_threshold: f64,
}

impl Default for BeamSkip {
    fn default() -> Self {
        Self {
            distance: 0.5,
            threshold: 0.3,
            error_threshold: 0.9,
        }
    }
}

/// How [`AmclLikelihoodField`]'s [`ScanModel`] combines its beams: nav2's two laser models.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AmclAggregation {
    /// nav2's `likelihood_field` (its default): the weight factor `1 + sum pz^3`, scored as
    /// its logarithm `ln(1 + sum pz^3)`. Not a likelihood (docs/models.md).
    #[default]
    CubeSum,
    /// nav2's `likelihood_field_prob` without beam skipping: `sum ln pz`. Beam skipping looks at
    /// the whole cloud, so it is not a per-pose score: use
    /// [`AmclLikelihoodField::prob_log_weights`] for it.
    Product,
}

/// nav2_amcl's likelihood field over one map (see the module documentation).
///
/// As a [`ScanModel`] it scores by its [`AmclAggregation`] ([`AmclLikelihoodField::with_aggregation`]);
/// an endpoint off the map scores as at the distance cap, as nav2 does.
#[derive(Clone, Debug)]
pub struct AmclLikelihoodField {
    params: LikelihoodFieldParams,
    aggregation: AmclAggregation,
    origin: [f64; 2],
    resolution: f64,
    width: usize,
    height: usize,
    /// Capped distance to the nearest cell of value 100, per cell (metres).
    occ_dist: Vec<f32>,
    max_occ_dist: f64,
    /// Per cell, nav2's `pz^3` (cube sum) and `ln pz` (product), so that the [`ScanModel`]
    /// reads one value per beam instead of evaluating an exp (and a ln); and the same two off
    /// the map. Each table holds one entry more, 0, read by the scoring lanes off the map.
    cube: Vec<f32>,
    log_pz: Vec<f32>,
    off_map: (f32, f32),
}

impl AmclLikelihoodField {
    /// Builds nav2's distance map: obstacles are cells of value 100, distances capped at the
    /// parameters' `distance_cap` (nav2's `laser_likelihood_max_dist`, default 2 m).
    ///
    /// # Errors
    /// A parameter out of range ([`LikelihoodFieldParams::validate`](crate::LikelihoodFieldParams::validate)).
    pub fn new(
        grid: &OccupancyGrid,
        params: LikelihoodFieldParams,
    ) -> Result<Self, LikelihoodFieldError> {
        params.validate()?;
        let max_occ_dist = params.distance_cap.unwrap_or(AMCL_DEFAULT_DISTANCE_CAP);
        let mask: Vec<bool> = grid.data().iter().map(|&v| v == 100).collect();
        let field = DistanceField::from_mask(*grid.geometry(), &mask, Some(max_occ_dist));
        let g = grid.geometry();
        let denom = 2.0 * params.sigma_hit * params.sigma_hit;
        let rand = params.z_rand / params.max_range;
        let pz_of = |z: f64| params.z_hit * (-(z * z) / denom).exp() + rand;
        let occ_dist = field.distances().to_vec();
        // Each with one entry more, 0, which the scoring lanes read off the map.
        let cube = occ_dist
            .iter()
            .map(|&z| pz_of(f64::from(z)).powi(3) as f32)
            .chain([0.0])
            .collect();
        let log_pz = occ_dist
            .iter()
            .map(|&z| pz_of(f64::from(z)).ln() as f32)
            .chain([0.0])
            .collect();
        let off = pz_of(max_occ_dist);
        Ok(Self {
            params,
            aggregation: AmclAggregation::default(),
            origin: [g.origin().x, g.origin().y],
            resolution: g.resolution(),
            width: g.width(),
            height: g.height(),
            occ_dist,
            max_occ_dist,
            cube,
            log_pz,
            off_map: (off.powi(3) as f32, off.ln() as f32),
        })
    }

    /// The same field, scored as a [`ScanModel`] by `aggregation`.
    pub fn with_aggregation(mut self, aggregation: AmclAggregation) -> Self {
        self.aggregation = aggregation;
        self
    }

    /// How the [`ScanModel`] combines beams.
    pub fn aggregation(&self) -> AmclAggregation {
        self.aggregation
    }

    /// nav2's `pz` and, on the map, the endpoint's obstacle distance.
    #[inline]
    pub fn pz(&self, x: f64, y: f64) -> (f64, Option<f64>) {
        let denom = 2.0 * self.params.sigma_hit * self.params.sigma_hit;
        let rand = self.params.z_rand / self.params.max_range;
        let mi = ((x - self.origin[0]) / self.resolution + 0.5).floor();
        let mj = ((y - self.origin[1]) / self.resolution + 0.5).floor();
        if mi >= 0.0 && mj >= 0.0 && mi < self.width as f64 && mj < self.height as f64 {
            let z = f64::from(self.occ_dist[mj as usize * self.width + mi as usize]);
            (self.params.z_hit * (-(z * z) / denom).exp() + rand, Some(z))
        } else {
            let max_dist_prob = (-(self.max_occ_dist * self.max_occ_dist) / denom).exp();
            (self.params.z_hit * max_dist_prob + rand, None)
        }
    }

    /// The world endpoints of the scan's beams for a robot pose; `None` for the beams nav2
    /// skips (max range, NaN; below range_min nav2 has already turned into max range).
    fn endpoints(&self, scan: &RangeScan, beams: &[usize], pose: &Pose2) -> Vec<Option<[f64; 2]>> {
        let g = scan.geometry();
        beams
            .iter()
            .map(|&k| match scan.reading(k) {
                Reading::Valid(r) if !Reading::reaches(r, self.params.max_range) => {
                    Some(g.endpoint(pose, k, f64::from(r)))
                }
                _ => None,
            })
            .collect()
    }

    /// nav2's `LikelihoodFieldModel` weight factor of each particle: `1 + sum pz^3`.
    pub fn cube_sum_weights(&self, scan: &RangeScan, beams: &[usize], poses: &[Pose2]) -> Vec<f64> {
        poses
            .iter()
            .map(|p| {
                1.0 + self
                    .endpoints(scan, beams, p)
                    .into_iter()
                    .flatten()
                    .map(|[x, y]| self.pz(x, y).0.powi(3))
                    .sum::<f64>()
            })
            .collect()
    }

    /// nav2's `LikelihoodFieldModelProb` log weight factor of each particle, `sum ln pz`, with
    /// beam skipping when `skip` is given and the cloud has `converged` (nav2 skips beams only
    /// then). Departure: nav2, when it falls back to all beams, also reads stale values for the
    /// beams it skipped as max range; here those beams never count.
    pub fn prob_log_weights(
        &self,
        scan: &RangeScan,
        beams: &[usize],
        poses: &[Pose2],
        skip: Option<BeamSkip>,
        converged: bool,
    ) -> Vec<f64> {
        let n = beams.len();
        let mut pz = vec![f64::NAN; poses.len() * n];
        let mut agree = vec![0usize; n];
        let skip_distance = skip.map_or(f64::NEG_INFINITY, |s| s.distance);
        for (row, p) in pz.chunks_mut(n.max(1)).zip(poses) {
            for (i, e) in self.endpoints(scan, beams, p).into_iter().enumerate() {
                if let Some([x, y]) = e {
                    let (value, z) = self.pz(x, y);
                    row[i] = value;
                    if z.is_some_and(|z| z < skip_distance) {
                        agree[i] += 1;
                    }
                }
            }
        }
        let mask: Vec<bool> = match skip {
            Some(s) if converged && !poses.is_empty() => {
                let mask: Vec<bool> = agree
                    .iter()
                    .map(|&c| c as f64 / poses.len() as f64 > s.threshold)
                    .collect();
                let skipped = mask.iter().filter(|&&m| !m).count();
                if skipped as f64 >= n as f64 * s.error_threshold {
                    vec![true; n]
                } else {
                    mask
                }
            }
            _ => vec![true; n],
        };
        pz.chunks(n.max(1))
            .take(poses.len())
            .map(|row| {
                row.iter()
                    .zip(&mask)
                    .filter(|&(v, &m)| m && !v.is_nan())
                    .map(|(v, _)| v.ln())
                    .sum()
            })
            .collect()
    }

    /// Prepares beams `beams` of a scan: the robot-frame endpoints of the readings nav2 uses.
    ///
    /// # Panics
    /// If a beam index is not a beam of the scan.
    pub fn prepare_scan(&self, scan: &RangeScan, beams: &[usize]) -> AmclScan<'_> {
        assert_beams_in_scan(scan, beams);
        let g = scan.geometry();
        let inv = 1.0 / self.resolution;
        let endpoints = beams
            .iter()
            .filter_map(|&k| match scan.reading(k) {
                Reading::Valid(r) if !Reading::reaches(r, self.params.max_range) => {
                    let [x, y] = g.endpoint_in_robot(k, f64::from(r));
                    Some([x * inv, y * inv])
                }
                _ => None,
            })
            .collect();
        AmclScan {
            field: self,
            endpoints: LaneEndpoints::new(endpoints),
        }
    }
}

/// A scan prepared by [`AmclLikelihoodField::prepare_scan`].
#[derive(Clone, Debug)]
pub struct AmclScan<'a> {
    field: &'a AmclLikelihoodField,
    /// Robot-frame endpoints of the readings nav2 uses, in cells.
    endpoints: LaneEndpoints,
}

impl PreparedScan for AmclScan<'_> {
    /// nav2's score of one pose from the per-cell tables: the endpoint's cell by nav2's rule
    /// (`floor((x - origin) / resolution + 0.5)`, the origin's yaw ignored as nav2 does), one
    /// read per beam, the pose's sin and cos once. Equals [`AmclLikelihoodField::pz`]'s values
    /// to f32 rounding (the tests compare them).
    fn log_likelihood(&self, pose: &Pose2) -> f64 {
        if !pose.is_finite() {
            return f64::NEG_INFINITY;
        }
        let f = self.field;
        let (sin, cos) = sin_cos(pose.theta);
        let inv = 1.0 / f.resolution;
        let (w, h) = (f.width as f64, f.height as f64);
        let (table, off) = match f.aggregation {
            AmclAggregation::CubeSum => (&f.cube, f.off_map.0),
            AmclAggregation::Product => (&f.log_pz, f.off_map.1),
        };
        // nav2's cell of an endpoint, floor((x - origin) / resolution + 0.5), in grid units.
        let pu = (pose.x - f.origin[0]) * inv + 0.5;
        let pv = (pose.y - f.origin[1]) * inv + 0.5;
        let total = match sum_nearest(
            table,
            f.width,
            f.height,
            (pu, pv),
            (cos, sin),
            &self.endpoints,
        ) {
            Some((sum, outside)) => sum + outside as f64 * f64::from(off),
            // The pose off the map (or a map too large for the lanes): the f64 way.
            None => self
                .endpoints
                .all()
                .iter()
                .map(|&[ex, ey]| {
                    let u = pu + cos * ex - sin * ey;
                    let v = pv + sin * ex + cos * ey;
                    // Truncation is floor for the non-negative values that pass.
                    let value = if u >= 0.0 && v >= 0.0 && u < w && v < h {
                        table[v as usize * f.width + u as usize]
                    } else {
                        off
                    };
                    f64::from(value)
                })
                .sum(),
        };
        match f.aggregation {
            AmclAggregation::CubeSum => total.ln_1p(),
            AmclAggregation::Product => total,
        }
    }

    /// Each pose in turn; in parallel with the `parallel` feature.
    fn log_likelihoods(&self, poses: &[Pose2], out: &mut [f64]) {
        assert_one_output_per_pose(poses, out);
        in_pose_chunks(
            poses,
            out,
            endpoint_chunks(self.endpoints.all().len()),
            || (),
            |(), p, o| {
                for (o, p) in o.iter_mut().zip(p) {
                    *o = self.log_likelihood(p);
                }
            },
        );
    }
}

/// nav2's models as a [`ScanModel`] (see [`AmclAggregation`]).
impl ScanModel for AmclLikelihoodField {
    fn prepare<'a>(&'a self, scan: &RangeScan, beams: &[usize]) -> Box<dyn PreparedScan + 'a> {
        Box::new(self.prepare_scan(scan, beams))
    }
}
