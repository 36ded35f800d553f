//! Grey-box identification of a robot's physical parameters from its own logs, by the
//! prediction-error method: maximum likelihood on the innovations of the EKF.
//!
//! For parameters $\theta$ (any subset of the joints' $k_1$, $k_3$, $d$, $f_v$, $f_c$,
//! $J_m$, the links' masses and centres of mass, the accelerometer's bias, position and
//! orientation and the gyro's bias and orientation, [`PhysicalParameter`]) the
//! EKF-RK4 with the torque noise $B(x)$ of (4.2) runs over each log $(u_k, z_k)$ with the
//! robot $\theta$ describes; its innovations $\nu_k$ and their covariances $S_k$ give the
//! Gaussian log-likelihood
//! $$\ell(\theta) = \sum_k \ell_k(\theta),\qquad
//!   \ell_k = -\tfrac12\left(\log\det 2\pi S_k + \nu_k^\top S_k^{-1}\nu_k\right),$$
//! which needs no ground truth of the tool, only what the robot logs: motor encoders,
//! motor torques and the IMU. $\hat\theta = \arg\max \ell$ is found by the tuner's bounded
//! SQP with a seeded multi-start ([`crate::minimize_with`]) over $\varphi = \log\theta$
//! for the positive parameters (bounds a factor [`IdentifySettings::bound_factor`]
//! either side of the nominal value) and $\varphi = \theta$ for the signed ones (biases,
//! sensor offsets and rotations, centres of mass). Its steps are the prediction-error method's
//! Gauss–Newton steps ([`Curvature`]): with the whitened innovations
//! $e_k = L_k^{-1}\nu_k$ ($S_k = L_kL_k^\top$), the gradient of $-\ell/M$ and the matrix
//! $F/M$, $F = \sum_k (\partial e_k/\partial\varphi)^\top(\partial e_k/\partial\varphi)$, by
//! central differences, 2P filter runs in parallel per iteration. ($F$ is the
//! Gauss–Newton matrix of the whitened innovations: to first order in $\nu$ it is the
//! prediction-error method's $\sum_k \psi_k^\top S_k^{-1}\psi_k$, the differences also
//! carrying how $L_k^{-1}$ moves, and it leaves out how $\log\det S_k$ bends, which the
//! physical parameters barely move. Unlike the outer product of the scores it stays a
//! good curvature far from the optimum.)
//!
//! **Accuracy.** $F$ is, to first order, the Fisher information of the prediction-error
//! method, $\sum_k \psi_k^\top S_k^{-1}\psi_k$ with $\psi_k = \partial\nu_k/\partial\varphi$;
//! $\mathrm{cov}\,\hat\varphi \approx F^{-1}$ at $\hat\varphi$, and the standard error
//! of each $\hat\theta_i$ follows through $d\theta/d\varphi$. A parameter whose standard error
//! exceeds [`IdentifySettings::max_relative_std`] of its value (or of its search range,
//! for a signed one), or whose direction the
//! logs do not excite at all) is reported as not identifiable, by name.

use crate::error::{Error, Result};
use crate::optim::multistart::{minimize_with, MultiStartSettings, OptimResult};
use crate::optim::sqp::Curvature;
use crate::optim::{Bounds, ProgressFn};
use ekf::Estimator;
use flexrobot::estimation::{
    DefaultNoise, FilterKind, NoiseForm, PriorSettings, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, Robot, Scheme};
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

pub use flexrobot::physical::{PhysicalParameter, Quantity};

/// How far a signed quantity is searched either side of its nominal value.
fn signed_bound(q: Quantity, s: &IdentifySettings) -> f64 {
    match q {
        Quantity::AccelerometerOffset
        | Quantity::CenterOfMassX
        | Quantity::CenterOfMassY
        | Quantity::CenterOfMassZ => s.offset_bound,
        Quantity::AccelerometerRotation | Quantity::GyroRotation => s.rotation_bound,
        Quantity::GyroBias => s.gyro_bias_bound,
        _ => s.bias_bound,
    }
}

/// One log of the robot: inputs $u$ (M × N) and measurements $z$ (M × $n_z$, NaN where
/// not measured), row-major, at the sample time of [`IdentifySettings::ts`].
#[derive(Clone, Debug, PartialEq)]
pub struct IdentifyLog {
    /// Motor torques, M × N.
    pub u: Vec<f64>,
    /// Encoders, accelerometer (and gyro), M × $n_z$.
    pub z: Vec<f64>,
}

