//! `sensor_models.OdometryMotionModel`: Table 5.6's sampler and Table 5.5's density on arrays of
//! particles (nav2's alpha names; the omni model with alpha5), the motion half of a filter step
//! for users who write their own loop.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rand::SeedableRng;
use sm::core::Pose2;
use sm::localization::{MotionKind, OdometryDelta, OdometryMotionModel as RustModel};

use crate::arrays::{self, pose_of};

/// The odometry motion model: `OdometryMotionModel(alpha1=0.2, alpha2=0.2, alpha3=0.2,
/// alpha4=0.2, alpha5=0.2, kind="differential")` (nav2's defaults; `kind="omni"` is nav2's
/// omni model, alpha5 its strafe noise). The motion `u` is given as the two odometry poses it
/// lies between.
#[pyclass(module = "sensor_models", frozen)]
pub struct OdometryMotionModel {
    model: RustModel,
}

#[pymethods]
impl OdometryMotionModel {
    #[new]
    #[pyo3(signature = (alpha1 = 0.2, alpha2 = 0.2, alpha3 = 0.2, alpha4 = 0.2, alpha5 = 0.2, kind = "differential"))]
    fn new(
        alpha1: f64,
        alpha2: f64,
        alpha3: f64,
        alpha4: f64,
        alpha5: f64,
        kind: &str,
    ) -> PyResult<Self> {
        let kind = match kind {
            "differential" => MotionKind::Differential,
            "omni" => MotionKind::Omni,
            other => {
                return Err(PyValueError::new_err(format!(
                    "kind must be \"differential\" or \"omni\", got {other:?}"
                )));
            }
        };
        let model = RustModel {
            alpha1,
            alpha2,
            alpha3,
            alpha4,
            alpha5,
            kind,
        };
        model
            .validate()
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { model })
    }

    /// Table 5.6: each particle of `poses` (N, 3) moved by the odometry motion from
    /// `odometry_from` to `odometry_to` with the model's noise (seeded) -> (N, 3) float64.
    #[pyo3(signature = (poses, odometry_from, odometry_to, seed = 0))]
    fn sample<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        odometry_from: (f64, f64, f64),
        odometry_to: (f64, f64, f64),
        seed: u64,
    ) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let u = OdometryDelta::between(
            &pose_of(odometry_from, "odometry_from")?,
            &pose_of(odometry_to, "odometry_to")?,
        );
        let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let model = self.model;
        let flat: Vec<f64> = py.detach(|| {
            poses
                .iter()
                .flat_map(|p| {
                    let q = model.sample(&u, p, &mut rng);
                    [q.x, q.y, q.theta]
                })
                .collect()
        });
        PyArray1::from_vec(py, flat).reshape([poses.len(), 3])
    }

    /// Table 5.5 (differential model): the density of each row of `poses_to` (N, 3) given its
    /// row of `poses_from` (N, 3) and the odometry motion, over (rot1, trans, rot2) as in the
    /// book -> (N,) float64.
    fn density<'py>(
        &self,
        py: Python<'py>,
        poses_to: PyReadonlyArray2<'py, f64>,
        poses_from: PyReadonlyArray2<'py, f64>,
        odometry_from: (f64, f64, f64),
        odometry_to: (f64, f64, f64),
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if self.model.kind != MotionKind::Differential {
            return Err(PyValueError::new_err(
                "the density is Table 5.5's, of the differential model only",
            ));
        }
        let u = OdometryDelta::between(
            &pose_of(odometry_from, "odometry_from")?,
            &pose_of(odometry_to, "odometry_to")?,
        );
        let to = arrays::poses(&poses_to, "poses_to", |[x, y, t]| Pose2::new(x, y, t))?;
        let from = arrays::poses(&poses_from, "poses_from", |[x, y, t]| Pose2::new(x, y, t))?;
        if to.len() != from.len() {
            return Err(PyValueError::new_err(format!(
                "poses_to has {} rows, poses_from {}",
                to.len(),
                from.len()
            )));
        }
        let out: Vec<f64> = to
            .iter()
            .zip(&from)
            .map(|(b, a)| self.model.density(b, &u, a))
            .collect();
        Ok(PyArray1::from_vec(py, out))
    }
}
