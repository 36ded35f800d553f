//! The Python binding of flexrobot: the only crate that knows pyo3.
//!
//! It converts NumPy arrays to Rust types and back, maps each crate's structured error to
//! a named Python exception, and releases the GIL while Rust computes; it computes
//! nothing itself. One file per Python class (`robot`, `discrete`, `filters`, `trajectory`, `scenario`),
//! the functions of the tuner in `tuning`, the shared conversions in `convert` and
//! `fields`, the exceptions in `errors`.

mod convert;
mod discrete;
mod errors;
mod fields;
mod filters;
mod robot;
mod scenario;
mod trajectory;
mod tuning;

use pyo3::prelude::*;

/// The native core of flexrobot.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<discrete::PyDiscreteModel>()?;
    m.add_function(wrap_pyfunction!(discrete::discretisation_study, m)?)?;
    trajectory::register(m)?;
    scenario::register(m)?;
    filters::register(m)?;
    tuning::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
