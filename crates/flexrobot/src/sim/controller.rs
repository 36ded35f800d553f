//! The motor-side tracking controller of the simulated truth (MODEL.md "The simulated
//! truth"): rigid-body feedforward with static deflection compensation and friction
//! feedforward, plus PD on the measured motor angles.
//!
//! **Reference.** From the joint reference $(q_a, \dot q_a, \ddot q_a)$ of the nominal
//! robot, the rigid torque demand $\tau = M_a\ddot q_a + C\dot q_a + G$ and the gear
//! deflection that carries it, $k_1\delta + k_3\delta^3 = -\tau$ per joint (the gear torque
//! must be $-\tau$ by the arm equation of (3.2)), give the motor reference
//! $q_{m,\text{ref}} = q_a - \delta$. Its rate $\dot q_{m,\text{ref}} = \dot q_a - \dot\delta$
//! uses central differences of the sampled $\delta$. The motor's acceleration reference is
//! $\ddot q_a$ alone: $\ddot\delta$ needs the fourth derivative of the path, a train of
//! impulses for a jerk-limited profile (a jerk step of $2j_{\max}$ is an impulse of
//! $\approx M_a\Delta\dddot q/k_1 \approx 0.2$ rad/s in $\dot\delta$, tens of kNm for one
//! sample), so it is left to the feedback. The gear damping $d\dot\delta$ is likewise left out of $\delta$.
//!
//! **Law.**
//! $$u = \tau + M_m\ddot q_a + f_v\dot q_{m,\text{ref}} + f_c\tanh(\alpha\dot q_{m,\text{ref}}) +
//!   K_p(q_{m,\text{ref}} - q_m) + K_d(\dot q_{m,\text{ref}} - \hat{\dot q}_m),$$
//! with $q_m$ the measured (noisy) encoder angles and $\hat{\dot q}_m$ their backward
//! difference through a first-order low-pass (default 100 Hz: the encoder noise,
//! $\sqrt2\sigma/T_s \approx 3\cdot10^{-3}$ rad/s raw, would otherwise put ~100 Nm of
//! noise into $u$ through $K_d$). Everything uses the NOMINAL robot.
//!
//! **Gains.** Below the flexible modes the motor moves the motor and the arm together,
//! so per joint the default is $J_i = M_{m,ii} + M_{a,ii}(q_a(0))$, $K_p = J_i\omega^2$,
//! $K_d = 2\zeta\omega J_i$ with $\omega = 2\pi\cdot 10$ Hz and $\zeta = 0.7$. Collocated
//! PD on the motor is passive, so the loop is stable for any positive gains.

use super::joint_path::JointTrajectory;
use crate::error::{check_len, Error, Result};
use crate::robot::{solve_stiffness, Robot};
use nalgebra::DMatrix;

/// Controller settings, validated by [`ControllerSettings::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSettings {
    /// Closed-loop bandwidth of the default gains (Hz, default 10).
    pub bandwidth_hz: f64,
    /// Damping ratio of the default gains (default 0.7).
    pub damping_ratio: f64,
    /// Cut-off of the motor velocity filter (Hz, default 100).
    pub velocity_filter_hz: f64,
    /// Position gains $K_p$ (Nm/rad, length N) instead of the default.
    pub kp: Option<Vec<f64>>,
    /// Velocity gains $K_d$ (Nm s/rad, length N) instead of the default.
    pub kd: Option<Vec<f64>>,
    /// Static deflection compensation $q_{m,\text{ref}} = q_a - \delta$ (default on).
    pub deflection_compensation: bool,
    /// Friction feedforward (default on).
    pub friction_feedforward: bool,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            bandwidth_hz: 10.0,
            damping_ratio: 0.7,
            velocity_filter_hz: 100.0,
            kp: None,
            kd: None,
            deflection_compensation: true,
            friction_feedforward: true,
        }
    }
}

impl ControllerSettings {
    /// Check every number is finite and positive.
    pub fn validate(&self) -> Result<()> {
        for (name, value) in [
            ("controller bandwidth_hz", self.bandwidth_hz),
            ("controller damping_ratio", self.damping_ratio),
            ("controller velocity_filter_hz", self.velocity_filter_hz),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value,
                    reason: "must be finite and > 0",
                });
            }
        }
        for (name, g) in [("kp", &self.kp), ("kd", &self.kd)] {
            if let Some(g) = g {
                if let Some(&v) = g.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
                    return Err(Error::InvalidParameter {
                        name: format!("controller {name}"),
                        value: v,
                        reason: "gains must be finite and >= 0",
                    });
                }
            }
        }
        Ok(())
    }
}

/// The precomputed reference, each M × N row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerReference {
    /// Arm reference $q_a$.
    pub qa: Vec<f64>,
    /// Motor reference $q_{m,\text{ref}} = q_a - \delta$.
    pub qm: Vec<f64>,
    /// $\dot q_{m,\text{ref}}$.
    pub qm_dot: Vec<f64>,
    /// Feedforward torque $u_{ff}$.
    pub u_ff: Vec<f64>,
}

/// The motor-side PD + feedforward controller (see the module docs).
#[derive(Clone, Debug)]
pub struct Controller {
    n: usize,
    ts: f64,
    kp: Vec<f64>,
    kd: Vec<f64>,
    beta: f64,
    reference: ControllerReference,
    qm_prev: Vec<f64>,
    qmd_est: Vec<f64>,
    started: bool,
}

