//! The rigid arm's terms at the level of the robot: the mass matrix $M_a(q_a)$, the
//! Coriolis matrix $C(q_a,\dot q_a)$, the gravity torque $G(q_a)$ and the rigid inverse
//! dynamics $M_a\ddot q_a + C\dot q_a + G$, each with its sizes checked and its result
//! checked finite. The arm's own functions ([`crate::arm::Arm`]) are the unchecked ones
//! the model calls inside a step; these are for callers outside it, whose rates of
//! 1e155 rad/s square to infinity: an error naming the term, not an infinite number.

use super::{Robot, RobotData};
use crate::error::Result;
use ekf::check::{check_finite_named, check_len, check_shape};
use nalgebra::DMatrix;

impl Robot {
    /// $M_a(q_a)$ into `m` (N × N).
    pub fn mass_matrix(&self, d: &mut RobotData, qa: &[f64], m: &mut DMatrix<f64>) -> Result<()> {
        let n = self.n_joints();
        check_len("qa", qa, n)?;
        check_shape("Ma", m, n, n)?;
        self.arm.mass_matrix(&mut d.arm, qa, m);
        self.check_joint_matrix("Ma(qa)", m)
    }

    /// $C(q_a,\dot q_a)$ into `c` (N × N), Christoffel form ($\dot M_a - 2C$ skew).
    pub fn coriolis_matrix(
        &self, d: &mut RobotData, qa: &[f64], qa_dot: &[f64], c: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n_joints();
        check_len("qa", qa, n)?;
        check_len("qa_dot", qa_dot, n)?;
        check_shape("C", c, n, n)?;
        self.arm.coriolis_matrix(&mut d.arm, qa, qa_dot, c);
        self.check_joint_matrix("C(qa, qa_dot)", c)
    }

    /// $G(q_a)$ into `g` (length N).
    pub fn gravity_torque(&self, d: &mut RobotData, qa: &[f64], g: &mut [f64]) -> Result<()> {
        let n = self.n_joints();
        check_len("qa", qa, n)?;
        check_len("G", g, n)?;
        self.arm.gravity_torque(&mut d.arm, qa, g);
        Ok(check_finite_named("G(qa)", g, |i| self.input_name(i))?)
    }

    /// The rigid inverse dynamics $\tau = M_a\ddot q_a + C\dot q_a + G$ into `tau`
    /// (length N).
    pub fn inverse_dynamics(
        &self, d: &mut RobotData, qa: &[f64], qa_dot: &[f64], qa_ddot: &[f64], tau: &mut [f64],
    ) -> Result<()> {
        let n = self.n_joints();
        check_len("qa", qa, n)?;
        check_len("qa_dot", qa_dot, n)?;
        check_len("qa_ddot", qa_ddot, n)?;
        check_len("tau", tau, n)?;
        self.arm
            .inverse_dynamics(&mut d.arm, qa, qa_dot, qa_ddot, tau);
        Ok(check_finite_named("the inverse dynamics", tau, |i| {
            self.input_name(i)
        })?)
    }

    /// An N × N matrix of the joints checked finite, naming the entry by its joints.
    fn check_joint_matrix(&self, what: &'static str, m: &DMatrix<f64>) -> Result<()> {
        let n = self.n_joints();
        Ok(check_finite_named(what, m.as_slice(), |i| {
            format!("the entry of joints ({}, {})", i % n + 1, i / n + 1)
        })?)
    }
}
