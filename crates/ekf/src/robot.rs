//! Adapters that make the flexrobot models filter models: the discrete robot as the
//! system, the sensors as the measurement, the tool position as the output.
//!
//! The noise inputs of the system are the torque disturbances $w = (v_a, v_m)$ (length
//! 2N), so $B(x) = \partial F/\partial w$ gives the paper's (4.2).

use crate::error::Result;
use crate::model::{MeasurementModel, OutputModel, SystemModel};
use flexrobot::{DiscreteData, DiscreteRobot, Robot, RobotData};
use nalgebra::DMatrix;

/// The discretised robot as a [`SystemModel`].
#[derive(Clone, Debug)]
pub struct RobotSystem(pub DiscreteRobot);

/// The robot's encoders and accelerometer as a [`MeasurementModel`].
#[derive(Clone, Debug)]
pub struct RobotMeasurement(pub Robot);

/// The tool position $p(q_a)$ (task components) as an [`OutputModel`].
#[derive(Clone, Debug)]
pub struct ToolPosition(pub Robot);

impl SystemModel for RobotSystem {
    type Data = DiscreteData;
    fn new_data(&self) -> DiscreteData {
        self.0.new_data()
    }
    fn nx(&self) -> usize {
        self.0.robot().n_state()
    }
    fn nu(&self) -> usize {
        self.0.robot().n_input()
    }
    fn nw(&self) -> usize {
        self.0.robot().n_disturbance()
    }
    fn transition(
        &self,
        d: &mut DiscreteData,
        x: &[f64],
        u: &[f64],
        w: Option<&[f64]>,
        x_next: &mut [f64],
    ) -> Result<()> {
        Ok(self.0.step(d, x, u, w, x_next)?)
    }
    fn transition_columns(
        &self,
        d: &mut DiscreteData,
        x: &DMatrix<f64>,
        u: &[f64],
        x_next: &mut DMatrix<f64>,
    ) -> Result<()> {
        Ok(self.0.step_columns(d, x, u, x_next)?)
    }
    fn transition_jacobians(
        &self,
        d: &mut DiscreteData,
        x: &[f64],
        u: &[f64],
        x_next: &mut [f64],
        a: &mut DMatrix<f64>,
        b: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        Ok(self.0.step_jacobians(d, x, u, None, x_next, a, b)?)
    }
}

impl MeasurementModel for RobotMeasurement {
    type Data = RobotData;
    fn new_data(&self) -> RobotData {
        self.0.new_data()
    }
    fn nx(&self) -> usize {
        self.0.n_state()
    }
    fn nz(&self) -> usize {
        self.0.n_measurement()
    }
    fn measure(&self, d: &mut RobotData, x: &[f64], u: &[f64], z: &mut [f64]) -> Result<()> {
        Ok(self.0.measurement(d, x, u, z)?)
    }
    fn measure_columns(
        &self,
        d: &mut RobotData,
        x: &DMatrix<f64>,
        u: &[f64],
        z: &mut DMatrix<f64>,
    ) -> Result<()> {
        Ok(self.0.measurement_columns(d, x, u, z)?)
    }
    fn measure_jacobian(
        &self,
        d: &mut RobotData,
        x: &[f64],
        u: &[f64],
        z: &mut [f64],
        h: &mut DMatrix<f64>,
    ) -> Result<()> {
        Ok(self.0.measurement_jacobian(d, x, u, z, h)?)
    }
}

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
        &self,
        d: &mut ToolData,
        x: &[f64],
        y: &mut [f64],
        jac: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        let n = self.0.n_joints();
        self.0.tool_position(&mut d.robot, &x[..n], y)?;
        if let Some(jac) = jac {
            self.0.tool_jacobian(&mut d.robot, &x[..n], &mut d.j)?;
            jac.fill(0.0);
            for r in 0..self.0.n_task() {
                for c in 0..n {
                    jac[(r, c)] = d.j[(r, c)];
                }
            }
        }
        Ok(())
    }
}
