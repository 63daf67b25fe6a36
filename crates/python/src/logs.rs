//! `sensor_models.read_carmen` and `sensor_models.read_bag`: a log as numpy arrays, the same
//! arrays whichever the format (the records every log command of the CLI reads).

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods};
use pyo3::exceptions::{PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sm::core::Pose2;
use sm::raycast::{CarmenOptions, LoggedScan, read_carmen as carmen};
use sm::rosbag::{BagError, BagOptions, Truth, read_bag as bag};

fn bag_error(e: BagError) -> PyErr {
    match e {
        BagError::Io { .. } => PyOSError::new_err(e.to_string()),
        other => PyValueError::new_err(other.to_string()),
    }
}

/// The records as a dict of arrays: `timestamps` (N,), `poses` and `odometry` (N, 3) (x, y,
/// theta; odometry rows NaN where a CARMEN line has none), `ranges` (N, B) float32, and the
/// first scan's geometry (`angle_min`, `angle_increment`, `range_min`, `range_max`,
/// `sensor_pose`), with `has_truth`.
fn arrays<'py>(
    py: Python<'py>,
    records: &[LoggedScan],
    has_truth: bool,
    name: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let Some(first) = records.first() else {
        return Err(PyValueError::new_err(format!("{name}: no scans")));
    };
    let g = first.scan.geometry();
    let beams = g.beam_count();
    if let Some(r) = records.iter().find(|r| r.scan.ranges().len() != beams) {
        return Err(PyValueError::new_err(format!(
            "{name}: the scan of line {} has {} beams where the first has {beams}: one array cannot hold them",
            r.line,
            r.scan.ranges().len()
        )));
    }
    let row = |p: Pose2| [p.x, p.y, p.theta];
    let poses: Vec<f64> = records.iter().flat_map(|r| row(r.pose)).collect();
    let odometry: Vec<f64> = records
        .iter()
        .flat_map(|r| r.odometry.map_or([f64::NAN; 3], row))
        .collect();
    let ranges: Vec<f32> = records
        .iter()
        .flat_map(|r| r.scan.ranges().iter().copied())
        .collect();
    let n = records.len();
    let d = PyDict::new(py);
    d.set_item(
        "timestamps",
        PyArray1::from_vec(py, records.iter().map(|r| r.timestamp).collect()),
    )?;
    d.set_item("poses", PyArray1::from_vec(py, poses).reshape([n, 3])?)?;
    d.set_item(
        "odometry",
        PyArray1::from_vec(py, odometry).reshape([n, 3])?,
    )?;
    d.set_item(
        "ranges",
        PyArray1::from_vec(py, ranges).reshape([n, beams])?,
    )?;
    d.set_item("angle_min", g.angle_min())?;
    d.set_item("angle_increment", g.angle_increment())?;
    d.set_item("range_min", g.range_min())?;
    d.set_item("range_max", g.range_max())?;
    let s = g.sensor_pose();
    d.set_item("sensor_pose", (s.x, s.y, s.theta))?;
    d.set_item("has_truth", has_truth)?;
    Ok(d)
}

/// A CARMEN log (FLASER / ROBOTLASER1, `.gz` too) as arrays: its corrected poses are `poses`,
/// its odometry fields `odometry`; readings as logged (`range_max` is the reader's 81.6 m).
#[pyfunction]
pub fn read_carmen<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let records = py
        .detach(|| carmen(&path, CarmenOptions::default()))
        .map_err(|e| match e {
            sm::raycast::RaycastError::Io { .. } => PyOSError::new_err(e.to_string()),
            other => PyValueError::new_err(other.to_string()),
        })?;
    arrays(py, &records, true, &path.display().to_string())
}

/// A ROS 2 bag (its folder, or one `.mcap` or `.db3` file) as the same arrays as
/// [`read_carmen`]: the odometry from `/tf` (`odom_frame` to `base_frame`, interpolated at each
/// scan's stamp) or `odom_topic`, the laser's mount from `/tf_static`, and `poses` the ground
/// truth (`truth_topic`, or the TUM file `truth`), or the odometry without one (`has_truth`
/// False).
#[pyfunction]
#[pyo3(signature = (path, scan_topic = "/scan", odom_frame = "odom", base_frame = "base_footprint", odom_topic = None, truth_topic = None, truth = None))]
#[allow(clippy::too_many_arguments)]
pub fn read_bag<'py>(
    py: Python<'py>,
    path: PathBuf,
    scan_topic: &str,
    odom_frame: &str,
    base_frame: &str,
    odom_topic: Option<String>,
    truth_topic: Option<String>,
    truth: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let truth = match (truth_topic, truth) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "give truth_topic or truth (a TUM file), not both",
            ));
        }
        (Some(t), None) => Truth::Topic(t),
        (None, Some(f)) => Truth::Tum(f),
        (None, None) => Truth::None,
    };
    let options = BagOptions::default()
        .with_scan_topic(scan_topic.into())
        .with_odom_frame(odom_frame.into())
        .with_base_frame(base_frame.into())
        .with_odom_topic(odom_topic)
        .with_truth(truth);
    let log = py.detach(|| bag(&path, &options)).map_err(bag_error)?;
    arrays(py, &log.scans, log.has_truth, &path.display().to_string())
}