/// Settings of [`identify`].
#[derive(Clone, Debug)]
pub struct IdentifySettings {
    /// Sample time $T_s$ of the logs (s).
    pub ts: f64,
    /// The filter's torque noise $Q_v$ and measurement noise $R$; `None`: the robot
    /// description's levels ([`DefaultNoise::for_robot`] of the nominal robot).
    pub noise: Option<(DMatrix<f64>, DMatrix<f64>)>,
    /// Positive parameters are searched within `[θ₀ / f, θ₀ f]` of the nominal θ₀ [2.0].
    pub bound_factor: f64,
    /// Biases are searched within ± this (m/s²) of the nominal [0.5].
    pub bias_bound: f64,
    /// Gyro biases are searched within ± this (rad/s) [0.05].
    pub gyro_bias_bound: f64,
    /// Sensor offsets and links' centres of mass are searched within ± this (m) of the
    /// nominal [0.05].
    pub offset_bound: f64,
    /// Sensor rotation-vector components are searched within ± this (rad) [0.05].
    pub rotation_bound: f64,
    /// Central-difference step of the score in $\varphi$ (log or bias units) [1e-4].
    pub score_step: f64,
    /// A parameter with a standard error above this fraction of its value (of its
    /// search range's half-width, for a signed one) is not identifiable from these logs
    /// [0.5].
    pub max_relative_std: f64,
    /// The multi-start SQP (its budget, starts and seed) [no samples, one start: from
    /// the nominal values].
    pub optimiser: MultiStartSettings,
    /// Noise levels estimated after the physical parameters, in the same likelihood
    /// ([`NoiseGroup`]; empty: none, the filter keeps `noise`).
    pub noise_groups: Vec<NoiseGroup>,
}

/// A group of the filter's noise standard deviations that [`identify`] can scale by one
/// factor $s$ (its variances by $s^2$), after the physical parameters: the torque noise
/// $Q_v$ on the arm or motor side, the measurement noise $R$ of the encoders, the
/// accelerometer or the gyro.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NoiseGroup {
    /// $v_a$, the first N rows of $Q_v$.
    ArmTorque,
    /// $v_m$, the last N rows of $Q_v$.
    MotorTorque,
    /// The encoders' rows of $R$.
    Encoder,
    /// The accelerometer's rows of $R$.
    Accelerometer,
    /// The gyro's rows of $R$.
    Gyro,
}

impl NoiseGroup {
    /// Every group, in the order of the docs.
    pub const ALL: [NoiseGroup; 5] = [
        NoiseGroup::ArmTorque,
        NoiseGroup::MotorTorque,
        NoiseGroup::Encoder,
        NoiseGroup::Accelerometer,
        NoiseGroup::Gyro,
    ];

    /// Its name: `"arm_torque"`, `"motor_torque"`, `"encoder"`, `"accelerometer"`,
    /// `"gyro"`.
    pub fn key(self) -> &'static str {
        match self {
            NoiseGroup::ArmTorque => "arm_torque",
            NoiseGroup::MotorTorque => "motor_torque",
            NoiseGroup::Encoder => "encoder",
            NoiseGroup::Accelerometer => "accelerometer",
            NoiseGroup::Gyro => "gyro",
        }
    }

    /// The group called `name` (see [`NoiseGroup::key`]).
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|g| g.key() == name.trim().to_ascii_lowercase())
            .ok_or_else(|| Error::InvalidSetting {
                name: "noise group",
                reason: format!(
                    "{name:?}: expected one of {}",
                    Self::ALL.map(|g| g.key()).join(", ")
                ),
            })
    }

    /// Its rows: of $Q_v$ (`true`) or of $R$ (`false`), and which.
    fn rows(self, robot: &Robot) -> (bool, std::ops::Range<usize>) {
        let (n, na, nz) = (
            robot.n_joints(),
            robot.sensors().n_accelerometer(),
            robot.n_measurement(),
        );
        match self {
            NoiseGroup::ArmTorque => (true, 0..n),
            NoiseGroup::MotorTorque => (true, n..2 * n),
            NoiseGroup::Encoder => (false, 0..n),
            NoiseGroup::Accelerometer => (false, n..n + na),
            NoiseGroup::Gyro => (false, n + na..nz),
        }
    }
}

