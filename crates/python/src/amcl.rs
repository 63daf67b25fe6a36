//! `sensor_models.AmclLikelihoodField`: nav2_amcl's two likelihood-field models (the cube sum,
//! `likelihood_field`, and the product, `likelihood_field_prob`, with its beam skipping) over a
//! map, scoring a scan at (N, 3) poses.

use numpy::{PyArray1, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sm::core::Pose2;
use sm::likelihood_field::{
    AmclAggregation, AmclLikelihoodField as RustAmcl, BeamSkip, LikelihoodFieldParams,
};

use crate::arrays::{self, value_error};
use crate::maps::Map;
use crate::models::{scan_request, score_with};
use sm::localization::spec::defaults;

/// nav2_amcl's likelihood field: `AmclLikelihoodField(map, max_range, z_hit=0.5, z_rand=0.5,
/// sigma_hit=0.2, max_dist=2.0, aggregation="cube")`, nav2's defaults (`laser_likelihood_max_dist`
/// is `max_dist`). `aggregation`: `"cube"` (nav2's `likelihood_field`: `ln(1 + sum pz^3)`, not a
/// likelihood) or `"product"` (`likelihood_field_prob`: `sum ln pz`). Obstacles are cells of
/// value 100; unknown cells are free space; an endpoint off the map scores as at `max_dist`.
#[pyclass(module = "sensor_models", frozen)]
pub struct AmclLikelihoodField {
    field: RustAmcl,
    max_range: f64,
}

impl AmclLikelihoodField {
    /// The Rust model.
    pub(crate) fn inner(&self) -> &RustAmcl {
        &self.field
    }

    /// Its maximum range.
    pub(crate) fn max_range(&self) -> f64 {
        self.max_range
    }
}

#[pymethods]
impl AmclLikelihoodField {
    #[new]
    #[pyo3(signature = (map, max_range, z_hit = None, z_rand = None, sigma_hit = None, max_dist = None, aggregation = "cube"))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn new(
        py: Python<'_>,
        map: &Map,
        max_range: f64,
        z_hit: Option<f64>,
        z_rand: Option<f64>,
        sigma_hit: Option<f64>,
        max_dist: Option<f64>,
        aggregation: &str,
    ) -> PyResult<Self> {
        let aggregation = match aggregation {
            "cube" => AmclAggregation::CubeSum,
            "product" => AmclAggregation::Product,
            other => {
                return Err(PyValueError::new_err(format!(
                    "aggregation must be \"cube\" or \"product\", got {other:?}"
                )));
            }
        };
        let params = LikelihoodFieldParams {
            z_hit: z_hit.unwrap_or(defaults::Z_HIT),
            z_rand: z_rand.unwrap_or(defaults::Z_RAND),
            sigma_hit: sigma_hit.unwrap_or(defaults::SIGMA_HIT),
            max_range,
            distance_cap: Some(max_dist.unwrap_or(defaults::MAX_DIST)),
        };
        let field = py
            .detach(|| RustAmcl::new(&map.grid, params))
            .map_err(value_error)?
            .with_aggregation(aggregation);
        Ok(Self { field, max_range })
    }

    /// `"cube"` or `"product"`.
    #[getter]
    fn aggregation(&self) -> &'static str {
        match self.field.aggregation() {
            AmclAggregation::CubeSum => "cube",
            AmclAggregation::Product => "product",
        }
    }

    /// The score of the scan at each pose (see `BeamModel.score`): `ln(1 + sum pz^3)` for the
    /// cube sum, `sum ln pz` for the product.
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

    /// nav2's `likelihood_field_prob` with beam skipping over a whole cloud (`poses` (N, 3)):
    /// when `converged` (nav2 skips only then; see `cloud_converged`), beams on which no more
    /// than `skip_threshold` of the particles have their endpoint within `skip_distance` of an
    /// obstacle are left out, unless `error_threshold` of the beams would be. -> (N,) `sum ln pz`.
    #[pyo3(signature = (ranges, angle_min, angle_increment, poses, converged, beams = None,
        skip_distance = 0.5, skip_threshold = 0.3, error_threshold = 0.9))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
    fn score_beam_skip<'py>(
        &self,
        py: Python<'py>,
        ranges: PyReadonlyArray1<'py, f32>,
        angle_min: f64,
        angle_increment: f64,
        poses: PyReadonlyArray2<'py, f64>,
        converged: bool,
        beams: Option<Vec<usize>>,
        skip_distance: f64,
        skip_threshold: f64,
        error_threshold: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        for (name, v) in [
            ("skip_distance", skip_distance),
            ("skip_threshold", skip_threshold),
            ("error_threshold", error_threshold),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(PyValueError::new_err(format!(
                    "{name} must be finite and not negative, got {v}"
                )));
            }
        }
        let (scan, beams, poses) = scan_request(
            &ranges,
            angle_min,
            angle_increment,
            self.max_range,
            &poses,
            beams,
        )?;
        let skip = BeamSkip {
            distance: skip_distance,
            threshold: skip_threshold,
            error_threshold,
        };
        let field = &self.field;
        let out =
            py.detach(|| field.prob_log_weights(&scan, &beams, &poses, Some(skip), converged));
        Ok(PyArray1::from_vec(py, out))
    }
}

/// nav2's convergence test (`pf_update_converged`): every pose within `distance` (0.5 m) of
/// the cloud's mean in x and in y.
#[pyfunction]
#[pyo3(signature = (poses, distance = None))]
pub fn cloud_converged(poses: PyReadonlyArray2<'_, f64>, distance: Option<f64>) -> PyResult<bool> {
    let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
    let distance = distance.unwrap_or(sm::localization::NAV2_CONVERGED_DISTANCE);
    Ok(sm::localization::cloud_converged(&poses, distance))
}
