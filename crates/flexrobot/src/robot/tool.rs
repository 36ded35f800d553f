//! The tool centre point: its position $p(q_a)$, its Jacobian and $\dot J\dot q_a$, in
//! the robot's task components; the tool's orientation $R_{wt}(q_a)$ and the full
//! 6 × N pose Jacobian; and the pose error between two tool poses.

use super::{Robot, RobotData};
use crate::error::Result;
use ekf::check::{
    check_covariance_entries, check_finite, check_finite_named, check_len, check_shape,
};
use nalgebra::{DMatrix, Matrix3, Vector3};

impl Robot {
    /// Tool centre point position $p(q_a)$, the task components (length `n_task`).
    pub fn tool_position(&self, d: &mut RobotData, qa: &[f64], p: &mut [f64]) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_len("p", p, self.n_task())?;
        check_finite_named("qa", qa, |i| self.state_name(i))?;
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
        &self, d: &mut RobotData, qa: &[f64], qa_dot: &[f64], out: &mut [f64],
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
        // quadratic in the rates: 1e155 rad/s overflows
        Ok(check_finite("J̇ q̇ (the tool acceleration bias)", out)?)
    }

    /// The tool frame's world pose $(R_{wt}(q_a), p(q_a))$, all three position components.
    pub fn tool_pose(&self, d: &mut RobotData, qa: &[f64]) -> Result<(Matrix3<f64>, Vector3<f64>)> {
        check_len("qa", qa, self.n_joints())?;
        check_finite_named("qa", qa, |i| self.state_name(i))?;
        Ok(self.arm.tool_pose(&mut d.arm, qa))
    }

    /// The full tool Jacobian (6 × N, world frame): rows 0–2 $\partial p/\partial q_a$ of
    /// the tool centre point, rows 3–5 the angular Jacobian $J_\omega$ with
    /// $\omega_w = J_\omega\dot q_a$ (column $i$ the world axis $z_i$ of joint $i$). A
    /// small rotation error $R = \exp([\theta]_\times)R_0$ is $\theta \approx J_\omega\,\delta q_a$.
    pub fn tool_pose_jacobian(
        &self, d: &mut RobotData, qa: &[f64], j: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n_joints();
        check_len("qa", qa, n)?;
        check_shape("J", j, 6, n)?;
        self.arm
            .point_jacobian(&mut d.arm, qa, &Vector3::zeros(), &mut d.jac);
        self.arm.joint_axes(&mut d.arm, qa, &mut d.axes_w);
        for c in 0..n {
            for r in 0..3 {
                j[(r, c)] = d.jac[(r, c)];
                j[(3 + r, c)] = d.axes_w[(r, c)];
            }
        }
        Ok(())
    }

    /// The error of the tool pose at the estimated arm angles `qa_hat` against the pose at
    /// the true ones `qa` ([`PoseError::between`]).
    pub fn pose_error(&self, d: &mut RobotData, qa_hat: &[f64], qa: &[f64]) -> Result<PoseError> {
        let (r_hat, p_hat) = self.tool_pose(d, qa_hat)?;
        let (r, p) = self.tool_pose(d, qa)?;
        Ok(PoseError::between((&r_hat, &p_hat), (&r, &p)))
    }

    /// The covariance of the tool pose (6 × 6: position in m², then the small rotation
    /// $\theta$ in rad², world axes) implied by the covariance `p` of a filter's state
    /// (at least N × N; its leading N × N block is that of $q_a$): $J P_{q_a} J^\top$ with
    /// the full tool Jacobian of [`Self::tool_pose_jacobian`] at `qa`. `p` must look like
    /// a covariance — square, finite, symmetric, variances ≥ 0, correlations at most one
    /// (checked without allocating by [`ekf::check::check_covariance_entries`]) — else
    /// that check's error.
    pub fn tool_pose_covariance(
        &self, d: &mut RobotData, qa: &[f64], p: &DMatrix<f64>, cov: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n_joints();
        if p.nrows() < n || p.ncols() != p.nrows() {
            check_shape("P", p, n.max(p.nrows()), n.max(p.nrows()))?;
        }
        let nx = self.n_state();
        check_covariance_entries("P", p, p.nrows(), |i| {
            if i < nx {
                self.state_name(i)
            } else {
                format!("state {i}")
            }
        })?;
        check_shape("pose covariance", cov, 6, 6)?;
        let mut j = std::mem::take(&mut d.pose_jac);
        let result = self.tool_pose_jacobian(d, qa, &mut j);
        if result.is_ok() {
            for r in 0..6 {
                for c in 0..6 {
                    let mut v = 0.0;
                    for a in 0..n {
                        let mut jp = 0.0;
                        for b in 0..n {
                            jp += p[(a, b)] * j[(c, b)];
                        }
                        v += j[(r, a)] * jp;
                    }
                    cov[(r, c)] = v;
                }
            }
        }
        d.pose_jac = j;
        result
    }
}

/// The error between an estimated and a true tool pose (MODEL6.md "What is estimated"):
/// the position error $\lVert p - \hat p\rVert$ and the orientation error, the angle of
/// the rotation $\hat R^\top R$.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseError {
    /// $\lVert p - \hat p\rVert$ (m).
    pub position: f64,
    /// $\angle(\hat R^\top R) \in [0, \pi]$ (rad).
    pub orientation: f64,
}

impl PoseError {
    /// The error of the estimate $(\hat R, \hat p)$ against the truth $(R, p)$. The angle
    /// is $\operatorname{atan2}(\lVert\operatorname{vee}(A - A^\top)\rVert/2,\,
    /// (\operatorname{tr}A - 1)/2)$ with $A = \hat R^\top R$, accurate for small and for
    /// large angles alike (the arccos of the trace loses half the digits near 0).
    pub fn between(
        estimate: (&Matrix3<f64>, &Vector3<f64>), truth: (&Matrix3<f64>, &Vector3<f64>),
    ) -> Self {
        let a = estimate.0.transpose() * truth.0;
        let v = Vector3::new(
            a[(2, 1)] - a[(1, 2)],
            a[(0, 2)] - a[(2, 0)],
            a[(1, 0)] - a[(0, 1)],
        );
        let (sin, cos) = (0.5 * v.norm(), 0.5 * (a.trace() - 1.0));
        Self {
            position: (truth.1 - estimate.1).norm(),
            orientation: sin.atan2(cos),
        }
    }
}
