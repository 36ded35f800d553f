//! The Python binding of flexrobot: the only crate that knows pyo3.
//!
//! It converts NumPy arrays to Rust types and back, maps each crate's structured error to
//! a named Python exception, and releases the GIL while Rust computes; it computes
//! nothing itself. One file per Python class (`robot`, `discrete`, `filters`, `trajectory`, `spatial`,
//! `scenario`, `excitation`),
//! the functions of the tuner in `tuning`, the shared conversions in `convert` and
//! `fields`, the exceptions in `errors`. What Python sees is listed once, in the module
//! `_core` below.

mod convert;
mod discrete;
mod errors;
mod excitation;
mod fields;
mod filters;
mod identify;
mod robot;
mod scenario;
mod spatial;
mod trajectory;
mod tuning;

use pyo3::prelude::*;

/// The native core of flexrobot: every class and function it exports, by the file that
/// binds it.
#[pymodule]
mod _core {
    use pyo3::prelude::*;

    #[pymodule_export]
    use crate::robot::PyRobot;

    #[pymodule_export]
    use crate::discrete::{discretisation_study, PyDiscreteModel};

    #[pymodule_export]
    use crate::trajectory::{inverse_kinematics_xz, PyTrajectory};

    #[pymodule_export]
    use crate::excitation::PyExcitation;

    #[pymodule_export]
    use crate::spatial::PySpatialTrajectory;

    #[pymodule_export]
    use crate::scenario::{simulate_raw, PyScenario};

    #[pymodule_export]
    use crate::filters::{chi2_interval, default_noise, initial_state, PyFilter};

    #[pymodule_export]
    use crate::identify::{
        identify_raw, information_raw, parameter_values, updated_flexibility_toml,
        with_parameter_values,
    };

    #[pymodule_export]
    use crate::tuning::{
        als_raw, als_time_varying, box_qp, steady_state_gain, tune_raw, tune_scenario,
    };

    #[pymodule_init]
    fn init(m: &Bound<'_, PyModule>) -> PyResult<()> {
        m.add("__version__", env!("CARGO_PKG_VERSION"))
    }
}
