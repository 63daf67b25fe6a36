//! `sensor_models.likelihood_exponent`: the exponent on a scan's likelihood learned from scans
//! at known poses (the umbrella crate's `estimate_likelihood_exponent`), for the filter's
//! `likelihood_exponent`.

use numpy::{PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sm::core::{Pose2, RangeScan, ScanGeometry, ScanLayout, ScanModel};
use sm::localization::{ExponentEstimate, ScoreSteps, estimate_likelihood_exponent};

use crate::arrays::{self, value_error};
use crate::casters::Caster;
use crate::localization::with_scan_model;
use crate::models::beams_of;

/// The exponent for a filter's `likelihood_exponent`, from `ranges` (S, beams) float32 scans
/// (at `angle_min + k angle_increment`) taken at `poses` (S, 3) known poses (corrected ones,
/// not the scans the filter will be judged on): `3 / tr(H^-1 J)`, at most 1, where `J` is the
/// variance of a scan's score and `H` what it would be were its beams independent (the composite
/// likelihood's magnitude adjustment; docs/models.md). `model` is a `LikelihoodField`,
/// `AmclLikelihoodField`, or `BeamModel` with its `caster`; `beams` the filter's (default all);
/// `steps` the finite-difference steps (metres, radians). Returns a dict: `exponent`,
/// `unclamped`, `inflation` (the eigenvalues of `H^-1 J`), `scans`, `beams`.
#[pyfunction]
#[pyo3(signature = (model, ranges, angle_min, angle_increment, poses, caster = None, beams = None, steps = None))]
#[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
pub fn likelihood_exponent<'py>(
    py: Python<'py>,
    model: &Bound<'py, PyAny>,
    ranges: PyReadonlyArray2<'py, f32>,
    angle_min: f64,
    angle_increment: f64,
    poses: PyReadonlyArray2<'py, f64>,
    caster: Option<PyRef<'py, Caster>>,
    beams: Option<Vec<usize>>,
    steps: Option<(f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = ScoreSteps::default();
    let steps = steps.unwrap_or((d.xy, d.theta));
    let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
    let shape = ranges.shape().to_vec();
    if shape[0] != poses.len() {
        return Err(PyValueError::new_err(format!(
            "ranges has {} scans but poses {}: one pose per scan",
            shape[0],
            poses.len()
        )));
    }
    arrays::require_c_contiguous(&*ranges, "ranges")?;
    let flat = ranges
        .as_slice()
        .map_err(|_| PyValueError::new_err("ranges must be C-contiguous"))?;
    let scans_of = |max_range: f64| -> PyResult<Vec<RangeScan>> {
        let geometry = ScanGeometry::new(ScanLayout {
            angle_min,
            angle_increment,
            beam_count: shape[1],
            range_min: 0.0,
            range_max: max_range,
            sensor_pose: Pose2::IDENTITY,
        })
        .map_err(value_error)?;
        flat.chunks_exact(shape[1].max(1))
            .map(|row| RangeScan::new(geometry.clone(), row.to_vec()).map_err(value_error))
            .collect()
    };
    let beams = beams_of(beams, shape[1])?;
    let steps = ScoreSteps {
        xy: steps.0,
        theta: steps.1,
    };
    let run = |scorer: &dyn ScanModel, scans: &[RangeScan]| -> PyResult<ExponentEstimate> {
        py.detach(|| {
            estimate_likelihood_exponent(
                scorer,
                scans.iter().zip(poses.iter().copied()),
                &beams,
                steps,
            )
        })
        .map_err(value_error)
    };
    let estimate = with_scan_model(model, caster, "likelihood_exponent", |scorer, max_range| {
        run(scorer, &scans_of(max_range)?)
    })?;
    let d = PyDict::new(py);
    d.set_item("exponent", estimate.exponent)?;
    d.set_item("unclamped", estimate.unclamped)?;
    d.set_item("inflation", estimate.inflation.to_vec())?;
    d.set_item("scans", estimate.scans)?;
    d.set_item("beams", estimate.beams)?;
    Ok(d)
}
