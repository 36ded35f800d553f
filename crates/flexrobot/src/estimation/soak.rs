//! Long runs: does a filter stay numerically sound and statistically consistent over
//! millions of steps?
//!
//! [`soak`] runs a [`RobotFilter`] against a truth that is exactly its own model: the robot
//! discretised as the filter discretises it ([`RobotFilter`]'s
//! [`Discretization`](crate::Discretization)), driven by the motor-side PD + feedforward
//! controller of the simulator ([`crate::sim::Controller`], from the measured encoders)
//! along the robot's reference path over and over (the path is closed and at rest at its
//! ends), with torque disturbances $w_k \sim \mathcal N(0, Q_v)$ and sensor noise $v_k \sim
//! \mathcal N(0, R)$ of the filter's own covariances. Since model and truth agree, the NEES
//! $(x_k - \hat x_{k|k})^\top P_{k|k}^{-1}(x_k - \hat x_{k|k})$ is, up to linearisation,
//! $\chi^2$ with $n_x$ degrees of freedom. At every step it checks:
//!
//! - $P_{k|k}$ finite, symmetric (to $10^{-9}$ of its largest entry, the filters'
//!   own tolerance) and positive definite (its Cholesky factor exists): the first step
//!   that is not is reported with the reason;
//! - the NEES: its long-run mean (which $n_x$ should be), the means of the two halves of
//!   the run (a drift of consistency would part them), and the range of its means over
//!   windows of [`SoakSettings::window`] steps, with the batch-means standard error of
//!   the long-run mean (the NEES of successive steps is correlated over the filter's time
//!   constants, so the band of an average of independent χ² samples,
//!   [`ekf::consistency::average_chi2_interval`], is far too narrow for a window; the
//!   spread of the window means is the honest one);
//! - the step time (update + predict), averaged over the first and the last tenth of
//!   the run: a drift would show as their ratio.
//!
//! Nothing allocates per step.

use super::defaults::PriorSettings;
use super::filter::{NoiseForm, RobotFilter};
use crate::sim::{Controller, ControllerSettings, Reference};
use crate::{DiscreteRobot, Result};
use ekf::linalg::cholesky_in_place;
use ekf::{Estimator, Gaussian};
use nalgebra::DMatrix;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use std::time::Instant;

/// How long and how finely a [`soak`] runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoakSettings {
    /// Steps.
    pub steps: usize,
    /// Steps per NEES window (≥ 10, and at most a third of `steps`).
    pub window: usize,
    /// Seed of the disturbances and the sensor noise.
    pub seed: u64,
}

impl Default for SoakSettings {
    fn default() -> Self {
        Self {
            steps: 1_000_000,
            window: 1000,
            seed: 1,
        }
    }
}

/// What a [`soak`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct SoakReport {
    /// Steps run (fewer than asked if a step failed).
    pub steps: usize,
    /// The first step whose covariance was not finite, symmetric and positive definite,
    /// or at which the filter failed, with the reason; `None`: sound throughout.
    pub failure: Option<(usize, String)>,
    /// Mean NEES over all steps after the first window (the prior's transient).
    pub nees_mean: f64,
    /// Its batch-means standard error: the standard deviation of the window means over
    /// the square root of their number.
    pub nees_std_error: f64,
    /// Mean NEES of the first and of the second half of the windows.
    pub nees_halves: (f64, f64),
    /// Degrees of freedom $n_x$.
    pub dof: usize,
    /// Smallest and largest window mean (after the first window).
    pub window_range: (f64, f64),
    /// Largest $|P - P^\top|$ relative to $\max|P|$ seen.
    pub max_asymmetry: f64,
    /// Mean step time (s) over the first and the last tenth of the steps.
    pub step_time: (f64, f64),
}

