//! `sensor_models.BeamModel` and `sensor_models.LikelihoodField`: Table 6.1 and Table 6.3 on
//! arrays. Each `score` takes a scan (ranges and its angles) and (N, 3) poses and returns (N,)
//! log-likelihoods, through the Rust `ScanModel` trait.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rand::SeedableRng;
use sm::beam::{BeamModel as RustBeamModel, BeamParams, BeamScanModel, BeamScorer, Evaluation};
use sm::core::{Pose2, RangeScan, ScanGeometry, ScanLayout, ScanModel};
use sm::likelihood_field::{
    FieldOptions, LikelihoodField as RustField, LikelihoodFieldParams, UnknownSpace,
};

/// The learned parameters and EM's report as a dict.
fn learned_dict<'py>(
    py: Python<'py>,
    params: &[(&str, f64)],
    iterations: usize,
    trace: &[f64],
    count: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in params {
        d.set_item(*k, *v)?;
    }
    d.set_item("iterations", iterations)?;
    d.set_item("log_likelihood", trace.last().copied().unwrap_or(f64::NAN))?;
    d.set_item("count", count)?;
    Ok(d)
}

use crate::arrays::{self, value_error};
use crate::casters::Caster;
use crate::maps::Map;

/// A scan from its ranges (metres; NaN and inf as REP 117 says) and its angles.
pub(crate) fn scan_of(
    ranges: &PyReadonlyArray1<'_, f32>,
    angle_min: f64,
    angle_increment: f64,
    range_max: f64,
    range_min: f64,
) -> PyResult<RangeScan> {
    let ranges = arrays::slice1(ranges, "ranges")?.to_vec();
    let geometry = ScanGeometry::new(ScanLayout {
        angle_min,
        angle_increment,
        beam_count: ranges.len(),
        range_min,
        range_max,
        sensor_pose: Pose2::IDENTITY,
    })
    .map_err(value_error)?;
    RangeScan::new(geometry, ranges).map_err(value_error)
}

/// The beams to score: all, or the given indices (each checked).
pub(crate) fn beams_of(beams: Option<Vec<usize>>, count: usize) -> PyResult<Vec<usize>> {
    match beams {
        None => Ok((0..count).collect()),
        Some(b) => match b.iter().find(|&&k| k >= count) {
            Some(k) => Err(PyValueError::new_err(format!(
                "beams: index {k} is not a beam of a {count}-beam scan"
            ))),
            None => Ok(b),
        },
    }
}