/// Check `groups` for `robot` before any search: each once, and rows it has.
fn check_noise_groups(robot: &Robot, groups: &[NoiseGroup]) -> Result<()> {
    for (k, g) in groups.iter().enumerate() {
        if groups[..k].contains(g) {
            return Err(Error::InvalidSetting {
                name: "noise group",
                reason: format!("{} is given twice", g.key()),
            });
        }
        if g.rows(robot).1.is_empty() {
            return Err(Error::InvalidSetting {
                name: "noise group",
                reason: format!("{}: the robot has no such rows (no gyro)", g.key()),
            });
        }
    }
    Ok(())
}

/// The noise levels [`identify`] estimated ([`IdentifySettings::noise_groups`]).
#[derive(Clone, Debug)]
pub struct NoiseEstimate {
    /// The groups, in order.
    pub groups: Vec<NoiseGroup>,
    /// The factor $\hat s$ on each group's standard deviations.
    pub scale: Vec<f64>,
    /// Standard errors of $\hat s$ (from the outer product of the per-sample scores).
    pub std_error: Vec<f64>,
    /// The filter's $Q_v$ and $R$ with the factors applied.
    pub qv: DMatrix<f64>,
    /// See `qv`.
    pub r: DMatrix<f64>,
    /// $\ell$ after the noise stage (the physical parameters at their estimates).
    pub log_likelihood: f64,
    /// The noise stage's optimiser record.
    pub optimisation: OptimResult,
}

impl Default for IdentifySettings {
    fn default() -> Self {
        // from the nominal robot alone: samples of the whole box would also scatter the
        // coordinates the logs cannot move (an unmeasured sensor axis), and the
        // Gauss–Newton steps converge from the nominal in a few iterations
        let optimiser = MultiStartSettings {
            n_samples: 0,
            n_starts: 1,
            max_evals: 400,
            ..MultiStartSettings::default()
        };
        Self {
            ts: 5e-4,
            noise: None,
            bound_factor: 2.0,
            bias_bound: 0.5,
            gyro_bias_bound: 0.05,
            offset_bound: 0.05,
            rotation_bound: 0.05,
            score_step: 1e-4,
            max_relative_std: 0.5,
            optimiser,
            noise_groups: Vec::new(),
        }
    }
}

/// What [`identify`] found.
#[derive(Clone, Debug)]
pub struct IdentifyResult {
    /// The parameters, in order.
    pub parameters: Vec<PhysicalParameter>,
    /// Their nominal values (the robot given).
    pub nominal: Vec<f64>,
    /// Their estimates $\hat\theta$.
    pub estimate: Vec<f64>,
    /// Standard errors of $\hat\theta$ from the Fisher information (NaN for a parameter
    /// the logs carry no information on).
    pub std_error: Vec<f64>,
    /// Correlations of $\hat\varphi$ (the identification coordinates), P × P.
    pub correlation: DMatrix<f64>,
    /// The parameters these logs do not determine (see the module docs), by name.
    pub not_identifiable: Vec<String>,
    /// $\ell(\hat\theta)$, summed over the logs.
    pub log_likelihood: f64,
    /// $\ell$ at the nominal parameters.
    pub initial_log_likelihood: f64,
    /// The optimiser's record (its `history` is of $-\ell$ per sample, best first).
    pub optimisation: OptimResult,
    /// The robot with the estimates.
    pub robot: Robot,
    /// The noise levels, if [`IdentifySettings::noise_groups`] asked for them.
    pub noise: Option<NoiseEstimate>,
}

/// The identification problem: the nominal robot, the logs and how they are filtered.
struct Problem<'a> {
    nominal: &'a Robot,
    logs: &'a [IdentifyLog],
    params: &'a [PhysicalParameter],
    disc: Discretization,
    qv: DMatrix<f64>,
    r: DMatrix<f64>,
    samples: usize,
}

