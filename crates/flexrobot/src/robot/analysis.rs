//! Physics of the model away from the filter: its total energy, the static
//! equilibrium that holds the arm at given angles, and the modes of the dynamics
//! linearised there.

use super::{Robot, RobotData};
use crate::error::Result;
use ekf::check::{check_finite, check_finite_named, check_len};
use nalgebra::DMatrix;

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
        let e = e + self.arm.potential_energy(&mut d.arm, q);
        // quadratic in the rates, quartic in the deflections: huge states overflow
        Ok(check_finite("the energy", &[e]).map(|_| e)?)
    }

    /// The static equilibrium at arm angles `qa`: the state $x$ at rest and the holding
    /// torque $u = G(q_a)$, with the deflection $\delta = q_a - q_m$ solving
    /// $k_1\delta + k_3\delta^3 = -G(q_a)$ per joint (Newton on a monotone cubic).
    pub fn static_equilibrium(
        &self, d: &mut RobotData, qa: &[f64], x: &mut [f64], u: &mut [f64],
    ) -> Result<()> {
        check_len("qa", qa, self.n_joints())?;
        check_finite_named("qa", qa, |i| self.state_name(i))?;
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
        // no silent NaN: a model that passed its checks but overflows here says so
        check_finite_named("the equilibrium's holding torque", u, |i| {
            format!("joint {}", i + 1)
        })?;
        Ok(check_finite_named("the equilibrium state", x, |i| {
            self.state_name(i)
        })?)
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