/// A scan request's parts: the scan (ranges at `angle_min + k angle_increment`), the beams to
/// score (checked), and the poses of an (N, 3) array.
pub(crate) fn scan_request(
    ranges: &PyReadonlyArray1<'_, f32>,
    angle_min: f64,
    angle_increment: f64,
    max_range: f64,
    poses: &PyReadonlyArray2<'_, f64>,
    beams: Option<Vec<usize>>,
) -> PyResult<(RangeScan, Vec<usize>, Vec<Pose2>)> {
    let scan = scan_of(ranges, angle_min, angle_increment, max_range, 0.0)?;
    let beams = beams_of(beams, scan.geometry().beam_count())?;
    let poses = arrays::poses(poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
    Ok((scan, beams, poses))
}

/// `model`'s log-likelihood of the scan at each pose, the GIL released.
pub(crate) fn score_with(
    py: Python<'_>,
    model: &dyn ScanModel,
    scan: &RangeScan,
    beams: &[usize],
    poses: &[Pose2],
) -> Vec<f64> {
    let mut out = vec![0.0; poses.len()];
    py.detach(|| model.scan_log_likelihoods(scan, beams, poses, &mut out));
    out
}

/// The beam model of Table 6.1: `BeamModel(z_hit, z_short, z_max, z_rand, sigma_hit,
/// lambda_short, max_range)` (weights summing to 1).
#[pyclass(module = "sensor_models", frozen)]
pub struct BeamModel {
    model: RustBeamModel,
}

impl BeamModel {
    /// The Rust model.
    pub(crate) fn inner(&self) -> &RustBeamModel {
        &self.model
    }
}

#[pymethods]
impl BeamModel {
    #[new]
    #[pyo3(signature = (z_hit, z_short, z_max, z_rand, sigma_hit, lambda_short, max_range))]
    fn new(
        z_hit: f64,
        z_short: f64,
        z_max: f64,
        z_rand: f64,
        sigma_hit: f64,
        lambda_short: f64,
        max_range: f64,
    ) -> PyResult<Self> {
        let params = BeamParams {
            z_hit,
            z_short,
            z_max,
            z_rand,
            sigma_hit,
            lambda_short,
            max_range,
        };
        Ok(Self {
            model: RustBeamModel::new(params).map_err(value_error)?,
        })
    }

    /// p(z | z*) for each pair: `z` and `z_star` (K,) float64 -> (K,) float64 (a reading at
    /// max range is the max-range event's probability mass).
    fn density<'py>(
        &self,
        py: Python<'py>,
        z: PyReadonlyArray1<'py, f64>,
        z_star: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (z, s) = arrays::paired(&z, "z", &z_star, "z_star")?;
        let out: Vec<f64> = z
            .iter()
            .zip(s)
            .map(|(&z, &s)| self.model.density(z, s))
            .collect();
        Ok(PyArray1::from_vec(py, out))
    }

    /// The four weighted components at each pair: `z`, `z_star` (K,) float64 -> dict of (K,)
    /// float64 arrays `hit`, `short`, `max` (the max-range probability mass, at z >= max
    /// range), `rand`; their sum is `density`.
    fn components<'py>(
        &self,
        py: Python<'py>,
        z: PyReadonlyArray1<'py, f64>,
        z_star: PyReadonlyArray1<'py, f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let (z, s) = arrays::paired(&z, "z", &z_star, "z_star")?;
        let c: Vec<_> = z
            .iter()
            .zip(s)
            .map(|(&z, &s)| self.model.components(z, s))
            .collect();
        let d = PyDict::new(py);
        d.set_item("hit", PyArray1::from_iter(py, c.iter().map(|c| c.hit)))?;
        d.set_item("short", PyArray1::from_iter(py, c.iter().map(|c| c.short)))?;
        d.set_item("max", PyArray1::from_iter(py, c.iter().map(|c| c.max)))?;
        d.set_item("rand", PyArray1::from_iter(py, c.iter().map(|c| c.rand)))?;
        Ok(d)
    }

    /// Readings drawn from p(z | z*) for each `z_star` (K,) float64 -> (K,) float64 (exact:
    /// the mixture's component, then the component; seeded).
    #[pyo3(signature = (z_star, seed = 0))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        z_star: PyReadonlyArray1<'py, f64>,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let s = arrays::slice1(&z_star, "z_star")?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let out: Vec<f64> = s.iter().map(|&z| self.model.sample(z, &mut rng)).collect();
        Ok(PyArray1::from_vec(py, out))
    }

    /// EM (Table 6.2, from the documented starts, the best kept) on (z, z*) pairs: `z` and
    /// `z_star` (K,) float64 -> (BeamModel, dict with `iterations`, `log_likelihood` per pair,
    /// `count`).
    #[staticmethod]
    fn learn<'py>(
        py: Python<'py>,
        z: PyReadonlyArray1<'py, f64>,
        z_star: PyReadonlyArray1<'py, f64>,
        max_range: f64,
    ) -> PyResult<(Self, Bound<'py, PyDict>)> {
        let (z, s) = arrays::paired(&z, "z", &z_star, "z_star")?;
        let pairs: Vec<[f64; 2]> = z.iter().zip(s).map(|(&z, &s)| [z, s]).collect();
        let learned = py
            .detach(|| sm::beam::learn_from_pairs(&pairs, max_range, Default::default()))
            .map_err(value_error)?;
        let p = learned.params;
        let report = learned_dict(
            py,
            &[
                ("z_hit", p.z_hit),
                ("z_short", p.z_short),
                ("z_max", p.z_max),
                ("z_rand", p.z_rand),
                ("sigma_hit", p.sigma_hit),
                ("lambda_short", p.lambda_short),
            ],
            learned.iterations,
            &learned.log_likelihood_trace,
            learned.pairs,
        )?;
        Ok((
            Self {
                model: RustBeamModel::new(p).map_err(value_error)?,
            },
            report,
        ))
    }

    /// The parameters as a dict.
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = self.model.params();
        let d = PyDict::new(py);
        for (k, v) in [
            ("z_hit", p.z_hit),
            ("z_short", p.z_short),
            ("z_max", p.z_max),
            ("z_rand", p.z_rand),
            ("sigma_hit", p.sigma_hit),
            ("lambda_short", p.lambda_short),
            ("max_range", p.max_range),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// ln p(scan | pose, map) at each pose: the scan's `ranges` (B,) float32 at angles
    /// `angle_min + k * angle_increment` (sensor at the robot's origin), `poses` (N, 3)
    /// float64, the expected ranges cast by `caster` -> (N,) float64. `beams`: indices to score
    /// (default all).
    #[pyo3(signature = (caster, ranges, angle_min, angle_increment, poses, beams = None))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn score<'py>(
        &self,
        py: Python<'py>,
        caster: &Caster,
        ranges: PyReadonlyArray1<'py, f32>,
        angle_min: f64,
        angle_increment: f64,
        poses: PyReadonlyArray2<'py, f64>,
        beams: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let max_range = self.model.params().max_range;
        let (scan, beams, poses) = scan_request(
            &ranges,
            angle_min,
            angle_increment,
            max_range,
            &poses,
            beams,
        )?;
        let model = BeamScanModel::new(
            BeamScorer::new(self.model, Evaluation::Direct),
            caster.inner(),
        );
        Ok(PyArray1::from_vec(
            py,
            score_with(py, &model, &scan, &beams, &poses),
        ))
    }
}

