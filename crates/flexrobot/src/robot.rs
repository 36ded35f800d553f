//! The flexible-joint robot: an [`Arm`] behind elastic gears, with encoders and a
//! tool-mounted accelerometer.
//!
//! State (the paper's (3.1)), length $4N$: $x = (q_a, q_m, \dot q_a, \dot q_m)$.
//! Input, length $N$: motor torques $u$ (arm side). Torque disturbances, length $2N$:
//! $w = (v_a, v_m)$, the paper's (4.1). Measurement, length $N + n_a$:
//! $z = (q_m, a_s)$ with $n_a$ accelerometer axes, the paper's (3.6).
//!
//! Dynamics, the paper's (3.2) with the disturbances of (4.1):
//! $$\ddot q_a = M_a(q_a)^{-1}\big(-C(q_a,\dot q_a)\dot q_a - G(q_a) - A(x) + v_a\big),\qquad
//!   \ddot q_m = M_m^{-1}\big(A(x) + \kappa(\dot q_m) + u + v_m\big).$$

use crate::arm::{Arm, ArmData, SpecificForceDerivatives, TwoAxisArm, TwoAxisParams};
use crate::error::{check_len, check_shape, Error, Result};
use crate::params::{JointParams, Sensors};
use ekf::linalg::{cholesky_in_place, cholesky_solve_vec};
use nalgebra::{DMatrix, DVector, Matrix3xX, Vector3};

/// [`crate::error::check_finite`] behind a branch-free test of the common case.
#[inline]
fn check_finite(what: &'static str, v: &[f64]) -> Result<()> {
    if ekf::linalg::all_finite(v) {
        Ok(())
    } else {
        crate::error::check_finite(what, v)
    }
}

/// An immutable flexible-joint robot model (Pinocchio's `Model`); evaluate it with a
/// [`RobotData`] workspace from [`Robot::new_data`].
#[derive(Clone, Debug, PartialEq)]
pub struct Robot {
    arm: Arm,
    joints: Vec<JointParams>,
    sensors: Sensors,
    task_axes: Vec<usize>,
    /// $1/(J_m r^2)$ per joint: the motor rows of $f$ multiply by it rather than divide
    /// (a division's latency sat at the end of every evaluation).
    inv_motor_inertia: Vec<f64>,
}

/// Preallocated scratch for one [`Robot`]: nothing allocates after it exists.
#[derive(Clone, Debug)]
pub struct RobotData {
    arm: ArmData,
    /// Cholesky factor of $M_a$ at the last evaluated configuration (for N = 2, $M_a$
    /// itself: it is inverted in closed form instead).
    chol: DMatrix<f64>,
    /// $M_a^{-1}$, after a Jacobian evaluation (for N = 2, after any evaluation of
    /// $\ddot q_a$).
    minv: DMatrix<f64>,
    zeros: DVector<f64>,
    tau: DVector<f64>,
    gear: DVector<f64>,
    stiffness: DVector<f64>,
    qdd_a: DVector<f64>,
    /// $\tanh(c\,\dot q_m)$ of the Coulomb friction, kept for its derivative.
    friction_tanh: DVector<f64>,
    /// One row of $R_{ts}^\top\,\partial f_t/\partial\ddot q$ (length N).
    h_row: DVector<f64>,
    dtau_dq: DMatrix<f64>,
    dtau_dqd: DMatrix<f64>,
    /// $\partial\ddot q_a/\partial x$ (N × 4N).
    dqdd_dx: DMatrix<f64>,
    f_dq: Matrix3xX<f64>,
    f_dqd: Matrix3xX<f64>,
    f_dqdd: Matrix3xX<f64>,
    jac: Matrix3xX<f64>,
}

/// A mode of the linearised dynamics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mode {
    /// Undamped natural frequency $|\lambda|/2\pi$ (Hz).
    pub frequency_hz: f64,
    /// Damping ratio $-\mathrm{Re}\,\lambda/|\lambda|$.
    pub damping_ratio: f64,
    /// The eigenvalue's real part (1/s).
    pub re: f64,
    /// The eigenvalue's imaginary part (rad/s, ≥ 0: one of each conjugate pair).
    pub im: f64,
}

