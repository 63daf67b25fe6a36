//! `sensor_models.range_libc`: range_libc's Python API (its `RangeLibc.pyx`) over this
//! project's casters, so that code written for range_libc (the MIT racecar particle filter)
//! changes one import.
//!
//! Frames, as range_libc has them. A map from an image (`PyOMap(path, threshold)`, or a 2-D
//! array with row 0 at the top) works in pixels: x the column, y the row counted from the top,
//! a ray at heading theta advancing by (cos theta, sin theta) in that frame, ranges in pixels.
//! A map from a nav_msgs/OccupancyGrid message (anything with `.info` and `.data`) works in
//! the message's world frame, in metres. Casts follow the named method: `PyBresenhamsLine`
//! (Bresenham), `PyRayMarching` (ray marching on the distance field), `PyCDDTCast` (the
//! compressed directional distance transform, `theta_disc` headings), `PyGiantLUTCast` (a
//! table of every cell and `theta_disc` headings); each within its documented error of the
//! exact traversal (docs/models.md).
//!
//! The sensor model helpers are range_libc's: `set_sensor_model(table)` takes a square
//! (R, R) float64 table indexed [observed][expected] in units of the map (pixels, or metres
//! divided by the resolution), and `eval_sensor_model` multiplies, per particle,
//! `table[int(obs)][int(expected)]` over the rays with both clamped to [0, R - 1]: a product,
//! not a log-likelihood, as range_libc (raise it to a power below one yourself, as the racecar
//! filter's `inv_squash_factor`).

use std::path::PathBuf;
use std::sync::RwLock;

use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyReadwriteArray1, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use sm::core::Pose2;
use sm::maps::{GridGeometry, OccupancyGrid};
use sm::raycast::CasterOptions;

use crate::arrays;
use crate::casters::{Caster, ranges_at_angles};
use crate::maps::Map;

/// How poses and ranges of range_libc's calls map onto the grid's world frame.
#[derive(Clone, Copy, Debug)]
enum Frame {
    /// Image pixels, y down: (x, y, theta) -> (x, height - y, -theta), ranges in pixels.
    Pixels { height: f64 },
    /// The map's world frame (a nav_msgs message), metres.
    World { resolution: f64 },
}

impl Frame {
    fn pose(&self, x: f64, y: f64, theta: f64) -> Pose2 {
        match *self {
            Frame::Pixels { height } => Pose2::new(x, height - y, -theta),
            Frame::World { .. } => Pose2::new(x, y, theta),
        }
    }

    fn angle(&self, a: f64) -> f64 {
        match self {
            Frame::Pixels { .. } => -a,
            Frame::World { .. } => a,
        }
    }

    /// The map unit of the sensor model table: pixels, or the resolution in metres.
    fn world_scale(&self) -> f64 {
        match *self {
            Frame::Pixels { .. } => 1.0,
            Frame::World { resolution } => resolution,
        }
    }
}

/// range_libc's occupancy map: `PyOMap(path, threshold)` (an image; a pixel is occupied when
/// its grey level is below `threshold`, default 128), `PyOMap(array)` (2-D, row 0 at the top,
/// nonzero occupied), or `PyOMap(map_msg)` (a nav_msgs/OccupancyGrid: occupied at 65 and
/// above, as map_server's occupied_thresh, world frame in metres).
#[pyclass(name = "PyOMap", module = "sensor_models.range_libc", frozen)]
pub struct PyOMap {
    map: Map,
    frame: Frame,
}

fn grid_from_rows_top_down(
    width: usize,
    height: usize,
    occupied: impl Fn(usize, usize) -> bool,
) -> PyResult<OccupancyGrid> {
    let geometry = GridGeometry::new(width, height, 1.0, Pose2::IDENTITY)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    let mut grid = OccupancyGrid::filled(geometry, 0);
    for row in 0..height {
        for col in 0..width {
            if occupied(col, row) {
                grid.set(col, height - 1 - row, 100);
            }
        }
    }
    Ok(grid)
}

