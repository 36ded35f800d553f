//! The Python binding of flexrobot: the only crate that knows pyo3.
//!
//! Arrays come in as anything NumPy can turn into `float64` and go out as new NumPy
//! arrays. Every function accepts one sample (1-D inputs) or a batch (2-D inputs, one
//! row per sample): the loop over rows runs in Rust with the GIL released, so Python
//! crosses into Rust once per batch.

use flexrobot::{
    Accelerometer, Arm, DiscreteData, DiscreteRobot, Discretization, JointParams, Robot, RobotData,
    Scheme, Sensors, TwoAxisParams,
};
use nalgebra::{DMatrix, Vector3};
use numpy::ndarray::{ArrayD, ArrayViewD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayDyn, PyArrayLikeDyn};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyType};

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

#[allow(non_snake_case)]
pub(crate) mod errors {
    use super::*;
    pub fn ShapeError(m: impl Into<String>) -> PyErr {
        py_error("ShapeError", m)
    }
    pub fn NonFiniteError(m: impl Into<String>) -> PyErr {
        py_error("NonFiniteError", m)
    }
    pub fn ParameterError(m: impl Into<String>) -> PyErr {
        py_error("ParameterError", m)
    }
    pub fn DescriptionError(m: impl Into<String>) -> PyErr {
        py_error("DescriptionError", m)
    }
    pub fn NumericalError(m: impl Into<String>) -> PyErr {
        py_error("NumericalError", m)
    }
    pub fn FlexrobotError(m: impl Into<String>) -> PyErr {
        py_error("FlexrobotError", m)
    }
}
use errors::*;

mod filters;
mod sim;
mod tuning;

/// Map a Rust error to the fitting Python exception; `row` names the batch row.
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
        | E::UnstableController { .. } => ParameterError(msg),
        E::Description { .. } | E::Urdf(_) | E::Toml(_) | E::Io { .. } => DescriptionError(msg),
        E::MassMatrixNotPositiveDefinite { .. } => NumericalError(msg),
        _ => FlexrobotError(msg),
    }
}

/// An input array with the row width the model needs.
struct Input<'a> {
    name: &'static str,
    view: ArrayViewD<'a, f64>,
    width: usize,
}

impl<'a> Input<'a> {
    fn new(name: &'static str, arr: &'a Arr<'_>, width: usize) -> Self {
        Self {
            name,
            view: arr.as_array(),
            width,
        }
    }
}

/// The inputs `x` (4N), `u` (N) and, if given, `w` (2N) of the model's functions.
fn state_inputs<'a>(
    r: &Robot,
    x: &'a Arr<'_>,
    u: &'a Arr<'_>,
    w: Option<&'a Arr<'_>>,
) -> Vec<Input<'a>> {
    let mut inputs = vec![
        Input::new("x", x, r.n_state()),
        Input::new("u", u, r.n_input()),
    ];
    if let Some(w) = w {
        inputs.push(Input::new("w", w, r.n_disturbance()));
    }
    inputs
}

