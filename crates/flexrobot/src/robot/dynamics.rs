//! The continuous dynamics $\dot x = f(x, u, w)$ (the paper's (3.2), (4.1)): the gear
//! torque, the arm's acceleration through $M_a$ (inverted in closed form for two
//! joints), the motors' acceleration.

use super::{Robot, RobotData};
use crate::arm::KEPT_PASSES;
use crate::error::{Error, Result};
use ekf::check::{check_finite_named, check_len};
use ekf::linalg::{cholesky_in_place, cholesky_solve_vec};
use nalgebra::DMatrix;

/// The arm configurations $q_a$ that many columns of a batch share, and what
/// [`Robot::arm_acceleration`] computes there: a chain's poses, screws and inertias or
/// the closed-form two-axis arm's sines and cosines (two `sin_cos`, about a third of its
/// $f$); $M_a$'s Cholesky factor (with the chain's pass, more than half of $f$ on the
/// six-axis robot), or for two joints $M_a$ and its inverse; and the bias torque at the
/// first evaluation's $\dot q_a$.
///
/// A UKF's sigma points $\hat x \pm \gamma L_{:,i}$ of a lower-triangular $L$ leave
/// the rows before $i$ untouched, bit for bit. With the state ordered
/// $(q_a, q_m, \dot q_a, \dot q_m)$:
/// - every column $i$ past the $q_a$ rows (three quarters of the points) has the mean's
///   $q_a$, at its first RK4 stage and in the measurement;
/// - every column $i$ of the $\dot q_m$ rows (a quarter) has the mean's $q_a$ and
///   $\dot q_a$ there, so the bias torque too is the mean's; and at the second stage,
///   $q_a + \tfrac h2\dot q_a$ is the mean's second-stage $q_a$.
///
/// A batch names up to [`KEPT_PASSES`] configurations
/// ([`RobotData::share_configuration`]); the first evaluation at each keeps what it
/// computed, and each later one at the same $q_a$ (compared bit for bit) copies it back
/// instead, and the bias torque and the motion of the pass as well at the same
/// $\dot q_a$: the same numbers, so results do not change, only their cost.
#[derive(Clone, Debug)]
pub(crate) struct SharedConfiguration {
    slots: [Slot; KEPT_PASSES],
    /// Evaluations served from each slot since the workspace was made (for the tests).
    #[cfg(test)]
    hits: [usize; KEPT_PASSES],
}

/// One shared configuration; what the arm computed there is kept in its workspace under
/// the same index (a chain's pass, the two-axis arm's sines and cosines).
#[derive(Clone, Debug)]
struct Slot {
    state: Shared,
    q: Vec<f64>,
    /// The Cholesky factor of $M_a$; for two joints $M_a$ itself, and `minv` its inverse
    /// (empty for more joints).
    chol: DMatrix<f64>,
    minv: DMatrix<f64>,
    /// $\dot q_a$ of the evaluation kept, and its bias torque.
    qd: Vec<f64>,
    tau: Vec<f64>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Shared {
    /// No batch is running.
    Off,
    /// `q` is named; nothing is kept yet.
    Named,
    /// The kinematics, the factor (two joints: $M_a$ and $M_a^{-1}$) and the bias torque
    /// at `q` are kept.
    Kept,
}

impl SharedConfiguration {
    pub(super) fn new(n: usize) -> Self {
        Self {
            slots: std::array::from_fn(|_| Slot {
                state: Shared::Off,
                q: vec![0.0; n],
                chol: DMatrix::zeros(n, n),
                minv: if n == 2 {
                    DMatrix::zeros(2, 2)
                } else {
                    DMatrix::zeros(0, 0)
                },
                qd: vec![0.0; n],
                tau: vec![0.0; n],
            }),
            #[cfg(test)]
            hits: [0; KEPT_PASSES],
        }
    }

    /// The slot named at `q` (length `n`, compared by [`crate::arm::same_bits`]), if any.
    #[inline(always)]
    fn at(&self, q: &[f64], n: usize) -> Option<usize> {
        // on slices of length n: for a constant n (two joints) the comparison unrolls
        self.slots
            .iter()
            .position(|s| s.state != Shared::Off && crate::arm::same_bits(&s.q[..n], &q[..n]))
    }
}

impl RobotData {
    /// Evaluations served from each shared slot so far, this workspace and its helper.
    #[cfg(test)]
    pub(crate) fn shared_hits(&self) -> [usize; KEPT_PASSES] {
        let mut hits = self.shared.hits;
        if let Some(h) = self.helper.as_deref() {
            for (a, b) in hits.iter_mut().zip(h.shared_hits()) {
                *a += b;
            }
        }
        hits
    }