impl Robot {
    /// Assemble a robot, validating every parameter. `task_axes` are the Cartesian
    /// components of the tool position that are reported (`[0, 2]`: x and z of a planar
    /// arm; `[0, 1, 2]` in space).
    pub fn new(
        arm: Arm,
        joints: Vec<JointParams>,
        sensors: Sensors,
        task_axes: Vec<usize>,
    ) -> Result<Self> {
        if joints.len() != arm.dof() {
            return Err(Error::DimensionMismatch {
                what: "joint parameters",
                expected: format!("{} entries (one per arm joint)", arm.dof()),
                got: format!("{} entries", joints.len()),
            });
        }
        for (i, j) in joints.iter().enumerate() {
            j.validate(&(i + 1).to_string())?;
        }
        sensors.validate()?;
        if task_axes.is_empty() || task_axes.len() > 3 || task_axes.iter().any(|&a| a > 2) {
            return Err(Error::InvalidSetting {
                name: "task_axes",
                reason: format!("{task_axes:?}: need 1 to 3 of the axes 0, 1, 2"),
            });
        }
        let inv_motor_inertia = joints
            .iter()
            .map(|j| 1.0 / j.arm_side_motor_inertia())
            .collect();
        Ok(Self {
            arm,
            joints,
            sensors,
            task_axes,
            inv_motor_inertia,
        })
    }

    /// The nominal two-axis robot of MODEL.md, the project's embedded default.
    pub fn two_axis_nominal() -> Self {
        Self::two_axis(
            TwoAxisParams::NOMINAL,
            [JointParams::NOMINAL_AXIS1, JointParams::NOMINAL_AXIS2],
            Sensors::nominal_planar(),
        )
        .expect("the nominal parameters are valid")
    }

    /// A two-axis robot with the given parameters.
    pub fn two_axis(
        arm: TwoAxisParams,
        joints: [JointParams; 2],
        sensors: Sensors,
    ) -> Result<Self> {
        Self::new(
            Arm::TwoAxis(TwoAxisArm::new(arm)?),
            joints.to_vec(),
            sensors,
            vec![0, 2],
        )
    }

    /// The same robot with other joint parameters.
    pub fn with_joints(&self, joints: Vec<JointParams>) -> Result<Self> {
        Self::new(
            self.arm.clone(),
            joints,
            self.sensors.clone(),
            self.task_axes.clone(),
        )
    }

    /// The same robot with other sensors (e.g. a mounting error).
    pub fn with_sensors(&self, sensors: Sensors) -> Result<Self> {
        Self::new(
            self.arm.clone(),
            self.joints.clone(),
            sensors,
            self.task_axes.clone(),
        )
    }

    /// The same robot with another arm of the same number of joints.
    pub fn with_arm(&self, arm: Arm) -> Result<Self> {
        Self::new(
            arm,
            self.joints.clone(),
            self.sensors.clone(),
            self.task_axes.clone(),
        )
    }

    /// The rigid arm.
    pub fn arm(&self) -> &Arm {
        &self.arm
    }
    /// Joint flexibility parameters, one per joint.
    pub fn joints(&self) -> &[JointParams] {
        &self.joints
    }
    /// The sensors.
    pub fn sensors(&self) -> &Sensors {
        &self.sensors
    }
    /// Reported Cartesian components of the tool position.
    pub fn task_axes(&self) -> &[usize] {
        &self.task_axes
    }
    /// Number of joints N.
    pub fn n_joints(&self) -> usize {
        self.joints.len()
    }
    /// State length $4N$.
    pub fn n_state(&self) -> usize {
        4 * self.n_joints()
    }
    /// Input length $N$.
    pub fn n_input(&self) -> usize {
        self.n_joints()
    }
    /// Disturbance length $2N$: $(v_a, v_m)$.
    pub fn n_disturbance(&self) -> usize {
        2 * self.n_joints()
    }
    /// Measurement length $N + n_a$.
    pub fn n_measurement(&self) -> usize {
        self.n_joints() + self.sensors.accelerometer.axes.len()
    }
    /// Length of the reported tool position.
    pub fn n_task(&self) -> usize {
        self.task_axes.len()
    }

    /// A workspace for this robot.
    pub fn new_data(&self) -> RobotData {
        let n = self.n_joints();
        RobotData {
            arm: self.arm.new_data(),
            chol: DMatrix::zeros(n, n),
            minv: DMatrix::zeros(n, n),
            zeros: DVector::zeros(n),
            tau: DVector::zeros(n),
            gear: DVector::zeros(n),
            stiffness: DVector::zeros(n),
            qdd_a: DVector::zeros(n),
            friction_tanh: DVector::zeros(n),
            h_row: DVector::zeros(n),
            dtau_dq: DMatrix::zeros(n, n),
            dtau_dqd: DMatrix::zeros(n, n),
            dqdd_dx: DMatrix::zeros(n, 4 * n),
            f_dq: Matrix3xX::zeros(n),
            f_dqd: Matrix3xX::zeros(n),
            f_dqdd: Matrix3xX::zeros(n),
            jac: Matrix3xX::zeros(n),
        }
    }

