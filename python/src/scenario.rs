//! `flexrobot._core.Scenario`: the nominal and the true robot, noise and controller of a
//! simulation, and the simulation itself.

use crate::convert::{rows_array, Int};
use crate::errors::*;
use crate::excitation::PyExcitation;
use crate::fields::{to_dict, updated};
use crate::robot::PyRobot;
use crate::spatial::PySpatialTrajectory;
use crate::trajectory::PyTrajectory;
use flexrobot::sim::{
    simulate, simulate_reference, ControllerSettings, DataSet, NoiseLevels, Reference, Scenario,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// `base` with the entries of `d` (if any) over it.
fn updated_or<T: serde::Serialize + serde::de::DeserializeOwned + Clone>(
    what: &str, d: Option<&Bound<'_, PyDict>>, base: &T,
) -> PyResult<T> {
    match d {
        Some(d) => updated(what, d, base),
        None => Ok(base.clone()),
    }
}

/// A simulation scenario: the filter's nominal robot, the true robot (with its sensor
/// errors), noise levels and the controller.
#[pyclass(module = "flexrobot._core", name = "Scenario", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub(crate) s: Scenario,
}

#[pymethods]
impl PyScenario {
    /// MODEL.md's sim1: the truth is the nominal robot.
    #[staticmethod]
    fn sim1() -> Self {
        Self {
            s: Scenario::sim1(),
        }
    }
    /// MODEL.md's sim2: sim3 plus model errors.
    #[staticmethod]
    fn sim2() -> Self {
        Self {
            s: Scenario::sim2(),
        }
    }
    /// MODEL.md's sim3: accelerometer calibration errors and bias.
    #[staticmethod]
    fn sim3() -> Self {
        Self {
            s: Scenario::sim3(),
        }
    }
    /// "sim1", "sim2", "sim3" (MODEL.md) or "six1", "six2", "six3" (MODEL6.md).
    #[staticmethod]
    fn by_name(name: &str) -> PyResult<Self> {
        Ok(Self {
            s: Scenario::by_name(name).map_err(|e| to_py(e, None))?,
        })
    }
    /// Any scenario: a nominal robot (the filter's), a true robot, noise levels (dict of
    /// encoder, accelerometer, gyro σ and motor_torque, arm_torque σ, each a number or one per
    /// joint; MODEL6.md's for a six-axis robot, MODEL.md's otherwise, by default) and
    /// controller settings (dict).
    #[staticmethod]
    #[pyo3(signature = (name, nominal, truth, noise=None, controller=None, ts=5e-4, substeps=Int::new(10), differences=""))]
    #[allow(clippy::too_many_arguments)]
    fn custom(
        name: &str, nominal: &PyRobot, truth: &PyRobot, noise: Option<&Bound<'_, PyDict>>,
        controller: Option<&Bound<'_, PyDict>>, ts: f64, substeps: Int<usize>, differences: &str,
    ) -> PyResult<Self> {
        let substeps = substeps.get("substeps")?;
        let mut s = Scenario::new(
            name,
            differences,
            nominal.robot.clone(),
            truth.robot.clone(),
            updated_or("noise", noise, &default_levels(&nominal.robot))?,
        )
        .map_err(|e| to_py(e, None))?;
        s.controller = updated_or("controller", controller, &ControllerSettings::default())?;
        s.ts = ts;
        s.substeps = substeps;
        s.validate().map_err(|e| to_py(e, None))?;
        Ok(Self { s })
    }
    /// The same scenario whose true robot becomes `truth` at time `at` (s) from the state
    /// reached (a parameter step: a warming gearbox's friction, a payload picked up).
    fn with_change(&self, at: f64, truth: &PyRobot) -> PyResult<Self> {
        Ok(Self {
            s: self
                .s
                .clone()
                .with_change(at, truth.robot.clone())
                .map_err(|e| to_py(e, None))?,
        })
    }
    /// The same scenario with every noise source off.
    fn noise_free(&self) -> Self {
        Self {
            s: self.s.clone().noise_free(),
        }
    }
    /// The name.
    #[getter]
    fn name(&self) -> String {
        self.s.name.clone()
    }
    /// How the truth differs from the nominal robot.
    #[getter]
    fn differences(&self) -> String {
        self.s.differences.clone()
    }
    /// The filter's robot.
    #[getter]
    fn nominal(&self) -> PyRobot {
        PyRobot {
            robot: self.s.nominal.clone(),
        }
    }
    /// The simulated robot.
    #[getter]
    fn truth(&self) -> PyRobot {
        PyRobot {
            robot: self.s.truth.clone(),
        }
    }
    /// Noise σ as a dict.
    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        to_dict(py, &self.s.noise)
    }
    /// Sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.s.ts
    }
    /// RK4 sub-steps of the truth per sample.
    #[getter]
    fn substeps(&self) -> usize {
        self.s.substeps
    }
    fn __repr__(&self) -> String {
        format!("Scenario({:?}: {})", self.s.name, self.s.differences)
    }
}

