//! The flexible-joint robot: an [`Arm`] behind elastic gears, with encoders and a
//! tool-mounted accelerometer.
//!
//! State (the paper's (3.1)), length $4N$: $x = (q_a, q_m, \dot q_a, \dot q_m)$.
//! Input, length $N$: motor torques $u$ (arm side). Torque disturbances, length $2N$:
//! $w = (v_a, v_m)$, the paper's (4.1). Measurement, length $N + n_a + n_g$:
//! $z = (q_m, a_s, \omega_s)$ with $n_a$ accelerometer axes (the paper's (3.6)) and $n_g$
//! gyro axes (MODEL6.md; none on the two-axis robot).
//!
//! Dynamics, the paper's (3.2) with the disturbances of (4.1):
//! $$\ddot q_a = M_a(q_a)^{-1}\big(-C(q_a,\dot q_a)\dot q_a - G(q_a) - A(x) + v_a\big),\qquad
//!   \ddot q_m = M_m^{-1}\big(A(x) + \kappa(\dot q_m) + u + v_m\big).$$
//!
//! The evaluations, by concern: `dynamics` ($f$ and the arm's acceleration),
//! `jacobians` ($\partial f/\partial x$, $\partial f/\partial w$), `state_jacobian_products`
//! (products with $\partial f/\partial x$ by its structure, for the RK4 stages),
//! `measurement` ($h$ and $H$), `tool` (the tool pose, its Jacobians and pose errors),
//! `analysis` (energy, static equilibrium, modes) and `names` (what each entry of
//! $x$, $u$, $w$ and $z$ is called in errors).

mod analysis;
mod dynamics;
mod jacobians;
mod measurement;
mod names;
mod rigid_body;
mod state_jacobian_products;
mod tool;

pub(crate) use analysis::solve_stiffness;
pub use analysis::Mode;
pub use names::{ANGLE_LIMIT, RATE_LIMIT};
pub use tool::PoseError;

use crate::arm::{Arm, ArmData, TwoAxisArm, TwoAxisParams};
use crate::error::{Error, Result};
use crate::params::{JointParams, Sensors};
use ekf::check::check_len;
use nalgebra::{DMatrix, DVector, Matrix3xX};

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
    /// World axes $z_i$ of the joints (3 × N), for the gyro.
    axes_w: Matrix3xX<f64>,
    /// The full tool Jacobian (6 × N), for the pose covariance.
    pose_jac: DMatrix<f64>,
    /// The configurations a batch of columns shares ([`dynamics::SharedConfiguration`]).
    shared: dynamics::SharedConfiguration,
    /// The second thread's workspace for batches of columns ([`crate::parallel`]).
    helper: Option<Box<RobotData>>,
}

impl crate::parallel::WithHelper for RobotData {
    fn helper(&mut self) -> &mut Option<Box<Self>> {
        &mut self.helper
    }
}

impl Robot {
    /// Assemble a robot, validating every parameter. `task_axes` are the Cartesian
    /// components of the tool position that are reported (`[0, 2]`: x and z of a planar
    /// arm; `[0, 1, 2]` in space).
    pub fn new(
        arm: Arm, joints: Vec<JointParams>, sensors: Sensors, task_axes: Vec<usize>,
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
        if let Some(k) = (1..task_axes.len()).find(|&k| task_axes[..k].contains(&task_axes[k])) {
            return Err(Error::InvalidSetting {
                name: "task_axes",
                reason: format!("{task_axes:?}: axis {} is repeated", task_axes[k]),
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
        arm: TwoAxisParams, joints: [JointParams; 2], sensors: Sensors,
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

    /// Set joint `index`'s `quantity` (a joint quantity, [`crate::Quantity::is_joint`])
    /// to `value` in place, without allocating: what a filter's workspace copy of the
    /// robot does when its parameter states move (the model a user holds stays
    /// immutable). The value must be finite, and a motor inertia > 0.
    pub(crate) fn set_joint_quantity(
        &mut self, quantity: crate::Quantity, index: usize, value: f64,
    ) -> Result<()> {
        use crate::Quantity as Q;
        if !value.is_finite() || (quantity == Q::MotorInertia && value <= 0.0) {
            return Err(Error::InvalidParameter {
                name: format!("{}[{index}]", quantity.key()),
                value,
                reason: "must be finite (a motor inertia > 0)",
            });
        }
        let j = &mut self.joints[index];
        *match quantity {
            Q::K1 => &mut j.k1,
            Q::K3 => &mut j.k3,
            Q::Damping => &mut j.damping,
            Q::ViscousFriction => &mut j.viscous_friction,
            Q::CoulombFriction => &mut j.coulomb_friction,
            Q::MotorInertia => &mut j.motor_inertia,
            q => {
                return Err(Error::InvalidSetting {
                    name: "joint quantity",
                    reason: format!("{} is not a joint quantity", q.key()),
                })
            }
        } = value;
        self.inv_motor_inertia[index] = 1.0 / j.arm_side_motor_inertia();
        Ok(())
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
    /// Measurement length $N + n_a + n_g$: encoders, accelerometer axes, gyro axes.
    pub fn n_measurement(&self) -> usize {
        self.n_joints() + self.sensors.n_accelerometer() + self.sensors.n_gyro()
    }
    /// Length of the reported tool position.
    pub fn n_task(&self) -> usize {
        self.task_axes.len()
    }

    /// A workspace for this robot (with a second one inside for the second thread of
    /// [`crate::parallel`], from [`crate::parallel::MIN_STATES`] states on).
    pub fn new_data(&self) -> RobotData {
        let mut d = self.new_serial_data();
        if self.n_state() >= crate::parallel::MIN_STATES {
            d.helper = Some(Box::new(self.new_serial_data()));
        }
        d
    }

    /// A workspace for one thread.
    pub(crate) fn new_serial_data(&self) -> RobotData {
        let n = self.n_joints();
        RobotData {
            arm: self.arm.new_data(),
            chol: DMatrix::zeros(n, n),
            minv: DMatrix::zeros(n, n),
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
            axes_w: Matrix3xX::zeros(n),
            pose_jac: DMatrix::zeros(6, n),
            shared: dynamics::SharedConfiguration::new(n),
            helper: None,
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
}

/// One robot of each kind of arm, for tests that a mechanism holds for all of them: the
/// six-axis chain, the closed-form two-axis arm, and the same two-axis arm as a URDF
/// chain of two joints.
#[cfg(test)]
pub(crate) fn one_of_each_arm() -> [Robot; 3] {
    [
        Robot::six_axis(),
        Robot::two_axis_nominal(),
        Robot::two_axis_from_urdf().unwrap(),
    ]
}
