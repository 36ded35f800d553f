//! Binding of `flexrobot::sim`: trajectories, scenarios and the simulation.

use crate::convert::{fmt_shape, Arr};
use crate::errors::*;
use crate::robot::PyRobot;
use flexrobot::sim::{
    check_reachable, inverse_kinematics_path, random_moves, simulate, ControllerSettings, DataSet,
    JerkLimits, NoiseLevels, Scenario, Series, Trajectory, TrajectorySettings,
};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

fn settings(v_max: f64, a_max: f64, j_max: f64, rest: f64, ts: f64) -> TrajectorySettings {
    TrajectorySettings {
        limits: JerkLimits {
            v_max,
            a_max,
            j_max,
        },
        rest,
        ts,
    }
}

fn rows<'py>(py: Python<'py>, data: &[f64], cols: usize) -> Bound<'py, PyArray2<f64>> {
    let r = data.len().checked_div(cols).unwrap_or(0);
    Array2::from_shape_vec((r, cols), data.to_vec())
        .expect("sizes agree")
        .into_pyarray(py)
}

fn series<'py>(py: Python<'py>, s: &Series) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((s.rows, s.cols), s.data.clone())
        .expect("sizes agree")
        .into_pyarray(py)
}

/// A sampled reference trajectory of the tool in the (x, z) plane.
#[pyclass(module = "flexrobot._core", name = "Trajectory", frozen)]
pub struct PyTrajectory {
    pub(crate) traj: Trajectory,
}

#[pymethods]
impl PyTrajectory {
    /// MODEL.md's reference polygon (the paper's Figure 3.1), clockwise, stopping at
    /// every corner, 0.2 s at rest at each end.
    #[staticmethod]
    #[pyo3(signature = (ts=5e-4))]
    fn reference_path(ts: f64) -> PyResult<Self> {
        Ok(Self {
            traj: Trajectory::reference_path(ts).map_err(|e| to_py(e, None))?,
        })
    }

    /// Rest-to-rest jerk-limited moves through `waypoints` [(x, z), ...], stopping at each.
    #[staticmethod]
    #[pyo3(signature = (waypoints, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    fn polyline(
        waypoints: Vec<(f64, f64)>,
        v_max: f64,
        a_max: f64,
        j_max: f64,
        rest: f64,
        ts: f64,
    ) -> PyResult<Self> {
        let pts: Vec<[f64; 2]> = waypoints.iter().map(|&(x, z)| [x, z]).collect();
        let traj = Trajectory::polyline(&pts, &settings(v_max, a_max, j_max, rest, ts))
            .map_err(|e| to_py(e, None))?;
        Ok(Self { traj })
    }

    /// `turns` times around a circle, one jerk-limited profile along the arc.
    #[staticmethod]
    #[pyo3(signature = (center, radius, turns=1.0, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn circle(
        center: (f64, f64),
        radius: f64,
        turns: f64,
        v_max: f64,
        a_max: f64,
        j_max: f64,
        rest: f64,
        ts: f64,
    ) -> PyResult<Self> {
        let traj = Trajectory::circle(
            [center.0, center.1],
            radius,
            turns,
            &settings(v_max, a_max, j_max, rest, ts),
        )
        .map_err(|e| to_py(e, None))?;
        Ok(Self { traj })
    }

    /// Gerono's figure-eight about `center`.
    #[staticmethod]
    #[pyo3(signature = (center, half_width, height, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn figure_eight(
        center: (f64, f64),
        half_width: f64,
        height: f64,
        v_max: f64,
        a_max: f64,
        j_max: f64,
        rest: f64,
        ts: f64,
    ) -> PyResult<Self> {
        let traj = Trajectory::figure_eight(
            [center.0, center.1],
            half_width,
            height,
            &settings(v_max, a_max, j_max, rest, ts),
        )
        .map_err(|e| to_py(e, None))?;
        Ok(Self { traj })
    }

    /// `n_moves` seeded random point-to-point moves inside the box lo–hi (x, z).
    #[staticmethod]
    #[pyo3(signature = (robot, lo, hi, n_moves, seed=0, v_max=1.0, a_max=10.0, j_max=500.0, rest=0.2, ts=5e-4))]
    #[allow(clippy::too_many_arguments)]
    fn random_moves(
        robot: &PyRobot,
        lo: (f64, f64),
        hi: (f64, f64),
        n_moves: usize,
        seed: u64,
        v_max: f64,
        a_max: f64,
        j_max: f64,
        rest: f64,
        ts: f64,
    ) -> PyResult<Self> {
        let traj = random_moves(
            &robot.robot,
            [lo.0, lo.1],
            [hi.0, hi.1],
            n_moves,
            &settings(v_max, a_max, j_max, rest, ts),
            seed,
        )
        .map_err(|e| to_py(e, None))?;
        Ok(Self { traj })
    }

    /// Sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.traj.ts
    }
    /// Sample times (M,).
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.traj.t)
    }
    /// Positions (M, 2): x, z.
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.traj.position, 2)
    }
    /// Velocities (M, 2).
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.traj.velocity, 2)
    }
    /// Accelerations (M, 2).
    #[getter]
    fn acceleration<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.traj.acceleration, 2)
    }
    /// Jerks (M, 2).
    #[getter]
    fn jerk<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        rows(py, &self.traj.jerk, 2)
    }
    /// The corners [(x, z), ...].
    #[getter]
    fn waypoints(&self) -> Vec<(f64, f64)> {
        self.traj.waypoints.iter().map(|p| (p[0], p[1])).collect()
    }
    /// Times at which each corner is reached.
    #[getter]
    fn waypoint_times(&self) -> Vec<f64> {
        self.traj.waypoint_times.clone()
    }
    /// What the trajectory is.
    #[getter]
    fn description(&self) -> String {
        self.traj.description.clone()
    }
    /// Duration (s).
    #[getter]
    fn duration(&self) -> f64 {
        self.traj.duration()
    }
    fn __len__(&self) -> usize {
        self.traj.len()
    }
    /// Raise if any sample is out of reach of `robot`, naming it.
    fn check_reachable(&self, robot: &PyRobot) -> PyResult<()> {
        check_reachable(&robot.robot, &self.traj).map_err(|e| to_py(e, None))
    }
    fn __repr__(&self) -> String {
        format!(
            "Trajectory({:?}, samples={})",
            self.traj.description,
            self.traj.len()
        )
    }
}