impl Problem<'_> {
    /// θ from the identification coordinates φ.
    fn theta(&self, phi: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(phi)
            .map(|(p, &v)| if p.quantity.is_positive() { v.exp() } else { v })
            .collect()
    }

    fn robot(&self, phi: &[f64]) -> Result<Robot> {
        let mut robot = self.nominal.clone();
        for (p, v) in self.params.iter().zip(self.theta(phi)) {
            robot = p.apply(&robot, v)?;
        }
        Ok(robot)
    }

    /// The filter's run over every log at `phi`: $\ell_k$ of every sample in order, and
    /// the whitened innovations $e_k = L_k^{-1}\nu_k$ ($S_k = L_kL_k^\top$ over the rows
    /// measured; 0 on the others), M × $n_z$ row-major.
    fn run(&self, phi: &[f64]) -> Result<Run> {
        let robot = self.robot(phi)?;
        let filter = RobotFilter::new(
            &robot,
            RobotFilterSettings {
                kind: FilterKind::Ekf { joseph: true },
                discretization: self.disc,
                noise: NoiseForm::Torque(self.qv.clone()),
                r: self.r.clone(),
                bias_walk: None,
                estimate: None,
            },
        )?;
        let (nu, nz) = (robot.n_input(), robot.n_measurement());
        let mut out = Run {
            l: Vec::with_capacity(self.samples),
            e: Vec::with_capacity(self.samples * nz),
        };
        let mut ws = filter.new_workspace();
        let mut l = DMatrix::zeros(nz, nz);
        let mut rows = Vec::with_capacity(nz);
        for log in self.logs {
            let mut est = PriorSettings::default().prior(&robot, &log.z, 0)?;
            for (k, (u, z)) in log
                .u
                .chunks_exact(nu)
                .zip(log.z.chunks_exact(nz))
                .enumerate()
            {
                let info = filter
                    .update(&mut est, &mut ws, z, u)
                    .map_err(|e| diverged(e, k))?;
                out.l.push(info.log_likelihood);
                rows.clear();
                rows.extend((0..nz).filter(|&i| z[i].is_finite()));
                let (y, sk) = (filter.innovation(&ws), filter.innovation_covariance(&ws));
                let m = rows.len();
                let mut lm = l.view_mut((0, 0), (m, m));
                for (a, &i) in rows.iter().enumerate() {
                    for (b, &j) in rows.iter().enumerate() {
                        lm[(a, b)] = sk[(i, j)];
                    }
                }
                let start = out.e.len();
                out.e.resize(start + nz, 0.0);
                let chol = lm
                    .clone_owned()
                    .cholesky()
                    .ok_or_else(|| Error::InvalidSetting {
                        name: "identification",
                        reason: format!(
                            "the innovation covariance at sample {k} is not positive definite"
                        ),
                    })?;
                let w = chol
                    .l()
                    .solve_lower_triangular(&nalgebra::DVector::from_iterator(
                        m,
                        rows.iter().map(|&i| y[i]),
                    ))
                    .expect("a Cholesky factor has a nonzero diagonal");
                for (a, &i) in rows.iter().enumerate() {
                    out.e[start + i] = w[a];
                }
                filter
                    .predict(&mut est, &mut ws, u)
                    .map_err(|e| diverged(e, k))?;
            }
        }
        Ok(out)
    }

    /// The scores $g_k = \partial\ell_k/\partial\varphi$ and the whitened innovations'
    /// sensitivities $\partial e_k/\partial\varphi$ by central differences of step `h`,
    /// one row per coordinate (of M, and of M × $n_z$), the 2P runs in parallel.
    fn sensitivities(&self, phi: &[f64], h: f64) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
        let diff = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        (0..phi.len())
            .into_par_iter()
            .map(|i| -> Result<_> {
                let (mut up, mut down) = (phi.to_vec(), phi.to_vec());
                up[i] += h;
                down[i] -= h;
                let (a, b) = (self.run(&up)?, self.run(&down)?);
                Ok((diff(&a.l, &b.l), diff(&a.e, &b.e)))
            })
            .collect()
    }

    /// The objective's gradient $-\sum_k g_k/M$ and its Gauss–Newton matrix
    /// $\sum_k (\partial e_k/\partial\varphi)^\top(\partial e_k/\partial\varphi)/M$ (the
    /// prediction-error method's, $\sum_k \psi_k S_k^{-1}\psi_k^\top$; it leaves out how
    /// $\log\det S_k$ bends) at `phi`, for the SQP's steps (`None` where a run fails).
    fn curvature(&self, phi: &[f64], h: f64) -> Option<(Vec<f64>, DMatrix<f64>)> {
        let sens = self.sensitivities(phi, h).ok()?;
        let m = self.samples as f64;
        let f = gauss_newton(&sens) / m;
        // a coordinate the innovations do not depend on (an unmeasured sensor axis) has
        // no curvature; its gradient (rounding of the log-determinant's differences)
        // would move it without meaning, so it stays where it is
        let fmax = f.diagonal().amax();
        let grad = sens
            .iter()
            .enumerate()
            .map(|(i, (g, _))| {
                if f[(i, i)] <= NO_INFORMATION * fmax {
                    0.0
                } else {
                    -g.iter().sum::<f64>() / m
                }
            })
            .collect();
        Some((grad, f))
    }

    /// $-\ell/M$ (M samples in all), $+\infty$ where the filter fails.
    fn objective(&self, phi: &[f64]) -> f64 {
        match self.run(phi) {
            Ok(r) => {
                let s: f64 = -r.l.iter().sum::<f64>() / self.samples as f64;
                if s.is_finite() {
                    s
                } else {
                    f64::INFINITY
                }
            }
            Err(_) => f64::INFINITY,
        }
    }
}