/// The likelihood field of Table 6.3 over a map: `LikelihoodField(map, z_hit, z_rand,
/// sigma_hit, max_range, distance_cap=None, unknown="book")` (`unknown="free"`: nav2's rule,
/// unknown cells are free space).
#[pyclass(module = "sensor_models", frozen)]
pub struct LikelihoodField {
    field: RustField,
    max_range: f64,
}

impl LikelihoodField {
    /// The Rust field.
    pub(crate) fn inner(&self) -> &RustField {
        &self.field
    }

    /// Its maximum range.
    pub(crate) fn max_range(&self) -> f64 {
        self.max_range
    }
}

#[pymethods]
impl LikelihoodField {
    #[new]
    #[pyo3(signature = (map, z_hit, z_rand, sigma_hit, max_range, distance_cap = None, unknown = "book"))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn new(
        py: Python<'_>,
        map: &Map,
        z_hit: f64,
        z_rand: f64,
        sigma_hit: f64,
        max_range: f64,
        distance_cap: Option<f64>,
        unknown: &str,
    ) -> PyResult<Self> {
        let unknown = match unknown {
            "book" => UnknownSpace::Book,
            "free" => UnknownSpace::Amcl,
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown must be \"book\" or \"free\", got {other:?}"
                )));
            }
        };
        let params = LikelihoodFieldParams {
            z_hit,
            z_rand,
            sigma_hit,
            max_range,
            distance_cap,
        };
        let field = py
            .detach(|| {
                RustField::new(
                    &map.grid,
                    params,
                    FieldOptions::default().with_unknown(unknown),
                )
            })
            .map_err(value_error)?;
        Ok(Self { field, max_range })
    }

    /// EM for z_hit, z_rand, sigma_hit from endpoint distances (metres to the nearest
    /// obstacle, (K,) float64): a half-normal for hits plus a uniform on [0, d_max] (`d_max`
    /// default: the largest distance) -> dict with `z_hit`, `z_rand`, `sigma_hit`,
    /// `iterations`, `log_likelihood` per reading, `count`.
    #[staticmethod]
    #[pyo3(signature = (distances, max_range, d_max = None))]
    fn learn<'py>(
        py: Python<'py>,
        distances: PyReadonlyArray1<'py, f64>,
        max_range: f64,
        d_max: Option<f64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let d = arrays::slice1(&distances, "distances")?;
        let learned = py
            .detach(|| {
                sm::likelihood_field::learn_from_distances(d, d_max, max_range, Default::default())
            })
            .map_err(value_error)?;
        let p = learned.params;
        learned_dict(
            py,
            &[
                ("z_hit", p.z_hit),
                ("z_rand", p.z_rand),
                ("sigma_hit", p.sigma_hit),
            ],
            learned.iterations,
            &learned.log_likelihood_trace,
            learned.readings,
        )
    }

    /// ln p(scan | pose, map) at each pose (see `BeamModel.score`; no caster needed).
    #[pyo3(signature = (ranges, angle_min, angle_increment, poses, beams = None))]
    fn score<'py>(
        &self,
        py: Python<'py>,
        ranges: PyReadonlyArray1<'py, f32>,
        angle_min: f64,
        angle_increment: f64,
        poses: PyReadonlyArray2<'py, f64>,
        beams: Option<Vec<usize>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (scan, beams, poses) = scan_request(
            &ranges,
            angle_min,
            angle_increment,
            self.max_range,
            &poses,
            beams,
        )?;
        Ok(PyArray1::from_vec(
            py,
            score_with(py, &self.field, &scan, &beams, &poses),
        ))
    }
}