fn noise_dict<'py>(py: Python<'py>, n: &NoiseLevels) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("encoder", n.encoder)?;
    d.set_item("accelerometer", n.accelerometer)?;
    d.set_item("motor_torque", n.motor_torque)?;
    d.set_item("arm_torque", n.arm_torque)?;
    Ok(d)
}

fn noise_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<NoiseLevels> {
    let mut n = NoiseLevels::MODEL;
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let v: f64 = v
                .extract()
                .map_err(|_| ParameterError(format!("noise {k} must be a number")))?;
            match k.as_str() {
                "encoder" => n.encoder = v,
                "accelerometer" => n.accelerometer = v,
                "motor_torque" => n.motor_torque = v,
                "arm_torque" => n.arm_torque = v,
                _ => {
                    return Err(ParameterError(format!(
                        "unknown noise level {k:?}; known: encoder, accelerometer, motor_torque, arm_torque"
                    )))
                }
            }
        }
    }
    Ok(n)
}

fn controller_from(d: Option<&Bound<'_, PyDict>>) -> PyResult<ControllerSettings> {
    let mut c = ControllerSettings::default();
    if let Some(d) = d {
        for (k, v) in d.iter() {
            let k: String = k.extract()?;
            let bad = |_| ParameterError(format!("controller {k} has the wrong type"));
            match k.as_str() {
                "bandwidth_hz" => c.bandwidth_hz = v.extract().map_err(bad)?,
                "damping_ratio" => c.damping_ratio = v.extract().map_err(bad)?,
                "velocity_filter_hz" => c.velocity_filter_hz = v.extract().map_err(bad)?,
                "kp" => c.kp = Some(v.extract().map_err(bad)?),
                "kd" => c.kd = Some(v.extract().map_err(bad)?),
                "deflection_compensation" => {
                    c.deflection_compensation = v.extract().map_err(bad)?
                }
                "friction_feedforward" => c.friction_feedforward = v.extract().map_err(bad)?,
                _ => return Err(ParameterError(format!("unknown controller setting {k:?}"))),
            }
        }
    }
    Ok(c)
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
    /// "sim1", "sim2" or "sim3".
    #[staticmethod]
    fn by_name(name: &str) -> PyResult<Self> {
        Ok(Self {
            s: Scenario::by_name(name).map_err(|e| to_py(e, None))?,
        })
    }
    /// Any scenario: a nominal robot (the filter's), a true robot, noise levels (dict of
    /// encoder, accelerometer, motor_torque, arm_torque σ; MODEL.md's by default) and
    /// controller settings (dict).
    #[staticmethod]
    #[pyo3(signature = (name, nominal, truth, noise=None, controller=None, ts=5e-4, substeps=10, differences=""))]
    #[allow(clippy::too_many_arguments)]
    fn custom(
        name: &str,
        nominal: &PyRobot,
        truth: &PyRobot,
        noise: Option<&Bound<'_, PyDict>>,
        controller: Option<&Bound<'_, PyDict>>,
        ts: f64,
        substeps: usize,
        differences: &str,
    ) -> PyResult<Self> {
        let mut s = Scenario::new(
            name,
            differences,
            nominal.robot.clone(),
            truth.robot.clone(),
            noise_from(noise)?,
        )
        .map_err(|e| to_py(e, None))?;
        s.controller = controller_from(controller)?;
        s.ts = ts;
        s.substeps = substeps;
        s.validate().map_err(|e| to_py(e, None))?;
        Ok(Self { s })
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
        noise_dict(py, &self.s.noise)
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
        out.set_item(k, series(py, s))?;
    }
    out.set_item("ts", d.ts)?;
    out.set_item("description", d.description.clone())?;
    Ok(out)
}