/// The problem, its starting point φ₀ (the nominal values) and its search box, after
/// checking the logs, parameters and settings.
fn setup<'a>(
    nominal: &'a Robot, logs: &'a [IdentifyLog], params: &'a [PhysicalParameter],
    settings: &IdentifySettings,
) -> Result<(Problem<'a>, Vec<f64>, Bounds)> {
    if logs.is_empty() {
        return Err(Error::EmptyData {
            what: "identification logs",
        });
    }
    if params.is_empty() {
        return Err(Error::EmptyData {
            what: "identification parameters",
        });
    }
    let (nu, nz) = (nominal.n_input(), nominal.n_measurement());
    let mut samples = 0;
    for (k, log) in logs.iter().enumerate() {
        let m = log.u.len() / nu.max(1);
        if m == 0 || log.u.len() != m * nu || log.z.len() != m * nz {
            return Err(Error::LengthMismatch {
                what: format!("log {k} (u M × {nu}, z M × {nz})"),
                expected: format!("u of a multiple of {nu} and z of M × {nz} entries"),
                got: format!("{} and {}", log.u.len(), log.z.len()),
            });
        }
        samples += m;
    }
    for (name, v, ok) in [
        (
            "bound_factor",
            settings.bound_factor,
            settings.bound_factor > 1.0,
        ),
        ("bias_bound", settings.bias_bound, settings.bias_bound > 0.0),
        (
            "offset_bound",
            settings.offset_bound,
            settings.offset_bound > 0.0,
        ),
        (
            "rotation_bound",
            settings.rotation_bound,
            settings.rotation_bound > 0.0,
        ),
        ("score_step", settings.score_step, settings.score_step > 0.0),
        (
            "max_relative_std",
            settings.max_relative_std,
            settings.max_relative_std > 0.0,
        ),
    ] {
        if !(v.is_finite() && ok) {
            return Err(Error::InvalidSetting {
                name,
                reason: format!("{v} is out of range (bound_factor > 1, the others > 0)"),
            });
        }
    }
    let (qv, r) = match &settings.noise {
        Some((qv, r)) => (qv.clone(), r.clone()),
        None => {
            let d = DefaultNoise::for_robot(nominal, settings.ts)?;
            (d.qv, d.r)
        }
    };
    let problem = Problem {
        nominal,
        logs,
        params,
        disc: Discretization::new(Scheme::Rk4, settings.ts, 1)?,
        qv,
        r,
        samples,
    };
    let nominal_values: Vec<f64> = params.iter().map(|p| p.value(nominal)).collect();
    let mut phi0 = Vec::with_capacity(params.len());
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for (p, &v) in params.iter().zip(&nominal_values) {
        if p.quantity.is_positive() {
            if v.is_nan() || v <= 0.0 {
                return Err(Error::InvalidSetting {
                    name: "identification parameter",
                    reason: format!(
                        "{p} is {v} in the nominal robot; a positive parameter needs a \
                         positive nominal value to search around"
                    ),
                });
            }
            let c = v.ln();
            phi0.push(c);
            lo.push(c - settings.bound_factor.ln());
            hi.push(c + settings.bound_factor.ln());
        } else {
            phi0.push(v);
            let b = signed_bound(p.quantity, settings);
            lo.push(v - b);
            hi.push(v + b);
        }
    }
    Ok((problem, phi0, Bounds::new(lo, hi)?))
}

/// Standard errors and what is not identifiable at φ, from the Fisher information there.
struct Accuracy {
    fisher: DMatrix<f64>,
    std_error: Vec<f64>,
    correlation: DMatrix<f64>,
    not_identifiable: Vec<String>,
}