/// Run `filter` against its own model for `settings.steps` steps (see the module docs).
///
/// # Errors
/// A filter with additive noise (the truth needs $Q_v$), a robot without a reference
/// path, invalid settings. A failure during the run is not an error: it is the
/// report's [`SoakReport::failure`].
pub fn soak(filter: &RobotFilter, settings: &SoakSettings) -> Result<SoakReport> {
    let invalid = |reason: String| crate::Error::InvalidSetting {
        name: "soak",
        reason,
    };
    let robot = filter.robot().clone();
    let given = filter.settings();
    let qv = match &given.noise {
        NoiseForm::Torque(qv) => qv.clone(),
        NoiseForm::Additive(_) => {
            return Err(invalid(
                "the truth is driven by torque noise: give the filter the noise B(x) Qv B(x)ᵀ"
                    .into(),
            ))
        }
    };
    if !filter.parameters().is_empty() {
        return Err(invalid(
            "a filter with parameter states has no true state to compare with".into(),
        ));
    }
    // three windows at least: the first is the prior's transient, and the standard
    // error of the NEES mean needs two window means after it (steps < 3·window written
    // so that it cannot overflow)
    if settings.window < 10 || settings.steps / 3 < settings.window {
        return Err(invalid(format!(
            "window {} must be ≥ 10 and steps {} at least three windows",
            settings.window, settings.steps
        )));
    }
    let (n, nx, nz, nr) = (robot.n_joints(), filter.nx(), filter.nz(), robot.n_state());
    let ts = given.discretization.ts;
    let reference = Reference::default_for(&robot, ts)?;
    let m = reference.joint.len();
    let mut ctrl = Controller::new(&robot, &reference.joint, ts, &ControllerSettings::default())?;
    let truth = DiscreteRobot::new(robot.clone(), given.discretization)?;
    let mut td = truth.new_data();
    let mut rd = robot.new_data();
    let (lq, lr) = (cholesky_factor(&qv), cholesky_factor(&given.r));
    let mut rng = ChaCha8Rng::seed_from_u64(settings.seed);

    // the truth starts at the reference's first pose at rest, the filter from its prior
    let (mut x, mut x_next, mut u) = (vec![0.0; nr], vec![0.0; nr], vec![0.0; n]);
    robot.static_equilibrium(&mut rd, &reference.joint.q[..n], &mut x, &mut u)?;
    let (mut w, mut e_w) = (vec![0.0; qv.nrows()], vec![0.0; qv.nrows()]);
    let (mut v, mut e_v, mut z) = (vec![0.0; nz], vec![0.0; nz], vec![0.0; nz]);
    let mut qm = vec![0.0; n];
    robot.measurement(&mut rd, &x, &u, &mut z)?;
    let mut est: Gaussian = filter.default_prior(&PriorSettings::default(), &z)?;
    let mut ws = filter.new_workspace();
    let mut chol = DMatrix::zeros(nx, nx);
    let mut err = vec![0.0; nx];

    let mut report = SoakReport {
        steps: 0,
        failure: None,
        nees_mean: f64::NAN,
        nees_std_error: f64::NAN,
        nees_halves: (f64::NAN, f64::NAN),
        dof: nx,
        window_range: (f64::INFINITY, f64::NEG_INFINITY),
        max_asymmetry: 0.0,
        step_time: (0.0, 0.0),
    };
    let tenth = (settings.steps / 10).max(1);
    let (mut window_sum, mut total, mut counted) = (0.0, 0.0, 0usize);
    // the window means after the first window, preallocated
    let mut means = Vec::with_capacity(settings.steps / settings.window);
    let (mut t_first, mut t_last) = (0.0, 0.0);
    for k in 0..settings.steps {
        // the encoders, the controller from them, then the whole measurement at (x, u)
        gaussian(&mut rng, &lr, &mut e_v, &mut v);
        for i in 0..n {
            qm[i] = x[n + i] + v[i];
        }
        if let Err(e) = ctrl
            .update(k % m, &qm, &mut u)
            .and_then(|()| robot.measurement(&mut rd, &x, &u, &mut z))
        {
            report.failure = Some((k, format!("the truth's controller or sensors: {e}")));
            break;
        }
        for (zi, vi) in z.iter_mut().zip(&v) {
            *zi += vi;
        }
        let t0 = Instant::now();
        if let Err(e) = filter.update(&mut est, &mut ws, &z, &u) {
            report.failure = Some((k, e.to_string()));
            break;
        }
        let t_update = t0.elapsed().as_secs_f64();
        if let Some(reason) = unsound(&est.p, &mut chol, &mut report.max_asymmetry) {
            report.failure = Some((k, reason));
            break;
        }
        // NEES through the Cholesky factor L of P: |L⁻¹(x − x̂)|²; the truth has no
        // sensor bias, so a bias state's true value is 0
        for i in 0..nx {
            err[i] = if i < nr { x[i] } else { 0.0 } - est.x[i];
        }
        let nees = forward_substitution_norm(&chol, &mut err);
        if k >= settings.window {
            total += nees;
            counted += 1;
        }
        window_sum += nees;
        if (k + 1) % settings.window == 0 {
            let mean = window_sum / settings.window as f64;
            window_sum = 0.0;
            if k >= 2 * settings.window - 1 {
                means.push(mean);
                report.window_range.0 = report.window_range.0.min(mean);
                report.window_range.1 = report.window_range.1.max(mean);
            }
        }
        let t1 = Instant::now();
        if let Err(e) = filter.predict(&mut est, &mut ws, &u) {
            report.failure = Some((k, e.to_string()));
            break;
        }
        let dt = t_update + t1.elapsed().as_secs_f64();
        if k < tenth {
            t_first += dt;
        } else if k >= settings.steps - tenth {
            t_last += dt;
        }
        gaussian(&mut rng, &lq, &mut e_w, &mut w);
        if let Err(e) = truth.step(&mut td, &x, &u, Some(&w), &mut x_next) {
            report.failure = Some((k, format!("the truth's step: {e}")));
            break;
        }
        std::mem::swap(&mut x, &mut x_next);
        report.steps = k + 1;
    }
    report.nees_mean = total / counted.max(1) as f64;
    let w = means.len();
    if w >= 2 {
        let mean = means.iter().sum::<f64>() / w as f64;
        let var = means.iter().map(|m| (m - mean).powi(2)).sum::<f64>() / (w - 1) as f64;
        report.nees_std_error = (var / w as f64).sqrt();
        let half = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        report.nees_halves = (half(&means[..w / 2]), half(&means[w / 2..]));
    }
    report.step_time = (t_first / tenth as f64, t_last / tenth as f64);
    Ok(report)
}