    /// Name the configurations `qs` (each of length N, at most [`KEPT_PASSES`]) that the
    /// columns of the coming batch share, in this workspace and its helper; an empty
    /// `qs` ends the batch.
    pub(crate) fn share_configuration(&mut self, qs: &[&[f64]]) {
        debug_assert!(
            qs.len() <= KEPT_PASSES,
            "at most {KEPT_PASSES} shared configurations"
        );
        for (k, s) in self.shared.slots.iter_mut().enumerate() {
            match qs.get(k) {
                Some(q) if q.len() == s.q.len() => {
                    s.q.copy_from_slice(q);
                    s.state = Shared::Named;
                }
                _ => s.state = Shared::Off,
            }
        }
        if let Some(h) = self.helper.as_deref_mut() {
            h.share_configuration(qs);
        }
    }
}

impl Robot {
    /// Gear torque $A(x)$ into `d.gear` and its stiffness $k_1 + 3k_3\delta^2$ into
    /// `d.stiffness`.
    #[inline(always)]
    fn gear_torque(&self, d: &mut RobotData, x: &[f64], n: usize) {
        // on slices of length n, so that nothing is bound-checked inside the loop
        let (qa, qm, qad, qmd) = (&x[..n], &x[n..2 * n], &x[2 * n..3 * n], &x[3 * n..4 * n]);
        let (gear, stiffness) = (
            &mut d.gear.as_mut_slice()[..n],
            &mut d.stiffness.as_mut_slice()[..n],
        );
        for (i, j) in self.joints[..n].iter().enumerate() {
            let delta = qa[i] - qm[i];
            let rate = qad[i] - qmd[i];
            gear[i] = j.damping * rate + j.k1 * delta + j.k3 * delta * delta * delta;
            stiffness[i] = j.k1 + 3.0 * j.k3 * delta * delta;
        }
    }

    /// Arm acceleration $\ddot q_a$ into `d.qdd_a`, with $M_a$'s Cholesky factor in
    /// `d.chol` (two joints: $M_a$ in `d.chol`, $M_a^{-1}$ in `d.minv`).
    pub(super) fn arm_acceleration(
        &self, d: &mut RobotData, x: &[f64], va: Option<&[f64]>,
    ) -> Result<()> {
        self.arm_acceleration_n(d, x, va, self.n_joints())
    }

