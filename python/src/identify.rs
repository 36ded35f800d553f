//! Binding of `tuner::identify`: the robot's physical parameters from its own logs.

use crate::convert::{mat, rows_of, Arr, Int};
use crate::errors::*;
use crate::fields::{dict_items, py_dict, required_item};
use crate::robot::PyRobot;
use crate::tuning::{cancellable, OptimiserArgs};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use tuner::identify::{
    identify, information, IdentifyLog, IdentifySettings, NoiseGroup, PhysicalParameter,
};

/// The logs (a list of dicts with u (M, N) and z (M, nz)) for `robot`.
fn logs_of<'py>(r: &flexrobot::Robot, logs: &Bound<'py, PyList>) -> PyResult<Vec<IdentifyLog>> {
    let (nu, nz) = (r.n_input(), r.n_measurement());
    let mut data = Vec::with_capacity(logs.len());
    for item in dict_items("logs", logs) {
        let (i, d) = item?;
        let get = |k: &str| -> PyResult<Arr<'py>> {
            required_item(&d, "log", i, k)?
                .extract()
                .map_err(|_| ShapeError(format!("log {i}: {k} must be a 2-D float array")))
        };
        let (m, u) = rows_of("u", &get("u")?, nu, false)?;
        let (mz, z) = rows_of("z", &get("z")?, nz, true)?;
        if m != mz {
            return Err(DataError(format!("log {i}: u has {m} rows and z {mz}")));
        }
        data.push(IdentifyLog { u, z });
    }
    Ok(data)
}

/// How well `logs` (as for `identify_raw`) determine `params` at `robot`, before
/// identifying them (`tuner::identify::information`). Returns a dict.
#[pyfunction]
#[pyo3(signature = (robot, logs, params, ts=5e-4))]
pub(crate) fn information_raw<'py>(
    py: Python<'py>, robot: &PyRobot, logs: &Bound<'py, PyList>, params: Vec<String>, ts: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let r = &robot.robot;
    let data = logs_of(r, logs)?;
    let names: Vec<&str> = params.iter().map(String::as_str).collect();
    let params = PhysicalParameter::parse_all(r, &names).map_err(robot_err)?;
    let settings = IdentifySettings {
        ts,
        ..IdentifySettings::default()
    };
    let info = py
        .detach(|| information(r, &data, &params, &settings))
        .map_err(tk)?;
    let nominal = info
        .parameters
        .iter()
        .map(|p| p.value(r))
        .collect::<flexrobot::Result<Vec<_>>>()
        .map_err(robot_err)?;
    py_dict!(py, {
        "names" => info.parameters.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        "nominal" => nominal,
        "fisher" => mat(py, &info.fisher),
        "condition" => info.condition,
        "std_error" => info.std_error.clone(),
        "not_identifiable" => info.not_identifiable.clone(),
    })
}

