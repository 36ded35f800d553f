//! The exact Jacobians of the dynamics: $\partial\ddot q_a/\partial x$ from the inverse
//! dynamics' derivatives, then $\partial f/\partial x$ and $\partial f/\partial w$ by
//! their block structure.

use super::{Robot, RobotData};
use crate::error::Result;
use ekf::check::{check_finite_named, check_len, check_shape, jacobian_entry};
use ekf::linalg::cholesky_solve_vec;
use nalgebra::DMatrix;

impl Robot {
    /// $\partial\ddot q_a/\partial x$ into `d.dqdd_dx` and $M_a^{-1}$ into `d.minv`, after
    /// [`Self::arm_acceleration`].
    ///
    /// From $M_a\ddot q_a + C\dot q_a + G = -A + v_a$:
    /// $\partial\ddot q_a/\partial q_a = -M_a^{-1}(\partial\tau/\partial q + K)$,
    /// $\partial\ddot q_a/\partial q_m = M_a^{-1}K$,
    /// $\partial\ddot q_a/\partial\dot q_a = -M_a^{-1}(\partial\tau/\partial\dot q + D)$,
    /// $\partial\ddot q_a/\partial\dot q_m = M_a^{-1}D$, with $\tau$ the inverse dynamics
    /// at $\ddot q_a$, $K = \mathrm{diag}(k_1 + 3k_3\delta^2)$, $D = \mathrm{diag}(d)$.
    pub(super) fn arm_acceleration_jacobian(&self, d: &mut RobotData, x: &[f64]) {
        // the two-axis size with n a constant, which the compiler unrolls
        match self.n_joints() {
            2 => self.arm_acceleration_jacobian_n(d, x, 2),
            n => self.arm_acceleration_jacobian_n(d, x, n),
        }
    }

    #[inline(always)]
    fn arm_acceleration_jacobian_n(&self, d: &mut RobotData, x: &[f64], n: usize) {
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        self.arm.inverse_dynamics_derivatives_after_bias(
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

    /// $f(x,u,w)$ and its exact Jacobians: `fx` = $\partial f/\partial x$ (4N × 4N) and, if
    /// given, `fw` = $\partial f/\partial w$ (4N × 2N). $\partial f/\partial u$ is the last N
    /// columns of `fw` ($u$ and $v_m$ enter alike).
    ///
    /// $\partial f/\partial x$ has the structure
    /// $\begin{pmatrix}0 & I\\ \partial\ddot q_a/\partial x\\ K_m\end{pmatrix}$ with $I$ of
    /// size 2N and the motor rows $K_m$ made of four diagonal N × N blocks.
    pub fn dynamics_jacobians(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, xdot: &mut [f64],
        fx: &mut DMatrix<f64>, fw: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        self.check_x_u(x, u, w)?;
        check_len("xdot", xdot, self.n_state())?;
        self.dynamics_jacobians_unchecked(d, x, u, w, xdot, fx, fw)?;
        let nx = self.n_state();
        check_finite_named("∂f/∂x", fx.as_slice(), |i| {
            jacobian_entry(|r| self.state_name(r), |c| self.state_name(c), nx, i)
        })?;
        Ok(())
    }

    /// [`Self::dynamics_jacobians`] for arguments of checked lengths, without the final
    /// check that $\partial f/\partial x$ is finite (the discretisation checks its
    /// $\partial F/\partial x$, which every stage's enters).
    pub(crate) fn dynamics_jacobians_unchecked(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, xdot: &mut [f64],
        fx: &mut DMatrix<f64>, fw: Option<&mut DMatrix<f64>>,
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
}
