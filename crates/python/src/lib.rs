//! Python bindings of sensor-models: the module `sensor_models` (built by maturin, see
//! crates/python/README.md).
//!
//! A thin layer over the Rust crates, with numpy arrays in and out: [`maps::Map`] (ROS map
//! YAML, map JSON, or an `int8` array), [`casters::Caster`] (every ray-casting method by name),
//! [`models::BeamModel`] and [`models::LikelihoodField`] (Tables 6.1 and 6.3, scoring a scan at
//! many poses), [`amcl::AmclLikelihoodField`] (nav2's cube sum and product, beam skipping),
//! [`features`] (landmark maps, Table 6.4's model and 6.5's pose sampler, association by ml,
//! nn, gnn, jcbb), [`weights`] (log-space weights, low-variance resampling),
//! [`motion::OdometryMotionModel`] (Tables 5.5, 5.6), [`localization::ParticleFilter`],
//! [`exponent::likelihood_exponent`] (the filter's likelihood exponent learned from data) and
//! [`range_libc`], range_libc's Python API (`PyOMap`, `PyBresenhamsLine`, `PyRayMarching`,
//! `PyCDDTCast`, `PyGiantLUTCast`) over this project's casters, so that a user of the MIT
//! racecar particle filter changes one import. Every heavy call releases the GIL. Arrays of the
//! wrong dtype raise `TypeError`, of the wrong shape or not C-contiguous `ValueError`, naming
//! the argument; nothing panics across the boundary.

mod amcl;
mod arrays;
mod casters;
mod exponent;
mod features;
mod localization;
mod logs;
mod maps;
mod models;
mod motion;
mod range_libc;
mod spec;
mod weights;

use pyo3::prelude::*;

/// The extension module, `sensor_models._native` (the package `sensor_models` re-exports it).
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<maps::Map>()?;
    m.add_class::<casters::Caster>()?;
    m.add_function(wrap_pyfunction!(maps::office, m)?)?;
    m.add_class::<models::BeamModel>()?;
    m.add_class::<models::LikelihoodField>()?;
    m.add_class::<amcl::AmclLikelihoodField>()?;
    m.add_function(wrap_pyfunction!(amcl::cloud_converged, m)?)?;
    m.add_class::<features::LandmarkMap>()?;
    m.add_class::<features::FeatureModel>()?;
    m.add_function(wrap_pyfunction!(features::associate, m)?)?;
    m.add_function(wrap_pyfunction!(weights::log_sum_exp, m)?)?;
    m.add_function(wrap_pyfunction!(weights::normalize_log_weights, m)?)?;
    m.add_function(wrap_pyfunction!(weights::effective_sample_size, m)?)?;
    m.add_function(wrap_pyfunction!(weights::low_variance_resample, m)?)?;
    m.add_class::<motion::OdometryMotionModel>()?;
    m.add_class::<localization::ParticleFilter>()?;
    m.add_class::<spec::FilterModel>()?;
    m.add_function(wrap_pyfunction!(exponent::likelihood_exponent, m)?)?;
    m.add_function(wrap_pyfunction!(localization::rotation_centre, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_carmen, m)?)?;
    m.add_function(wrap_pyfunction!(logs::read_bag, m)?)?;
    let compat = PyModule::new(m.py(), "range_libc")?;
    range_libc::register(&compat)?;
    m.add_submodule(&compat)?;
    Ok(())
}