    fn check_x_u(&self, x: &[f64], u: &[f64], w: Option<&[f64]>) -> Result<()> {
        check_len("x", x, self.n_state())?;
        check_len("u", u, self.n_input())?;
        if let Some(w) = w {
            check_len("w (torque disturbance)", w, self.n_disturbance())?;
        }
        Ok(())
    }

    /// Gear torque $A(x)$ into `d.gear` and its stiffness $k_1 + 3k_3\delta^2$ into
    /// `d.stiffness`.
    #[inline(always)]
    fn gear_torque(&self, d: &mut RobotData, x: &[f64], n: usize) {
        for (i, j) in self.joints[..n].iter().enumerate() {
            let delta = x[i] - x[n + i];
            let rate = x[2 * n + i] - x[3 * n + i];
            d.gear[i] = j.damping * rate + j.k1 * delta + j.k3 * delta * delta * delta;
            d.stiffness[i] = j.k1 + 3.0 * j.k3 * delta * delta;
        }
    }

    /// Arm acceleration $\ddot q_a$ into `d.qdd_a`, factorising $M_a$ into `d.chol`.
    fn arm_acceleration(&self, d: &mut RobotData, x: &[f64], va: Option<&[f64]>) -> Result<()> {
        self.arm_acceleration_n(d, x, va, self.n_joints())
    }

    /// [`Self::arm_acceleration`] with `n` the number of joints (a constant where inlined).
    #[inline(always)]
    fn arm_acceleration_n(
        &self,
        d: &mut RobotData,
        x: &[f64],
        va: Option<&[f64]>,
        n: usize,
    ) -> Result<()> {
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        self.gear_torque(d, x, n);
        self.arm.mass_matrix_and_bias(
            &mut d.arm,
            q,
            qd,
            d.zeros.as_slice(),
            &mut d.chol,
            d.tau.as_mut_slice(),
        );
        if n == 2 {
            Self::invert_2x2(d)?;
        } else {
            cholesky_in_place(&mut d.chol)
                .map_err(|pivot| Error::MassMatrixNotPositiveDefinite { pivot })?;
        }
        for i in 0..n {
            d.qdd_a[i] = -d.tau[i] - d.gear[i] + va.map_or(0.0, |v| v[i]);
        }
        if n == 2 {
            let (m, b) = (d.minv.as_slice(), d.qdd_a.as_mut_slice());
            let (b0, b1) = (b[0], b[1]);
            // one store of both: the caller's 16-byte copy of q̈_a then forwards from it
            // (two 8-byte stores stalled it)
            b[..2].copy_from_slice(&[m[0] * b0 + m[2] * b1, m[1] * b0 + m[3] * b1]);
        } else {
            cholesky_solve_vec(&d.chol, d.qdd_a.as_mut_slice());
        }
        Ok(())
    }

    /// $M_a^{-1}$ of the 2 × 2 mass matrix in `d.chol` into `d.minv`, by its adjugate:
    /// one division where the Cholesky factor and its solve take two square roots and
    /// two divisions in a chain (most of the time of $f$ at this size). $M_a$ is positive
    /// definite exactly when $M_{11} > 0$ and $\det M_a > 0$; the failing one is
    /// reported as the pivot the Cholesky factorisation would have failed at.
    #[inline]
    fn invert_2x2(d: &mut RobotData) -> Result<()> {
        let m = d.chol.as_slice();
        let (a, b, c) = (m[0], m[1], m[3]);
        if !(a.is_finite() && a > 0.0) {
            return Err(Error::MassMatrixNotPositiveDefinite { pivot: 0 });
        }
        let det = a * c - b * b;
        if !(det.is_finite() && det > 0.0) {
            return Err(Error::MassMatrixNotPositiveDefinite { pivot: 1 });
        }
        let inv = 1.0 / det;
        d.minv
            .as_mut_slice()
            .copy_from_slice(&[c * inv, -b * inv, -b * inv, a * inv]);
        Ok(())
    }