impl Controller {
    /// The controller of the `nominal` robot for the joint reference `joint`, sampled at
    /// `ts`.
    pub fn new(
        nominal: &Robot,
        joint: &JointTrajectory,
        ts: f64,
        settings: &ControllerSettings,
    ) -> Result<Self> {
        settings.validate()?;
        if !(ts.is_finite() && ts > 0.0) {
            return Err(Error::InvalidSetting {
                name: "ts",
                reason: format!("sample time must be finite and > 0, got {ts}"),
            });
        }
        let n = nominal.n_joints();
        if joint.n_joints != n || joint.is_empty() {
            return Err(Error::DimensionMismatch {
                what: "joint trajectory",
                expected: format!("{n} joints and at least one sample"),
                got: format!("{} joints, {} samples", joint.n_joints, joint.len()),
            });
        }
        let m = joint.len();
        let arm = nominal.arm();
        let mut ad = arm.new_data();
        let joints = nominal.joints();
        let mut tau = vec![0.0; n];
        let mut delta = vec![0.0; m * n];
        let mut u_ff = vec![0.0; m * n];
        for k in 0..m {
            let r = k * n..(k + 1) * n;
            arm.inverse_dynamics(
                &mut ad,
                &joint.q[r.clone()],
                &joint.qd[r.clone()],
                &joint.qdd[r.clone()],
                &mut tau,
            );
            for i in 0..n {
                if settings.deflection_compensation {
                    delta[k * n + i] = solve_stiffness(joints[i].k1, joints[i].k3, -tau[i]);
                }
                u_ff[k * n + i] =
                    tau[i] + joints[i].arm_side_motor_inertia() * joint.qdd[k * n + i];
            }
        }
        let mut qm = joint.q.clone();
        let mut qm_dot = joint.qd.clone();
        for k in 0..m {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(m - 1));
            let span = (b - a) as f64 * ts;
            for i in 0..n {
                qm[k * n + i] -= delta[k * n + i];
                if span > 0.0 {
                    qm_dot[k * n + i] -= (delta[b * n + i] - delta[a * n + i]) / span;
                }
                if settings.friction_feedforward {
                    let j = &joints[i];
                    let w = qm_dot[k * n + i];
                    u_ff[k * n + i] += j.viscous_friction * w
                        + j.coulomb_friction * (j.coulomb_smoothing * w).tanh();
                }
            }
        }
        let (kp, kd) = {
            let mut ma = DMatrix::zeros(n, n);
            arm.mass_matrix(&mut ad, &joint.q[..n], &mut ma);
            let w = 2.0 * std::f64::consts::PI * settings.bandwidth_hz;
            let inertia: Vec<f64> = (0..n)
                .map(|i| joints[i].arm_side_motor_inertia() + ma[(i, i)])
                .collect();
            let kp = match &settings.kp {
                Some(g) => {
                    check_len("controller kp", g, n)?;
                    g.clone()
                }
                None => inertia.iter().map(|j| j * w * w).collect(),
            };
            let kd = match &settings.kd {
                Some(g) => {
                    check_len("controller kd", g, n)?;
                    g.clone()
                }
                None => inertia
                    .iter()
                    .map(|j| 2.0 * settings.damping_ratio * w * j)
                    .collect(),
            };
            (kp, kd)
        };
        let beta = 1.0 - (-2.0 * std::f64::consts::PI * settings.velocity_filter_hz * ts).exp();
        Ok(Self {
            n,
            ts,
            kp,
            kd,
            beta,
            reference: ControllerReference {
                qa: joint.q.clone(),
                qm,
                qm_dot,
                u_ff,
            },
            qm_prev: vec![0.0; n],
            qmd_est: vec![0.0; n],
            started: false,
        })
    }

    /// $K_p$ (length N).
    pub fn kp(&self) -> &[f64] {
        &self.kp
    }

    /// $K_d$ (length N).
    pub fn kd(&self) -> &[f64] {
        &self.kd
    }

    /// The precomputed reference.
    pub fn reference(&self) -> &ControllerReference {
        &self.reference
    }

    /// Number of reference samples M.
    pub fn len(&self) -> usize {
        self.reference.qa.len() / self.n
    }

    /// Whether the reference is empty (never, for a built controller).
    pub fn is_empty(&self) -> bool {
        self.reference.qa.is_empty()
    }

    /// Forget the velocity filter: the next [`Self::update`] starts from rest.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// The input $u_k$ (length N) at sample `k` from the measured motor angles `qm`
    /// (length N). Past the reference's end it holds the last sample's reference.
    pub fn update(&mut self, k: usize, qm: &[f64], u: &mut [f64]) -> Result<()> {
        check_len("qm (measured)", qm, self.n)?;
        check_len("u", u, self.n)?;
        let n = self.n;
        if !self.started {
            self.qm_prev.copy_from_slice(qm);
            self.qmd_est.fill(0.0);
            self.started = true;
        }
        let k = k.min(self.len() - 1);
        let r = &self.reference;
        for i in 0..n {
            let raw = (qm[i] - self.qm_prev[i]) / self.ts;
            self.qmd_est[i] += self.beta * (raw - self.qmd_est[i]);
            self.qm_prev[i] = qm[i];
            let e = r.qm[k * n + i] - qm[i];
            let ed = r.qm_dot[k * n + i] - self.qmd_est[i];
            u[i] = r.u_ff[k * n + i] + self.kp[i] * e + self.kd[i] * ed;
        }
        Ok(())
    }
}
