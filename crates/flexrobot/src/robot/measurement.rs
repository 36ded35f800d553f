//! The measurement $z = h(x, u) = (q_m, a_s, \omega_s)$ of the paper's (3.6)–(3.7) and
//! MODEL6.md: the motor encoders, the tool-mounted accelerometer, which sees $\ddot q_a$
//! from the dynamics, and the gyro, which sees the tool's angular velocity; and the
//! Jacobian $H$.
//!
//! The gyro (MODEL6.md): $\omega_s = R_{gs}^\top R_{wt}^\top\omega_w + b_g$ with
//! $\omega_w = \sum_i z_i\dot q_{a,i}$, $z_i$ the world axis of joint $i$. Since
//! $\partial R_{wt}/\partial q_j = [z_j]_\times R_{wt}$ and
//! $\partial z_i/\partial q_j = z_j\times z_i$ for $j < i$, its exact derivatives are
//! $$\frac{\partial\omega_t}{\partial\dot q_j} = R_{wt}^\top z_j,\qquad
//!   \frac{\partial\omega_t}{\partial q_j} = -R_{wt}^\top\Big(z_j\times\sum_{i\le j}z_i\dot q_i\Big),$$
//! and it depends on neither $q_m$, $\dot q_m$ nor $\ddot q_a$.

use super::{Robot, RobotData};
use crate::arm::SpecificForceDerivatives;
use crate::error::Result;
use ekf::check::{check_finite_named, check_len, check_shape, column_entry, jacobian_entry};
use nalgebra::{DMatrix, Vector3};

/// Rows of $H$ (column-major, `nz` rows) for one sensor block, written by the gyro.
struct HRows<'a> {
    h: &'a mut [f64],
    nz: usize,
    row0: usize,
}

impl Robot {
    /// The accelerometer's reading without noise and, with `jac`, its derivatives in
    /// `d.f_dq`, `d.f_dqd`, `d.f_dqdd`: after `arm_acceleration`, and with `jac` after
    /// `arm_acceleration_jacobian` at the same `x`.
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
        // a chain reads the pass that arm_acceleration (and arm_acceleration_jacobian)
        // made at this x
        self.arm.specific_force_after_bias(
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

    /// The gyro's reading without noise into `z_gyro` ($n_g$ entries; nothing without a
    /// gyro) and, with `rows`, its rows of $H$ (see the module docs).
    fn gyro(&self, d: &mut RobotData, x: &[f64], z_gyro: &mut [f64], rows: Option<HRows<'_>>) {
        let Some(gyro) = &self.sensors.gyro else {
            return;
        };
        let n = self.n_joints();
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        let r_wt = self
            .arm
            .joint_axes_after_dynamics(&mut d.arm, q, &mut d.axes_w);
        let omega_w = &d.axes_w * nalgebra::DVectorView::from_slice(qd, n);
        let omega_s = (r_wt * gyro.rotation).transpose() * omega_w + gyro.bias;
        for (k, &axis) in gyro.axes.iter().enumerate() {
            z_gyro[k] = omega_s[axis];
        }
        let Some(HRows { h, nz, row0 }) = rows else {
            return;
        };
        for (k, &axis) in gyro.axes.iter().enumerate() {
            // the sensor axis in world coordinates: ω_s[axis] = s_wᵀ ω_w
            let s_w = r_wt * gyro.rotation.column(axis);
            let mut w_partial = Vector3::zeros();
            for j in 0..n {
                let z_j = d.axes_w.column(j);
                w_partial += z_j * qd[j];
                h[j * nz + row0 + k] = -s_w.dot(&z_j.cross(&w_partial));
                h[(2 * n + j) * nz + row0 + k] = s_w.dot(&z_j);
            }
        }
    }

    /// Measurement $z = h(x,u) = (q_m, a_s, \omega_s)$ without noise (the paper's
    /// (3.6)–(3.7), MODEL6.md), length $N + n_a + n_g$. The accelerometer sees $\ddot q_a$
    /// from the dynamics; in a joint-flexible model $u$ drives only the motor side, so
    /// $\partial h/\partial u = 0$.
    pub fn measurement(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], z: &mut [f64],
    ) -> Result<()> {
        self.check_x_u(x, u, None)?;
        check_len("z", z, self.n_measurement())?;
        // a NaN state named as such, not as the mass matrix it would break
        check_finite_named("x", x, |i| self.state_name(i))?;
        let n = self.n_joints();
        self.arm_acceleration(d, x, None)?;
        let na = self.sensors.n_accelerometer();
        z[..n].copy_from_slice(&x[n..2 * n]);
        self.accelerometer(d, x, &mut z[n..n + na], false);
        self.gyro(d, x, &mut z[n + na..], None);
        check_finite_named("h(x, u)", z, |i| self.measurement_name(i))?;
        Ok(())
    }