#[pymethods]
impl PyOMap {
    #[new]
    #[pyo3(signature = (arg, threshold = None))]
    fn new(py: Python<'_>, arg: &Bound<'_, PyAny>, threshold: Option<f64>) -> PyResult<Self> {
        if let Ok(path) = arg.extract::<PathBuf>() {
            let threshold = threshold.unwrap_or(128.0);
            let grid = py.detach(|| -> PyResult<OccupancyGrid> {
                let img = image::open(&path)
                    .map_err(|e| PyOSError::new_err(format!("{}: {e}", path.display())))?
                    .to_luma8();
                let (w, h) = (img.width() as usize, img.height() as usize);
                grid_from_rows_top_down(w, h, |c, r| {
                    f64::from(img.get_pixel(c as u32, r as u32).0[0]) < threshold
                })
            })?;
            let height = grid.height() as f64;
            return Ok(Self {
                map: Map { grid },
                frame: Frame::Pixels { height },
            });
        }
        if let (Ok(info), Ok(data)) = (arg.getattr("info"), arg.getattr("data")) {
            let width: usize = info.getattr("width")?.extract()?;
            let height: usize = info.getattr("height")?.extract()?;
            let resolution: f64 = info.getattr("resolution")?.extract()?;
            let origin = info.getattr("origin")?;
            let position = origin.getattr("position")?;
            // The origin's yaw from its quaternion (0 when the message has none).
            let yaw = match origin.getattr("orientation") {
                Ok(q) => {
                    let f = |k: &str| -> PyResult<f64> { q.getattr(k)?.extract() };
                    let (x, y, z, w) = (f("x")?, f("y")?, f("z")?, f("w")?);
                    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
                }
                Err(_) => 0.0,
            };
            let (ox, oy): (f64, f64) = (
                position.getattr("x")?.extract()?,
                position.getattr("y")?.extract()?,
            );
            let cells: Vec<i8> = data.extract()?;
            let geometry = GridGeometry::new(width, height, resolution, Pose2::new(ox, oy, yaw))
                .map_err(|e| PyValueError::new_err(e.to_string()))?;
            let grid = OccupancyGrid::new(geometry, cells).map_err(crate::maps::map_error)?;
            return Ok(Self {
                map: Map { grid },
                frame: Frame::World { resolution },
            });
        }
        if let Ok(array) = arg.extract::<PyReadonlyArray2<'_, u8>>() {
            let shape = array.shape();
            let (h, w) = (shape[0], shape[1]);
            let view = array.as_array();
            let grid = grid_from_rows_top_down(w, h, |c, r| view[[r, c]] != 0)?;
            return Ok(Self {
                map: Map { grid },
                frame: Frame::Pixels { height: h as f64 },
            });
        }
        if let Ok(array) = arg.extract::<PyReadonlyArray2<'_, bool>>() {
            let shape = array.shape();
            let (h, w) = (shape[0], shape[1]);
            let view = array.as_array();
            let grid = grid_from_rows_top_down(w, h, |c, r| view[[r, c]])?;
            return Ok(Self {
                map: Map { grid },
                frame: Frame::Pixels { height: h as f64 },
            });
        }
        Err(PyTypeError::new_err(
            "PyOMap takes an image path (and a threshold), a 2-D uint8 or bool array, or a nav_msgs/OccupancyGrid",
        ))
    }

    /// Cells across.
    fn width(&self) -> usize {
        self.map.grid.width()
    }

    /// Cells up.
    fn height(&self) -> usize {
        self.map.grid.height()
    }

    /// Whether the cell at column x, row y (range_libc's frame: from the top for an image) is
    /// occupied.
    fn is_occupied(&self, x: usize, y: usize) -> PyResult<bool> {
        let (w, h) = (self.map.grid.width(), self.map.grid.height());
        if x >= w || y >= h {
            return Err(PyValueError::new_err(format!(
                "({x}, {y}) is outside the {w} x {h} map"
            )));
        }
        let row = match self.frame {
            Frame::Pixels { .. } => h - 1 - y,
            Frame::World { .. } => y,
        };
        Ok(self.map.grid.is_occupied(x, row))
    }
}