    /// $\partial\ddot q_a/\partial x$ into `d.dqdd_dx` and $M_a^{-1}$ into `d.minv`, after
    /// [`Self::arm_acceleration`].
    ///
    /// From $M_a\ddot q_a + C\dot q_a + G = -A + v_a$:
    /// $\partial\ddot q_a/\partial q_a = -M_a^{-1}(\partial\tau/\partial q + K)$,
    /// $\partial\ddot q_a/\partial q_m = M_a^{-1}K$,
    /// $\partial\ddot q_a/\partial\dot q_a = -M_a^{-1}(\partial\tau/\partial\dot q + D)$,
    /// $\partial\ddot q_a/\partial\dot q_m = M_a^{-1}D$, with $\tau$ the inverse dynamics
    /// at $\ddot q_a$, $K = \mathrm{diag}(k_1 + 3k_3\delta^2)$, $D = \mathrm{diag}(d)$.
    fn arm_acceleration_jacobian(&self, d: &mut RobotData, x: &[f64]) {
        // the two-axis size with n a constant, which the compiler unrolls
        match self.n_joints() {
            2 => self.arm_acceleration_jacobian_n(d, x, 2),
            n => self.arm_acceleration_jacobian_n(d, x, n),
        }
    }

    #[inline(always)]
    fn arm_acceleration_jacobian_n(&self, d: &mut RobotData, x: &[f64], n: usize) {
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        self.arm.inverse_dynamics_derivatives(
            &mut d.arm,
            q,
            qd,
            d.qdd_a.as_slice(),
            &mut d.dtau_dq,
            &mut d.dtau_dqd,
        );
        // M⁻¹ once (N solves; for N = 2 `arm_acceleration` left it), then every block
        // is M⁻¹ times a small matrix
        if n != 2 {
            let minv = d.minv.as_mut_slice();
            minv.fill(0.0);
            for (c, col) in minv.chunks_exact_mut(n).enumerate() {
                col[c] = 1.0;
                cholesky_solve_vec(&d.chol, col);
            }
        }
        let minv = d.minv.as_slice();
        let (tq, tqd) = (d.dtau_dq.as_slice(), d.dtau_dqd.as_slice());
        // column-major N × 4N: the blocks of q_a, q_m, q̇_a, q̇_m side by side
        let (jq, rest) = d.dqdd_dx.as_mut_slice().split_at_mut(n * n);
        let (jm, rest) = rest.split_at_mut(n * n);
        let (jqd, jmd) = rest.split_at_mut(n * n);
        for c in 0..n {
            let (k, damping) = (d.stiffness[c], self.joints[c].damping);
            let (a, b) = (&mut jq[c * n..(c + 1) * n], &mut jqd[c * n..(c + 1) * n]);
            a.fill(0.0);
            b.fill(0.0);
            for (i, mi) in minv.chunks_exact(n).enumerate() {
                let (ti, tdi) = (tq[c * n + i], tqd[c * n + i]);
                for r in 0..n {
                    a[r] += mi[r] * ti;
                    b[r] += mi[r] * tdi;
                }
            }
            let mc = &minv[c * n..(c + 1) * n];
            for r in 0..n {
                let m = mc[r];
                a[r] = -a[r] - m * k;
                jm[c * n + r] = m * k;
                b[r] = -b[r] - m * damping;
                jmd[c * n + r] = m * damping;
            }
        }
    }

    /// Continuous dynamics $\dot x = f(x, u, w)$ (the paper's (3.2), (4.1)) into `xdot`
    /// (length $4N$). `w = None` means no disturbance.
    pub fn dynamics(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        xdot: &mut [f64],
    ) -> Result<()> {
        self.check_x_u(x, u, w)?;
        check_len("xdot", xdot, self.n_state())?;
        self.dynamics_unchecked(d, x, u, w, xdot)
    }

    /// [`Self::dynamics`] for arguments of checked lengths.
    pub(crate) fn dynamics_unchecked(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        xdot: &mut [f64],
    ) -> Result<()> {
        // the two-axis size with n a constant: fixed-size copies and unrolled loops
        match self.n_joints() {
            2 => self.dynamics_n(d, x, u, w, xdot, 2),
            n => self.dynamics_n(d, x, u, w, xdot, n),
        }
    }

