//! The posterior Cramér–Rao bound on the whole tool pose (MODEL6.md "What is estimated"):
//! the floor on the position error and on the orientation error of any estimator.
//!
//! [`ekf::bound::posterior_crb`] propagates the information along the true states and
//! projects it onto an output $y = g(x)$ as $G J_k^{-1} G^\top$. For the orientation the
//! output is the small world-frame rotation $\theta$ of MODEL6.md's error
//! $R = \exp([\theta]_\times)\hat R$, which is $\theta \approx J_\omega\,\delta q_a$ to
//! first order ([`Robot::tool_pose_jacobian`]); so the bound on its covariance is
//! $J_\omega J_k^{-1} J_\omega^\top$ and the floor on the RMS orientation error (the
//! angle $\angle(\hat R^\top R) = \lVert\theta\rVert$) is its trace's square root.

use super::filter::RobotFilter;
use crate::{Robot, RobotData};
use ekf::model::OutputModel;
use nalgebra::DMatrix;

/// The tool pose to first order about the state it is evaluated at: the task position
/// $p(q_a)$, then the rotation $\theta$ (rad, world axes) relative to the tool's own
/// orientation there — zero as a value, $J_\omega$ as a Jacobian. Only a covariance
/// projected through its Jacobian means anything, so it stays private to the bound.
struct PoseTangent<'a>(&'a Robot);

struct PoseTangentData {
    robot: RobotData,
    j: DMatrix<f64>,
}

impl OutputModel for PoseTangent<'_> {
    type Data = PoseTangentData;
    fn new_data(&self) -> PoseTangentData {
        PoseTangentData {
            robot: self.0.new_data(),
            j: DMatrix::zeros(6, self.0.n_joints()),
        }
    }
    fn ny(&self) -> usize {
        self.0.n_task() + 3
    }
    fn output(
        &self, d: &mut PoseTangentData, x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> ekf::Result<()> {
        let (n, nt) = (self.0.n_joints(), self.0.n_task());
        self.0.tool_position(&mut d.robot, &x[..n], &mut y[..nt])?;
        y[nt..].fill(0.0);
        if let Some(jac) = jac {
            self.0.tool_pose_jacobian(&mut d.robot, &x[..n], &mut d.j)?;
            jac.fill(0.0);
            for c in 0..n {
                for (k, &a) in self.0.task_axes().iter().enumerate() {
                    jac[(k, c)] = d.j[(a, c)];
                }
                for r in 0..3 {
                    jac[(nt + r, c)] = d.j[(3 + r, c)];
                }
            }
        }
        Ok(())
    }
}

/// The bound per sample, position and orientation apart.
#[derive(Clone, Debug, Default)]
pub struct PoseBound {
    /// Samples M.
    pub len: usize,
    /// $\mathrm{diag}\,J_k^{-1}$, M × $n_x$ (rad², (rad/s)²).
    pub p_diag: Vec<f64>,
    /// The tool position bound $J_p J_k^{-1} J_p^\top$, M × $n_{task}$ × $n_{task}$ (m²).
    pub position_cov: Vec<f64>,
    /// $\sqrt{\mathrm{tr}}$ of it: the floor on the RMS position error (m), M.
    pub position_rms: Vec<f64>,
    /// The orientation bound $J_\omega J_k^{-1} J_\omega^\top$, M × 3 × 3 (rad², world axes).
    pub orientation_cov: Vec<f64>,
    /// $\sqrt{\mathrm{tr}}$ of it: the floor on the RMS orientation error (rad), M.
    pub orientation_rms: Vec<f64>,
}

/// The posterior Cramér–Rao bound of [`ekf::bound::posterior_crb`] with the linearisation
/// and noise of the EKF `filter` (without bias states: the truth has none), prior
/// covariance `p0` ($4N × 4N$), true states `truth` (M × 4N) and inputs `u` (M × N),
/// projected onto the tool position and the tool orientation.
///
/// Errors: a UKF or a filter with bias states ([`ekf::Error::InvalidSetting`]), and those
/// of [`ekf::bound::posterior_crb`] (sizes, a failed step with its sample).
pub fn pose_crb(
    filter: &RobotFilter, p0: &DMatrix<f64>, truth: &[f64], u: &[f64],
) -> ekf::Result<PoseBound> {
    if filter.n_bias() > 0 {
        return Err(ekf::Error::InvalidSetting {
            name: "bound",
            reason: format!(
                "the filter has {} bias states, which the true state lacks: bound a filter without them",
                filter.n_bias()
            ),
        });
    }
    let robot = filter.robot();
    let nt = robot.n_task();
    let ny = nt + 3;
    let b = ekf::bound::posterior_crb(filter, Some(&PoseTangent(robot)), p0, truth, u)?;
    let mut out = PoseBound {
        len: b.len,
        p_diag: b.p_diag,
        ..Default::default()
    };
    let block = |cov: &[f64], start: usize, size: usize, into: &mut Vec<f64>| {
        let mut tr = 0.0;
        for c in start..start + size {
            for r in start..start + size {
                let v = cov[c * ny + r];
                into.push(v);
                if r == c {
                    tr += v;
                }
            }
        }
        f64::max(tr, 0.0).sqrt()
    };
    for cov in b.y_cov.chunks_exact(ny * ny) {
        let p = block(cov, 0, nt, &mut out.position_cov);
        out.position_rms.push(p);
        let o = block(cov, nt, 3, &mut out.orientation_cov);
        out.orientation_rms.push(o);
    }
    Ok(out)
}