/// One of range_libc's casters: this project's caster of the matching method, in the map's
/// frame, with range_libc's sensor-model helpers.
struct Compat {
    caster: Caster,
    frame: Frame,
    table: RwLock<Option<(usize, Vec<f64>)>>,
}

impl Compat {
    fn new(
        map: &PyOMap,
        method: &str,
        max_range: f64,
        theta_disc: Option<usize>,
    ) -> PyResult<Self> {
        let mut options = CasterOptions::default();
        if let Some(bins) = theta_disc {
            options = options.with_heading_bins(bins);
        }
        let max_range_m = max_range * map.frame.world_scale();
        Ok(Self {
            caster: Caster::build(&map.map, method, max_range_m, options)?,
            frame: map.frame,
            table: RwLock::new(None),
        })
    }

    fn queries(&self, queries: &PyReadonlyArray2<'_, f32>) -> PyResult<Vec<Pose2>> {
        let frame = self.frame;
        arrays::poses(queries, "queries", |[x, y, t]| {
            frame.pose(f64::from(x), f64::from(y), f64::from(t))
        })
    }

    /// range_libc's float32 angles, into the grid's frame.
    fn angles(&self, angles: &PyReadonlyArray1<'_, f32>) -> PyResult<Vec<f64>> {
        Ok(arrays::slice1(angles, "angles")?
            .iter()
            .map(|&a| self.frame.angle(f64::from(a)))
            .collect())
    }

    fn calc_range(&self, x: f64, y: f64, theta: f64) -> f32 {
        self.caster.inner().cast(&self.frame.pose(x, y, theta))
    }

    fn calc_range_many(
        &self,
        py: Python<'_>,
        queries: PyReadonlyArray2<'_, f32>,
        mut out: PyReadwriteArray1<'_, f32>,
    ) -> PyResult<()> {
        let poses = self.queries(&queries)?;
        let out = arrays::slice1_mut(&mut out, "out", poses.len())?;
        py.detach(|| self.caster.inner().cast_batch(&poses, out));
        Ok(())
    }

    fn calc_range_repeat_angles(
        &self,
        py: Python<'_>,
        queries: PyReadonlyArray2<'_, f32>,
        angles: PyReadonlyArray1<'_, f32>,
        mut out: PyReadwriteArray1<'_, f32>,
    ) -> PyResult<()> {
        let poses = self.queries(&queries)?;
        let angles = self.angles(&angles)?;
        let out = arrays::slice1_mut(&mut out, "out", poses.len() * angles.len())?;
        py.detach(|| ranges_at_angles(self.caster.inner(), &poses, &angles, out));
        Ok(())
    }

    fn set_sensor_model(&self, table: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
        let shape = table.shape();
        if shape[0] != shape[1] || shape[0] == 0 {
            return Err(PyValueError::new_err(format!(
                "table must be square and not empty, got ({}, {})",
                shape[0], shape[1]
            )));
        }
        arrays::require_c_contiguous(&*table, "table")?;
        let data = table
            .as_slice()
            .map_err(|_| PyValueError::new_err("table must be C-contiguous"))?
            .to_vec();
        *self.table.write().unwrap_or_else(|e| e.into_inner()) = Some((shape[0], data));
        Ok(())
    }

