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
//! $K_d = 2\zeta\omega J_i$ with $\omega = 2\pi\cdot 10$ Hz and $\zeta = 0.7$.
//!
//! **Stability of the sampled loop.** Collocated PD on the motor is passive, so in
//! continuous time the loop is stable for any positive gains. This controller is not
//! continuous: it reads $q_m$ once per $T_s$, differentiates it by a backward difference
//! through the low-pass, and its $u_k$ is held over the sample (zero-order hold). And
//! above the flexible modes the gear decouples the arm: what the PD pushes on at high
//! frequency is the motor alone, $J_mr^2$, not the $J_i$ the gains are sized for. For a
//! motor alone with the raw difference, $a = K_pT_s^2/(J_mr^2)$ and $b = K_dT_s/(J_mr^2)$,
//! the ZOH loop $q_{k+1} = q_k + T_s v_k + \tfrac{T_s^2}{2J_mr^2}u_k$,
//! $v_{k+1} = v_k + \tfrac{T_s}{J_mr^2}u_k$, $u_k = -K_pq_k - K_d(q_k - q_{k-1})/T_s$ has the
//! characteristic polynomial $2z^3 + (a + b - 4)z^2 + (2 + a)z - b$, whose roots Jury's
//! test puts inside the unit circle iff
//! $$b < 2 \quad\text{and}\quad a < \frac{2b(2 - b)}{2 + b}.$$
//! With the default gains, $a = r_J(\omega T_s)^2$ and $b = 2\zeta r_J\omega T_s$ with the
//! inertia ratio $r_J = J_i/(J_mr^2)$, and for large $r_J$ the first condition binds:
//! $\omega T_s < 1/(\zeta r_J)$. The two-axis robot ($r_J \approx 1.6$–$1.8$) has room to
//! spare: at $T_s$ = 0.5 ms its 10 Hz gains are stable up to 89 Hz. A six-axis arm of
//! KR 210 size with its payload does not: its axis 2 at KUKA's home pose has
//! $r_J \approx 140$ and is stable only up to 3.22 Hz, where Jury's bound says 3.19 Hz
//! (`tests/integration/sim_controller_is_stable_in_discrete_time.rs`).
//!
//! The low-pass adds lag and the gear's spring and damping and the arm move the limit,
//! so [`Controller::new`] checks the whole loop: the nominal robot linearised about its
//! static equilibrium at the reference's first pose, $\dot x = Ax + Bu$ (4N states),
//! sampled exactly, $\Phi = e^{AT_s}$, $\Gamma = \int_0^{T_s}e^{A\tau}d\tau\,B$, with the
//! controller's own states, the last reading $p_k = q_{m,k-1}$ and the filtered rate
//! $v_k$. With $C$ picking $q_m$ out of $x$ and $\beta = 1 - e^{-2\pi f_vT_s}$ the filter
//! gain, per sample
//! $$v_{k+1} = (1-\beta)v_k + \tfrac{\beta}{T_s}(Cx_k - p_k),\quad
//!   u_k = -K_pCx_k - K_dv_{k+1},\quad x_{k+1} = \Phi x_k + \Gamma u_k,\quad p_{k+1} = Cx_k,$$
//! a linear map $\xi_{k+1} = A_{cl}\xi_k$ of $\xi = (x, p, v)$ (6N states), and the
//! deviation from the reference grows as $\rho(A_{cl})^k$. The gains are refused
//! ([`Error::UnstableController`]) if the spectral radius $\rho(A_{cl}) > 1 + 10^{-9}$
//! (the tolerance lets a joint without position gain, which only drifts, through); the
//! error names the joint whose motor leads the growing mode and the bandwidth up to which
//! the same gains, scaled at the same damping ratio ($s^2K_p$, $sK_d$), are stable.
//! The Coulomb friction's slope $f_c\alpha$ at rest is left out of $A$: it damps only
//! motor rates below about $1/\alpha$, which a moving or a growing motor leaves at once.
//! [`sampled_loop_spectral_radius`] evaluates $\rho(A_{cl})$ for any gains and pose.

use super::joint_path::JointTrajectory;
use crate::error::{Error, Result};
use crate::params::JointParams;
use crate::params::{check_positive, check_sign};
use crate::robot::{solve_stiffness, Robot};
use ekf::check::{check_finite, check_len};
use nalgebra::{Complex, DMatrix, DVector};