/// Simulate `scenario` along `trajectory` (the reference path if None) with `seed`: the
/// loop runs in Rust with the GIL released. Returns a dict of arrays (wrapped by
/// `flexrobot.simulate` into a DataSet).
#[pyfunction]
#[pyo3(signature = (scenario, trajectory=None, seed=0))]
fn simulate_raw<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    trajectory: Option<&PyTrajectory>,
    seed: u64,
) -> PyResult<Bound<'py, PyDict>> {
    let s = &scenario.s;
    let owned;
    let traj = match trajectory {
        Some(t) => &t.traj,
        None => {
            owned = Trajectory::reference_path(s.ts).map_err(|e| to_py(e, None))?;
            &owned
        }
    };
    if (traj.ts - s.ts).abs() > 1e-15 * s.ts {
        return Err(ParameterError(format!(
            "the trajectory is sampled at {} s but the scenario at {} s",
            traj.ts, s.ts
        )));
    }
    let data = py
        .detach(|| simulate(s, traj, seed))
        .map_err(|e| to_py(e, None))?;
    dataset_dict(py, &data)
}

/// Inverse kinematics of the tool positions p (2,) or (M, 2) (x, z): arm angles (…, N),
/// by `flexrobot::sim::inverse_kinematics_path` with the GIL released (the error names
/// the failing point).
#[pyfunction]
fn inverse_kinematics_xz<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    p: Arr<'py>,
) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
    let v = p.as_array();
    let n = robot.robot.n_joints();
    let points: Vec<[f64; 2]> = match v.shape() {
        [2] => vec![[v[[0]], v[[1]]]],
        [m, 2] => (0..*m).map(|k| [v[[k, 0]], v[[k, 1]]]).collect(),
        s => {
            return Err(ShapeError(format!(
                "p has shape {}, expected (2,) or (M, 2)",
                fmt_shape(s)
            )))
        }
    };
    let shape: Vec<usize> = match v.shape() {
        [_] => vec![n],
        _ => vec![points.len(), n],
    };
    let r = &robot.robot;
    let q = py
        .detach(|| inverse_kinematics_path(r, &points, None))
        .map_err(|e| to_py(e, None))?;
    Ok(
        numpy::ndarray::ArrayD::from_shape_vec(numpy::ndarray::IxDyn(&shape), q)
            .expect("sizes")
            .into_pyarray(py),
    )
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyTrajectory>()?;
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(simulate_raw, m)?)?;
    m.add_function(wrap_pyfunction!(inverse_kinematics_xz, m)?)?;
    Ok(())
}
