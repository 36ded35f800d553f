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

mod noise;
mod problem;

use crate::error::Result;
use crate::optim::multistart::{minimize_with, MultiStartSettings, OptimResult};
use crate::optim::sqp::Curvature;
use crate::optim::ProgressFn;
use flexrobot::Robot;
use nalgebra::DMatrix;
use std::sync::atomic::AtomicBool;

use noise::check_noise_groups;
pub use noise::{NoiseEstimate, NoiseGroup};
use problem::{covariance_and_correlation, setup};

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
    /// RK4 sub-steps per sample of the filter's model (≥ 1): more, where the
    /// discretisation's error at $T_s$ would bias the most precisely determined
    /// parameters beyond their standard errors.
    pub substeps: usize,
    /// The filter's torque noise $Q_v$ and measurement noise $R$; `None`: the robot
    /// description's levels ([`DefaultNoise::for_robot`] of the nominal robot).
    ///
    /// [`DefaultNoise::for_robot`]: flexrobot::estimation::DefaultNoise::for_robot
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
    /// After the search, estimate how far the filter's discretisation moves $\hat\theta$
    /// ([`IdentifyResult::discretisation_shift`]: one Gauss–Newton step of the
    /// likelihood with twice the sub-steps, 2P runs at twice the cost) [true].
    pub check_discretisation: bool,
    /// Lag $L$ (samples) of the scores' long-run covariance behind
    /// [`IdentifyResult::robust_std_error`]; `None`: Newey & West's (1994) pilot rule
    /// $\lfloor 4 (M/100)^{2/9}\rfloor$ (11 for 6 s at 2 kHz), short beside the
    /// innovations' correlation time near a flexible mode when the noise model is far
    /// off: set it to a mode's period or more there [None].
    pub score_lag: Option<usize>,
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
            substeps: 1,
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
            check_discretisation: true,
            score_lag: None,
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
    /// Standard errors of $\hat\theta$ that hold when the filter's model is not exactly
    /// the truth: the sandwich $F^{-1}JF^{-1}$ with $J$ the scores' long-run covariance
    /// (Bartlett weights, lag [`IdentifySettings::score_lag`]). When the model is right,
    /// about `std_error`: $F$ (Gauss–Newton) leaves out how $\log\det S_k$ bends, which
    /// the scores carry, so a parameter that moves $S_k$ much (a noise level) reads
    /// somewhat larger here.
    pub robust_std_error: Vec<f64>,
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
    /// With [`IdentifySettings::check_discretisation`], how far each estimate would move,
    /// in its standard errors, were the filter's model integrated with twice the
    /// sub-steps: $\delta = -F_2^{-1} (g_2 - g_1)$ at $\hat\varphi$ ($g_2$, $F_2$ the
    /// gradient and Gauss–Newton matrix of $-\ell/M$ with $2\times$ the sub-steps, $g_1$
    /// the gradient with the search's own, which a converged search leaves ≈ 0), divided
    /// by $\sigma(\hat\varphi_i)$. RK4's global error is $O(h^4)$, so the exact model's
    /// estimate lies about $\hat\theta + \tfrac{16}{15}\delta$ (Richardson): a shift of
    /// $+s\sigma$ says the present estimate is about $s\sigma$ below it. NaN for a
    /// parameter with no information, or where a run (or the finer discretisation
    /// itself) failed; empty when not checked (or after Ctrl-C).
    pub discretisation_shift: Vec<f64>,
    /// The parameters whose estimate the discretisation moves by more than one standard
    /// error ($|\delta_i| > \sigma_i$): identify again with more
    /// [`IdentifySettings::substeps`], by name.
    pub discretisation_biased: Vec<String>,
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
    let a = problem.accuracy(&phi0, settings, false)?;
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
    let nominal_values = params
        .iter()
        .map(|p| p.value(nominal))
        .collect::<flexrobot::Result<Vec<f64>>>()?;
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
    let a = problem.accuracy(&phi, settings, true)?;
    let cancelled = || cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed));
    let noise = if settings.noise_groups.is_empty() || cancelled() {
        None
    } else {
        Some(problem.noise_stage(&phi, settings, progress, cancel)?)
    };
    let discretisation_shift = if settings.check_discretisation && !cancelled() {
        discretisation_shift(nominal, logs, params, settings, &phi, &a)?
    } else {
        Vec::new()
    };
    let discretisation_biased = params
        .iter()
        .zip(&discretisation_shift)
        .filter(|(_, s)| s.abs() > 1.0)
        .map(|(p, _)| p.to_string())
        .collect();
    Ok(IdentifyResult {
        parameters: params.to_vec(),
        nominal: nominal_values,
        estimate,
        std_error: a.std_error,
        robust_std_error: a.robust_std_error,
        correlation: a.correlation,
        not_identifiable: a.not_identifiable,
        log_likelihood: -optimisation.f * samples as f64,
        initial_log_likelihood: -initial * samples as f64,
        optimisation,
        robot,
        noise,
        discretisation_shift,
        discretisation_biased,
    })
}

/// [`IdentifyResult::discretisation_shift`] at `phi` (the estimate), `a` its accuracy
/// (Fisher information and gradient).
fn discretisation_shift(
    nominal: &Robot, logs: &[IdentifyLog], params: &[PhysicalParameter],
    settings: &IdentifySettings, phi: &[f64], a: &problem::Accuracy,
) -> Result<Vec<f64>> {
    let fine = IdentifySettings {
        substeps: 2 * settings.substeps,
        ..settings.clone()
    };
    let n = phi.len();
    // a discretisation the settings' checks refuse (too many sub-steps) is not measured
    let Ok((problem, _, _)) = setup(nominal, logs, params, &fine) else {
        return Ok(vec![f64::NAN; n]);
    };
    let Some((grad, f)) = problem.curvature(phi, settings.score_step) else {
        return Ok(vec![f64::NAN; n]);
    };
    let (Some(step_inverse), _) = covariance_and_correlation(&f) else {
        return Ok(vec![f64::NAN; n]);
    };
    let (cov, _) = covariance_and_correlation(&a.fisher);
    // the search's own gradient is subtracted (both are of −ℓ/M)
    let grad: Vec<f64> = grad
        .iter()
        .zip(&a.gradient)
        .map(|(g2, g1)| g2 - g1)
        .collect();
    Ok((0..n)
        .map(|i| {
            // coordinates with no information have NaN rows and a zero gradient
            let delta: f64 = (0..n)
                .filter(|&j| !step_inverse[(i, j)].is_nan())
                .map(|j| -step_inverse[(i, j)] * grad[j])
                .sum();
            let sigma = cov.as_ref().map_or(f64::NAN, |c| c[(i, i)].sqrt());
            if step_inverse[(i, i)].is_nan() {
                f64::NAN
            } else {
                delta / sigma
            }
        })
        .collect())
}