fn dataset_dict<'py>(py: Python<'py>, d: &DataSet) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    out.set_item("t", PyArray1::from_slice(py, &d.t))?;
    for (k, s) in [
        ("u", &d.u),
        ("z", &d.z),
        ("x_true", &d.x_true),
        ("p_true", &d.p_true),
        ("a_true", &d.a_true),
        ("p_ref", &d.p_ref),
        ("w", &d.w),
    ] {
        out.set_item(k, rows_array(py, s.data.clone(), s.cols))?;
    }
    out.set_item("ts", d.ts)?;
    out.set_item("description", d.description.clone())?;
    Ok(out)
}

/// Simulate `scenario` along `trajectory` (the reference path if None) with `seed`: the
/// loop runs in Rust with the GIL released. Returns a dict of arrays (wrapped by
/// `flexrobot.simulate` into a DataSet).
#[pyfunction]
#[pyo3(signature = (scenario, trajectory=None, seed=Int::new(0)))]
pub(crate) fn simulate_raw<'py>(
    py: Python<'py>, scenario: &PyScenario, trajectory: Option<&Bound<'py, PyAny>>, seed: Int<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = seed.get("seed")?;
    let s = &scenario.s;
    let ts_matches = |ts: f64| {
        if (ts - s.ts).abs() > 1e-15 * s.ts {
            return Err(ParameterError(format!(
                "the trajectory is sampled at {ts} s but the scenario at {} s",
                s.ts
            )));
        }
        Ok(())
    };
    let data = match trajectory {
        None => py.detach(|| {
            let reference = Reference::default_for(&s.nominal, s.ts)?;
            simulate_reference(s, &reference, seed)
        }),
        Some(t) => {
            if let Ok(t) = t.downcast::<PyTrajectory>() {
                let t = t.get();
                ts_matches(t.traj.ts)?;
                py.detach(|| simulate(s, &t.traj, seed))
            } else if let Ok(e) = t.downcast::<PyExcitation>() {
                let e = e.get();
                ts_matches(e.e.reference.ts)?;
                py.detach(|| simulate_reference(s, &e.e.reference, seed))
            } else if let Ok(t) = t.downcast::<PySpatialTrajectory>() {
                let t = t.get();
                ts_matches(t.traj.ts)?;
                py.detach(|| {
                    let reference = Reference::spatial(&s.nominal, &t.traj)?;
                    simulate_reference(s, &reference, seed)
                })
            } else {
                return Err(ParameterError(
                    "trajectory must be a Trajectory (x–z plane), a SpatialTrajectory (3-D) or an Excitation (joint space)",
                ));
            }
        }
    }
    .map_err(|e| to_py(e, None))?;
    dataset_dict(py, &data)
}

/// The noise levels a custom scenario starts from: MODEL6.md's for a six-axis robot in
/// space, MODEL.md's otherwise (as the built-in scenarios).
fn default_levels(robot: &flexrobot::Robot) -> NoiseLevels {
    if flexrobot::estimation::is_spatial_six_axis(robot) {
        NoiseLevels::model6()
    } else {
        NoiseLevels::MODEL
    }
}