    #[inline(always)]
    fn dynamics_n(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        xdot: &mut [f64],
        n: usize,
    ) -> Result<()> {
        let (x, u, xdot) = (&x[..4 * n], &u[..n], &mut xdot[..4 * n]);
        self.arm_acceleration_n(d, x, w.map(|w| &w[..n]), n)?;
        xdot[..2 * n].copy_from_slice(&x[2 * n..]);
        xdot[2 * n..3 * n].copy_from_slice(&d.qdd_a.as_slice()[..n]);
        if n == 2 {
            // one store of both, as for q̈_a: the next RK4 stage reads them as one
            // 16-byte load, which two 8-byte stores could not forward to
            let m = [
                self.motor_acceleration(d, x, u, w, n, 0),
                self.motor_acceleration(d, x, u, w, n, 1),
            ];
            xdot[3 * n..].copy_from_slice(&m);
        } else {
            for i in 0..n {
                xdot[3 * n + i] = self.motor_acceleration(d, x, u, w, n, i);
            }
        }
        check_finite("f(x, u)", xdot)
    }

    /// $\ddot q_{m,i} = (A_i(x) + \kappa_i(\dot q_m) + u_i + v_{m,i}) / (J_m r^2)$, after
    /// [`Self::gear_torque`], keeping $\tanh(c\,\dot q_{m,i})$ in `d.friction_tanh`.
    #[inline(always)]
    fn motor_acceleration(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        n: usize,
        i: usize,
    ) -> f64 {
        let j = &self.joints[i];
        let qmd = x[3 * n + i];
        let t = (j.coulomb_smoothing * qmd).tanh();
        d.friction_tanh[i] = t;
        let kappa = -(j.viscous_friction * qmd + j.coulomb_friction * t);
        let vm = w.map_or(0.0, |w| w[n + i]);
        (d.gear[i] + kappa + u[i] + vm) * self.inv_motor_inertia[i]
    }

    /// $f(x,u,w)$ and its exact Jacobians: `fx` = $\partial f/\partial x$ (4N × 4N) and, if
    /// given, `fw` = $\partial f/\partial w$ (4N × 2N). $\partial f/\partial u$ is the last N
    /// columns of `fw` ($u$ and $v_m$ enter alike).
    ///
    /// $\partial f/\partial x$ has the structure
    /// $\begin{pmatrix}0 & I\\ \partial\ddot q_a/\partial x\\ K_m\end{pmatrix}$ with $I$ of
    /// size 2N and the motor rows $K_m$ made of four diagonal N × N blocks.
    pub fn dynamics_jacobians(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        xdot: &mut [f64],
        fx: &mut DMatrix<f64>,
        fw: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        self.check_x_u(x, u, w)?;
        check_len("xdot", xdot, self.n_state())?;
        self.dynamics_jacobians_unchecked(d, x, u, w, xdot, fx, fw)?;
        check_finite("∂f/∂x", fx.as_slice())
    }

    /// [`Self::dynamics_jacobians`] for arguments of checked lengths, without the final
    /// check that $\partial f/\partial x$ is finite (the discretisation checks its
    /// $\partial F/\partial x$, which every stage's enters).
    pub(crate) fn dynamics_jacobians_unchecked(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        xdot: &mut [f64],
        fx: &mut DMatrix<f64>,
        fw: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        let n = self.n_joints();
        let nx = 4 * n;
        check_shape("fx", fx, nx, nx)?;
        if let Some(fw) = fw.as_deref() {
            check_shape("fw", fw, nx, 2 * n)?;
        }
        self.dynamics_unchecked(d, x, u, w, xdot)?;
        self.arm_acceleration_jacobian(d, x);
        // column-major: entry (r, c) at c * nx + r
        let f = fx.as_mut_slice();
        f.fill(0.0);
        for i in 0..2 * n {
            f[(2 * n + i) * nx + i] = 1.0;
        }
        for (col, jc) in f
            .chunks_exact_mut(nx)
            .zip(d.dqdd_dx.as_slice().chunks_exact(n))
        {
            col[2 * n..3 * n].copy_from_slice(jc);
        }
        for (i, j) in self.joints.iter().enumerate() {
            let inv_mm = self.inv_motor_inertia[i];
            // sech² = 1 − tanh² from the tanh the dynamics just computed
            let t = d.friction_tanh[i];
            let sech2 = (1.0 - t) * (1.0 + t);
            let dkappa = -(j.viscous_friction + j.coulomb_friction * j.coulomb_smoothing * sech2);
            let r = 3 * n + i;
            f[i * nx + r] = d.stiffness[i] * inv_mm;
            f[(n + i) * nx + r] = -d.stiffness[i] * inv_mm;
            f[(2 * n + i) * nx + r] = j.damping * inv_mm;
            f[(3 * n + i) * nx + r] = (-j.damping + dkappa) * inv_mm;
        }
        if let Some(fw) = fw {
            let g = fw.as_mut_slice();
            g.fill(0.0);
            for (c, mc) in d.minv.as_slice().chunks_exact(n).enumerate() {
                g[c * nx + 2 * n..c * nx + 3 * n].copy_from_slice(mc);
                g[(n + c) * nx + 3 * n + c] = self.inv_motor_inertia[c];
            }
        }
        Ok(())
    }