/// `out` = L e with `e` standard normal draws (a sample of N(0, L Lᵀ)).
fn gaussian(rng: &mut ChaCha8Rng, l: &DMatrix<f64>, e: &mut [f64], out: &mut [f64]) {
    for x in e.iter_mut() {
        *x = StandardNormal.sample(rng);
    }
    for (i, o) in out.iter_mut().enumerate() {
        *o = (0..=i).map(|j| l[(i, j)] * e[j]).sum();
    }
}

/// Why `p` is not a sound covariance (non-finite, asymmetric beyond 10⁻⁹ of its largest
/// entry, or without a Cholesky factor), else `None` with its factor in `chol` and the
/// largest relative asymmetry so far in `max_asymmetry`.
fn unsound(p: &DMatrix<f64>, chol: &mut DMatrix<f64>, max_asymmetry: &mut f64) -> Option<String> {
    if let Some(i) = p.iter().position(|v| !v.is_finite()) {
        return Some(format!("P has a non-finite entry (index {i})"));
    }
    let n = p.nrows();
    let scale = p.amax().max(f64::MIN_POSITIVE);
    let mut asym = 0.0f64;
    for j in 0..n {
        for i in 0..j {
            asym = asym.max((p[(i, j)] - p[(j, i)]).abs());
        }
    }
    *max_asymmetry = max_asymmetry.max(asym / scale);
    if asym > 1e-9 * scale {
        return Some(format!(
            "P is not symmetric: |P − Pᵀ| = {asym:e} of max {scale:e}"
        ));
    }
    chol.copy_from(p);
    match cholesky_in_place(chol) {
        Ok(()) => None,
        Err(pivot) => Some(format!(
            "P is not positive definite (Cholesky pivot {pivot})"
        )),
    }
}

/// $|L^{-1}e|^2$ for the lower-triangular `l`, overwriting `e` with $L^{-1}e$.
fn forward_substitution_norm(l: &DMatrix<f64>, e: &mut [f64]) -> f64 {
    let n = e.len();
    for i in 0..n {
        let mut s = e[i];
        for j in 0..i {
            s -= l[(i, j)] * e[j];
        }
        e[i] = s / l[(i, i)];
    }
    e.iter().map(|v| v * v).sum()
}

/// The lower Cholesky factor of a covariance (zero rows where a variance is zero).
fn cholesky_factor(c: &DMatrix<f64>) -> DMatrix<f64> {
    let mut l = c.clone();
    match cholesky_in_place(&mut l) {
        Ok(()) => l,
        // a semi-definite noise (a zero variance): its square roots on the diagonal
        Err(_) => DMatrix::from_fn(c.nrows(), c.ncols(), |i, j| {
            if i == j {
                c[(i, i)].max(0.0).sqrt()
            } else {
                0.0
            }
        }),
    }
}
