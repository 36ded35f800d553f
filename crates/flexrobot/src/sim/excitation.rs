//! Excitation trajectories for identification: multisine joint references within joint
//! and torque limits, for any robot (the random rest-to-rest moves of
//! [`super::joint_path::random_moves`] are the planar robot's other choice).
//!
//! Joint $i$ follows
//! $$q_i(t) = c_i + s\,w(t)\,\frac{A_i}{\hat m_i}\sum_{k\in K_i} \sin(2\pi k f_0 t + \varphi_{ik}),$$
//! a sum of harmonics $K_i$ of the base frequency $f_0$: harmonic $k = 1 \ldots n_h N$
//! goes to joint $(k-1) \bmod N$, so no two joints share a frequency and their effects
//! on the logs stay apart; the phases $\varphi_{ik}$ are Schroeder's,
//! $\varphi_{ik} = -\pi k(k-1)/n_h$ over the joint's own harmonics, which keep the
//! crest factor low, plus a seeded random offset per joint; $\hat m_i$ is the sum's
//! largest magnitude over the periods, so $A_i$ is the joint's amplitude. The window
//! $w(t)$ rises over `ramp` seconds with the quintic $10\tau^3 - 15\tau^4 + 6\tau^5$ and
//! falls the same way, so the robot starts and ends at rest at $c$ with $\dot q$ and
//! $\ddot q$ continuous; $\dot q$ and $\ddot q$ are exact derivatives of $q$.
//!
//! Limits: the centre ± amplitude must lie inside the joint limits (an error names the
//! joint otherwise); if the largest joint rate or the torque the reference needs exceeds
//! its limit, every amplitude is scaled by one factor $s \le 1$ until it does not (the
//! factor is reported). The torque is the rigid inverse dynamics
//! $M_a(q)\ddot q + C\dot q + G(q)$ plus the motor's inertia and friction at
//! $q_m \approx q$: $J_mr^2\ddot q + f_v\dot q + f_c\tanh(c\,\dot q)$, the arm-side
//! motor torque of a stiff gear.

use super::joint_path::JointTrajectory;
use super::simulate::{Reference, Series};
use crate::error::{Error, Result};
use crate::robot::Robot;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The multisine's shape: where it is centred, how far and how fast it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct MultisineSettings {
    /// Centre pose $c$ (rad, N): where the robot starts, oscillates about and ends.
    pub center: Vec<f64>,
    /// Amplitude $A_i$ of each joint (rad, N, ≥ 0), before any scaling to the limits.
    pub amplitude: Vec<f64>,
    /// Base frequency $f_0$ (Hz): the period of the excitation is $1/f_0$.
    pub base_frequency: f64,
    /// Harmonics per joint $n_h$ (≥ 1): joint $i$ gets $i+1, i+1+N, \ldots$ times $f_0$.
    pub harmonics_per_joint: usize,
    /// Periods $1/f_0$ of full excitation (≥ 1), between the ramps.
    pub periods: usize,
    /// Duration of the rise and of the fall of the window (s, > 0).
    pub ramp: f64,
    /// Sample time $T_s$ (s).
    pub ts: f64,
    /// Seed of the phase offsets.
    pub seed: u64,
}

/// Limits the excitation must respect, per joint (`None`: not limited).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct JointLimits {
    /// $(q_{min}, q_{max})$ per joint (rad).
    pub position: Option<Vec<(f64, f64)>>,
    /// $|\dot q|$ limit per joint (rad/s).
    pub velocity: Option<Vec<f64>>,
    /// Arm-side motor torque limit per joint (Nm).
    pub torque: Option<Vec<f64>>,
}

/// A multisine excitation: the reference to simulate or run, and what it needed.
#[derive(Clone, Debug, PartialEq)]
pub struct Excitation {
    /// The joint reference and the tool positions along it.
    pub reference: Reference,
    /// The factor $s$ the amplitudes were scaled by to meet the limits (1: none).
    pub scale: f64,
    /// The largest $|\dot q_i|$ (rad/s) per joint.
    pub peak_velocity: Vec<f64>,
    /// The largest torque the reference needs per joint (Nm).
    pub peak_torque: Vec<f64>,
}

fn invalid(name: &'static str, reason: String) -> Error {
    Error::InvalidSetting { name, reason }
}