    /// range_libc's product of table entries per particle.
    fn weigh(&self, obs: &[f32], ranges: &[f32], out: &mut [f64]) -> PyResult<()> {
        let guard = self.table.read().unwrap_or_else(|e| e.into_inner());
        let Some((size, table)) = guard.as_ref() else {
            return Err(PyValueError::new_err(
                "no sensor model: call set_sensor_model(table) first",
            ));
        };
        let scale = 1.0 / self.frame.world_scale() as f32;
        let top = (*size - 1) as f32;
        // NaN clamps to NaN and casts to 0, range_libc's (int) of a NaN aside.
        let index = |v: f32| (v * scale).clamp(0.0, top) as usize;
        let rows: Vec<usize> = obs.iter().map(|&o| index(o) * size).collect();
        let rays = obs.len().max(1);
        let weigh_one = |(w, expected): (&mut f64, &[f32])| {
            *w = rows
                .iter()
                .zip(expected)
                .map(|(&row, &d)| table[row + index(d)])
                .product();
        };
        // In parallel from 64k lookups (a W2 update is 244k), in whole particles.
        if ranges.len() >= 1 << 16 {
            use rayon::prelude::*;
            out.par_iter_mut()
                .zip(ranges.par_chunks_exact(rays))
                .with_min_len(256)
                .for_each(weigh_one);
        } else {
            out.iter_mut()
                .zip(ranges.chunks_exact(rays))
                .for_each(weigh_one);
        }
        Ok(())
    }

    fn eval_sensor_model(
        &self,
        py: Python<'_>,
        obs: PyReadonlyArray1<'_, f32>,
        ranges: PyReadonlyArray1<'_, f32>,
        mut out: PyReadwriteArray1<'_, f64>,
        num_rays: usize,
        num_particles: usize,
    ) -> PyResult<()> {
        let obs = arrays::slice1(&obs, "obs")?;
        if obs.len() < num_rays {
            return Err(PyValueError::new_err(format!(
                "obs has {} entries, fewer than num_rays {num_rays}",
                obs.len()
            )));
        }
        let ranges = arrays::slice1(&ranges, "ranges")?;
        if ranges.len() < num_rays * num_particles {
            return Err(PyValueError::new_err(format!(
                "ranges has {} entries, fewer than num_rays x num_particles = {}",
                ranges.len(),
                num_rays * num_particles
            )));
        }
        let out = arrays::slice1_mut(&mut out, "out", num_particles)?;
        let (obs, ranges) = (&obs[..num_rays], &ranges[..num_rays * num_particles]);
        py.detach(|| self.weigh(obs, ranges, out))
    }

    fn calc_range_repeat_angles_eval_sensor_model(
        &self,
        py: Python<'_>,
        particles: PyReadonlyArray2<'_, f32>,
        angles: PyReadonlyArray1<'_, f32>,
        obs: PyReadonlyArray1<'_, f32>,
        mut weights: PyReadwriteArray1<'_, f64>,
    ) -> PyResult<()> {
        let poses = self.queries(&particles)?;
        let angles = self.angles(&angles)?;
        let obs = arrays::slice1(&obs, "obs")?;
        if obs.len() != angles.len() {
            return Err(PyValueError::new_err(format!(
                "obs has {} entries, expected one per angle ({})",
                obs.len(),
                angles.len()
            )));
        }
        let out = arrays::slice1_mut(&mut weights, "weights", poses.len())?;
        py.detach(|| {
            let mut ranges = vec![0.0f32; poses.len() * angles.len()];
            ranges_at_angles(self.caster.inner(), &poses, &angles, &mut ranges);
            self.weigh(obs, &ranges, out)
        })
    }
}

