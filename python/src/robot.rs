//! `flexrobot._core.Robot`: a flexible-joint robot (immutable) and its model functions,
//! each on one sample or a batch of rows.

use crate::convert::{
    array, fmt_shape, map_rows, map_rows_matrix, map_rows_one, state_inputs, vector_of, Arr, Input,
    Out, RowOut, Shape,
};
use crate::errors::{robot_err, NonFiniteError, ParameterError, ShapeError};
use crate::fields::{
    accelerometer_dict, accelerometer_updated, dict_list, gyro_dict, gyro_updated, py_dict,
    sequence_items, to_dict, updated,
};
use flexrobot::{Arm, Gyro, JointParams, Robot, RobotData, Sensors, TwoAxisParams};
use nalgebra::DMatrix;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// A flexible-joint robot (immutable). See the module docstring in `_core.pyi`.
#[pyclass(module = "flexrobot._core", name = "Robot", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub(crate) robot: Robot,
}

impl PyRobot {
    /// The robot the core made, or its error as the fitting exception.
    fn made(robot: flexrobot::Result<Robot>) -> PyResult<Self> {
        robot.map(|robot| Self { robot }).map_err(robot_err)
    }

    fn data(&self) -> RobotData {
        self.robot.new_data()
    }

    /// `joints` (a sequence of dicts, one per joint) over `base`.
    fn joints_updated(
        joints: &Bound<'_, PyAny>, base: &[JointParams],
    ) -> PyResult<Vec<JointParams>> {
        let joints = sequence_items("joints", joints)?;
        if joints.len() != base.len() {
            return Err(ShapeError(format!(
                "joints has {} entries, the robot has {}",
                joints.len(),
                base.len()
            )));
        }
        joints
            .iter()
            .zip(base)
            .enumerate()
            .map(|(i, (item, b))| {
                let d = item.downcast::<PyDict>().map_err(|_| {
                    ParameterError(format!("joints[{i}] (joint {}) must be a dict", i + 1))
                })?;
                updated(&format!("joint {}", i + 1), d, b)
            })
            .collect()
    }

    /// A function of the arm angles `qa` (N,) or (M, N) only, one output of `shape` per
    /// row.
    fn of_qa<'py, W: Send>(
        &self, py: Python<'py>, qa: &Arr<'py>, shape: Shape, ws: W,
        f: impl Fn(&mut W, &[f64], &mut RowOut<'_>) -> flexrobot::Result<()> + Send + Sync,
    ) -> PyResult<Out<'py>> {
        let inputs = [Input::new("qa", qa, self.robot.n_joints())?];
        map_rows_one(py, &inputs, shape, ws, |w, i, o| f(w, &i[0], o))
    }

    /// [`Self::of_qa`] for a function that fills one `rows × cols` matrix per row.
    fn matrix_of_qa<'py, W: Send>(
        &self, py: Python<'py>, qa: &Arr<'py>, dims: (usize, usize), ws: W,
        f: impl Fn(&mut W, &[f64], &mut DMatrix<f64>) -> flexrobot::Result<()> + Send + Sync,
    ) -> PyResult<Out<'py>> {
        let inputs = [Input::new("qa", qa, self.robot.n_joints())?];
        map_rows_matrix(py, &inputs, dims, ws, |w, i, m| f(w, &i[0], m))
    }
}

