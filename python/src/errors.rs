//! The Python exceptions (the hierarchy of `flexrobot/errors.py`) and the mapping of each
//! crate's structured error onto them: bad input is a `ValueError` subclass naming it,
//! a failed computation a `NumericalError` or `DivergenceError`.

use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyType;

/// A Python exception of the hierarchy in `flexrobot/errors.py` (defined in Python so
/// that the input errors can also be `ValueError`s).
pub(crate) fn py_error(kind: &'static str, msg: impl Into<String>) -> PyErr {
    let msg = msg.into();
    Python::attach(|py| {
        let cls = py
            .import("flexrobot.errors")
            .and_then(|m| m.getattr(kind))
            .and_then(|c| c.downcast_into::<PyType>().map_err(PyErr::from));
        match cls {
            Ok(cls) => PyErr::from_type(cls, msg),
            Err(_) => PyRuntimeError::new_err(format!("{kind}: {msg}")),
        }
    })
}

/// One constructor per exception class, named after it.
macro_rules! exceptions {
    ($($name:ident),*) => {
        $(
            #[allow(non_snake_case)]
            pub(crate) fn $name(m: impl Into<String>) -> PyErr {
                py_error(stringify!($name), m)
            }
        )*
    };
}

exceptions!(
    ShapeError,
    DTypeError,
    NonFiniteError,
    ParameterError,
    DescriptionError,
    NumericalError,
    DataError,
    DivergenceError,
    NotIdentifiableError,
    FlexrobotError
);

/// A robot-model error as the fitting exception; `row` names the batch row.
pub(crate) fn to_py(e: flexrobot::Error, row: Option<usize>) -> PyErr {
    use flexrobot::Error as E;
    let msg = match row {
        Some(r) if r > 0 || matches!(e, E::NonFinite { .. }) => format!("row {r}: {e}"),
        _ => e.to_string(),
    };
    match e {
        E::DimensionMismatch { .. } => ShapeError(msg),
        E::NonFinite { .. } => NonFiniteError(msg),
        E::InvalidParameter { .. }
        | E::InvalidSetting { .. }
        | E::Unreachable { .. }
        | E::Singular { .. }
        | E::UnstableController { .. }
        | E::NotCovariance(_) => ParameterError(msg),
        E::Description { .. } | E::Urdf(_) | E::Toml(_) | E::Io { .. } => DescriptionError(msg),
        E::MassMatrixNotPositiveDefinite { .. } => NumericalError(msg),
        E::MissingData { .. } => DataError(msg),
        _ => FlexrobotError(msg),
    }
}

/// [`to_py`] for a single call (no batch row).
pub(crate) fn robot_err(e: flexrobot::Error) -> PyErr {
    to_py(e, None)
}

/// A filter error as the fitting exception (a robot error inside it as [`to_py`] does).
pub(crate) fn ek(e: ekf::Error) -> PyErr {
    use ekf::Error as E;
    let msg = e.to_string();
    match e {
        E::DimensionMismatch { .. } => ShapeError(msg),
        E::NonFinite { .. } => NonFiniteError(msg),
        E::NotPositiveDefinite { .. }
        | E::NotCovariance(_)
        | E::CholeskyFailed { .. }
        | E::Unphysical { .. } => ParameterError(msg),
        E::InvalidSetting { .. } => ParameterError(msg),
        E::Diverged { .. } => DivergenceError(msg),
        E::Model(inner) => match inner.downcast::<flexrobot::Error>() {
            Ok(robot_error) => to_py(*robot_error, None),
            Err(other) => FlexrobotError(other.to_string()),
        },
        _ => FlexrobotError(msg),
    }
}

/// A tuner error as the fitting exception.
pub(crate) fn tk(e: tuner::Error) -> PyErr {
    use tuner::Error as E;
    let msg = e.to_string();
    match e {
        E::EmptyData { .. } | E::LengthMismatch { .. } => DataError(msg),
        E::NonFinite { .. } => NonFiniteError(msg),
        E::InvalidBounds { .. } | E::InvalidSetting { .. } | E::NotCovariance(_) => {
            ParameterError(msg)
        }
        E::NotIdentifiable { .. } => NotIdentifiableError(msg),
        E::OutputDiverged { .. } => DivergenceError(msg),
        E::Ekf(e) => ek(e),
        E::Model(e) => to_py(e, None),
        _ => FlexrobotError(msg),
    }
}