    /// $C \leftarrow C + \alpha\,(\partial f/\partial x)\,X$ (`x`, `c`: 4N × m) for the
    /// $\partial f/\partial x$ that [`Self::dynamics_jacobians`] left in `fx`, by its
    /// structure: the identity rows copy, the motor rows have four entries each; only the
    /// N arm rows are a dense product. Each entry sums the same nonzero terms in the same
    /// order as the dense product.
    pub(crate) fn add_state_jacobian_times(
        &self,
        fx: &DMatrix<f64>,
        alpha: f64,
        x: &DMatrix<f64>,
        c: &mut DMatrix<f64>,
    ) {
        let n = self.n_joints();
        let nx = 4 * n;
        assert!(
            fx.shape() == (nx, nx) && x.nrows() == nx && c.shape() == x.shape(),
            "add_state_jacobian_times: shapes do not agree"
        );
        // the two-axis size with n a constant, which the compiler unrolls
        if n == 2 {
            state_jacobian_times(2, fx.as_slice(), alpha, x.as_slice(), c.as_mut_slice());
        } else {
            state_jacobian_times(n, fx.as_slice(), alpha, x.as_slice(), c.as_mut_slice());
        }
    }

    /// The accelerometer's reading without noise and its parts, after `arm_acceleration`.
    fn accelerometer(&self, d: &mut RobotData, x: &[f64], z_acc: &mut [f64], jac: bool) {
        let n = self.n_joints();
        let acc = &self.sensors.accelerometer;
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        let mut f = Vector3::zeros();
        let derivs = jac.then_some(SpecificForceDerivatives {
            dq: &mut d.f_dq,
            dqd: &mut d.f_dqd,
            dqdd: &mut d.f_dqdd,
        });
        self.arm.specific_force(
            &mut d.arm,
            q,
            qd,
            d.qdd_a.as_slice(),
            &acc.offset,
            &mut f,
            derivs,
        );
        // (3.7): a_s = R_tsᵀ f_t + b
        let a_s = acc.rotation.transpose() * f + acc.bias;
        for (k, &axis) in acc.axes.iter().enumerate() {
            z_acc[k] = a_s[axis];
        }
    }

    /// Measurement $z = h(x,u) = (q_m, a_s)$ without noise (the paper's (3.6)–(3.7)), length
    /// $N + n_a$. The accelerometer sees $\ddot q_a$ from the dynamics; in a joint-flexible
    /// model $u$ drives only the motor side, so $\partial h/\partial u = 0$.
    pub fn measurement(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        z: &mut [f64],
    ) -> Result<()> {
        self.check_x_u(x, u, None)?;
        check_len("z", z, self.n_measurement())?;
        let n = self.n_joints();
        self.arm_acceleration(d, x, None)?;
        z[..n].copy_from_slice(&x[n..2 * n]);
        self.accelerometer(d, x, &mut z[n..], false);
        check_finite("h(x, u)", z)
    }

    /// [`Self::measurement`] for each column of `x` (4N × m) into the same column of `z`
    /// ($(N + n_a)$ × m), e.g. a filter's sigma points: sizes checked once for the batch.
    pub fn measurement_columns(
        &self,
        d: &mut RobotData,
        x: &DMatrix<f64>,
        u: &[f64],
        z: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (nx, nz) = (self.n_state(), self.n_measurement());
        check_shape("x", x, nx, x.ncols())?;
        check_shape("z", z, nz, x.ncols())?;
        check_len("u", u, self.n_input())?;
        let n = self.n_joints();
        for (xc, zc) in x
            .as_slice()
            .chunks_exact(nx)
            .zip(z.as_mut_slice().chunks_exact_mut(nz))
        {
            self.arm_acceleration(d, xc, None)?;
            zc[..n].copy_from_slice(&xc[n..2 * n]);
            self.accelerometer(d, xc, &mut zc[n..], false);
        }
        check_finite("h(x, u)", z.as_slice())
    }