impl Problem<'_> {
    fn accuracy(&self, phi: &[f64], settings: &IdentifySettings) -> Result<Accuracy> {
        let fisher = gauss_newton(&self.sensitivities(phi, settings.score_step)?);
        let (cov_phi, correlation) = covariance_and_correlation(&fisher);
        let theta = self.theta(phi);
        let mut std_error = Vec::with_capacity(phi.len());
        let mut not_identifiable = Vec::new();
        for (i, p) in self.params.iter().enumerate() {
            // (f64::max would turn a NaN variance into 0)
            let s_phi = match &cov_phi {
                Some(c) if !c[(i, i)].is_nan() => c[(i, i)].max(0.0).sqrt(),
                _ => f64::NAN,
            };
            let (s, relative) = if p.quantity.is_positive() {
                (theta[i] * s_phi, s_phi)
            } else {
                (s_phi, s_phi / signed_bound(p.quantity, settings))
            };
            std_error.push(s);
            // NaN (a singular F) counts as not identifiable
            if relative.is_nan() || relative > settings.max_relative_std {
                not_identifiable.push(p.to_string());
            }
        }
        Ok(Accuracy {
            fisher,
            std_error,
            correlation,
            not_identifiable,
        })
    }
}

/// How well `logs` determine `params` at the nominal robot, before identifying them: the
/// experiment's design figure.
#[derive(Clone, Debug)]
pub struct Information {
    /// The parameters, in order.
    pub parameters: Vec<PhysicalParameter>,
    /// The prediction-error Fisher information in the identification coordinates
    /// ($\log\theta$, or $\theta$ for signed parameters), P × P.
    pub fisher: DMatrix<f64>,
    /// Condition number of the Fisher information scaled to a unit diagonal (its
    /// correlation form; ∞ if a parameter carries no information): how nearly the logs
    /// confuse some combination of the parameters.
    pub condition: f64,
    /// The standard errors identification would have at the nominal values (θ units).
    pub std_error: Vec<f64>,
    /// The parameters these logs would not determine, by name.
    pub not_identifiable: Vec<String>,
}

/// The [`Information`] of `logs` about `params` at `nominal`: one filter run per
/// parameter and direction, no search. A log of the nominal robot along a candidate
/// trajectory tells how well an experiment along it would identify them.
///
/// # Errors
/// As [`identify`] for the logs, parameters and settings.
pub fn information(
    nominal: &Robot, logs: &[IdentifyLog], params: &[PhysicalParameter],
    settings: &IdentifySettings,
) -> Result<Information> {
    let (problem, phi0, _) = setup(nominal, logs, params, settings)?;
    let a = problem.accuracy(&phi0, settings)?;
    let d = a.fisher.diagonal();
    let condition = if a.fisher.iter().all(|v| v.is_finite()) && d.iter().all(|&v| v > 0.0) {
        let scaled = DMatrix::from_fn(d.len(), d.len(), |i, j| {
            a.fisher[(i, j)] / (d[i] * d[j]).sqrt()
        });
        let e = scaled.symmetric_eigen().eigenvalues;
        let (lo, hi) = (e.min(), e.max());
        if lo > 0.0 {
            hi / lo
        } else {
            f64::INFINITY
        }
    } else {
        f64::INFINITY
    };
    Ok(Information {
        parameters: params.to_vec(),
        fisher: a.fisher,
        condition,
        std_error: a.std_error,
        not_identifiable: a.not_identifiable,
    })
}