/// Controller settings, validated by [`ControllerSettings::validate`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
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
    /// Refuse gains under which the sampled loop is unstable (default on; see the module
    /// docs). Off only to watch an unstable loop blow up.
    pub check_stability: bool,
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
            check_stability: true,
        }
    }
}

impl ControllerSettings {
    /// Check every number is finite and positive.
    pub fn validate(&self) -> Result<()> {
        check_positive(&[
            ("controller bandwidth_hz", self.bandwidth_hz),
            ("controller damping_ratio", self.damping_ratio),
            ("controller velocity_filter_hz", self.velocity_filter_hz),
        ])?;
        for (name, gains) in [("kp", &self.kp), ("kd", &self.kd)] {
            for &g in gains.iter().flatten() {
                check_sign(format_args!("controller {name}"), g, true)?;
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
    spectral_radius: f64,
    reference: ControllerReference,
    qm_prev: Vec<f64>,
    qmd_est: Vec<f64>,
    started: bool,
}

impl Controller {
    /// The controller of the `nominal` robot for the joint reference `joint`, sampled at
    /// `ts`.
    ///
    /// Errors: [`Error::UnstableController`] if `settings.check_stability` is on and the
    /// gains make the sampled loop unstable at the reference's first pose (module docs);
    /// invalid settings or sizes.
    pub fn new(
        nominal: &Robot, joint: &JointTrajectory, ts: f64, settings: &ControllerSettings,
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
        let inertia: Vec<f64> = {
            let mut ma = DMatrix::zeros(n, n);
            arm.mass_matrix(&mut ad, &joint.q[..n], &mut ma);
            (0..n)
                .map(|i| joints[i].arm_side_motor_inertia() + ma[(i, i)])
                .collect()
        };
        let (kp, kd) = {
            let w = 2.0 * std::f64::consts::PI * settings.bandwidth_hz;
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
        let beta = velocity_filter_gain(settings.velocity_filter_hz, ts);
        let sampled = SampledLoop::new(nominal, &joint.q[..n], beta, ts)?;
        let a_cl = sampled.closed_loop(&kp, &kd);
        let (mu, spectral_radius) = sampled.dominant_eigenvalue(&a_cl)?;
        if settings.check_stability && spectral_radius > 1.0 + STABILITY_TOLERANCE {
            let joint = dominant_joint(&a_cl, mu, n);
            let i = joint - 1;
            let bandwidth_hz = if settings.kp.is_none() && settings.kd.is_none() {
                settings.bandwidth_hz
            } else if kp[i] > 0.0 {
                (kp[i] / inertia[i]).sqrt() / (2.0 * std::f64::consts::PI)
            } else {
                kd[i] / (2.0 * settings.damping_ratio * inertia[i]) / (2.0 * std::f64::consts::PI)
            };
            let scale = sampled.stable_gain_scale(&kp, &kd)?;
            return Err(Error::UnstableController {
                joint,
                bandwidth_hz,
                limit_hz: scale * bandwidth_hz,
                spectral_radius,
                ts,
            });
        }
        Ok(Self {
            n,
            ts,
            kp,
            kd,
            beta,
            spectral_radius,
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

    /// Spectral radius of the sampled closed loop linearised at the reference's first
    /// pose (see the module docs): < 1 for a stable loop, the factor by which its
    /// slowest-decaying (or fastest-growing) mode changes per sample.
    pub fn spectral_radius(&self) -> f64 {
        self.spectral_radius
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

/// Spectral radius above which [`Controller::new`] refuses the gains: $1 + 10^{-9}$.
pub const STABILITY_TOLERANCE: f64 = 1e-9;

/// The velocity low-pass's gain per sample, $\beta = 1 - e^{-2\pi f_v T_s}$.
fn velocity_filter_gain(velocity_filter_hz: f64, ts: f64) -> f64 {
    1.0 - (-2.0 * std::f64::consts::PI * velocity_filter_hz * ts).exp()
}

/// Spectral radius $\rho(A_{cl})$ of the motor PD's sampled closed loop about the static
/// equilibrium of `nominal` at arm angles `qa` (length N), with gains `kp`, `kd` (length
/// N), the velocity low-pass at `velocity_filter_hz` and the sample time `ts` (see the
/// [module docs](self)). Below 1 the loop is stable; a mode grows by $\rho$ per sample
/// above.
///
/// ```
/// use flexrobot::sim::controller::sampled_loop_spectral_radius;
/// use flexrobot::Robot;
/// let robot = Robot::two_axis_nominal();
/// let qa = flexrobot::study::reference_pose();
/// let rho = |kp: f64, kd: f64| {
///     sampled_loop_spectral_radius(&robot, &qa, &[kp, kp], &[kd, kd], 100.0, 5e-4).unwrap()
/// };
/// assert!(rho(1e6, 2e4) < 1.0);
/// assert!(rho(1e6, 2e6) > 1.0); // K_d T_s far above twice the motor inertia
/// ```
pub fn sampled_loop_spectral_radius(
    nominal: &Robot, qa: &[f64], kp: &[f64], kd: &[f64], velocity_filter_hz: f64, ts: f64,
) -> Result<f64> {
    let n = nominal.n_joints();
    check_len("qa", qa, n)?;
    check_len("controller kp", kp, n)?;
    check_len("controller kd", kd, n)?;
    check_finite("controller kp", kp)?;
    check_finite("controller kd", kd)?;
    check_positive(&[
        ("controller velocity_filter_hz", velocity_filter_hz),
        ("controller ts", ts),
    ])?;
    let sampled = SampledLoop::new(
        nominal,
        qa,
        velocity_filter_gain(velocity_filter_hz, ts),
        ts,
    )?;
    Ok(sampled.dominant_eigenvalue(&sampled.closed_loop(kp, kd))?.1)
}

/// The plant of the sampled loop: $\Phi$ and $\Gamma$ of the linearised nominal robot.
struct SampledLoop {
    n: usize,
    ts: f64,
    beta: f64,
    phi: DMatrix<f64>,
    gamma: DMatrix<f64>,
}

impl SampledLoop {
    fn new(nominal: &Robot, qa: &[f64], beta: f64, ts: f64) -> Result<Self> {
        let n = nominal.n_joints();
        // the Coulomb slope f_c α at rest is no damping to count on (module docs)
        let joints: Vec<JointParams> = nominal
            .joints()
            .iter()
            .map(|j| JointParams {
                coulomb_friction: 0.0,
                ..*j
            })
            .collect();
        let robot = nominal.with_joints(joints)?;
        let mut d = robot.new_data();
        let (nx, nu) = (4 * n, n);
        let mut x = vec![0.0; nx];
        let mut u = vec![0.0; nu];
        robot.static_equilibrium(&mut d, qa, &mut x, &mut u)?;
        let mut xdot = vec![0.0; nx];
        let mut a = DMatrix::zeros(nx, nx);
        let mut fw = DMatrix::zeros(nx, 2 * n);
        robot.dynamics_jacobians(&mut d, &x, &u, None, &mut xdot, &mut a, Some(&mut fw))?;
        check_finite("∂f/∂w", fw.as_slice())?;
        // exp([[A, B], [0, 0]] Ts) = [[Φ, Γ], [0, I]]
        let mut m = DMatrix::zeros(nx + nu, nx + nu);
        m.view_mut((0, 0), (nx, nx)).copy_from(&(a * ts));
        // ∂f/∂u is the motor-torque half of ∂f/∂w
        m.view_mut((0, nx), (nx, nu))
            .copy_from(&(fw.columns(n, n) * ts));
        let e = m.exp();
        check_finite("the sampled plant e^{A Ts}", e.as_slice())?;
        Ok(Self {
            n,
            ts,
            beta,
            phi: e.view((0, 0), (nx, nx)).into_owned(),
            gamma: e.view((0, nx), (nx, nu)).into_owned(),
        })
    }

    /// $A_{cl}$ on $\xi = (x, p, v)$ (module docs), 6N × 6N.
    fn closed_loop(&self, kp: &[f64], kd: &[f64]) -> DMatrix<f64> {
        let n = self.n;
        let nx = 4 * n;
        let size = nx + 2 * n;
        let (cp, cv) = (nx, nx + n); // columns of p and v in ξ
                                     // v_{k+1} = (β/Ts) C x - (β/Ts) p + (1 - β) v, as a row block V (N × 6N)
        let g = self.beta / self.ts;
        let mut v_row = DMatrix::zeros(n, size);
        for i in 0..n {
            v_row[(i, n + i)] = g;
            v_row[(i, cp + i)] = -g;
            v_row[(i, cv + i)] = 1.0 - self.beta;
        }
        // u = -Kp C x - Kd V
        let mut u_row = DMatrix::zeros(n, size);
        for i in 0..n {
            for c in 0..size {
                u_row[(i, c)] = -kd[i] * v_row[(i, c)];
            }
            u_row[(i, n + i)] -= kp[i];
        }
        let mut a_cl = DMatrix::zeros(size, size);
        a_cl.view_mut((0, 0), (nx, nx)).copy_from(&self.phi);
        let gu = &self.gamma * &u_row;
        let mut top = a_cl.rows_mut(0, nx);
        top += gu;
        for i in 0..n {
            a_cl[(cp + i, n + i)] = 1.0;
        }
        a_cl.rows_mut(cv, n).copy_from(&v_row);
        a_cl
    }

    /// The eigenvalue of largest modulus of `a_cl` and that modulus.
    fn dominant_eigenvalue(&self, a_cl: &DMatrix<f64>) -> Result<(Complex<f64>, f64)> {
        check_finite("the sampled closed loop", a_cl.as_slice())?;
        let schur = nalgebra::Schur::try_new(a_cl.clone(), f64::EPSILON, 100_000).ok_or(
            Error::InvalidSetting {
                name: "controller gains",
                reason: "the eigenvalues of the sampled closed loop did not converge".into(),
            },
        )?;
        let mu = schur
            .complex_eigenvalues()
            .iter()
            .copied()
            .max_by(|a, b| a.norm().total_cmp(&b.norm()))
            .unwrap_or_default();
        Ok((mu, mu.norm()))
    }

    /// The largest $s \le 1$ (to $10^{-6}$) with the gains $(s^2K_p, sK_d)$ stable, by
    /// bisection from the largest stable $2^{-k}$; 0 if none down to $2^{-40}$ is.
    fn stable_gain_scale(&self, kp: &[f64], kd: &[f64]) -> Result<f64> {
        let stable = |s: f64| -> Result<bool> {
            let kp: Vec<f64> = kp.iter().map(|k| k * s * s).collect();
            let kd: Vec<f64> = kd.iter().map(|k| k * s).collect();
            let rho = self.dominant_eigenvalue(&self.closed_loop(&kp, &kd))?.1;
            Ok(rho <= 1.0 + STABILITY_TOLERANCE)
        };
        let (mut lo, mut hi) = (0.5, 1.0);
        while !stable(lo)? {
            hi = lo;
            lo *= 0.5;
            if lo < 2f64.powi(-40) {
                return Ok(0.0);
            }
        }
        while hi - lo > 1e-6 * lo {
            let mid = 0.5 * (lo + hi);
            if stable(mid)? {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(lo)
    }
}

/// The joint (from 1) whose motor angle leads the eigenvector of `a_cl` for `mu`, by
/// inverse iteration with a shift just off `mu`.
fn dominant_joint(a_cl: &DMatrix<f64>, mu: Complex<f64>, n: usize) -> usize {
    let size = a_cl.nrows();
    let shift = mu + Complex::new(1e-9 * mu.norm().max(1.0), 0.0);
    let mut m: DMatrix<Complex<f64>> = a_cl.map(|v| Complex::new(v, 0.0));
    for i in 0..size {
        m[(i, i)] -= shift;
    }
    let lu = m.lu();
    let mut v = DVector::from_element(size, Complex::new(1.0, 0.0));
    for _ in 0..3 {
        match lu.solve(&v) {
            Some(w) if w.iter().all(|c| c.re.is_finite() && c.im.is_finite()) => {
                let norm = w.norm();
                if norm == 0.0 {
                    break;
                }
                v = w.unscale(norm);
            }
            _ => break,
        }
    }
    (0..n)
        .max_by(|&a, &b| v[n + a].norm().total_cmp(&v[n + b].norm()))
        .map_or(1, |i| i + 1)
}