    /// $h(x,u)$ and $H = \partial h/\partial x$ ($(N + n_a)$ × 4N).
    pub fn measurement_jacobian(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        z: &mut [f64],
        hx: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.check_x_u(x, u, None)?;
        check_len("z", z, self.n_measurement())?;
        let n = self.n_joints();
        check_shape("hx", hx, self.n_measurement(), 4 * n)?;
        self.arm_acceleration(d, x, None)?;
        self.arm_acceleration_jacobian(d, x);
        z[..n].copy_from_slice(&x[n..2 * n]);
        self.accelerometer(d, x, &mut z[n..], true);
        let nz = hx.nrows();
        let h = hx.as_mut_slice();
        h.fill(0.0);
        for i in 0..n {
            h[(n + i) * nz + i] = 1.0;
        }
        let acc = &self.sensors.accelerometer;
        let (f_dq, f_dqd, f_dqdd) = (d.f_dq.as_slice(), d.f_dqd.as_slice(), d.f_dqdd.as_slice());
        let jac = d.dqdd_dx.as_slice();
        let g = d.h_row.as_mut_slice();
        for (k, &axis) in acc.axes.iter().enumerate() {
            // row sᵀ of R_tsᵀ for this sensor axis (the axis's column of R_ts):
            // ∂a/∂x = sᵀ(∂f/∂q̈ ∂q̈_a/∂x + [∂f/∂q, 0, ∂f/∂q̇, 0])
            let s = acc.rotation.column(axis);
            let dot =
                |m: &[f64], j: usize| s[0] * m[3 * j] + s[1] * m[3 * j + 1] + s[2] * m[3 * j + 2];
            for (j, gj) in g.iter_mut().enumerate() {
                *gj = dot(f_dqdd, j);
            }
            for (c, jc) in jac.chunks_exact(n).enumerate() {
                let mut v = 0.0;
                for (gj, dj) in g.iter().zip(jc) {
                    v += gj * dj;
                }
                if c < n {
                    v += dot(f_dq, c);
                } else if (2 * n..3 * n).contains(&c) {
                    v += dot(f_dqd, c - 2 * n);
                }
                h[c * nz + n + k] = v;
            }
        }
        check_finite("h(x, u)", z)?;
        check_finite("∂h/∂x", hx.as_slice())
    }

