//! `sensor_models.LandmarkMap`, `sensor_models.FeatureModel` and `sensor_models.associate`: the
//! feature-based model of Tables 6.4 and 6.5 and data association (ml, nn, gnn, jcbb) on
//! arrays. Measurements are rows (range, bearing, signature); correspondences are landmark
//! ids, -1 for none.

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use rand::SeedableRng;
use sm::core::Pose2;
use sm::features::{
    AssociationMethod, AssociationOptions, FeatureModel as RustModel, JointTest, LandmarkParams,
    Measurement,
};
use sm::maps::{Landmark, LandmarkMap as RustMap};

use crate::arrays::{self, pose_of, value_error};

/// Rows (range, bearing, signature) as measurements.
fn measurements_of(array: &PyReadonlyArray2<'_, f64>, name: &str) -> PyResult<Vec<Measurement>> {
    let z = arrays::rows(array, name, "range, bearing, signature", |[r, b, s]| {
        Measurement {
            range: r,
            bearing: b,
            signature: s,
        }
    })?;
    if let Some((i, _)) = z
        .iter()
        .enumerate()
        .find(|(_, m)| !(m.range.is_finite() && m.bearing.is_finite() && m.signature.is_finite()))
    {
        return Err(PyValueError::new_err(format!("{name}[{i}] is not finite")));
    }
    Ok(z)
}

/// Sampled measurements (K, 3) and their true landmark ids (K,).
type Sampled<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<u32>>);

/// A map of point landmarks: `LandmarkMap(landmarks)` from an (L, 3) float64 array of rows
/// (x, y, signature) with `ids` (L,) (default 0..L), or `LandmarkMap.load(path)` (the
/// project's `{"landmarks": [{"id", "x", "y", "signature"}]}` JSON).
#[pyclass(module = "sensor_models", frozen)]
pub struct LandmarkMap {
    pub(crate) map: RustMap,
}

#[pymethods]
impl LandmarkMap {
    #[new]
    #[pyo3(signature = (landmarks, ids = None))]
    fn new(landmarks: PyReadonlyArray2<'_, f64>, ids: Option<Vec<u32>>) -> PyResult<Self> {
        let rows = arrays::rows(&landmarks, "landmarks", "x, y, signature", |r| r)?;
        let ids = ids.unwrap_or_else(|| (0..rows.len() as u32).collect());
        if ids.len() != rows.len() {
            return Err(PyValueError::new_err(format!(
                "ids has {} entries, landmarks {} rows",
                ids.len(),
                rows.len()
            )));
        }
        let list = rows
            .iter()
            .zip(ids)
            .map(|([x, y, s], id)| Landmark {
                id,
                x: *x,
                y: *y,
                signature: *s,
            })
            .collect();
        Ok(Self {
            map: RustMap::new(list).map_err(value_error)?,
        })
    }

    /// Reads a landmark JSON.
    #[staticmethod]
    fn load(path: std::path::PathBuf) -> PyResult<Self> {
        RustMap::read(&path)
            .map(|map| Self { map })
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// The built-in office's pillars.
    #[staticmethod]
    fn office() -> Self {
        Self {
            map: sm::maps::office().pillars,
        }
    }

    /// Writes the landmark JSON (atomically: a temporary file beside it, then a rename).
    fn save(&self, path: std::path::PathBuf) -> PyResult<()> {
        self.map
            .write(&path)
            .map_err(|e| PyOSError::new_err(e.to_string()))
    }

    /// The landmarks as an (L, 3) float64 array (x, y, signature).
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let flat: Vec<f64> = self
            .map
            .iter()
            .flat_map(|l| [l.x, l.y, l.signature])
            .collect();
        PyArray1::from_vec(py, flat).reshape([self.map.len(), 3])
    }

    /// The ids, (L,) uint32, in the order of `array()`.
    fn ids<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_vec(py, self.map.iter().map(|l| l.id).collect())
    }

    fn __len__(&self) -> usize {
        self.map.len()
    }
}

/// The landmark sensor of Table 6.4: `FeatureModel(sigma_range, sigma_bearing,
/// sigma_signature, sensor_pose=(0, 0, 0))` (the sensor's pose on the robot).
#[pyclass(module = "sensor_models", frozen)]
pub struct FeatureModel {
    model: RustModel,
}