impl MultisineSettings {
    fn validate(&self, n: usize) -> Result<()> {
        for (what, v) in [("center", &self.center), ("amplitude", &self.amplitude)] {
            if v.len() != n {
                return Err(Error::DimensionMismatch {
                    what: if what == "center" {
                        "multisine center"
                    } else {
                        "multisine amplitude"
                    },
                    expected: format!("{n} entries (one per joint)"),
                    got: format!("{} entries", v.len()),
                });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(invalid(
                    "multisine",
                    format!("{what} of joint {} is not finite", i + 1),
                ));
            }
        }
        if let Some(i) = self.amplitude.iter().position(|&a| a < 0.0) {
            return Err(invalid(
                "multisine amplitude",
                format!("joint {} has a negative amplitude", i + 1),
            ));
        }
        let positive = |x: f64| x.is_finite() && x > 0.0;
        if !positive(self.base_frequency) || !positive(self.ramp) || !positive(self.ts) {
            return Err(invalid(
                "multisine",
                format!(
                    "base_frequency ({}), ramp ({}) and ts ({}) must be finite and > 0",
                    self.base_frequency, self.ramp, self.ts
                ),
            ));
        }
        if self.harmonics_per_joint == 0 || self.periods == 0 {
            return Err(invalid(
                "multisine",
                format!(
                    "harmonics_per_joint ({}) and periods ({}) must be >= 1",
                    self.harmonics_per_joint, self.periods
                ),
            ));
        }
        let duration = self.periods as f64 / self.base_frequency + 2.0 * self.ramp;
        super::checked_samples(
            "multisine",
            (duration / self.ts).round() + 1.0,
            duration,
            self.ts,
        )?;
        let top = self.harmonics_per_joint as f64 * n as f64 * self.base_frequency;
        if top > 0.25 / self.ts {
            return Err(invalid(
                "multisine",
                format!(
                    "its highest harmonic {top} Hz is above a quarter of the sample rate {} Hz",
                    1.0 / self.ts
                ),
            ));
        }
        Ok(())
    }
}

/// The quintic window rising from 0 to 1 over `[0, ramp]` and falling over the last
/// `ramp` of `total` seconds, with its first and second derivatives.
fn window(t: f64, ramp: f64, total: f64) -> (f64, f64, f64) {
    let rise = |s: f64| -> (f64, f64, f64) {
        let tau = (s / ramp).clamp(0.0, 1.0);
        if tau <= 0.0 || tau >= 1.0 {
            return (if tau >= 1.0 { 1.0 } else { 0.0 }, 0.0, 0.0);
        }
        let (t2, t3) = (tau * tau, tau * tau * tau);
        (
            10.0 * t3 - 15.0 * t3 * tau + 6.0 * t3 * t2,
            (30.0 * t2 - 60.0 * t3 + 30.0 * t2 * t2) / ramp,
            (60.0 * tau - 180.0 * t2 + 120.0 * t3) / (ramp * ramp),
        )
    };
    if t < total / 2.0 {
        rise(t)
    } else {
        let (w, dw, ddw) = rise(total - t);
        (w, -dw, ddw)
    }
}