    /// Tool centre point position $p(q_a)$, the task components (length `n_task`).
    pub fn tool_position(&self, d: &mut RobotData, qa: &[f64], p: &mut [f64]) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_len("p", p, self.n_task())?;
        let (_, pw) = self.arm.tool_pose(&mut d.arm, qa);
        for (k, &a) in self.task_axes.iter().enumerate() {
            p[k] = pw[a];
        }
        Ok(())
    }

    /// Tool Jacobian $J = \partial p/\partial q_a$, task rows (`n_task` × N).
    pub fn tool_jacobian(&self, d: &mut RobotData, qa: &[f64], j: &mut DMatrix<f64>) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_shape("J", j, self.n_task(), self.n_joints())?;
        self.arm
            .point_jacobian(&mut d.arm, qa, &Vector3::zeros(), &mut d.jac);
        for (k, &a) in self.task_axes.iter().enumerate() {
            for c in 0..self.n_joints() {
                j[(k, c)] = d.jac[(a, c)];
            }
        }
        Ok(())
    }

    /// $\dot J(q_a,\dot q_a)\dot q_a$ of the tool centre point, task components.
    pub fn tool_acceleration_bias(
        &self,
        d: &mut RobotData,
        qa: &[f64],
        qa_dot: &[f64],
        out: &mut [f64],
    ) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_len("qa_dot", qa_dot, self.n_joints())?;
        check_len("out", out, self.n_task())?;
        let b = self
            .arm
            .point_acceleration_bias(&mut d.arm, qa, qa_dot, &Vector3::zeros());
        for (k, &a) in self.task_axes.iter().enumerate() {
            out[k] = b[a];
        }
        Ok(())
    }

    /// Total mechanical energy: kinetic (arm and motors), gravity and gear springs
    /// $\sum_i \tfrac12 k_{1,i}\delta_i^2 + \tfrac14 k_{3,i}\delta_i^4$ (J).
    pub fn energy(&self, d: &mut RobotData, x: &[f64]) -> Result<f64> {
        check_len("x", x, self.n_state())?;
        let n = self.n_joints();
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        self.arm.mass_matrix(&mut d.arm, q, &mut d.chol);
        let mut e = 0.0;
        for r in 0..n {
            for c in 0..n {
                e += 0.5 * qd[r] * d.chol[(r, c)] * qd[c];
            }
        }
        for (i, j) in self.joints.iter().enumerate() {
            let delta = x[i] - x[n + i];
            let qmd = x[3 * n + i];
            e += 0.5 * j.arm_side_motor_inertia() * qmd * qmd;
            e += 0.5 * j.k1 * delta * delta + 0.25 * j.k3 * delta.powi(4);
        }
        Ok(e + self.arm.potential_energy(&mut d.arm, q))
    }

    /// The static equilibrium at arm angles `qa`: the state $x$ at rest and the holding
    /// torque $u = G(q_a)$, with the deflection $\delta = q_a - q_m$ solving
    /// $k_1\delta + k_3\delta^3 = -G(q_a)$ per joint (Newton on a monotone cubic).
    pub fn static_equilibrium(
        &self,
        d: &mut RobotData,
        qa: &[f64],
        x: &mut [f64],
        u: &mut [f64],
    ) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_finite("qa", qa)?;
        check_len("x", x, self.n_state())?;
        check_len("u", u, self.n_input())?;
        let n = self.n_joints();
        self.arm
            .gravity_torque(&mut d.arm, qa, d.tau.as_mut_slice());
        x.fill(0.0);
        for (i, j) in self.joints.iter().enumerate() {
            let delta = solve_stiffness(j.k1, j.k3, -d.tau[i]);
            x[i] = qa[i];
            x[n + i] = qa[i] - delta;
            u[i] = d.tau[i];
        }
        Ok(())
    }

    /// Modes of the dynamics linearised about the static equilibrium at `qa`, sorted by
    /// frequency; real eigenvalues are left out (they are not vibrations).
    pub fn modes(&self, qa: &[f64]) -> Result<Vec<Mode>> {
        let n = self.n_joints();
        let mut d = self.new_data();
        let mut x = vec![0.0; 4 * n];
        let mut u = vec![0.0; n];
        self.static_equilibrium(&mut d, qa, &mut x, &mut u)?;
        let mut xdot = vec![0.0; 4 * n];
        let mut fx = DMatrix::zeros(4 * n, 4 * n);
        self.dynamics_jacobians(&mut d, &x, &u, None, &mut xdot, &mut fx, None)?;
        let mut modes: Vec<Mode> = fx
            .complex_eigenvalues()
            .iter()
            .filter(|l| l.im > 1e-9)
            .map(|l| {
                let w = l.norm();
                Mode {
                    frequency_hz: w / (2.0 * std::f64::consts::PI),
                    damping_ratio: -l.re / w,
                    re: l.re,
                    im: l.im,
                }
            })
            .collect();
        modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        Ok(modes)
    }
}

/// The root of $k_1\delta + k_3\delta^3 = \tau$ ($k_1 > 0$, $k_3 \ge 0$: unique).
pub(crate) fn solve_stiffness(k1: f64, k3: f64, tau: f64) -> f64 {
    let mut delta = tau / k1;
    if k3 > 0.0 {
        // the cube-root branch is a better start when the cubic term dominates
        let cubic = (tau / k3).cbrt();
        if cubic.abs() < delta.abs() {
            delta = cubic;
        }
    }
    for _ in 0..60 {
        let r = k1 * delta + k3 * delta.powi(3) - tau;
        let step = r / (k1 + 3.0 * k3 * delta * delta);
        delta -= step;
        if step.abs() <= 1e-16 * (1.0 + delta.abs()) {
            break;
        }
    }
    delta
}

/// [`Robot::add_state_jacobian_times`] on column-major slices, N joints.
#[inline(always)]
fn state_jacobian_times(n: usize, f: &[f64], alpha: f64, x: &[f64], c: &mut [f64]) {
    let nx = 4 * n;
    for (xj, cj) in x.chunks_exact(nx).zip(c.chunks_exact_mut(nx)) {
        // (0 I) rows: q̇ of x
        for r in 0..2 * n {
            cj[r] += alpha * xj[2 * n + r];
        }
        // arm rows: dense
        for r in 2 * n..3 * n {
            let mut s = 0.0;
            for p in 0..nx {
                s += f[p * nx + r] * xj[p];
            }
            cj[r] += alpha * s;
        }
        // motor rows: diagonal blocks
        for i in 0..n {
            let r = 3 * n + i;
            let s = f[i * nx + r] * xj[i]
                + f[(n + i) * nx + r] * xj[n + i]
                + f[(2 * n + i) * nx + r] * xj[2 * n + i]
                + f[(3 * n + i) * nx + r] * xj[3 * n + i];
            cj[r] += alpha * s;
        }
    }
}