impl FeatureModel {
    fn landmark<'a>(&self, map: &'a LandmarkMap, id: i64) -> PyResult<&'a Landmark> {
        u32::try_from(id)
            .ok()
            .and_then(|id| map.map.get(id))
            .ok_or_else(|| PyValueError::new_err(format!("no landmark with id {id} in the map")))
    }
}

#[pymethods]
impl FeatureModel {
    #[new]
    #[pyo3(signature = (sigma_range, sigma_bearing, sigma_signature, sensor_pose = (0.0, 0.0, 0.0)))]
    fn new(
        sigma_range: f64,
        sigma_bearing: f64,
        sigma_signature: f64,
        sensor_pose: (f64, f64, f64),
    ) -> PyResult<Self> {
        let params = LandmarkParams {
            sigma_range,
            sigma_bearing,
            sigma_signature,
        };
        let sensor = pose_of(sensor_pose, "sensor_pose")?;
        Ok(Self {
            model: RustModel::new(params, sensor).map_err(value_error)?,
        })
    }

    /// The noise-free measurement of every landmark of `map` from `pose`: (L, 3) float64
    /// (range, bearing, signature), in the order of `map.array()`.
    fn expected<'py>(
        &self,
        py: Python<'py>,
        map: &LandmarkMap,
        pose: (f64, f64, f64),
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pose = pose_of(pose, "pose")?;
        let flat: Vec<f64> = map
            .map
            .iter()
            .flat_map(|l| {
                let m = self.model.expected(&pose, l);
                [m.range, m.bearing, m.signature]
            })
            .collect();
        PyArray1::from_vec(py, flat).reshape([map.map.len(), 3])
    }

    /// Table 6.4 at each pose: `sum ln p(z_i | c_i, pose, map)` over the measurements
    /// (M, 3) with their landmark ids `correspondences` (M,) (-1: left out) -> (N,) float64
    /// for `poses` (N, 3).
    fn log_likelihood<'py>(
        &self,
        py: Python<'py>,
        map: &LandmarkMap,
        measurements: PyReadonlyArray2<'py, f64>,
        correspondences: PyReadonlyArray1<'py, i64>,
        poses: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let z = measurements_of(&measurements, "measurements")?;
        let c = arrays::slice1(&correspondences, "correspondences")?;
        if c.len() != z.len() {
            return Err(PyValueError::new_err(format!(
                "correspondences has {} entries, measurements {} rows",
                c.len(),
                z.len()
            )));
        }
        let mut pairs = Vec::with_capacity(z.len());
        for (m, &id) in z.iter().zip(c) {
            if id >= 0 {
                pairs.push((*m, self.landmark(map, id)?));
            }
        }
        let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
        let out: Vec<f64> = py.detach(|| {
            poses
                .iter()
                .map(|p| {
                    pairs
                        .iter()
                        .map(|(m, l)| self.model.log_likelihood(m, p, l))
                        .sum()
                })
                .collect()
        });
        Ok(PyArray1::from_vec(py, out))
    }

    /// Measurements of every landmark within `max_range` and `field_of_view` (radians, centred
    /// on the sensor's heading) from `pose`, with the model's noise (seeded; occlusion not
    /// checked) -> ((K, 3) float64, (K,) uint32 true ids).
    #[pyo3(signature = (map, pose, field_of_view, max_range, seed = 0))]
    fn sample_measurements<'py>(
        &self,
        py: Python<'py>,
        map: &LandmarkMap,
        pose: (f64, f64, f64),
        field_of_view: f64,
        max_range: f64,
        seed: u64,
    ) -> PyResult<Sampled<'py>> {
        let pose = pose_of(pose, "pose")?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let seen =
            self.model
                .sample_measurements(&map.map, &pose, field_of_view, max_range, &mut rng);
        let flat: Vec<f64> = seen
            .iter()
            .flat_map(|(_, m)| [m.range, m.bearing, m.signature])
            .collect();
        let ids: Vec<u32> = seen.iter().map(|(id, _)| *id).collect();
        Ok((
            PyArray1::from_vec(py, flat).reshape([seen.len(), 3])?,
            PyArray1::from_vec(py, ids),
        ))
    }

    /// Table 6.5: `count` robot poses drawn from those consistent with one measurement
    /// (range, bearing, signature) of the landmark `landmark_id` -> (count, 3) float64.
    #[pyo3(signature = (map, measurement, landmark_id, count = 1, seed = 0))]
    fn sample_pose<'py>(
        &self,
        py: Python<'py>,
        map: &LandmarkMap,
        measurement: (f64, f64, f64),
        landmark_id: i64,
        count: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        if count > 10_000_000 {
            return Err(PyValueError::new_err(format!(
                "count {count} is above the limit of 10000000"
            )));
        }
        let z = Measurement {
            range: measurement.0,
            bearing: measurement.1,
            signature: measurement.2,
        };
        if !(z.range.is_finite() && z.range > 0.0 && z.bearing.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "measurement must have a finite positive range and a finite bearing, got {measurement:?}"
            )));
        }
        let l = self.landmark(map, landmark_id)?;
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let flat: Vec<f64> = py.detach(|| {
            (0..count)
                .flat_map(|_| {
                    let p = self.model.sample_pose(&z, l, &mut rng);
                    [p.x, p.y, p.theta]
                })
                .collect()
        });
        PyArray1::from_vec(py, flat).reshape([count, 3])
    }
}

