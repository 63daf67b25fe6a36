//! `sensor_models.Map`: an occupancy grid from a ROS map YAML, a map JSON or an `int8` array.

use std::path::PathBuf;

use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use sm::maps::{
    DistanceField, GridGeometry, LoadOptions, MapError, OccupancyGrid, Pose2, load_map, save_map,
};

/// A map error as Python sees it: a missing or unreadable file is an `OSError`, anything else a
/// `ValueError`; both carry the Rust message (which names the file and the field).
pub fn map_error(e: MapError) -> PyErr {
    match e {
        MapError::Io { .. } => PyOSError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// An occupancy grid (nav_msgs/OccupancyGrid's convention: `int8` cells, -1 unknown, 0..100
/// occupancy, row-major with row 0 at the bottom, the origin the pose of cell (0, 0)'s corner).
#[pyclass(module = "sensor_models", frozen)]
pub struct Map {
    pub grid: OccupancyGrid,
}

#[pymethods]
impl Map {
    /// Reads a ROS map_server YAML (with its image) or a map JSON, by extension.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let grid = py
            .detach(|| load_map(&path, LoadOptions::default()))
            .map_err(map_error)?;
        Ok(Self { grid })
    }

    /// A map from an `int8` array of shape (height, width), row 0 at the bottom (nav_msgs'
    /// `data` reshaped), cells of `resolution` metres, the grid's corner at `origin`
    /// (x, y, yaw).
    #[staticmethod]
    #[pyo3(signature = (data, resolution, origin = (0.0, 0.0, 0.0)))]
    fn from_array(
        data: PyReadonlyArray2<'_, i8>,
        resolution: f64,
        origin: (f64, f64, f64),
    ) -> PyResult<Self> {
        let shape = data.shape();
        let (height, width) = (shape[0], shape[1]);
        crate::arrays::require_c_contiguous(&*data, "data")?;
        let cells = data
            .as_slice()
            .map_err(|_| PyValueError::new_err("data must be C-contiguous"))?
            .to_vec();
        let geometry = GridGeometry::new(
            width,
            height,
            resolution,
            Pose2::new(origin.0, origin.1, origin.2),
        )
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
        let grid = OccupancyGrid::new(geometry, cells).map_err(map_error)?;
        Ok(Self { grid })
    }

    /// Writes the map: a ROS YAML (and its PGM beside it) or a map JSON, by extension; nothing
    /// is left behind if writing fails.
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| save_map(&self.grid, &path)).map_err(map_error)
    }

    /// Cells across.
    #[getter]
    fn width(&self) -> usize {
        self.grid.width()
    }

    /// Cells up.
    #[getter]
    fn height(&self) -> usize {
        self.grid.height()
    }

    /// Metres per cell.
    #[getter]
    fn resolution(&self) -> f64 {
        self.grid.geometry().resolution()
    }

    /// The pose (x, y, yaw) of the grid's corner.
    #[getter]
    fn origin(&self) -> (f64, f64, f64) {
        let o = self.grid.geometry().origin();
        (o.x, o.y, o.theta)
    }

    /// The cells as an `int8` array of shape (height, width), row 0 at the bottom (a copy).
    fn data<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i8>>> {
        let (w, h) = (self.grid.width(), self.grid.height());
        let flat = numpy::PyArray1::from_slice(py, self.grid.data());
        flat.reshape([h, w])
    }

    /// Each cell's distance in metres to the nearest occupied cell (value >= 65), exact
    /// (Felzenszwalb-Huttenlocher), as a `float32` array of shape (height, width); `inf` where
    /// the map has no obstacle.
    fn distance_field<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (w, h) = (self.grid.width(), self.grid.height());
        let field = py.detach(|| DistanceField::new(&self.grid));
        let flat = numpy::PyArray1::from_slice(py, field.distances());
        flat.reshape([h, w])
    }

    /// Metres from each point of `points` (N, 2) float64 (world x, y) to the nearest occupied
    /// cell -> (N,) float64, NaN off the map (as `sensor-models map distance`'s null).
    fn distance_at<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        let points = crate::arrays::rows(&points, "points", "x, y", |p: [f64; 2]| p)?;
        let out = py.detach(|| {
            let field = DistanceField::new(&self.grid);
            points
                .iter()
                .map(|p| {
                    field
                        .at_world(p[0], p[1])
                        .filter(|d| d.is_finite())
                        .map_or(f64::NAN, f64::from)
                })
                .collect::<Vec<f64>>()
        });
        Ok(numpy::PyArray1::from_vec(py, out))
    }

    fn __repr__(&self) -> String {
        let (x, y, t) = self.origin();
        format!(
            "Map(width={}, height={}, resolution={}, origin=({x}, {y}, {t}))",
            self.width(),
            self.height(),
            self.resolution()
        )
    }
}

/// The built-in office floor (20 m x 15 m at 0.05 m), the map of the demo and of the examples.
#[pyfunction]
pub fn office() -> Map {
    Map {
        grid: sm::maps::office().grid,
    }
}
