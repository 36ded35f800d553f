//! The robots as filter models: the `ekf` crate's traits implemented for the discrete
//! robot (the system), the robot's sensors (the measurement) and the tool position (an
//! output), as any user's own model would implement them.
//!
//! The noise inputs of the system are the torque disturbances $w = (v_a, v_m)$ (length
//! 2N), so $B(x) = \partial F/\partial w$ gives the paper's (4.2). The models name their
//! entries ([`Robot::state_name`], [`Robot::measurement_name`], …), so that a filter's
//! errors say which component failed: "P after the prediction is not positive
//! semi-definite: the variance of q̇a of joint 1 (row 4) is -1e-5".
//!
//! ```
//! use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise};
//! use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
//! use nalgebra::{DMatrix, DVector};
//!
//! let robot = Robot::two_axis_nominal();
//! let sys = DiscreteRobot::new(robot.clone(), Discretization::new(Scheme::Rk4, 0.5e-3, 1)?)?;
//! let r = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-12, 1e-12, 2.5e-3, 2.5e-3]));
//! let qv = DMatrix::from_diagonal(&DVector::from_vec(vec![4.0, 4.0, 25.0, 25.0]));
//! let ekf = Ekf::new(sys, robot.clone(), ProcessNoise::Input(qv), r, EkfSettings::default())?;
//! let mut ws = ekf.new_workspace();                       // allocates, once
//! let (mut x0, mut u) = (vec![0.0; 8], vec![0.0; 2]);
//! robot.static_equilibrium(&mut robot.new_data(), &[0.3, -0.2], &mut x0, &mut u)?;
//! let mut est = Gaussian::new(&x0, DMatrix::identity(8, 8) * 1e-8)?;
//! let mut z = vec![0.0; 4];
//! robot.measurement(&mut robot.new_data(), &x0, &u, &mut z)?;
//! let info = ekf.update(&mut est, &mut ws, &z, &u)?;   // (3.4), no allocation
//! ekf.predict(&mut est, &mut ws, &u)?;                  // (3.5), no allocation
//! assert!(info.nis < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use crate::{DiscreteData, DiscreteRobot, Robot, RobotData};
use ekf::model::{
    LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, OutputModel, SystemModel,
};
use nalgebra::DMatrix;

/// A robot-model error seen by a filter: wrapped as [`ekf::Error::Model`], from which
/// [`model_error`] gets it back.
impl From<crate::Error> for ekf::Error {
    fn from(e: crate::Error) -> Self {
        ekf::Error::Model(Box::new(e))
    }
}

/// The robot error inside a filter error, if the filter failed in the robot model
/// (looking through [`ekf::Error::Diverged`]).
pub fn model_error(e: &ekf::Error) -> Option<&crate::Error> {
    match e {
        ekf::Error::Model(m) => m.downcast_ref::<crate::Error>(),
        ekf::Error::Diverged { source, .. } => model_error(source),
        _ => None,
    }
}

impl SystemModel for DiscreteRobot {
    type Data = DiscreteData;
    fn new_data(&self) -> DiscreteData {
        DiscreteRobot::new_data(self)
    }
    fn nx(&self) -> usize {
        self.robot().n_state()
    }
    fn nu(&self) -> usize {
        self.robot().n_input()
    }
    fn nw(&self) -> usize {
        self.robot().n_disturbance()
    }
    fn state_name(&self, i: usize) -> String {
        self.robot().state_name(i)
    }
    fn state_limit(&self, i: usize) -> f64 {
        self.robot().state_limit(i)
    }
    fn input_name(&self, i: usize) -> String {
        self.robot().input_name(i)
    }
    fn noise_name(&self, i: usize) -> String {
        self.robot().disturbance_name(i)
    }
    fn transition(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> ekf::Result<()> {
        Ok(self.step(d, x, u, w, x_next)?)
    }
    fn transition_columns(
        &self, d: &mut DiscreteData, x: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        Ok(self.step_columns(d, x, u, x_next)?)
    }
    fn transition_noise_columns(
        &self, d: &mut DiscreteData, xw: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        Ok(self.step_noise_columns(d, xw, u, x_next)?)
    }
}

impl LinearizedSystemModel for DiscreteRobot {
    fn transition_jacobians(
        &self, d: &mut DiscreteData, x: &[f64], u: &[f64], x_next: &mut [f64],
        a: &mut DMatrix<f64>, b: Option<&mut DMatrix<f64>>,
    ) -> ekf::Result<()> {
        Ok(self.step_jacobians(d, x, u, None, x_next, a, b)?)
    }
}

/// The robot's encoders and accelerometer, $z = (q_m, a_s)$ of (3.6)–(3.7).
impl MeasurementModel for Robot {
    type Data = RobotData;
    fn new_data(&self) -> RobotData {
        Robot::new_data(self)
    }
    fn nx(&self) -> usize {
        self.n_state()
    }
    fn nz(&self) -> usize {
        self.n_measurement()
    }
    fn measurement_name(&self, i: usize) -> String {
        Robot::measurement_name(self, i)
    }
    fn measure(&self, d: &mut RobotData, x: &[f64], u: &[f64], z: &mut [f64]) -> ekf::Result<()> {
        Ok(self.measurement(d, x, u, z)?)
    }
    fn measure_columns(
        &self, d: &mut RobotData, x: &DMatrix<f64>, u: &[f64], z: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        Ok(self.measurement_columns(d, x, u, z)?)
    }
}

impl LinearizedMeasurementModel for Robot {
    fn measure_jacobian(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], z: &mut [f64], h: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        Ok(self.measurement_jacobian(d, x, u, z, h)?)
    }
}

/// The tool position $p(q_a)$ (the robot's task components) as an [`OutputModel`], so
/// that a filter run reports it with its covariance $J P J^\top$.
#[derive(Clone, Debug)]
pub struct ToolPosition(pub Robot);

/// Workspace of [`ToolPosition`].
#[derive(Clone, Debug)]
pub struct ToolData {
    robot: RobotData,
    j: DMatrix<f64>,
}

impl OutputModel for ToolPosition {
    type Data = ToolData;
    fn new_data(&self) -> ToolData {
        ToolData {
            robot: self.0.new_data(),
            j: DMatrix::zeros(self.0.n_task(), self.0.n_joints()),
        }
    }
    fn ny(&self) -> usize {
        self.0.n_task()
    }
    fn output(
        &self, d: &mut ToolData, x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> ekf::Result<()> {
        let n = self.0.n_joints();
        if x.len() < n {
            return Err(ekf::Error::DimensionMismatch {
                what: "x",
                expected: format!("length ≥ {n} (q_a first)"),
                got: format!("length {}", x.len()),
            });
        }
        if let Some(jac) = jac.as_deref() {
            ekf::check::check_shape("∂p/∂x", jac, self.0.n_task(), x.len())?;
        }
        self.0.tool_position(&mut d.robot, &x[..n], y)?;
        if let Some(jac) = jac {
            self.0.tool_jacobian(&mut d.robot, &x[..n], &mut d.j)?;
            jac.fill(0.0);
            jac.view_mut((0, 0), (self.0.n_task(), n)).copy_from(&d.j);
        }
        Ok(())
    }
}