/// Which landmark each measurement (M, 3) saw from `pose` with covariance `pose_covariance`
/// ((3, 3), default zero: a known pose): `method` `"ml"` (maximum likelihood, never refuses),
/// `"nn"` (gated nearest neighbour), `"gnn"` (global nearest neighbour, one-to-one) or
/// `"jcbb"` (joint compatibility branch and bound), gates at `gate_probability` -> (M,) int64
/// landmark ids, -1 for none. `joint_test`: JCBB's joint test at each hypothesis' own pose
/// estimate (`"relinearized"`) or linearised at `pose` (`"linear"`); `joint_gate_probability`:
/// JCBB's joint gate (default 0.999, or `gate_probability` if higher; pass `gate_probability`
/// for Neira & Tardos' single probability).
#[pyfunction]
#[pyo3(signature = (model, map, pose, measurements, method = "jcbb", pose_covariance = None, gate_probability = 0.95, joint_test = "relinearized", joint_gate_probability = None))]
#[allow(clippy::too_many_arguments)] // Python's keyword arguments, one by one
pub fn associate<'py>(
    py: Python<'py>,
    model: &FeatureModel,
    map: &LandmarkMap,
    pose: (f64, f64, f64),
    measurements: PyReadonlyArray2<'py, f64>,
    method: &str,
    pose_covariance: Option<PyReadonlyArray2<'py, f64>>,
    gate_probability: f64,
    joint_test: &str,
    joint_gate_probability: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let method: AssociationMethod = method.parse().map_err(value_error)?;
    let joint_test = match joint_test {
        "relinearized" => JointTest::Relinearized,
        "linear" => JointTest::Linear,
        other => {
            return Err(PyValueError::new_err(format!(
                "joint_test must be \"relinearized\" or \"linear\", got {other:?}"
            )));
        }
    };
    for (name, p) in [
        ("gate_probability", Some(gate_probability)),
        ("joint_gate_probability", joint_gate_probability),
    ] {
        if let Some(p) = p
            && !(p > 0.0 && p < 1.0)
        {
            return Err(PyValueError::new_err(format!(
                "{name} must be in (0, 1), got {p}"
            )));
        }
    }
    let pose = pose_of(pose, "pose")?;
    let z = measurements_of(&measurements, "measurements")?;
    let mut options = AssociationOptions::default()
        .with_method(method)
        .with_gate_probability(gate_probability)
        .with_joint_gate_probability(joint_gate_probability)
        .with_joint_test(joint_test);
    if let Some(c) = pose_covariance {
        let a = c.as_array();
        if a.shape() != [3, 3] {
            return Err(PyValueError::new_err(format!(
                "pose_covariance must have shape (3, 3), got {:?}",
                a.shape()
            )));
        }
        if a.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("pose_covariance is not finite"));
        }
        options = options.with_pose_covariance(nalgebra::Matrix3::from_fn(|i, j| a[[i, j]]));
    }
    let found = py.detach(|| sm::features::associate(&model.model, &map.map, &pose, &z, &options));
    Ok(PyArray1::from_vec(
        py,
        found
            .correspondences
            .iter()
            .map(|c| c.map_or(-1, i64::from))
            .collect(),
    ))
}
