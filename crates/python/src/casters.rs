//! `sensor_models.Caster`: every ray-casting method of the raycast crate, by name, on arrays.

use numpy::{
    PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use sm::core::{Pose2, ScanGeometry, ScanLayout};
use sm::raycast::{CasterKind, CasterOptions, RangeCaster, UnknownCells, build_caster};

use crate::arrays;
use crate::maps::Map;

/// Casts rays on a map with one of the methods: `bresenham`, `dda` (exact), `ray-marching`,
/// `cddt`, `pcddt` (pruned CDDT), `lut` (giant lookup table). Ranges in metres, poses in the
/// map's world frame; a ray that hits nothing within `max_range` returns `max_range`.
#[pyclass(module = "sensor_models", frozen)]
pub struct Caster {
    caster: Box<dyn RangeCaster>,
}

impl Caster {
    /// Builds a caster (shared by the range_libc classes).
    pub fn build(
        map: &Map,
        method: &str,
        max_range: f64,
        options: CasterOptions,
    ) -> PyResult<Self> {
        let kind: CasterKind = method
            .parse()
            .map_err(|e: sm::core::InvalidValue| PyValueError::new_err(e.to_string()))?;
        let caster = build_caster(kind, &map.grid, max_range, options)
            .map_err(|e| PyValueError::new_err(e.to_string()))?;
        Ok(Self { caster })
    }

    /// The caster.
    pub fn inner(&self) -> &dyn RangeCaster {
        self.caster.as_ref()
    }
}

/// Ranges for `poses` at every angle of `angles` (robot frame), row-major (pose, angle), into
/// `out`: a scan geometry's batched path when the angles are evenly spaced, else one cast per
/// ray.
pub fn ranges_at_angles(
    caster: &dyn RangeCaster,
    poses: &[Pose2],
    angles: &[f64],
    out: &mut [f32],
) {
    let b = angles.len();
    if b == 0 || poses.is_empty() {
        return;
    }
    // Evenly spaced to within a few f32 ulps (range_libc's angles are float32): the scan
    // geometry's path hoists the rotations out of the particle loop.
    let step = if b > 1 {
        (angles[b - 1] - angles[0]) / (b - 1) as f64
    } else {
        1.0
    };
    let even = step != 0.0
        && angles
            .iter()
            .enumerate()
            .all(|(k, a)| (a - (angles[0] + step * k as f64)).abs() <= 1e-6 * (1.0 + a.abs()));
    let geometry = even
        .then(|| {
            ScanGeometry::new(ScanLayout {
                angle_min: angles[0],
                angle_increment: step,
                beam_count: b,
                range_min: 0.0,
                range_max: f64::from(caster.max_range()),
                sensor_pose: Pose2::IDENTITY,
            })
            .ok()
        })
        .flatten();
    match geometry {
        Some(g) => {
            let beams: Vec<usize> = (0..b).collect();
            caster.expected_scans(poses, &g, &beams, out);
        }
        None => {
            let rays: Vec<Pose2> = poses
                .iter()
                .flat_map(|p| {
                    angles
                        .iter()
                        .map(move |a| Pose2::new(p.x, p.y, p.theta + a))
                })
                .collect();
            caster.cast_batch(&rays, out);
        }
    }
}

#[pymethods]
impl Caster {
    /// `Caster(map, method, max_range, heading_bins=None, unknown="free")`. `heading_bins`
    /// (CDDT, pruned CDDT, LUT: headings over the full circle); `unknown`: `"free"` (rays pass
    /// unknown cells) or `"occupied"` (they stop there, as AMCL).
    #[new]
    #[pyo3(signature = (map, method, max_range, heading_bins = None, unknown = "free"))]
    fn new(
        py: Python<'_>,
        map: &Map,
        method: &str,
        max_range: f64,
        heading_bins: Option<usize>,
        unknown: &str,
    ) -> PyResult<Self> {
        let mut options = CasterOptions::default();
        if let Some(bins) = heading_bins {
            options = options.with_heading_bins(bins);
        }
        options = options.with_unknown(match unknown {
            "free" => UnknownCells::Free,
            "occupied" => UnknownCells::Occupied,
            other => {
                return Err(PyValueError::new_err(format!(
                    "unknown must be \"free\" or \"occupied\", got {other:?}"
                )));
            }
        });
        py.detach(|| Self::build(map, method, max_range, options))
    }

    /// The method's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.caster.name()
    }

    /// The maximum range in metres.
    #[getter]
    fn max_range(&self) -> f32 {
        self.caster.max_range()
    }

    /// Heap memory in bytes.
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.caster.memory_bytes()
    }

    /// The range along each pose's heading: `poses` (N, 3) float64 (x, y, theta) -> (N,)
    /// float32.
    fn cast<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
        let mut out = vec![0.0f32; poses.len()];
        py.detach(|| self.caster.cast_batch(&poses, &mut out));
        Ok(PyArray1::from_vec(py, out))
    }

    /// The range at every angle of `angles` (B,) float64 (radians, robot frame) from every pose
    /// of `poses` (N, 3) float64 -> (N, B) float32; written into `out` ((N, B) float32,
    /// C-contiguous) and returned when given, so that a filter loop allocates nothing.
    #[pyo3(signature = (poses, angles, out = None))]
    fn expected_scans<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        angles: PyReadonlyArray1<'py, f64>,
        out: Option<Bound<'py, PyArray2<f32>>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let poses = arrays::poses(&poses, "poses", |[x, y, t]| Pose2::new(x, y, t))?;
        let angles = arrays::slice1(&angles, "angles")?.to_vec();
        let shape = [poses.len(), angles.len()];
        let caster = self.caster.as_ref();
        match out {
            Some(array) => {
                {
                    let mut rw = array.try_readwrite().map_err(|_| {
                        PyValueError::new_err("out is not writable (or is borrowed elsewhere)")
                    })?;
                    if rw.shape() != shape {
                        return Err(PyValueError::new_err(format!(
                            "out must have shape ({}, {}), got {:?}",
                            shape[0],
                            shape[1],
                            rw.shape()
                        )));
                    }
                    arrays::require_c_contiguous(&array, "out")?;
                    let data = rw
                        .as_slice_mut()
                        .map_err(|_| PyValueError::new_err("out must be C-contiguous"))?;
                    py.detach(|| ranges_at_angles(caster, &poses, &angles, data));
                }
                Ok(array)
            }
            None => {
                let mut data = vec![0.0f32; shape[0] * shape[1]];
                py.detach(|| ranges_at_angles(caster, &poses, &angles, &mut data));
                PyArray1::from_vec(py, data).reshape(shape)
            }
        }
    }

    fn __repr__(&self) -> String {
        format!(
            "Caster(method={:?}, max_range={})",
            self.caster.name(),
            self.caster.max_range()
        )
    }
}