/// A shape as NumPy prints it: `(7,)`, `(3, 8)`.
pub(crate) fn fmt_shape(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        s => format!(
            "({})",
            s.iter()
                .map(|n| n.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// How many rows a set of inputs has, and whether they are batched (2-D).
fn batch_shape(inputs: &[Input<'_>]) -> PyResult<(bool, usize)> {
    let first = &inputs[0];
    let batched = first.view.ndim() == 2;
    let rows = if batched { first.view.shape()[0] } else { 1 };
    for i in inputs {
        let shape = i.view.shape();
        let ok = match (batched, i.view.ndim()) {
            (false, 1) => shape[0] == i.width,
            (true, 2) => shape[0] == rows && shape[1] == i.width,
            _ => false,
        };
        if !ok {
            let expected = if batched {
                format!("({rows}, {}) like {}", i.width, first.name)
            } else {
                format!("({},) or (M, {})", i.width, i.width)
            };
            return Err(ShapeError(format!(
                "{} has shape {}, expected {expected}",
                i.name,
                fmt_shape(shape)
            )));
        }
        if let Some((k, v)) = i.view.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            let at = if batched {
                format!("row {}, column {}", k / i.width, k % i.width)
            } else {
                format!("entry {k}")
            };
            return Err(NonFiniteError(format!(
                "{} is not finite at {at} ({v})",
                i.name
            )));
        }
    }
    Ok((batched, rows))
}

/// Evaluate `f` on every row of `inputs` with the GIL released. `outputs` are the shapes
/// of one row's outputs; matrices are written row-major (NumPy's order).
fn run_batch<'py, W: Send>(
    py: Python<'py>,
    inputs: &[Input<'_>],
    outputs: &[&[usize]],
    mut ws: W,
    f: impl Fn(&mut W, &[Vec<f64>], &mut [Vec<f64>]) -> flexrobot::Result<()> + Send + Sync,
) -> PyResult<Vec<Bound<'py, PyArrayDyn<f64>>>> {
    let (batched, rows) = batch_shape(inputs)?;
    let sizes: Vec<usize> = outputs.iter().map(|s| s.iter().product()).collect();
    let result = py.detach(|| {
        let mut row_in: Vec<Vec<f64>> = inputs.iter().map(|i| vec![0.0; i.width]).collect();
        let mut row_out: Vec<Vec<f64>> = sizes.iter().map(|&s| vec![0.0; s]).collect();
        let mut all: Vec<Vec<f64>> = sizes
            .iter()
            .map(|&s| Vec::with_capacity(s * rows))
            .collect();
        for r in 0..rows {
            for (buf, inp) in row_in.iter_mut().zip(inputs) {
                for (k, b) in buf.iter_mut().enumerate() {
                    *b = if batched {
                        inp.view[[r, k]]
                    } else {
                        inp.view[[k]]
                    };
                }
            }
            f(&mut ws, &row_in, &mut row_out).map_err(|e| (r, e))?;
            for (a, o) in all.iter_mut().zip(&row_out) {
                a.extend_from_slice(o);
            }
        }
        Ok::<_, (usize, flexrobot::Error)>(all)
    });
    let all = result.map_err(|(r, e)| to_py(e, batched.then_some(r)))?;
    all.into_iter()
        .zip(outputs)
        .map(|(v, shape)| {
            let mut full = Vec::with_capacity(shape.len() + 1);
            if batched {
                full.push(rows);
            }
            full.extend_from_slice(shape);
            let a = ArrayD::from_shape_vec(IxDyn(&full), v).expect("sizes agree");
            Ok(a.into_pyarray(py))
        })
        .collect()
}

/// Copy a column-major nalgebra matrix into a row-major buffer.
pub(crate) fn write_row_major(m: &DMatrix<f64>, out: &mut [f64]) {
    let c = m.ncols();
    for i in 0..m.nrows() {
        for j in 0..c {
            out[i * c + j] = m[(i, j)];
        }
    }
}

pub(crate) fn matrix_from(
    name: &'static str,
    a: &PyArrayLikeDyn<'_, f64, AllowTypeChange>,
    rows: usize,
    cols: usize,
) -> PyResult<DMatrix<f64>> {
    let v = a.as_array();
    if v.shape() != [rows, cols] {
        return Err(ShapeError(format!(
            "{name} has shape {}, expected ({rows}, {cols})",
            fmt_shape(v.shape())
        )));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(NonFiniteError(format!("{name} is not finite ({x})")));
    }
    Ok(DMatrix::from_fn(rows, cols, |i, j| v[[i, j]]))
}

type Pair<'py> = (Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>);
type Triple<'py> = (
    Bound<'py, PyArrayDyn<f64>>,
    Bound<'py, PyArrayDyn<f64>>,
    Bound<'py, PyArrayDyn<f64>>,
);

pub(crate) type Arr<'py> = PyArrayLikeDyn<'py, f64, AllowTypeChange>;

fn one(mut v: Vec<Bound<'_, PyArrayDyn<f64>>>) -> Bound<'_, PyArrayDyn<f64>> {
    v.remove(0)
}

// ---------------------------------------------------------------------------------
// parameters <-> dicts

fn get_f64(d: &Bound<'_, PyDict>, key: &str, default: f64) -> PyResult<f64> {
    match d.get_item(key)? {
        Some(v) => v
            .extract::<f64>()
            .map_err(|_| ParameterError(format!("{key} must be a number"))),
        None => Ok(default),
    }
}

fn check_keys(d: &Bound<'_, PyDict>, what: &str, allowed: &[&str]) -> PyResult<()> {
    for k in d.keys() {
        let k: String = k.extract()?;
        if !allowed.contains(&k.as_str()) {
            return Err(ParameterError(format!(
                "unknown {what} parameter {k:?}; known: {}",
                allowed.join(", ")
            )));
        }
    }
    Ok(())
}

const ARM_KEYS: [&str; 9] = ["l1", "l2", "m1", "m2", "c1", "c2", "i1", "i2", "g"];
const JOINT_KEYS: [&str; 8] = [
    "gear_ratio",
    "motor_inertia",
    "k1",
    "k3",
    "damping",
    "viscous_friction",
    "coulomb_friction",
    "coulomb_smoothing",
];
const ACC_KEYS: [&str; 5] = ["rotation", "offset", "bias", "axes", "noise_std"];

fn arm_from_dict(d: &Bound<'_, PyDict>, base: TwoAxisParams) -> PyResult<TwoAxisParams> {
    check_keys(d, "arm", &ARM_KEYS)?;
    Ok(TwoAxisParams {
        l1: get_f64(d, "l1", base.l1)?,
        l2: get_f64(d, "l2", base.l2)?,
        m1: get_f64(d, "m1", base.m1)?,
        m2: get_f64(d, "m2", base.m2)?,
        c1: get_f64(d, "c1", base.c1)?,
        c2: get_f64(d, "c2", base.c2)?,
        i1: get_f64(d, "i1", base.i1)?,
        i2: get_f64(d, "i2", base.i2)?,
        g: get_f64(d, "g", base.g)?,
    })
}

fn joint_from_dict(d: &Bound<'_, PyDict>, b: JointParams) -> PyResult<JointParams> {
    check_keys(d, "joint", &JOINT_KEYS)?;
    Ok(JointParams {
        gear_ratio: get_f64(d, "gear_ratio", b.gear_ratio)?,
        motor_inertia: get_f64(d, "motor_inertia", b.motor_inertia)?,
        k1: get_f64(d, "k1", b.k1)?,
        k3: get_f64(d, "k3", b.k3)?,
        damping: get_f64(d, "damping", b.damping)?,
        viscous_friction: get_f64(d, "viscous_friction", b.viscous_friction)?,
        coulomb_friction: get_f64(d, "coulomb_friction", b.coulomb_friction)?,
        coulomb_smoothing: get_f64(d, "coulomb_smoothing", b.coulomb_smoothing)?,
    })
}

fn vec3(d: &Bound<'_, PyDict>, key: &str, base: Vector3<f64>) -> PyResult<Vector3<f64>> {
    match d.get_item(key)? {
        None => Ok(base),
        Some(v) => {
            let v: Vec<f64> = v
                .extract()
                .map_err(|_| ParameterError(format!("{key} must be 3 numbers")))?;
            if v.len() != 3 {
                return Err(ShapeError(format!(
                    "{key} has length {}, expected 3",
                    v.len()
                )));
            }
            Ok(Vector3::new(v[0], v[1], v[2]))
        }
    }
}

fn accelerometer_from_dict(d: &Bound<'_, PyDict>, base: &Accelerometer) -> PyResult<Accelerometer> {
    check_keys(d, "accelerometer", &ACC_KEYS)?;
    let rotation = match d.get_item("rotation")? {
        None => base.rotation,
        Some(v) => {
            let rows: Vec<Vec<f64>> = v
                .extract()
                .map_err(|_| ParameterError("rotation must be a 3×3 matrix (rows)"))?;
            if rows.len() != 3 || rows.iter().any(|r| r.len() != 3) {
                return Err(ShapeError("rotation must have shape (3, 3)"));
            }
            nalgebra::Matrix3::from_fn(|i, j| rows[i][j])
        }
    };
    let axes = match d.get_item("axes")? {
        None => base.axes.clone(),
        Some(v) => v
            .extract()
            .map_err(|_| ParameterError("axes must be a list of 0, 1, 2"))?,
    };
    Ok(Accelerometer {
        rotation,
        offset: vec3(d, "offset", base.offset)?,
        bias: vec3(d, "bias", base.bias)?,
        axes,
        noise_std: get_f64(d, "noise_std", base.noise_std)?,
    })
}

fn joint_dict<'py>(py: Python<'py>, j: &JointParams) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gear_ratio", j.gear_ratio)?;
    d.set_item("motor_inertia", j.motor_inertia)?;
    d.set_item("k1", j.k1)?;
    d.set_item("k3", j.k3)?;
    d.set_item("damping", j.damping)?;
    d.set_item("viscous_friction", j.viscous_friction)?;
    d.set_item("coulomb_friction", j.coulomb_friction)?;
    d.set_item("coulomb_smoothing", j.coulomb_smoothing)?;
    Ok(d)
}