    /// [`Self::measurement`] for each column of `x` (4N × m) into the same column of `z`
    /// ($(N + n_a + n_g)$ × m), e.g. a filter's sigma points: sizes checked once for the
    /// batch.
    pub fn measurement_columns(
        &self, d: &mut RobotData, x: &DMatrix<f64>, u: &[f64], z: &mut DMatrix<f64>,
    ) -> Result<()> {
        let (nx, nz) = (self.n_state(), self.n_measurement());
        check_shape("x", x, nx, x.ncols())?;
        check_shape("z", z, nz, x.ncols())?;
        check_len("u", u, self.n_input())?;
        let (n, na) = (self.n_joints(), self.sensors.n_accelerometer());
        // the first column's q_a, which three quarters of a UKF's points share (and a
        // quarter its q̇_a too)
        d.share_configuration(x.as_slice().get(..n).as_slice());
        let done = crate::parallel::for_each_column_of(
            d,
            x.as_slice(),
            nx,
            z.as_mut_slice(),
            nz,
            |d, xc, zc| {
                self.arm_acceleration(d, xc, None)?;
                zc[..n].copy_from_slice(&xc[n..2 * n]);
                self.accelerometer(d, xc, &mut zc[n..n + na], false);
                self.gyro(d, xc, &mut zc[n + na..], None);
                Ok(())
            },
        );
        d.share_configuration(&[]);
        done?;
        check_finite_named("h(x, u)", z.as_slice(), |i| {
            column_entry(|r| self.measurement_name(r), nz, i)
        })?;
        Ok(())
    }

    /// $h(x,u)$ and $H = \partial h/\partial x$ ($(N + n_a + n_g)$ × 4N).
    pub fn measurement_jacobian(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], z: &mut [f64], hx: &mut DMatrix<f64>,
    ) -> Result<()> {
        self.check_x_u(x, u, None)?;
        check_len("z", z, self.n_measurement())?;
        check_finite_named("x", x, |i| self.state_name(i))?;
        let n = self.n_joints();
        check_shape("hx", hx, self.n_measurement(), 4 * n)?;
        self.arm_acceleration(d, x, None)?;
        self.arm_acceleration_jacobian(d, x);
        let na = self.sensors.n_accelerometer();
        z[..n].copy_from_slice(&x[n..2 * n]);
        self.accelerometer(d, x, &mut z[n..n + na], true);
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
        self.gyro(
            d,
            x,
            &mut z[n + na..],
            Some(HRows {
                h,
                nz,
                row0: n + na,
            }),
        );
        check_finite_named("h(x, u)", z, |i| self.measurement_name(i))?;
        check_finite_named("∂h/∂x", hx.as_slice(), |i| {
            jacobian_entry(|r| self.measurement_name(r), |c| self.state_name(c), nz, i)
        })?;
        Ok(())
    }

    /// [`Self::measurement_jacobian`] and $\partial h/\partial\theta$ (rows × p) of the
    /// joint parameters `params` ([`crate::Quantity::is_joint`]) into `hp`. Only the
    /// accelerometer depends on them, through $\ddot q_a$: with $S_a$ the arm rows of
    /// [`Self::parameter_torques`], $\partial\ddot q_a/\partial\theta = M_a^{-1}S_a$ and
    /// $\partial a_s/\partial\theta = s^\top(\partial f_t/\partial\ddot q)\,M_a^{-1}S_a$; the
    /// encoders and the gyro rows are zero.
    #[allow(clippy::too_many_arguments)]
    pub fn measurement_parameter_jacobian(
        &self, d: &mut RobotData, params: &[crate::PhysicalParameter], x: &[f64], u: &[f64],
        z: &mut [f64], hx: &mut DMatrix<f64>, hp: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n_joints();
        if let Some(q) = params
            .iter()
            .find(|q| !q.quantity.is_joint() || q.index >= n)
        {
            return Err(crate::Error::InvalidSetting {
                name: "parameters",
                reason: format!("{q} is not a joint quantity of this robot"),
            });
        }
        check_shape("hp = ∂h/∂θ", hp, self.n_measurement(), params.len())?;
        self.measurement_jacobian(d, x, u, z, hx)?;
        hp.fill(0.0);
        let acc = &self.sensors.accelerometer;
        let (minv, f_dqdd) = (d.minv.as_slice(), d.f_dqdd.as_slice());
        for (c, p) in params.iter().enumerate() {
            let (arm, _) = self.parameter_torque(x, 0.0, p);
            if arm == 0.0 {
                continue;
            }
            // ∂q̈_a/∂θ = M⁻¹ e_i · arm (column i of M⁻¹)
            let mcol = &minv[p.index * n..(p.index + 1) * n];
            for (k, &axis) in acc.axes.iter().enumerate() {
                let s = acc.rotation.column(axis);
                let mut v = 0.0;
                for (j, m) in mcol.iter().enumerate() {
                    let g =
                        s[0] * f_dqdd[3 * j] + s[1] * f_dqdd[3 * j + 1] + s[2] * f_dqdd[3 * j + 2];
                    v += g * m;
                }
                hp[(n + k, c)] = v * arm;
            }
        }
        Ok(())
    }
}