    /// [`Self::arm_acceleration`] with `n` the number of joints (a constant where inlined).
    #[inline(always)]
    fn arm_acceleration_n(
        &self, d: &mut RobotData, x: &[f64], va: Option<&[f64]>, n: usize,
    ) -> Result<()> {
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        self.gear_torque(d, x, n);
        // a named slot at q: kept already (serve it) or not yet (keep this evaluation)
        let slot = d.shared.at(q, n);
        match slot.filter(|&k| d.shared.slots[k].state == Shared::Kept) {
            Some(k) => {
                #[cfg(test)]
                {
                    d.shared.hits[k] += 1;
                }
                let kept = &d.shared.slots[k];
                // copies of constant length for two joints
                d.chol.as_mut_slice()[..n * n].copy_from_slice(&kept.chol.as_slice()[..n * n]);
                if n == 2 {
                    d.minv.as_mut_slice()[..4].copy_from_slice(&kept.minv.as_slice()[..4]);
                }
                if crate::arm::same_bits(&kept.qd[..n], qd) {
                    d.tau.as_mut_slice()[..n].copy_from_slice(&kept.tau[..n]);
                    self.arm.restore_kept(&mut d.arm, k);
                } else {
                    self.arm
                        .bias_from_kept(&mut d.arm, k, qd, d.tau.as_mut_slice());
                }
            }
            None => {
                self.arm
                    .mass_matrix_and_bias(&mut d.arm, q, qd, &mut d.chol, d.tau.as_mut_slice());
                if n == 2 {
                    Self::invert_2x2(d)?;
                } else {
                    cholesky_in_place(&mut d.chol)
                        .map_err(|pivot| Error::MassMatrixNotPositiveDefinite { pivot })?;
                }
                if let Some(k) = slot {
                    self.arm.keep_pass(&mut d.arm, k);
                    let s = &mut d.shared.slots[k];
                    s.chol.as_mut_slice()[..n * n].copy_from_slice(&d.chol.as_slice()[..n * n]);
                    if n == 2 {
                        s.minv.as_mut_slice()[..4].copy_from_slice(&d.minv.as_slice()[..4]);
                    }
                    s.qd[..n].copy_from_slice(qd);
                    s.tau[..n].copy_from_slice(&d.tau.as_slice()[..n]);
                    s.state = Shared::Kept;
                }
            }
        }
        let (qdd, tau, gear) = (
            &mut d.qdd_a.as_mut_slice()[..n],
            &d.tau.as_slice()[..n],
            &d.gear.as_slice()[..n],
        );
        for i in 0..n {
            qdd[i] = -tau[i] - gear[i] + va.map_or(0.0, |v| v[i]);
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

    /// Continuous dynamics $\dot x = f(x, u, w)$ (the paper's (3.2), (4.1)) into `xdot`
    /// (length $4N$). `w = None` means no disturbance.
    pub fn dynamics(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, xdot: &mut [f64],
    ) -> Result<()> {
        self.check_x_u(x, u, w)?;
        check_len("xdot", xdot, self.n_state())?;
        self.dynamics_unchecked(d, x, u, w, xdot)
    }

    /// [`Self::dynamics`] for arguments of checked lengths.
    pub(crate) fn dynamics_unchecked(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, xdot: &mut [f64],
    ) -> Result<()> {
        // the two-axis size with n a constant: fixed-size copies and unrolled loops
        match self.n_joints() {
            2 => self.dynamics_n(d, x, u, w, xdot, 2),
            n => self.dynamics_n(d, x, u, w, xdot, n),
        }
    }

    #[inline(always)]
    fn dynamics_n(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, xdot: &mut [f64],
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
        check_finite_named("f(x, u)", xdot, |i| self.state_name(i))?;
        Ok(())
    }

    /// $\ddot q_{m,i} = (A_i(x) + \kappa_i(\dot q_m) + u_i + v_{m,i}) / (J_m r^2)$, after
    /// [`Self::gear_torque`], keeping $\tanh(c\,\dot q_{m,i})$ in `d.friction_tanh`.
    #[inline(always)]
    fn motor_acceleration(
        &self, d: &mut RobotData, x: &[f64], u: &[f64], w: Option<&[f64]>, n: usize, i: usize,
    ) -> f64 {
        let j = &self.joints[i];
        let qmd = x[3 * n + i];
        let t = (j.coulomb_smoothing * qmd).tanh();
        d.friction_tanh[i] = t;
        let kappa = -(j.viscous_friction * qmd + j.coulomb_friction * t);
        let vm = w.map_or(0.0, |w| w[n + i]);
        (d.gear[i] + kappa + u[i] + vm) * self.inv_motor_inertia[i]
    }
}

#[cfg(test)]
mod tests {
    use super::Shared;
    use crate::Robot;

    #[test]
    fn a_shared_configuration_is_kept_at_its_first_evaluation_and_used_after() {
        // a chain's pass and factor; the closed form's sines and cosines, M_a and M_a⁻¹
        for robot in crate::robot::one_of_each_arm() {
            check_shared_configuration(robot);
        }
    }

    /// What `M_a`'s inverse is served from: the factor of a chain, or for two joints the
    /// inverse kept beside `M_a` (the two-axis `chol` slot holds `M_a` itself).
    fn served_inverse(s: &mut super::Slot) -> &mut nalgebra::DMatrix<f64> {
        if s.q.len() == 2 {
            &mut s.minv
        } else {
            &mut s.chol
        }
    }

    fn check_shared_configuration(robot: Robot) {
        let n = robot.n_joints();
        let last = n - 1;
        let mut d = robot.new_serial_data();
        let mut x = vec![0.0; 4 * n];
        for i in 0..n {
            x[i] = 0.2 + 0.1 * i as f64;
            x[n + i] = x[i] + 1e-4;
            x[2 * n + i] = 0.3;
            x[3 * n + i] = 0.31;
        }
        let u = vec![0.0; n];
        let f = |d: &mut super::RobotData, x: &[f64]| {
            let mut xdot = vec![0.0; 4 * n];
            robot.dynamics(d, x, &u, None, &mut xdot).unwrap();
            xdot
        };
        let fresh = |x: &[f64]| f(&mut robot.new_data(), x);
        // f, and what the workspace holds after it (the factor or, for two joints, M_a and
        // its inverse; the bias torque), bit for bit those of a workspace of its own
        let bits = |m: &[f64]| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let held = |d: &super::RobotData| {
            [
                bits(d.chol.as_slice()),
                bits(d.minv.as_slice()),
                bits(&d.tau.as_slice()[..n]),
            ]
        };
        let same_as_fresh = |d: &mut super::RobotData, x: &[f64]| {
            let mut alone = robot.new_data();
            let (served, own) = (f(d, x), f(&mut alone, x));
            bits(&served) == bits(&own) && held(d) == held(&alone)
        };
        // a second configuration, named in the second slot
        let mut second = x.clone();
        second[last] -= 0.05;
        d.share_configuration(&[&x[..n], &second[..n]]);
        let states = |d: &super::RobotData| d.shared.slots.each_ref().map(|s| s.state);
        assert_eq!(states(&d), [Shared::Named; 2]);
        f(&mut d, &x);
        assert_eq!(states(&d), [Shared::Kept, Shared::Named]);
        f(&mut d, &second);
        assert_eq!(states(&d), [Shared::Kept; 2]);
        // the same q_a at other motor velocities (the same q̇_a): the kept bias torque,
        // equal to a fresh evaluation; made wrong on purpose, it changes the result
        x[3 * n + last] = 0.9;
        assert!(same_as_fresh(&mut d, &x));
        d.shared.slots[0].tau[last] += 1.0;
        assert_ne!(f(&mut d, &x), fresh(&x));
        d.shared.slots[0].tau[last] -= 1.0;
        // the same q_a at another q̇_a: the kept kinematics and factor, the bias anew
        // (the wrong bias is not used), equal to a fresh evaluation; a wrong factor is used
        x[2 * n] = -0.7;
        d.shared.slots[0].tau[last] += 1.0;
        assert!(same_as_fresh(&mut d, &x));
        *served_inverse(&mut d.shared.slots[0]) *= 1.5;
        assert_ne!(f(&mut d, &x), fresh(&x));
        // the second slot serves its own configuration, between those of the first
        second[3 * n] = 0.4;
        assert!(same_as_fresh(&mut d, &second));
        second[2 * n] = 0.1;
        assert!(same_as_fresh(&mut d, &second));
        *served_inverse(&mut d.shared.slots[1]) *= 1.5;
        assert_ne!(f(&mut d, &second), fresh(&second));
        // at another q_a, and after the batch, nothing kept is used
        let mut other = x.clone();
        other[0] += 0.1;
        assert!(same_as_fresh(&mut d, &other));
        d.share_configuration(&[]);
        assert_eq!(states(&d), [Shared::Off; 2]);
        assert!(same_as_fresh(&mut d, &x));
    }

    #[test]
    fn a_kept_pass_restored_gives_the_measurement_of_a_pass_of_its_own() {
        // h reads the arm's pass (the two-axis arm: its sines and cosines) after the
        // dynamics (specific force, joint axes): after the kept bias torque, and after an
        // evaluation elsewhere in between
        for robot in crate::robot::one_of_each_arm() {
            check_restored_measurement(robot);
        }
    }

    fn check_restored_measurement(robot: Robot) {
        let (n, nz) = (robot.n_joints(), robot.n_measurement());
        let mut d = robot.new_serial_data();
        let x: Vec<f64> = (0..4 * n).map(|i| 0.1 + 0.05 * i as f64).collect();
        let h = |d: &mut super::RobotData, x: &[f64]| {
            let mut z = vec![0.0; nz];
            robot.measurement(d, x, &vec![0.0; n], &mut z).unwrap();
            z
        };
        let (mut y, mut other) = (x.clone(), x.clone());
        y[3 * n + n - 1] += 0.3;
        other[1] += 0.2;
        d.share_configuration(&[&x[..n]]);
        h(&mut d, &x);
        assert_eq!(d.shared.slots[0].state, Shared::Kept);
        assert_eq!(h(&mut d, &y), h(&mut robot.new_data(), &y));
        h(&mut d, &other);
        assert_eq!(h(&mut d, &y), h(&mut robot.new_data(), &y));
        d.share_configuration(&[]);
    }
}