// ---------------------------------------------------------------------------------
// Robot

/// A flexible-joint robot (immutable). See the module docstring in `_core.pyi`.
#[pyclass(module = "flexrobot._core", name = "Robot", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub(crate) robot: Robot,
}

impl PyRobot {
    fn data(&self) -> RobotData {
        self.robot.new_data()
    }
}

#[pymethods]
impl PyRobot {
    /// The nominal two-axis robot of MODEL.md, optionally with parameters overridden.
    #[staticmethod]
    #[pyo3(signature = (arm=None, joints=None, accelerometer=None, encoder_noise_std=None))]
    fn two_axis(
        arm: Option<&Bound<'_, PyDict>>,
        joints: Option<&Bound<'_, PyList>>,
        accelerometer: Option<&Bound<'_, PyDict>>,
        encoder_noise_std: Option<f64>,
    ) -> PyResult<Self> {
        let arm = match arm {
            Some(d) => arm_from_dict(d, TwoAxisParams::NOMINAL)?,
            None => TwoAxisParams::NOMINAL,
        };
        let mut jp = [JointParams::NOMINAL_AXIS1, JointParams::NOMINAL_AXIS2];
        if let Some(list) = joints {
            if list.len() != 2 {
                return Err(ShapeError(format!(
                    "joints has {} entries, the two-axis robot has 2",
                    list.len()
                )));
            }
            for (i, item) in list.iter().enumerate() {
                let d = item
                    .downcast::<PyDict>()
                    .map_err(|_| ParameterError(format!("joints[{i}] must be a dict")))?;
                jp[i] = joint_from_dict(d, jp[i])?;
            }
        }
        let mut sensors = Sensors::nominal_planar();
        if let Some(d) = accelerometer {
            sensors.accelerometer = accelerometer_from_dict(d, &sensors.accelerometer)?;
        }
        if let Some(s) = encoder_noise_std {
            sensors.encoder_noise_std = s;
        }
        let robot = Robot::two_axis(arm, jp, sensors).map_err(|e| to_py(e, None))?;
        Ok(Self { robot })
    }

