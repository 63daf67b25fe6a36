//! Python bindings of sensor-models: the module `sensor_models` (built by maturin, see
//! crates/python/README.md).
//!
//! A thin layer over the Rust crates, with numpy arrays in and out: [`maps::Map`] (ROS map
//! YAML, map JSON, or an `int8` array), [`casters::Caster`] (every ray-casting method by name),
//! [`models::BeamModel`] and [`models::LikelihoodField`] (Tables 6.1 and 6.3, scoring a scan at
//! many poses) and [`range_libc`], range_libc's Python API (`PyOMap`, `PyBresenhamsLine`, `PyRayMarching`,
//! `PyCDDTCast`, `PyGiantLUTCast`) over this project's casters, so that a user of the MIT
//! racecar particle filter changes one import. Every heavy call releases the GIL. Arrays of the
//! wrong dtype raise `TypeError`, of the wrong shape or not C-contiguous `ValueError`, naming
//! the argument; nothing panics across the boundary.

mod arrays;
mod casters;
mod localization;
mod maps;
mod models;
mod range_libc;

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
    m.add_class::<localization::ParticleFilter>()?;
    let compat = PyModule::new(m.py(), "range_libc")?;
    range_libc::register(&compat)?;
    m.add_submodule(&compat)?;
    Ok(())
}