/// `Robot`'s `#[pymethods]` block: its items, then one getter per size named in
/// `sizes { … }`, each the core robot's method of that name. A macro writes the whole
/// block because pyo3 expands no macro inside a `#[pymethods]` block.
macro_rules! robot_pymethods {
    (sizes { $( $(#[doc = $doc:tt])* $size:ident, )* } $($item:tt)*) => {
        #[pymethods]
        impl PyRobot {
            $(
                $(#[doc = $doc])*
                #[getter]
                fn $size(&self) -> usize {
                    self.robot.$size()
                }
            )*

            $($item)*
        }
    };
}

robot_pymethods! {
    sizes {
        /// Number of joints N.
        n_joints,
        /// State length 4N: x = (qa, qm, qa_dot, qm_dot).
        n_state,
        /// Input length N (motor torques, arm side).
        n_input,
        /// Torque disturbance length 2N: w = (va, vm).
        n_disturbance,
        /// Measurement length N + n_a + n_g: encoders, accelerometer axes, gyro axes.
        n_measurement,
        /// Length of the reported tool position.
        n_task,
    }

    /// The nominal two-axis robot of MODEL.md, optionally with parameters overridden.
    #[staticmethod]
    #[pyo3(signature = (arm=None, joints=None, accelerometer=None, encoder_noise_std=None))]
    fn two_axis(
        arm: Option<&Bound<'_, PyDict>>, joints: Option<&Bound<'_, PyAny>>,
        accelerometer: Option<&Bound<'_, PyDict>>, encoder_noise_std: Option<f64>,
    ) -> PyResult<Self> {
        let arm = match arm {
            Some(d) => updated("arm", d, &TwoAxisParams::NOMINAL)?,
            None => TwoAxisParams::NOMINAL,
        };
        let mut jp = [JointParams::NOMINAL_AXIS1, JointParams::NOMINAL_AXIS2];
        if let Some(list) = joints {
            let v = Self::joints_updated(list, &jp)?;
            jp.copy_from_slice(&v);
        }
        let mut sensors = Sensors::nominal_planar();
        if let Some(d) = accelerometer {
            sensors.accelerometer = accelerometer_updated(d, &sensors.accelerometer)?;
        }
        if let Some(s) = encoder_noise_std {
            sensors.encoder_noise_std = s;
        }
        Self::made(Robot::two_axis(arm, jp, sensors))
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
        Self::made(Robot::from_urdf(&urdf_path, &flex_path))
    }

    /// Load a robot from URDF and flexibility (TOML) text.
    #[staticmethod]
    fn from_urdf_string(urdf: &str, flex: &str) -> PyResult<Self> {
        Self::made(Robot::from_urdf_string(urdf, flex))
    }

    /// The two-axis robot loaded from its shipped URDF and flexibility file.
    #[staticmethod]
    fn two_axis_from_urdf() -> PyResult<Self> {
        Self::made(Robot::two_axis_from_urdf())
    }

    /// The shipped URDF and flexibility file of the two-axis robot, as text.
    #[staticmethod]
    fn two_axis_description() -> (&'static str, &'static str) {
        (
            flexrobot::urdf::TWO_AXIS_URDF,
            flexrobot::urdf::TWO_AXIS_FLEX,
        )
    }

    /// The six-axis robot of MODEL6.md (KR 210 class with a 60 kg spindle and an IMU),
    /// the embedded six-axis default.
    #[staticmethod]
    fn six_axis() -> Self {
        Self {
            robot: Robot::six_axis(),
        }
    }

    /// The shipped URDF and flexibility file of the six-axis robot, as text.
    #[staticmethod]
    fn six_axis_description() -> (&'static str, &'static str) {
        (
            flexrobot::urdf::SIX_AXIS_URDF,
            flexrobot::urdf::SIX_AXIS_FLEX,
        )
    }

    /// The same robot with other joint parameters (a sequence of dicts, one per joint;
    /// missing keys keep their values).
    fn with_joints(&self, joints: &Bound<'_, PyAny>) -> PyResult<Self> {
        let jp = Self::joints_updated(joints, self.robot.joints())?;
        Self::made(self.robot.with_joints(jp))
    }

    /// The same robot with another accelerometer (a dict; missing keys keep their values).
    fn with_accelerometer(&self, accelerometer: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut s = self.robot.sensors().clone();
        s.accelerometer = accelerometer_updated(accelerometer, &s.accelerometer)?;
        Self::made(self.robot.with_sensors(s))
    }

    /// The same robot with a gyro (a dict of rotation, bias, axes, noise_std over the
    /// present gyro or MODEL6.md's nominal one), or without one (`None`).
    #[pyo3(signature = (gyro))]
    fn with_gyro(&self, gyro: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let mut s = self.robot.sensors().clone();
        s.gyro = match gyro {
            None => None,
            Some(d) => {
                let base = s.gyro.clone().unwrap_or_else(Gyro::nominal);
                Some(gyro_updated(d, &base)?)
            }
        };
        Self::made(self.robot.with_sensors(s))
    }

    /// "two_axis" (closed form) or "chain" (URDF).
    #[getter]
    fn kind(&self) -> &'static str {
        match self.robot.arm() {
            Arm::TwoAxis(_) => "two_axis",
            Arm::Chain(_) => "chain",
        }
    }

    /// The parameters as a dict: joints, accelerometer, encoder_noise_std, task_axes, and
    /// arm (for the closed-form two-axis robot).
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let joints = dict_list(py, self.robot.joints(), |j| to_dict(py, j))?;
        d.set_item("joints", joints)?;
        if let Arm::TwoAxis(a) = self.robot.arm() {
            d.set_item("arm", to_dict(py, a.params())?)?;
        }
        let s = self.robot.sensors();
        d.set_item("accelerometer", accelerometer_dict(py, &s.accelerometer)?)?;
        match &s.gyro {
            Some(g) => d.set_item("gyro", gyro_dict(py, g)?)?,
            None => d.set_item("gyro", py.None())?,
        }
        d.set_item("encoder_noise_std", s.encoder_noise_std)?;
        d.set_item("task_axes", self.robot.task_axes().to_vec())?;
        Ok(d)
    }

    /// Continuous dynamics f(x, u, w) (3.2)/(4.1): x (4N,) or (M, 4N), u (N,) or (M, N),
    /// w (2N,) or (M, 2N) or None. Returns x_dot with the shape of x.
    #[pyo3(signature = (x, u, w=None))]
    fn dynamics<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>, w: Option<Arr<'py>>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let inputs = state_inputs(r, &x, &u, w.as_ref())?;
        map_rows_one(
            py,
            &inputs,
            Shape::Vector(r.n_state()),
            self.data(),
            |d, i, o| r.dynamics(d, &i[0], &i[1], i.get(2).map(|w| w.as_slice()), o.vec(0)),
        )
    }

    /// f and its exact Jacobians: returns (x_dot, fx (…, 4N, 4N), fw (…, 4N, 2N)); ∂f/∂u is
    /// fw[..., N:].
    #[pyo3(signature = (x, u, w=None))]
    fn dynamics_jacobians<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>, w: Option<Arr<'py>>,
    ) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
        let r = &self.robot;
        let inputs = state_inputs(r, &x, &u, w.as_ref())?;
        with_jacobians(py, &inputs, r, self.data(), |d, i, xdot, fx, fw| {
            let w = i.get(2).map(|w| w.as_slice());
            r.dynamics_jacobians(d, &i[0], &i[1], w, xdot, fx, Some(fw))
        })
    }

    /// Measurement h(x, u) = (qm, a_s, ω_s) without noise (3.6)–(3.7), MODEL6.md: encoders,
    /// accelerometer axes, gyro axes.
    fn measurement<'py>(&self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let inputs = state_inputs(r, &x, &u, None)?;
        map_rows_one(
            py,
            &inputs,
            Shape::Vector(r.n_measurement()),
            self.data(),
            |d, i, o| r.measurement(d, &i[0], &i[1], o.vec(0)),
        )
    }

    /// h(x, u) and H = ∂h/∂x: returns (z, H (…, N + n_a + n_g, 4N)).
    fn measurement_jacobian<'py>(
        &self, py: Python<'py>, x: Arr<'py>, u: Arr<'py>,
    ) -> PyResult<(Out<'py>, Out<'py>)> {
        let r = &self.robot;
        let (nx, nz) = (r.n_state(), r.n_measurement());
        let inputs = state_inputs(r, &x, &u, None)?;
        let ws = (self.data(), DMatrix::zeros(nz, nx));
        let shapes = [Shape::Vector(nz), Shape::Matrix(nz, nx)];
        let mut out = map_rows(py, &inputs, &shapes, ws, |(d, hx), i, o| {
            r.measurement_jacobian(d, &i[0], &i[1], o.vec(0), hx)?;
            o.mat(1, hx);
            Ok(())
        })?;
        let hx = out.remove(1);
        Ok((out.remove(0), hx))
    }

    /// Tool position p(qa): qa (N,) or (M, N) → (n_task,) or (M, n_task).
    fn tool_position<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        self.of_qa(
            py,
            &qa,
            Shape::Vector(r.n_task()),
            self.data(),
            |d, q, o| r.tool_position(d, q, o.vec(0)),
        )
    }

    /// Tool Jacobian J = ∂p/∂qa: (…, n_task, N).
    fn tool_jacobian<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let dims = (r.n_task(), r.n_joints());
        self.matrix_of_qa(py, &qa, dims, self.data(), |d, q, j| {
            r.tool_jacobian(d, q, j)
        })
    }

    /// Tool pose (R_wt (…, 3, 3), p (…, 3)) in the world frame, all three components.
    fn tool_pose<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<(Out<'py>, Out<'py>)> {
        let r = &self.robot;
        let inputs = [Input::new("qa", &qa, r.n_joints())?];
        let shapes = [Shape::Matrix(3, 3), Shape::Vector(3)];
        let out = map_rows(py, &inputs, &shapes, self.data(), |d, i, o| {
            let (rot, p) = r.tool_pose(d, &i[0])?;
            let (ro, po) = o.pair(0, 1);
            for a in 0..3 {
                po[a] = p[a];
                for b in 0..3 {
                    ro[3 * a + b] = rot[(a, b)];
                }
            }
            Ok(())
        })?;
        let mut it = out.into_iter();
        Ok((it.next().unwrap(), it.next().unwrap()))
    }

    /// Covariance of the tool pose (…, 6, 6) — position (m²), then the small rotation θ
    /// (rad², world axes) — implied by state covariances `p` (…, k, k), k ≥ N, whose
    /// leading N × N block is that of qa: J P_qa Jᵀ with the 6 × N tool Jacobian at `qa`
    /// (…, N). One crossing for the whole batch.
    fn tool_pose_covariance<'py>(
        &self, py: Python<'py>, qa: Arr<'py>, p: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        let (qv, pv) = (qa.view("qa")?, p.view("p")?);
        let batched = qv.ndim() == 2;
        let shape_err = || {
            ShapeError(format!(
                "qa {} and p {} must be (N,) and (k, k), or (M, N) and (M, k, k), with N = {n} ≤ k",
                fmt_shape(qv.shape()),
                fmt_shape(pv.shape())
            ))
        };
        let (m, k) = match (qv.shape(), pv.shape()) {
            ([a], [b, c]) if *a == n && b == c && *b >= n => (1, *b),
            ([ma, a], [mb, b, c]) if batched && ma == mb && *a == n && b == c && *b >= n => {
                (*ma, *b)
            }
            _ => return Err(shape_err()),
        };
        let (qs, ps): (Vec<f64>, Vec<f64>) =
            (qv.iter().copied().collect(), pv.iter().copied().collect());
        if let Some(x) = qs.iter().chain(&ps).find(|x| !x.is_finite()) {
            return Err(NonFiniteError(format!("qa or p is not finite ({x})")));
        }
        let mut d = self.data();
        let (mut pm, mut cov) = (DMatrix::zeros(k, k), DMatrix::zeros(6, 6));
        let mut out = Vec::with_capacity(36 * m);
        for i in 0..m {
            // sample i's P, NumPy's row-major order into nalgebra's column-major
            pm.as_mut_slice()
                .copy_from_slice(&ps[i * k * k..(i + 1) * k * k]);
            pm.transpose_mut();
            r.tool_pose_covariance(&mut d, &qs[i * n..(i + 1) * n], &pm, &mut cov)
                .map_err(robot_err)?;
            out.extend(cov.transpose().iter());
        }
        let shape: Vec<usize> = if batched { vec![m, 6, 6] } else { vec![6, 6] };
        array(py, &shape, out)
    }

    /// Tool pose error of estimated arm angles against true ones: (…, 2) of the position
    /// error ‖p − p̂‖ (m) and the orientation error ∠(R̂ᵀR) (rad).
    fn pose_error<'py>(
        &self, py: Python<'py>, qa_hat: Arr<'py>, qa: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa_hat", &qa_hat, n)?, Input::new("qa", &qa, n)?];
        map_rows_one(py, &inputs, Shape::Vector(2), self.data(), |d, i, o| {
            let e = r.pose_error(d, &i[0], &i[1])?;
            o.vec(0).copy_from_slice(&[e.position, e.orientation]);
            Ok(())
        })
    }

    /// Full tool Jacobian (…, 6, N), world frame: rows 0–2 ∂p/∂qa, rows 3–5 the angular
    /// Jacobian (ω = J_ω qa_dot).
    fn tool_pose_jacobian<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let dims = (6, r.n_joints());
        self.matrix_of_qa(py, &qa, dims, self.data(), |d, q, j| {
            r.tool_pose_jacobian(d, q, j)
        })
    }

    /// J̇(qa, qa_dot) qa_dot of the tool: (…, n_task).
    fn tool_acceleration_bias<'py>(
        &self, py: Python<'py>, qa: Arr<'py>, qa_dot: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa", &qa, n)?, Input::new("qa_dot", &qa_dot, n)?];
        map_rows_one(
            py,
            &inputs,
            Shape::Vector(r.n_task()),
            self.data(),
            |d, i, o| r.tool_acceleration_bias(d, &i[0], &i[1], o.vec(0)),
        )
    }

    /// Arm mass matrix Ma(qa): (…, N, N).
    fn mass_matrix<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        self.matrix_of_qa(py, &qa, (n, n), self.data(), |d, q, m| {
            r.mass_matrix(d, q, m)
        })
    }

    /// Coriolis matrix C(qa, qa_dot) (Christoffel form, Ṁ − 2C skew): (…, N, N).
    fn coriolis_matrix<'py>(
        &self, py: Python<'py>, qa: Arr<'py>, qa_dot: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [Input::new("qa", &qa, n)?, Input::new("qa_dot", &qa_dot, n)?];
        map_rows_matrix(py, &inputs, (n, n), self.data(), |d, i, c| {
            r.coriolis_matrix(d, &i[0], &i[1], c)
        })
    }

    /// Gravity torque G(qa): (…, N).
    fn gravity_torque<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        self.of_qa(
            py,
            &qa,
            Shape::Vector(r.n_joints()),
            self.data(),
            |d, q, o| r.gravity_torque(d, q, o.vec(0)),
        )
    }

    /// Rigid inverse dynamics Ma q̈ + C q̇ + G: (…, N).
    fn inverse_dynamics<'py>(
        &self, py: Python<'py>, qa: Arr<'py>, qa_dot: Arr<'py>, qa_ddot: Arr<'py>,
    ) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let n = r.n_joints();
        let inputs = [
            Input::new("qa", &qa, n)?,
            Input::new("qa_dot", &qa_dot, n)?,
            Input::new("qa_ddot", &qa_ddot, n)?,
        ];
        map_rows_one(py, &inputs, Shape::Vector(n), self.data(), |d, i, o| {
            r.inverse_dynamics(d, &i[0], &i[1], &i[2], o.vec(0))
        })
    }

    /// Total mechanical energy (kinetic, gravity, gear springs): (…,) for x (…, 4N).
    fn energy<'py>(&self, py: Python<'py>, x: Arr<'py>) -> PyResult<Out<'py>> {
        let r = &self.robot;
        let inputs = [Input::new("x", &x, r.n_state())?];
        map_rows_one(py, &inputs, Shape::Scalar, self.data(), |d, i, o| {
            o.vec(0)[0] = r.energy(d, &i[0])?;
            Ok(())
        })
    }

    /// Static equilibrium at arm angles qa: returns (x at rest, holding torque u).
    fn static_equilibrium<'py>(
        &self, py: Python<'py>, qa: Arr<'py>,
    ) -> PyResult<(Out<'py>, Out<'py>)> {
        let r = &self.robot;
        let inputs = [Input::new("qa", &qa, r.n_joints())?];
        let shapes = [Shape::Vector(r.n_state()), Shape::Vector(r.n_input())];
        let mut out = map_rows(py, &inputs, &shapes, self.data(), |d, i, o| {
            let (x, u) = o.pair(0, 1);
            r.static_equilibrium(d, &i[0], x, u)
        })?;
        let u = out.remove(1);
        Ok((out.remove(0), u))
    }

    /// Modes of the dynamics linearised at the static equilibrium at qa (N,): a list of
    /// dicts with frequency_hz, damping_ratio, re, im, sorted by frequency.
    fn modes<'py>(&self, py: Python<'py>, qa: Arr<'py>) -> PyResult<Bound<'py, PyList>> {
        let qa = vector_of("qa", &qa, self.robot.n_joints(), false)?;
        let modes = self.robot.modes(&qa).map_err(robot_err)?;
        dict_list(py, modes, |m| {
            py_dict!(py, {
                "frequency_hz" => m.frequency_hz,
                "damping_ratio" => m.damping_ratio,
                "re" => m.re,
                "im" => m.im,
            })
        })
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

/// A function and its Jacobians with respect to x and w, per row: (value (…, 4N),
/// ∂/∂x (…, 4N, 4N), ∂/∂w (…, 4N, 2N)), for the continuous and the discrete model alike.
pub(crate) fn with_jacobians<'py, D: Send>(
    py: Python<'py>, inputs: &[Input<'_>], robot: &Robot, data: D,
    f: impl Fn(
            &mut D,
            &[Vec<f64>],
            &mut [f64],
            &mut DMatrix<f64>,
            &mut DMatrix<f64>,
        ) -> flexrobot::Result<()>
        + Send
        + Sync,
) -> PyResult<(Out<'py>, Out<'py>, Out<'py>)> {
    let (nx, nw) = (robot.n_state(), robot.n_disturbance());
    let ws = (data, DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nw));
    let shapes = [
        Shape::Vector(nx),
        Shape::Matrix(nx, nx),
        Shape::Matrix(nx, nw),
    ];
    let out = map_rows(py, inputs, &shapes, ws, |(d, a, b), i, o| {
        f(d, i, o.vec(0), a, b)?;
        o.mat(1, a);
        o.mat(2, b);
        Ok(())
    })?;
    let mut it = out.into_iter();
    match (it.next(), it.next(), it.next()) {
        (Some(v), Some(a), Some(b)) => Ok((v, a, b)),
        _ => unreachable!("map_rows returns one array per output shape"),
    }
}