    /// The nominal two-axis robot of MODEL.md.
    #[staticmethod]
    fn nominal() -> Self {
        Self {
            robot: Robot::two_axis_nominal(),
        }
    }

    /// Load a robot from a URDF file and its joint flexibility file (TOML).
    #[staticmethod]
    fn from_urdf(urdf_path: std::path::PathBuf, flex_path: std::path::PathBuf) -> PyResult<Self> {
        let robot = flexrobot::urdf::robot_from_urdf_files(&urdf_path, &flex_path)
            .map_err(|e| to_py(e, None))?;
        Ok(Self { robot })
    }

    /// Load a robot from URDF and flexibility (TOML) text.
    #[staticmethod]
    fn from_urdf_string(urdf: &str, flex: &str) -> PyResult<Self> {
        let robot = flexrobot::urdf::robot_from_urdf_str(urdf, flex).map_err(|e| to_py(e, None))?;
        Ok(Self { robot })
    }

    /// The two-axis robot loaded from its shipped URDF and flexibility file.
    #[staticmethod]
    fn two_axis_from_urdf() -> PyResult<Self> {
        let robot = flexrobot::urdf::two_axis_from_urdf().map_err(|e| to_py(e, None))?;
        Ok(Self { robot })
    }

    /// The shipped URDF and flexibility file of the two-axis robot, as text.
    #[staticmethod]
    fn two_axis_description() -> (&'static str, &'static str) {
        (
            flexrobot::urdf::TWO_AXIS_URDF,
            flexrobot::urdf::TWO_AXIS_FLEX,
        )
    }

    /// The same robot with other joint parameters (a list of dicts, missing keys keep
    /// their values).
    fn with_joints(&self, joints: &Bound<'_, PyList>) -> PyResult<Self> {
        let n = self.robot.n_joints();
        if joints.len() != n {
            return Err(ShapeError(format!(
                "joints has {} entries, the robot has {n}",
                joints.len()
            )));
        }
        let mut jp = self.robot.joints().to_vec();
        for (i, item) in joints.iter().enumerate() {
            let d = item
                .downcast::<PyDict>()
                .map_err(|_| ParameterError(format!("joints[{i}] must be a dict")))?;
            jp[i] = joint_from_dict(d, jp[i])?;
        }
        Ok(Self {
            robot: self.robot.with_joints(jp).map_err(|e| to_py(e, None))?,
        })
    }

    /// The same robot with another accelerometer (a dict; missing keys keep their values).
    fn with_accelerometer(&self, accelerometer: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut s = self.robot.sensors().clone();
        s.accelerometer = accelerometer_from_dict(accelerometer, &s.accelerometer)?;
        Ok(Self {
            robot: self.robot.with_sensors(s).map_err(|e| to_py(e, None))?,
        })
    }