/// Identify `params` (names such as "k1", "k1[0]", "fv", "mass[1]", "acc_bias") of
/// `robot` from `logs` (a list of dicts with u (M, N) and z (M, nz)) by maximum
/// likelihood on the EKF-RK4 B(x) innovations (`tuner::identify`). Runs in Rust (GIL
/// released but for progress calls); Ctrl-C stops it with the best so far. Returns a
/// dict.
#[pyfunction]
#[pyo3(signature = (robot, logs, params, ts=5e-4, bound_factor=2.0, budget=Int::new(400), n_samples=Int::new(0), n_starts=Int::new(1), seed=Int::new(0), progress=None, noise=Vec::new(), substeps=Int::new(1), check_discretisation=true, score_lag=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify_raw<'py>(
    py: Python<'py>, robot: &PyRobot, logs: &Bound<'py, PyList>, params: Vec<String>, ts: f64,
    bound_factor: f64, budget: Int<usize>, n_samples: Int<usize>, n_starts: Int<usize>,
    seed: Int<u64>, progress: Option<Py<PyAny>>, noise: Vec<String>, substeps: Int<usize>,
    check_discretisation: bool, score_lag: Option<Int<usize>>,
) -> PyResult<Bound<'py, PyDict>> {
    let opt = OptimiserArgs::new(budget, n_samples, n_starts, seed, "seed")?;
    let substeps = substeps.get("substeps")?;
    let r = &robot.robot;
    let data = logs_of(r, logs)?;
    let names: Vec<&str> = params.iter().map(String::as_str).collect();
    let params = PhysicalParameter::parse_all(r, &names).map_err(robot_err)?;
    let noise_groups = noise
        .iter()
        .map(|n| NoiseGroup::parse(n))
        .collect::<tuner::Result<Vec<_>>>()
        .map_err(tk)?;
    let mut settings = IdentifySettings {
        ts,
        substeps,
        bound_factor,
        noise_groups,
        check_discretisation,
        score_lag: score_lag.map(|l| l.get("score_lag")).transpose()?,
        ..IdentifySettings::default()
    };
    opt.apply(&mut settings.optimiser);
    let (result, interrupted) = cancellable(py, progress.as_ref(), |cb, cancel| {
        identify(r, &data, &params, &settings, Some(cb), Some(cancel))
    });
    let result = result.map_err(tk)?;
    let noise = match &result.noise {
        None => None,
        Some(n) => Some(py_dict!(py, {
            "names" => n.groups.iter().map(|g| g.key()).collect::<Vec<_>>(),
            "scale" => n.scale.clone(),
            "std_error" => n.std_error.clone(),
            "Qv" => mat(py, &n.qv),
            "R" => mat(py, &n.r),
            "log_likelihood" => n.log_likelihood,
            "evaluations" => n.optimisation.evaluations,
            "reason" => format!("{:?}", n.optimisation.stop),
        })?),
    };
    py_dict!(py, {
        "noise" => noise,
        "names" => result.parameters.iter().map(|p| p.to_string()).collect::<Vec<_>>(),
        "nominal" => result.nominal.clone(),
        "estimate" => result.estimate.clone(),
        "std_error" => result.std_error.clone(),
        "robust_std_error" => result.robust_std_error.clone(),
        "correlation" => mat(py, &result.correlation),
        "not_identifiable" => result.not_identifiable.clone(),
        "log_likelihood" => result.log_likelihood,
        "initial_log_likelihood" => result.initial_log_likelihood,
        "evaluations" => result.optimisation.evaluations,
        "reason" => format!("{:?}", result.optimisation.stop),
        "history" => result.optimisation.history.clone(),
        "interrupted" => interrupted,
        "robot" => PyRobot { robot: result.robot.clone() },
        "discretisation_shift" => result.discretisation_shift.clone(),
        "discretisation_biased" => result.discretisation_biased.clone(),
    })
}

/// The flexibility file `flex` with `robot`'s joint parameters, accelerometer and gyro
/// written into it (`flexrobot::urdf::updated_flexibility_toml`): an identified robot as
/// a file that `Robot.from_urdf` loads with the same URDF.
#[pyfunction]
pub(crate) fn updated_flexibility_toml(flex: &str, robot: &PyRobot) -> PyResult<String> {
    flexrobot::urdf::updated_flexibility_toml(flex, &robot.robot).map_err(robot_err)
}

/// The values of the physical parameters `params` ("k1", "acc_rotation[2]", …) in
/// `robot`: (names one per parameter, values), as `identify` names and measures them.
#[pyfunction]
pub(crate) fn parameter_values(
    robot: &PyRobot, params: Vec<String>,
) -> PyResult<(Vec<String>, Vec<f64>)> {
    let r = &robot.robot;
    let names: Vec<&str> = params.iter().map(String::as_str).collect();
    let ps = PhysicalParameter::parse_all(r, &names).map_err(robot_err)?;
    Ok((
        ps.iter().map(|p| p.to_string()).collect(),
        ps.iter()
            .map(|p| p.value(r))
            .collect::<flexrobot::Result<Vec<_>>>()
            .map_err(robot_err)?,
    ))
}

/// `robot` with the physical parameters `params` (as [`parameter_values`] names them, each
/// expanded to one per joint, link or axis) set to `values`, one per expanded parameter.
#[pyfunction]
pub(crate) fn with_parameter_values(
    robot: &PyRobot, params: Vec<String>, values: Vec<f64>,
) -> PyResult<PyRobot> {
    let names: Vec<&str> = params.iter().map(String::as_str).collect();
    let ps = PhysicalParameter::parse_all(&robot.robot, &names).map_err(robot_err)?;
    if ps.len() != values.len() {
        return Err(crate::errors::ShapeError(format!(
            "values has length {}, expected {} (one per parameter of {params:?})",
            values.len(),
            ps.len()
        )));
    }
    let mut r = robot.robot.clone();
    for (p, v) in ps.iter().zip(values) {
        r = p.apply(&r, v).map_err(robot_err)?;
    }
    Ok(PyRobot { robot: r })
}