/// The multisine reference of `robot` for `settings` within `limits` (see the module
/// docs): errors name a centre ± amplitude outside the joint limits, a limit that is not
/// positive, and settings out of range.
pub fn multisine(
    robot: &Robot, settings: &MultisineSettings, limits: &JointLimits,
) -> Result<Excitation> {
    let n = robot.n_joints();
    settings.validate(n)?;
    let s = settings;
    if let Some(p) = &limits.position {
        if p.len() != n {
            return Err(Error::DimensionMismatch {
                what: "position limits",
                expected: format!("{n} (lower, upper) pairs"),
                got: format!("{} pairs", p.len()),
            });
        }
        for (i, &(lo, hi)) in p.iter().enumerate() {
            let (c, a) = (s.center[i], s.amplitude[i]);
            if !(c - a >= lo && c + a <= hi) {
                return Err(invalid(
                    "multisine amplitude",
                    format!(
                        "joint {}: center {c:.4} ± amplitude {a:.4} rad leaves its limits [{lo:.4}, {hi:.4}] rad",
                        i + 1
                    ),
                ));
            }
        }
    }
    for (what, l) in [
        ("velocity limits", &limits.velocity),
        ("torque limits", &limits.torque),
    ] {
        if let Some(l) = l {
            if l.len() != n {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: format!("{n} entries (one per joint)"),
                    got: format!("{} entries", l.len()),
                });
            }
            if let Some(i) = l.iter().position(|&v| !(v.is_finite() && v > 0.0)) {
                return Err(invalid(
                    "joint limits",
                    format!(
                        "the {what} of joint {} must be finite and > 0, got {}",
                        i + 1,
                        l[i]
                    ),
                ));
            }
        }
    }

    // the unit-amplitude signal: per joint its harmonics, Schroeder phases plus an offset
    let nh = s.harmonics_per_joint;
    let mut rng = ChaCha8Rng::seed_from_u64(s.seed);
    let omega0 = 2.0 * PI * s.base_frequency;
    let harmonics: Vec<Vec<(f64, f64)>> = (0..n)
        .map(|i| {
            let offset: f64 = rng.random_range(0.0..2.0 * PI);
            (1..=nh)
                .map(|j| {
                    let k = (i + 1 + (j - 1) * n) as f64;
                    let schroeder = -PI * (j * (j - 1)) as f64 / nh as f64;
                    (k * omega0, schroeder + offset)
                })
                .collect()
        })
        .collect();
    let excite = s.periods as f64 / s.base_frequency;
    let total = excite + 2.0 * s.ramp;
    let m = (total / s.ts).round() as usize + 1;
    let t: Vec<f64> = (0..m).map(|k| k as f64 * s.ts).collect();
    // sum, and its first two derivatives, of joint i's sines at time t
    let sines = |i: usize, t: f64| -> (f64, f64, f64) {
        harmonics[i]
            .iter()
            .fold((0.0, 0.0, 0.0), |(a, b, c), &(w, ph)| {
                let (sn, cs) = (w * t + ph).sin_cos();
                (a + sn, b + w * cs, c - w * w * sn)
            })
    };
    let peak: Vec<f64> = (0..n)
        .map(|i| {
            t.iter()
                .map(|&tk| sines(i, tk).0.abs())
                .fold(0.0, f64::max)
                .max(1e-300)
        })
        .collect();
    let build = |scale: f64| -> JointTrajectory {
        let mut j = JointTrajectory {
            n_joints: n,
            q: vec![0.0; m * n],
            qd: vec![0.0; m * n],
            qdd: vec![0.0; m * n],
        };
        for (k, &tk) in t.iter().enumerate() {
            let (w, dw, ddw) = window(tk, s.ramp, total);
            for i in 0..n {
                let g = scale * s.amplitude[i] / peak[i];
                let (y, dy, ddy) = sines(i, tk);
                j.q[k * n + i] = s.center[i] + g * w * y;
                j.qd[k * n + i] = g * (dw * y + w * dy);
                j.qdd[k * n + i] = g * (ddw * y + 2.0 * dw * dy + w * ddy);
            }
        }
        j
    };
    // the largest joint rates and torques of a reference
    let mut arm = robot.arm().new_data();
    let mut tau = vec![0.0; n];
    let mut peaks = |j: &JointTrajectory| -> (Vec<f64>, Vec<f64>) {
        let (mut v, mut u) = (vec![0.0f64; n], vec![0.0f64; n]);
        for k in 0..m {
            let r = k * n..(k + 1) * n;
            let (q, qd, qdd) = (&j.q[r.clone()], &j.qd[r.clone()], &j.qdd[r]);
            robot.arm().inverse_dynamics(&mut arm, q, qd, qdd, &mut tau);
            for i in 0..n {
                let p = &robot.joints()[i];
                let motor = p.arm_side_motor_inertia() * qdd[i]
                    + p.viscous_friction * qd[i]
                    + p.coulomb_friction * (p.coulomb_smoothing * qd[i]).tanh();
                v[i] = v[i].max(qd[i].abs());
                u[i] = u[i].max((tau[i] + motor).abs());
            }
        }
        (v, u)
    };
    let over = |v: &[f64], u: &[f64]| -> f64 {
        let mut worst = 0.0f64;
        if let Some(l) = &limits.velocity {
            worst = v.iter().zip(l).map(|(a, b)| a / b).fold(worst, f64::max);
        }
        if let Some(l) = &limits.torque {
            worst = u.iter().zip(l).map(|(a, b)| a / b).fold(worst, f64::max);
        }
        worst
    };
    let mut scale = 1.0;
    let mut joint = build(scale);
    let (mut v, mut u) = peaks(&joint);
    if over(&v, &u) > 1.0 {
        // the rates scale with s; the torques nearly (gravity does not): bisect on s
        if let Some(l) = &limits.torque {
            let (_, u0) = peaks(&build(0.0));
            if let Some(i) = (0..n).find(|&i| u0[i] >= l[i]) {
                return Err(invalid(
                    "torque limits",
                    format!(
                        "joint {} needs {:.1} Nm to hold the centre pose, above its limit {:.1} Nm",
                        i + 1,
                        u0[i],
                        l[i]
                    ),
                ));
            }
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..40 {
            let mid = 0.5 * (lo + hi);
            let (vm, um) = peaks(&build(mid));
            if over(&vm, &um) > 1.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        scale = lo;
        joint = build(scale);
        (v, u) = peaks(&joint);
    }
    // the tool along it
    let nt = robot.n_task();
    let mut rd = robot.new_data();
    let mut p = vec![0.0; m * nt];
    for k in 0..m {
        robot.tool_position(
            &mut rd,
            &joint.q[k * n..(k + 1) * n],
            &mut p[k * nt..(k + 1) * nt],
        )?;
    }
    let description = format!(
        "multisine excitation: {} harmonics per joint of {} Hz (joint i at (i + kN)·f0), {} periods between {} s ramps, \
         amplitudes {:?} rad scaled by {:.3} to the limits, seed {}; {} samples",
        nh, s.base_frequency, s.periods, s.ramp, s.amplitude, scale, s.seed, m
    );
    Ok(Excitation {
        reference: Reference {
            ts: s.ts,
            t,
            joint,
            p_ref: Series {
                rows: m,
                cols: nt,
                data: p,
            },
            description,
        },
        scale,
        peak_velocity: v,
        peak_torque: u,
    })
}

/// A centre pose for an excitation of `robot`: the first pose of its reference path
/// ([`Reference::default_for`]), well inside its workspace.
pub fn default_center(robot: &Robot) -> Result<Vec<f64>> {
    let r = Reference::default_for(robot, 5e-4)?;
    Ok(r.joint.q[..robot.n_joints()].to_vec())
}