    /// Number of joints N.
    #[getter]
    fn n_joints(&self) -> usize {
        self.robot.n_joints()
    }
    /// State length 4N: x = (qa, qm, qa_dot, qm_dot).
    #[getter]
    fn n_state(&self) -> usize {
        self.robot.n_state()
    }
    /// Input length N (motor torques, arm side).
    #[getter]
    fn n_input(&self) -> usize {
        self.robot.n_input()
    }
    /// Torque disturbance length 2N: w = (va, vm).
    #[getter]
    fn n_disturbance(&self) -> usize {
        self.robot.n_disturbance()
    }
    /// Measurement length N + accelerometer axes.
    #[getter]
    fn n_measurement(&self) -> usize {
        self.robot.n_measurement()
    }
    /// Length of the reported tool position.
    #[getter]
    fn n_task(&self) -> usize {
        self.robot.n_task()
    }
    /// "two_axis" (closed form) or "chain" (URDF).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.robot.arm() {
            Arm::TwoAxis(_) => "two_axis",
            Arm::Chain(_) => "chain",
        }
    }

    /// The parameters as a dict: joints, accelerometer, encoder_noise_std, and arm (for
    /// the closed-form two-axis robot).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let joints = PyList::empty(py);
        for j in self.robot.joints() {
            joints.append(joint_dict(py, j)?)?;
        }
        d.set_item("joints", joints)?;
        if let Arm::TwoAxis(a) = self.robot.arm() {
            let p = a.params();
            let ad = PyDict::new(py);
            for (k, v) in ARM_KEYS
                .iter()
                .zip([p.l1, p.l2, p.m1, p.m2, p.c1, p.c2, p.i1, p.i2, p.g])
            {
                ad.set_item(*k, v)?;
            }
            d.set_item("arm", ad)?;
        }
        let s = self.robot.sensors();
        let acc = PyDict::new(py);
        let r = s.accelerometer.rotation;
        let rows: Vec<Vec<f64>> = (0..3)
            .map(|i| (0..3).map(|j| r[(i, j)]).collect())
            .collect();
        acc.set_item("rotation", rows)?;
        acc.set_item("offset", s.accelerometer.offset.as_slice().to_vec())?;
        acc.set_item("bias", s.accelerometer.bias.as_slice().to_vec())?;
        acc.set_item("axes", s.accelerometer.axes.clone())?;
        acc.set_item("noise_std", s.accelerometer.noise_std)?;
        d.set_item("accelerometer", acc)?;
        d.set_item("encoder_noise_std", s.encoder_noise_std)?;
        d.set_item("task_axes", self.robot.task_axes().to_vec())?;
        Ok(d)
    }

    /// Continuous dynamics f(x, u, w) (3.2)/(4.1): x (4N,) or (M, 4N), u (N,) or (M, N),
    /// w (2N,) or (M, 2N) or None. Returns x_dot with the shape of x.
    #[pyo3(signature = (x, u, w=None))]
    fn dynamics<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
        w: Option<Arr<'py>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let inputs = state_inputs(r, &x, &u, w.as_ref());
        let out = run_batch(py, &inputs, &[&[r.n_state()]], self.data(), |d, i, o| {
            r.dynamics(d, &i[0], &i[1], i.get(2).map(|w| w.as_slice()), &mut o[0])
        })?;
        Ok(one(out))
    }

    /// f and its exact Jacobians: returns (x_dot, fx (…, 4N, 4N), fw (…, 4N, 2N)); ∂f/∂u is
    /// fw[..., N:].
    #[pyo3(signature = (x, u, w=None))]
    fn dynamics_jacobians<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
        w: Option<Arr<'py>>,
    ) -> PyResult<Triple<'py>> {
        let r = &self.robot;
        let (nx, nw) = (r.n_state(), r.n_disturbance());
        let inputs = state_inputs(r, &x, &u, w.as_ref());
        let ws = (self.data(), DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nw));
        let mut out = run_batch(
            py,
            &inputs,
            &[&[nx], &[nx, nx], &[nx, nw]],
            ws,
            |(d, fx, fw), i, o| {
                let (a, b) = o.split_at_mut(1);
                r.dynamics_jacobians(
                    d,
                    &i[0],
                    &i[1],
                    i.get(2).map(|w| w.as_slice()),
                    &mut a[0],
                    fx,
                    Some(fw),
                )?;
                write_row_major(fx, &mut b[0]);
                write_row_major(fw, &mut b[1]);
                Ok(())
            },
        )?;
        let fw = out.pop().unwrap();
        let fx = out.pop().unwrap();
        Ok((out.pop().unwrap(), fx, fw))
    }

    /// Measurement h(x, u) = (qm, a_s) without noise (3.6)–(3.7).
    fn measurement<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let inputs = [
            Input::new("x", &x, r.n_state()),
            Input::new("u", &u, r.n_input()),
        ];
        let out = run_batch(
            py,
            &inputs,
            &[&[r.n_measurement()]],
            self.data(),
            |d, i, o| r.measurement(d, &i[0], &i[1], &mut o[0]),
        )?;
        Ok(one(out))
    }

    /// h(x, u) and H = ∂h/∂x: returns (z, H (…, N + n_a, 4N)).
    fn measurement_jacobian<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
    ) -> PyResult<Pair<'py>> {
        let r = &self.robot;
        let (nx, nz) = (r.n_state(), r.n_measurement());
        let inputs = [Input::new("x", &x, nx), Input::new("u", &u, r.n_input())];
        let ws = (self.data(), DMatrix::zeros(nz, nx));
        let mut out = run_batch(py, &inputs, &[&[nz], &[nz, nx]], ws, |(d, hx), i, o| {
            let (a, b) = o.split_at_mut(1);
            r.measurement_jacobian(d, &i[0], &i[1], &mut a[0], hx)?;
            write_row_major(hx, &mut b[0]);
            Ok(())
        })?;
        let hx = out.pop().unwrap();
        Ok((out.pop().unwrap(), hx))
    }

    /// Tool position p(qa): qa (N,) or (M, N) → (n_task,) or (M, n_task).
    fn tool_position<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let inputs = [Input::new("qa", &qa, r.n_joints())];
        let out = run_batch(py, &inputs, &[&[r.n_task()]], self.data(), |d, i, o| {
            r.tool_position(d, &i[0], &mut o[0])
        })?;
        Ok(one(out))
    }

    /// Tool Jacobian J = ∂p/∂qa: (…, n_task, N).
    fn tool_jacobian<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let (nt, n) = (r.n_task(), r.n_joints());
        let inputs = [Input::new("qa", &qa, n)];
        let out = run_batch(
            py,
            &inputs,
            &[&[nt, n]],
            (self.data(), DMatrix::zeros(nt, n)),
            |(d, j), i, o| {
                r.tool_jacobian(d, &i[0], j)?;
                write_row_major(j, &mut o[0]);
                Ok(())
            },
        )?;
        Ok(one(out))
    }

    /// J̇(qa, qa_dot) qa_dot of the tool: (…, n_task).
    fn tool_acceleration_bias<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
        qa_dot: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let inputs = [
            Input::new("qa", &qa, r.n_joints()),
            Input::new("qa_dot", &qa_dot, r.n_joints()),
        ];
        let out = run_batch(py, &inputs, &[&[r.n_task()]], self.data(), |d, i, o| {
            r.tool_acceleration_bias(d, &i[0], &i[1], &mut o[0])
        })?;
        Ok(one(out))
    }

    /// Arm mass matrix Ma(qa): (…, N, N).
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa", &qa, n)];
        let out = run_batch(
            py,
            &inputs,
            &[&[n, n]],
            (r.arm().new_data(), DMatrix::zeros(n, n)),
            |(d, m), i, o| {
                r.arm().mass_matrix(d, &i[0], m);
                write_row_major(m, &mut o[0]);
                Ok(())
            },
        )?;
        Ok(one(out))
    }

    /// Coriolis matrix C(qa, qa_dot) (Christoffel form, Ṁ − 2C skew): (…, N, N).
    fn coriolis_matrix<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
        qa_dot: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa", &qa, n), Input::new("qa_dot", &qa_dot, n)];
        let out = run_batch(
            py,
            &inputs,
            &[&[n, n]],
            (r.arm().new_data(), DMatrix::zeros(n, n)),
            |(d, c), i, o| {
                r.arm().coriolis_matrix(d, &i[0], &i[1], c);
                write_row_major(c, &mut o[0]);
                Ok(())
            },
        )?;
        Ok(one(out))
    }

    /// Gravity torque G(qa): (…, N).
    fn gravity_torque<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa", &qa, n)];
        let out = run_batch(py, &inputs, &[&[n]], r.arm().new_data(), |d, i, o| {
            r.arm().gravity_torque(d, &i[0], &mut o[0]);
            Ok(())
        })?;
        Ok(one(out))
    }

    /// Rigid inverse dynamics Ma q̈ + C q̇ + G: (…, N).
    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        qa: Arr<'py>,
        qa_dot: Arr<'py>,
        qa_ddot: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [
            Input::new("qa", &qa, n),
            Input::new("qa_dot", &qa_dot, n),
            Input::new("qa_ddot", &qa_ddot, n),
        ];
        let out = run_batch(py, &inputs, &[&[n]], r.arm().new_data(), |d, i, o| {
            r.arm().inverse_dynamics(d, &i[0], &i[1], &i[2], &mut o[0]);
            Ok(())
        })?;
        Ok(one(out))
    }

    /// Total mechanical energy (kinetic, gravity, gear springs): (…,) for x (…, 4N).
    fn energy<'py>(&self, py: Python<'py>, x: Arr<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = &self.robot;
        let inputs = [Input::new("x", &x, r.n_state())];
        let out = run_batch(py, &inputs, &[&[]], self.data(), |d, i, o| {
            o[0][0] = r.energy(d, &i[0])?;
            Ok(())
        })?;
        Ok(one(out))
    }

    /// Static equilibrium at arm angles qa: returns (x at rest, holding torque u).
    fn static_equilibrium<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Pair<'py>> {
        let r = &self.robot;
        let inputs = [Input::new("qa", &qa, r.n_joints())];
        let mut out = run_batch(
            py,
            &inputs,
            &[&[r.n_state()], &[r.n_input()]],
            self.data(),
            |d, i, o| {
                let (a, b) = o.split_at_mut(1);
                r.static_equilibrium(d, &i[0], &mut a[0], &mut b[0])
            },
        )?;
        let u = out.pop().unwrap();
        Ok((out.pop().unwrap(), u))
    }

    /// Modes of the dynamics linearised at the static equilibrium at qa (N,): a list of
    /// dicts with frequency_hz, damping_ratio, re, im, sorted by frequency.
    fn modes<'py>(&self, py: Python<'py>, qa: Vec<f64>) -> PyResult<Bound<'py, PyList>> {
        let modes = self.robot.modes(&qa).map_err(|e| to_py(e, None))?;
        let list = PyList::empty(py);
        for m in modes {
            let d = PyDict::new(py);
            d.set_item("frequency_hz", m.frequency_hz)?;
            d.set_item("damping_ratio", m.damping_ratio)?;
            d.set_item("re", m.re)?;
            d.set_item("im", m.im)?;
            list.append(d)?;
        }
        Ok(list)
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(kind={:?}, n_joints={}, n_state={}, n_measurement={})",
            self.kind(),
            self.robot.n_joints(),
            self.robot.n_state(),
            self.robot.n_measurement()
        )
    }
}