/// Identify `params` of `nominal` from `logs` (see the module docs). The nominal values
/// start the search (with the multi-start's samples); `progress` is called after each
/// evaluation; setting `cancel` stops at the best point so far, which is then analysed
/// as a converged one would be.
///
/// # Errors
/// Empty logs or parameters, logs of the wrong shape, bad settings, a nominal robot the
/// filter fails on, and an estimate at which the filter fails.
pub fn identify(
    nominal: &Robot, logs: &[IdentifyLog], params: &[PhysicalParameter],
    settings: &IdentifySettings, progress: Option<ProgressFn<'_>>, cancel: Option<&AtomicBool>,
) -> Result<IdentifyResult> {
    let (problem, phi0, bounds) = setup(nominal, logs, params, settings)?;
    check_noise_groups(nominal, &settings.noise_groups)?;
    let nominal_values: Vec<f64> = params.iter().map(|p| p.value(nominal)).collect();
    let samples = problem.samples;
    let initial = problem.objective(&phi0);
    if !initial.is_finite() {
        // say why, from the filter's own error
        problem.run(&phi0)?;
    }
    let f = |phi: &[f64]| problem.objective(phi);
    let h = settings.score_step;
    let model = |phi: &[f64]| problem.curvature(phi, h);
    let curvature = Curvature {
        model: &model,
        cost: 2 * params.len(),
    };
    // the budget is the whole search's: a local run may use all of it
    let mut optimiser = settings.optimiser;
    optimiser.local.max_evals = optimiser.max_evals;
    let optimisation = minimize_with(
        &f,
        Some(&curvature),
        &bounds,
        &[phi0],
        &optimiser,
        progress,
        cancel,
    )?;
    let phi = optimisation.x.clone();
    let robot = problem.robot(&phi)?;
    let estimate = problem.theta(&phi);
    let a = problem.accuracy(&phi, settings)?;
    let noise = if settings.noise_groups.is_empty()
        || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    {
        None
    } else {
        Some(problem.noise_stage(&phi, settings, progress, cancel)?)
    };
    Ok(IdentifyResult {
        parameters: params.to_vec(),
        nominal: nominal_values,
        estimate,
        std_error: a.std_error,
        correlation: a.correlation,
        not_identifiable: a.not_identifiable,
        log_likelihood: -optimisation.f * samples as f64,
        initial_log_likelihood: -initial * samples as f64,
        optimisation,
        robot,
        noise,
    })
}

impl Problem<'_> {
    /// The same problem with the filter's noise standard deviations of `groups` scaled by
    /// $e^{\psi_g}$ (their variances, and covariances with other rows, accordingly).
    fn with_noise(&self, groups: &[NoiseGroup], psi: &[f64]) -> Problem<'_> {
        let (mut sv, mut sr) = (vec![1.0; self.qv.nrows()], vec![1.0; self.r.nrows()]);
        for (g, &p) in groups.iter().zip(psi) {
            let (of_qv, rows) = g.rows(self.nominal);
            for i in rows {
                if of_qv {
                    sv[i] = p.exp();
                } else {
                    sr[i] = p.exp();
                }
            }
        }
        let scaled = |m: &DMatrix<f64>, s: &[f64]| {
            DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * s[i] * s[j])
        };
        Problem {
            nominal: self.nominal,
            logs: self.logs,
            params: self.params,
            disc: self.disc,
            qv: scaled(&self.qv, &sv),
            r: scaled(&self.r, &sr),
            samples: self.samples,
        }
    }

    /// The scores $g_k = \partial\ell_k/\partial\psi$ of the noise factors at ψ by central
    /// differences (2G runs in parallel): the gradient of $-\ell/M$ and the outer product
    /// of the scores $\sum_k g_kg_k^\top/M$ (BHHH), the Fisher information of the noise
    /// levels (the Gauss–Newton matrix of the whitened innovations leaves out how
    /// $\log\det S_k$ bends, which is all a noise level moves).
    fn noise_scores(
        &self, phi: &[f64], groups: &[NoiseGroup], psi: &[f64], h: f64,
    ) -> Result<(Vec<f64>, DMatrix<f64>)> {
        let scores: Vec<Vec<f64>> = (0..psi.len())
            .into_par_iter()
            .map(|i| -> Result<Vec<f64>> {
                let (mut up, mut down) = (psi.to_vec(), psi.to_vec());
                up[i] += h;
                down[i] -= h;
                let a = self.with_noise(groups, &up).run(phi)?;
                let b = self.with_noise(groups, &down).run(phi)?;
                Ok(a.l
                    .iter()
                    .zip(&b.l)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect())
            })
            .collect::<Result<_>>()?;
        let g = psi.len();
        let m = self.samples as f64;
        let grad = scores.iter().map(|s| -s.iter().sum::<f64>() / m).collect();
        let f = DMatrix::from_fn(g, g, |i, j| {
            scores[i]
                .iter()
                .zip(&scores[j])
                .map(|(a, b)| a * b)
                .sum::<f64>()
        });
        Ok((grad, f))
    }

    /// The noise stage: the factors $\psi = \ln s$ of [`IdentifySettings::noise_groups`]
    /// that maximise the same likelihood with the physical parameters at φ, within a
    /// factor 10 either side of the robot description's levels.
    fn noise_stage(
        &self, phi: &[f64], settings: &IdentifySettings, progress: Option<ProgressFn<'_>>,
        cancel: Option<&AtomicBool>,
    ) -> Result<NoiseEstimate> {
        let groups = &settings.noise_groups;
        let h = settings.score_step;
        let f = |psi: &[f64]| self.with_noise(groups, psi).objective(phi);
        let model = |psi: &[f64]| {
            self.noise_scores(phi, groups, psi, h)
                .ok()
                .map(|(g, f)| (g, f / self.samples as f64))
        };
        let curvature = Curvature {
            model: &model,
            cost: 2 * groups.len(),
        };
        let bounds = Bounds::new(
            vec![-(10f64.ln()); groups.len()],
            vec![10f64.ln(); groups.len()],
        )?;
        let mut optimiser = settings.optimiser;
        optimiser.local.max_evals = optimiser.max_evals;
        let optimisation = minimize_with(
            &f,
            Some(&curvature),
            &bounds,
            &[vec![0.0; groups.len()]],
            &optimiser,
            progress,
            cancel,
        )?;
        let psi = optimisation.x.clone();
        let (_, fisher) = self.noise_scores(phi, groups, &psi, h)?;
        let (cov, _) = covariance_and_correlation(&fisher);
        let scale: Vec<f64> = psi.iter().map(|p| p.exp()).collect();
        let std_error = (0..groups.len())
            .map(|i| match &cov {
                Some(c) if !c[(i, i)].is_nan() => scale[i] * c[(i, i)].max(0.0).sqrt(),
                _ => f64::NAN,
            })
            .collect();
        let best = self.with_noise(groups, &psi);
        Ok(NoiseEstimate {
            groups: groups.clone(),
            scale,
            std_error,
            qv: best.qv,
            r: best.r,
            log_likelihood: -optimisation.f * self.samples as f64,
            optimisation,
        })
    }
}

