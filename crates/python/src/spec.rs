//! `sensor_models.FilterModel`: a measurement model built from a model spec, the same
//! description (`{"model": "amcl-prob", "max_range": 30, ...}`) the CLI's flags and the
//! interactive page parse into, with the same names and defaults (`spec.defaults` of the
//! localization crate).

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyString;
use sm::localization::{FilterModel as RustFilterModel, ModelSpec};

use crate::maps::Map;
use crate::models::scan_request;

/// A measurement model from a spec: `FilterModel(map, spec)`, `spec` a dict or a JSON string
/// with `model` (`beam`, `likelihood-field`, `amcl`, `amcl-prob`) and `max_range`, and
/// optionally `caster`, `ray_unknown`, `beam` (the beam model's parameters), `renormalize`,
/// `field` (`z_hit`, `z_rand`, `sigma_hit`), `unknown`, `max_dist`, `beam_skip`; what it leaves
/// out is nav2's default. `ParticleFilter.update(..., model=FilterModel)` scores with it
/// (nav2's beam skipping included when the spec asks for it).
#[pyclass(module = "sensor_models", frozen)]
pub struct FilterModel {
    model: RustFilterModel<'static>,
    spec: ModelSpec,
}

impl FilterModel {
    /// The Rust model.
    pub(crate) fn inner(&self) -> &RustFilterModel<'static> {
        &self.model
    }

    /// The spec's maximum range.
    pub(crate) fn max_range(&self) -> f64 {
        self.spec.max_range
    }
}

#[pymethods]
impl FilterModel {
    #[new]
    fn new(py: Python<'_>, map: &Map, spec: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = if spec.is_instance_of::<PyString>() {
            spec.extract::<String>()?
        } else {
            let json = py.import("json")?;
            json.call_method1("dumps", (spec,))?.extract::<String>()?
        };
        let spec = ModelSpec::from_json_str(&text)
            .map_err(|e| PyValueError::new_err(format!("spec: {e}")))?;
        let model = py
            .detach(|| spec.build(&map.grid))
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { model, spec })
    }

    /// The model's name.
    #[getter]
    fn model(&self) -> &'static str {
        self.model.kind().name()
    }

    /// The whole spec, every default filled in, as JSON.
    #[getter]
    fn spec(&self) -> String {
        self.spec.to_json_string()
    }

    /// Whether nav2's beam skipping is on.
    #[getter]
    fn beam_skipping(&self) -> bool {
        self.model.beam_skipping()
    }

    /// The log-likelihood of the scan (`ranges` (B,) float32 at `angle_min + k *
    /// angle_increment`) at each of `poses` (N, 3), scored as the filter scores a cloud (with
    /// beam skipping, the poses are the cloud).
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
            self.spec.max_range,
            &poses,
            beams,
        )?;
        let mut out = vec![0.0; poses.len()];
        py.detach(|| self.model.score_cloud(&scan, &beams, &poses, &mut out));
        Ok(PyArray1::from_vec(py, out))
    }

    fn __repr__(&self) -> String {
        format!("FilterModel({})", self.spec.to_json_string())
    }
}