// ---------------------------------------------------------------------------------
// DiscreteModel

/// A robot discretised with a scheme (Euler or RK4), a sample time and sub-steps.
#[pyclass(module = "flexrobot._core", name = "DiscreteModel", frozen)]
pub struct PyDiscreteModel {
    model: DiscreteRobot,
}

impl PyDiscreteModel {
    fn data(&self) -> DiscreteData {
        self.model.new_data()
    }
}

pub(crate) fn parse_scheme(s: &str) -> PyResult<Scheme> {
    s.parse::<Scheme>().map_err(|e| to_py(e, None))
}

fn scheme_name(s: Scheme) -> &'static str {
    match s {
        Scheme::Euler => "euler",
        Scheme::Rk4 => "rk4",
    }
}

#[pymethods]
impl PyDiscreteModel {
    /// `DiscreteModel(robot, scheme="rk4", ts=5e-4, substeps=1)`.
    #[new]
    #[pyo3(signature = (robot, scheme="rk4", ts=5e-4, substeps=1))]
    fn new(robot: &PyRobot, scheme: &str, ts: f64, substeps: i64) -> PyResult<Self> {
        if substeps < 1 {
            return Err(ParameterError(format!(
                "substeps must be >= 1, got {substeps}"
            )));
        }
        let disc = Discretization::new(parse_scheme(scheme)?, ts, substeps as usize)
            .map_err(|e| to_py(e, None))?;
        let model = DiscreteRobot::new(robot.robot.clone(), disc).map_err(|e| to_py(e, None))?;
        Ok(Self { model })
    }