/// A diagonal entry of the Fisher information below this fraction of the largest is no
/// information: the finite differences' rounding, not a sensitivity (an unmeasured
/// sensor axis, or a second-order effect at exactly zero).
const NO_INFORMATION: f64 = 1e-14;

/// $\sum_k (\partial e_k/\partial\varphi)^\top(\partial e_k/\partial\varphi)$ from
/// [`Problem::sensitivities`]: the Fisher information of the prediction-error method.
fn gauss_newton(sens: &[(Vec<f64>, Vec<f64>)]) -> DMatrix<f64> {
    let n = sens.len();
    DMatrix::from_fn(n, n, |i, j| {
        sens[i].1.iter().zip(&sens[j].1).map(|(a, b)| a * b).sum()
    })
}

/// One run of the filter over the logs: per-sample log-likelihoods and whitened
/// innovations.
struct Run {
    l: Vec<f64>,
    e: Vec<f64>,
}

/// A filter error at sample `k` as the filter's own error (a divergence names k).
fn diverged(e: ekf::Error, k: usize) -> Error {
    match e {
        ekf::Error::Diverged { .. } => Error::Ekf(e),
        other => Error::Ekf(ekf::Error::Diverged {
            step: k,
            source: Box::new(other),
        }),
    }
}

/// $F^{-1}$ and the correlation matrix from the Fisher information `f`, by its
/// eigen-decomposition: an eigenvalue below $10^{-14}\lambda_{\max}$ (a direction the logs
/// do not excite) is raised to that floor, so the parameters along it get huge variances
/// and are named not identifiable, rather than an inverse failing for all. A coordinate
/// with no information (below [`NO_INFORMATION`] of the largest diagonal) gets NaN, as do
/// its correlations.
fn covariance_and_correlation(f: &DMatrix<f64>) -> (Option<DMatrix<f64>>, DMatrix<f64>) {
    let n = f.nrows();
    if !f.iter().all(|v| v.is_finite()) {
        return (None, DMatrix::from_element(n, n, f64::NAN));
    }
    let eig = f.clone().symmetric_eigen();
    let floor = 1e-14 * eig.eigenvalues.max().max(f64::MIN_POSITIVE);
    let inv = eig.eigenvalues.map(|l| 1.0 / l.max(floor));
    let mut cov = &eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose();
    let fmax = f.diagonal().amax();
    for i in 0..n {
        if f[(i, i)] <= NO_INFORMATION * fmax {
            cov.row_mut(i).fill(f64::NAN);
            cov.column_mut(i).fill(f64::NAN);
        }
    }
    let corr = DMatrix::from_fn(n, n, |i, j| {
        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt()
    });
    (Some(cov), corr)
}