macro_rules! range_libc_caster {
    ($(#[$doc:meta])* $rust:ident, $python:literal, $method:literal, heading_bins: $bins:tt) => {
        $(#[$doc])*
        #[pyclass(name = $python, module = "sensor_models.range_libc", frozen)]
        pub struct $rust {
            inner: Compat,
        }

        #[pymethods]
        impl $rust {
            /// range_libc's constructor: the map, the maximum range in map units (pixels, or
            /// metres for a map message) and, for the CDDT and the LUT, `theta_disc` headings.
            #[new]
            #[pyo3(signature = (omap, max_range, theta_disc = None))]
            fn new(py: Python<'_>, omap: &PyOMap, max_range: f64, theta_disc: Option<usize>) -> PyResult<Self> {
                if !$bins && theta_disc.is_some() {
                    return Err(PyTypeError::new_err(concat!($python, "(omap, max_range) takes no theta_disc")));
                }
                Ok(Self { inner: py.detach(|| Compat::new(omap, $method, max_range, theta_disc))? })
            }

            /// The range from (x, y) at heading theta, in the map's frame.
            fn calc_range(&self, x: f64, y: f64, theta: f64) -> f32 {
                self.inner.calc_range(x, y, theta)
            }

            /// `queries` (N, 3) float32 (x, y, theta) -> `out` (N,) float32, in place.
            fn calc_range_many(&self, py: Python<'_>, queries: PyReadonlyArray2<'_, f32>, out: PyReadwriteArray1<'_, f32>) -> PyResult<()> {
                self.inner.calc_range_many(py, queries, out)
            }

            /// `queries` (N, 3) float32 and `angles` (B,) float32 added to each heading ->
            /// `out` (N * B,) float32, pose-major, in place.
            fn calc_range_repeat_angles(&self, py: Python<'_>, queries: PyReadonlyArray2<'_, f32>, angles: PyReadonlyArray1<'_, f32>, out: PyReadwriteArray1<'_, f32>) -> PyResult<()> {
                self.inner.calc_range_repeat_angles(py, queries, angles, out)
            }

            /// The (R, R) float64 table, [observed][expected] in map units.
            fn set_sensor_model(&self, table: PyReadonlyArray2<'_, f64>) -> PyResult<()> {
                self.inner.set_sensor_model(table)
            }

            /// Per particle, the product over rays of table[int(obs)][int(range)] -> `out`
            /// (num_particles,) float64, in place.
            fn eval_sensor_model(&self, py: Python<'_>, obs: PyReadonlyArray1<'_, f32>, ranges: PyReadonlyArray1<'_, f32>, out: PyReadwriteArray1<'_, f64>, num_rays: usize, num_particles: usize) -> PyResult<()> {
                self.inner.eval_sensor_model(py, obs, ranges, out, num_rays, num_particles)
            }

            /// Casts every particle's rays and weighs them: `weights` (N,) float64, in place.
            fn calc_range_repeat_angles_eval_sensor_model(&self, py: Python<'_>, particles: PyReadonlyArray2<'_, f32>, angles: PyReadonlyArray1<'_, f32>, obs: PyReadonlyArray1<'_, f32>, weights: PyReadwriteArray1<'_, f64>) -> PyResult<()> {
                self.inner.calc_range_repeat_angles_eval_sensor_model(py, particles, angles, obs, weights)
            }
        }
    };
}

range_libc_caster!(
    /// `PyBresenhamsLine(omap, max_range)`: Bresenham's line walk.
    PyBresenhamsLine, "PyBresenhamsLine", "bresenham", heading_bins: false
);
range_libc_caster!(
    /// `PyRayMarching(omap, max_range)`: sphere tracing on the distance field.
    PyRayMarching, "PyRayMarching", "ray-marching", heading_bins: false
);
range_libc_caster!(
    /// `PyCDDTCast(omap, max_range, theta_disc)`: the compressed directional distance
    /// transform (pruned, as range_libc's after `prune()`).
    PyCDDTCast, "PyCDDTCast", "pcddt", heading_bins: true
);
range_libc_caster!(
    /// `PyGiantLUTCast(omap, max_range, theta_disc)`: a table of every cell and heading.
    PyGiantLUTCast, "PyGiantLUTCast", "lut", heading_bins: true
);

/// Adds the classes to the submodule.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyOMap>()?;
    m.add_class::<PyBresenhamsLine>()?;
    m.add_class::<PyRayMarching>()?;
    m.add_class::<PyCDDTCast>()?;
    m.add_class::<PyGiantLUTCast>()?;
    Ok(())
}