    /// The continuous robot.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            robot: self.model.robot().clone(),
        }
    }
    /// "euler" or "rk4".
    #[getter]
    fn scheme(&self) -> &'static str {
        scheme_name(self.model.discretization().scheme)
    }
    /// Sample time (s).
    #[getter]
    fn ts(&self) -> f64 {
        self.model.discretization().ts
    }
    /// Sub-steps per sample.
    #[getter]
    fn substeps(&self) -> usize {
        self.model.discretization().substeps
    }

    /// One sample x_{k+1} = F(x_k, u_k, w_k): x (4N,) or (M, 4N) → same shape.
    #[pyo3(signature = (x, u, w=None))]
    fn step<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
        w: Option<Arr<'py>>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = self.model.robot();
        let inputs = state_inputs(r, &x, &u, w.as_ref());
        let m = &self.model;
        let out = run_batch(py, &inputs, &[&[r.n_state()]], self.data(), |d, i, o| {
            m.step(d, &i[0], &i[1], i.get(2).map(|w| w.as_slice()), &mut o[0])
        })?;
        Ok(one(out))
    }

    /// One sample with its exact Jacobians: (x_next, A = ∂F/∂x (…, 4N, 4N),
    /// B = ∂F/∂w (…, 4N, 2N)); ∂F/∂u is B[..., N:].
    #[pyo3(signature = (x, u, w=None))]
    fn step_jacobians<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
        w: Option<Arr<'py>>,
    ) -> PyResult<Triple<'py>> {
        let r = self.model.robot();
        let (nx, nw) = (r.n_state(), r.n_disturbance());
        let inputs = state_inputs(r, &x, &u, w.as_ref());
        let m = &self.model;
        let ws = (self.data(), DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nw));
        let mut out = run_batch(
            py,
            &inputs,
            &[&[nx], &[nx, nx], &[nx, nw]],
            ws,
            |(d, a, b), i, o| {
                let (xo, mats) = o.split_at_mut(1);
                m.step_jacobians(
                    d,
                    &i[0],
                    &i[1],
                    i.get(2).map(|w| w.as_slice()),
                    &mut xo[0],
                    a,
                    Some(b),
                )?;
                write_row_major(a, &mut mats[0]);
                write_row_major(b, &mut mats[1]);
                Ok(())
            },
        )?;
        let b = out.pop().unwrap();
        let a = out.pop().unwrap();
        Ok((out.pop().unwrap(), a, b))
    }

    /// Discrete process noise of torque disturbances (4.2): Q = B(x) Qv B(x)ᵀ, with Qv the
    /// (2N, 2N) covariance of w = (va, vm). x (4N,) or (M, 4N) → (…, 4N, 4N).
    fn process_noise<'py>(
        &self,
        py: Python<'py>,
        x: Arr<'py>,
        u: Arr<'py>,
        qv: Arr<'py>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let r = self.model.robot();
        let (nx, nw) = (r.n_state(), r.n_disturbance());
        let qv = matrix_from("Qv", &qv, nw, nw)?;
        let inputs = [Input::new("x", &x, nx), Input::new("u", &u, r.n_input())];
        let m = &self.model;
        let out = run_batch(
            py,
            &inputs,
            &[&[nx, nx]],
            (self.data(), DMatrix::zeros(nx, nx)),
            |(d, q), i, o| {
                m.process_noise(d, &i[0], &i[1], &qv, q)?;
                write_row_major(q, &mut o[0]);
                Ok(())
            },
        )?;
        Ok(one(out))
    }

    fn __repr__(&self) -> String {
        let d = self.model.discretization();
        format!(
            "DiscreteModel(scheme={:?}, ts={}, substeps={})",
            scheme_name(d.scheme),
            d.ts,
            d.substeps
        )
    }
}

/// The discretisation study: one-sample error against a fine RK4 reference and
/// stability, for every sample time and (scheme, substeps) variant. Returns a list of
/// dicts; `variants=None` uses the default set.
#[pyfunction]
#[pyo3(signature = (robot, ts, variants=None, seed=0))]
fn discretisation_study<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    ts: Vec<f64>,
    variants: Option<Vec<(String, usize)>>,
    seed: u64,
) -> PyResult<Bound<'py, PyList>> {
    let variants = match variants {
        None => flexrobot::study::default_variants(),
        Some(v) => v
            .iter()
            .map(|(s, n)| Ok((parse_scheme(s)?, *n)))
            .collect::<PyResult<Vec<_>>>()?,
    };
    let r = &robot.robot;
    let rows = py
        .detach(|| flexrobot::study::discretisation_study(r, &ts, &variants, seed))
        .map_err(|e| to_py(e, None))?;
    let list = PyList::empty(py);
    for row in rows {
        let d = PyDict::new(py);
        d.set_item("scheme", scheme_name(row.scheme))?;
        d.set_item("substeps", row.substeps)?;
        d.set_item("ts", row.ts)?;
        d.set_item("evaluations", row.evaluations)?;
        d.set_item("tool_error", row.tool_error)?;
        d.set_item("state_error", row.state_error)?;
        d.set_item("spectral_radius", row.spectral_radius)?;
        d.set_item("stable", row.stable)?;
        list.append(d)?;
    }
    Ok(list)
}

/// The native core of flexrobot.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRobot>()?;
    m.add_class::<PyDiscreteModel>()?;
    m.add_function(wrap_pyfunction!(discretisation_study, m)?)?;
    sim::register(m)?;
    filters::register(m)?;
    tuning::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
