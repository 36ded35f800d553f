//! The time-varying ALS: autocovariance least squares along the trajectory of an EKF,
//! for any model of the `ekf` crate (a robot, or a linear system).
//!
//! An EKF with deliberately wrong covariances $\gamma Q_{v0}$, $\gamma R_0$ ($\gamma$ =
//! `guess`) runs over the log. Linearised along its trajectory — $A_k, G_k = \partial F/\partial x,
//! \partial F/\partial w$ at $\hat x_{k|k}$, $C_k = \partial h/\partial x$ at
//! $\hat x_{k|k-1}$, $L_k$ the EKF's gain — its prediction error
//! $\varepsilon_k = x_k - \hat x_{k|k-1}$ has, with $\bar A_k = A_k(I - L_kC_k)$,
//! $$P_{k+1} = \bar A_kP_k\bar A_k^\top + G_kQ_vG_k^\top + A_kL_kRL_k^\top A_k^\top,$$
//! and the innovations $e_k$ have lagged products whose expectations are linear in
//! $\theta = (\mathrm{diag}\,Q_v, \mathrm{diag}\,R)$:
//! $$\mathrm E[e_ke_k^\top] = C_kP_kC_k^\top + R,\qquad
//! \mathrm E[e_{k+j}e_k^\top] = C_{k+j}\bar A_{k+j-1}\cdots\bar A_{k+1}(\bar A_kP_kC_k^\top - A_kL_kR)\quad(j \ge 1).$$
//! $P_k$ is propagated per unit $\theta_i$ from $P_0 = 0$ (the start is forgotten by the
//! burn-in). The products $e_{k+j}e_k^\top$ for every $k$ from `burn_in` to $M - N$ and
//! every lag $j < N$ are fitted to these expectations by least squares, with the rows
//! scaled by $1/\sigma$ of $R_0$ (entry $(a, b)$ by $(R_{0,aa}R_{0,bb})^{-1/2}$, so that
//! encoder and accelerometer residuals weigh alike) and the unknowns by
//! $s = (\mathrm{diag}\,Q_{v0}, \mathrm{diag}\,R_0)$, $\theta = s \odot \varphi$. The normal
//! equations $H\varphi = g$ are accumulated as the log is read — the filter, the unit
//! covariances and $N - 1$ open lag windows are all the state kept, so memory does not
//! grow with $M$. If the smallest eigenvalue of $H$ is at most `rank_tol` times the
//! largest the answer is [`Error::NotIdentifiable`]; otherwise
//! $\min_{\varphi \ge 0} \tfrac12\varphi^\top H\varphi - g^\top\varphi + \tfrac12\rho\,s_Q^\top\varphi_Q$
//! (Clarabel) with $\rho$ = `trace_penalty`.
//!
//! This is, operation for operation, the NumPy implementation that the Python package
//! had before (`flexrobot.als(form="time-varying")`), which now calls it.

mod normal_equations;
mod robot;

use crate::error::{check_finite, check_matrix, Error, Result};
use ekf::{
    Ekf, EkfSettings, Estimator, Gaussian, LinearizedMeasurementModel, LinearizedSystemModel,
    ProcessNoise,
};
use nalgebra::{DMatrix, DVector};
use normal_equations::{NormalEquations, Solution};
pub use robot::als_time_varying_robot;
use std::collections::VecDeque;

/// Settings of [`als_time_varying`] (defaults in brackets, those of the Python
/// package's `flexrobot.als`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlsTimeVaryingSettings {
    /// Lags $N \ge 1$ of the products $e_{k+j}e_k^\top$, $j < N$ \[15\].
    pub lags: usize,
    /// Samples before the first product: the filter's transient \[200\].
    pub burn_in: usize,
    /// $\gamma > 0$: the EKF runs with $\gamma Q_{v0}$, $\gamma R_0$ \[10\].
    pub guess: f64,
    /// $\rho \ge 0$ of the penalty on the scaled $Q_v$ \[0\].
    pub trace_penalty: f64,
    /// Eigenvalues of the scaled normal matrix $H$ at most `rank_tol` $\lambda_{max}$ count
    /// as zero [1e-12] (singular values of the scaled least-squares matrix below
    /// $10^{-6}\sigma_{max}$).
    pub rank_tol: f64,
}

impl Default for AlsTimeVaryingSettings {
    fn default() -> Self {
        Self {
            lags: 15,
            burn_in: 200,
            guess: 10.0,
            trace_penalty: 0.0,
            rank_tol: 1e-12,
        }
    }
}

impl AlsTimeVaryingSettings {
    /// Check every setting's range.
    pub fn validate(&self) -> Result<()> {
        let bad = |name: &'static str, reason: String| Err(Error::InvalidSetting { name, reason });
        if self.lags == 0 {
            return bad("lags", "need at least lag 0 (lags ≥ 1)".into());
        }
        if !(self.guess.is_finite() && self.guess > 0.0) {
            return bad(
                "guess",
                format!("must be finite and > 0, is {}", self.guess),
            );
        }
        if !(self.trace_penalty.is_finite() && self.trace_penalty >= 0.0) {
            let p = self.trace_penalty;
            return bad("trace_penalty", format!("must be finite and >= 0, is {p}"));
        }
        if !(self.rank_tol > 0.0 && self.rank_tol < 1.0) {
            let t = self.rank_tol;
            return bad("rank_tol", format!("must be in (0, 1), is {t}"));
        }
        Ok(())
    }
}

/// The estimate of [`als_time_varying`].
#[derive(Clone, Debug, PartialEq)]
pub struct AlsTimeVaryingResult {
    /// $Q_v$ (diagonal, $n_w × n_w$): the covariance of the model's noise inputs $w$.
    pub qv: DMatrix<f64>,
    /// $R$ (diagonal, $n_z × n_z$).
    pub r: DMatrix<f64>,
    /// The squared residual $\lVert M\varphi - d\rVert^2$ of the scaled least squares
    /// (products $d$ and their model $M\varphi$ with the rows scaled by $1/\sigma$ of $R_0$).
    pub residual: f64,
    /// Singular values of the scaled least-squares matrix, $\sqrt{\lambda(H)}$ (descending).
    pub singular_values: Vec<f64>,
    /// Start samples $k$ of the products: $M - N + 1 - $ `burn_in`.
    pub samples: usize,
}

/// The positive diagonal of a diagonal covariance, or which entry is not.
fn positive_diagonal(what: &'static str, m: &DMatrix<f64>, n: usize) -> Result<Vec<f64>> {
    check_matrix(what, m, n, n)?;
    for j in 0..n {
        for i in 0..n {
            let v = m[(i, j)];
            if (i == j && v <= 0.0) || (i != j && v != 0.0) {
                return Err(Error::InvalidSetting {
                    name: what,
                    reason: format!("must be diagonal with positive entries; ({i}, {j}) is {v}"),
                });
            }
        }
    }
    Ok(m.diagonal().iter().copied().collect())
}

/// A start sample $k$ whose lagged products are still being formed.
struct Window {
    start: usize,
    /// The scaled innovation $e_k / \sigma$.
    e: Vec<f64>,
    /// Per unit $\theta_i$: $\bar A_{k+j-1}\cdots\bar A_{k+1}(\bar A_kP_kC_k^\top - A_kL_kR)$ ($n_x × n_z$).
    z: Vec<DMatrix<f64>>,
}

/// The diagonal time-varying ALS (module docs) on the system `sys` and the measurement
/// `meas` from the inputs `u` ($M × n_u$, row-major), the measurements `z` ($M × n_z$,
/// every entry measured: a NaN is [`Error::NonFinite`]) and the EKF's `prior`
/// $\mathcal N(\hat x_{0|-1}, P_{0|-1})$, with the guess covariances `qv0` ($n_w × n_w$)
/// and `r0` ($n_z × n_z$), both diagonal and positive. $M$ must exceed
/// `burn_in + lags`. A filter failure at sample $k$ is [`ekf::Error::Diverged`] with $k$.
///
/// ```
/// use ekf::linear::{LinearMeasurement, LinearSystem};
/// use ekf::Gaussian;
/// use nalgebra::{dmatrix, DMatrix};
/// use tuner::tuning::als::{als_time_varying, AlsTimeVaryingSettings};
/// let sys = LinearSystem::new(dmatrix![0.9], DMatrix::zeros(1, 0), dmatrix![1.0])?;
/// let meas = LinearMeasurement::new(dmatrix![1.0], DMatrix::zeros(1, 0))?;
/// // a log of y = x + v, x⁺ = 0.9 x + w (a deterministic stand-in for the example)
/// let z: Vec<f64> = (0..2000).map(|k| ((k * 7919) % 1000) as f64 / 500.0 - 1.0).collect();
/// let prior = Gaussian::new(&[0.0], dmatrix![1.0])?;
/// let s = AlsTimeVaryingSettings { lags: 5, burn_in: 50, ..Default::default() };
/// let est = als_time_varying(&sys, &meas, &[], &z, &prior, &dmatrix![1.0], &dmatrix![1.0], &s)?;
/// assert_eq!((est.qv.nrows(), est.r.nrows(), est.samples), (1, 1, 2000 - 5 + 1 - 50));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn als_time_varying<S, M>(
    sys: &S, meas: &M, u: &[f64], z: &[f64], prior: &Gaussian, qv0: &DMatrix<f64>,
    r0: &DMatrix<f64>, settings: &AlsTimeVaryingSettings,
) -> Result<AlsTimeVaryingResult>
where
    S: LinearizedSystemModel + Clone,
    M: LinearizedMeasurementModel + Clone,
{
    settings.validate()?;
    let (nx, nu, nw, nz) = (sys.nx(), sys.nu(), sys.nw(), meas.nz());
    if meas.nx() != nx {
        return Err(Error::LengthMismatch {
            what: "the measurement model's state".into(),
            expected: format!("length {nx} (the system's)"),
            got: format!("length {}", meas.nx()),
        });
    }
    for (what, len) in [("noise inputs w of the system", nw), ("measurements", nz)] {
        if len == 0 {
            return Err(Error::LengthMismatch {
                what: what.into(),
                expected: "at least one".into(),
                got: "none".into(),
            });
        }
    }
    if z.is_empty() || !z.len().is_multiple_of(nz) {
        return Err(Error::LengthMismatch {
            what: "z".into(),
            expected: format!("M × {nz} values, M > 0"),
            got: format!("{} values", z.len()),
        });
    }
    let m = z.len() / nz;
    if u.len() != m * nu {
        return Err(Error::LengthMismatch {
            what: "u".into(),
            expected: format!("M × {nu} = {} values (M = {m} from z)", m * nu),
            got: format!("{} values", u.len()),
        });
    }
    check_finite("u", u)?;
    if let Some(i) = z.iter().position(|v| !v.is_finite()) {
        return Err(Error::NonFinite {
            what: format!(
                "z (row {}, column {}: the time-varying ALS needs every measurement)",
                i / nz,
                i % nz
            ),
            index: i,
            value: z[i],
        });
    }
    if prior.x.len() != nx || prior.p.shape() != (nx, nx) {
        return Err(Error::LengthMismatch {
            what: "prior (x̂, P)".into(),
            expected: format!("length {nx} and {nx} × {nx}"),
            got: format!(
                "length {} and {} × {}",
                prior.x.len(),
                prior.p.nrows(),
                prior.p.ncols()
            ),
        });
    }
    super::check_log_length("z", m, settings.burn_in, settings.lags)?;
    let qv_diag = positive_diagonal("Qv0", qv0, nw)?;
    let r_diag = positive_diagonal("R0", r0, nz)?;
    let r_filter = r0 * settings.guess;
    let ekf = Ekf::new(
        sys.clone(),
        meas.clone(),
        ProcessNoise::Input(qv0 * settings.guess),
        r_filter.clone(),
        EkfSettings::default(),
    )?;
    let at = |k: usize, e: ekf::Error| -> Error {
        match e {
            ekf::Error::Diverged { .. } => e.into(),
            e => ekf::Error::Diverged {
                step: k,
                source: Box::new(e),
            }
            .into(),
        }
    };

    let nt = nw + nz;
    let (lags, last_start) = (settings.lags, m - settings.lags);
    // rows scaled by 1/σ of R0; `outer` is that scale of the product entry (a, b)
    let sc: Vec<f64> = r_diag.iter().map(|r| 1.0 / r.sqrt()).collect();
    let mut normal = NormalEquations::new(nt, &sc);

    let mut est = prior.clone();
    let mut ws = ekf.new_workspace();
    let (mut sd, mut md) = (sys.new_data(), meas.new_data());
    let (mut a, mut g, mut c) = (
        DMatrix::zeros(nx, nx),
        DMatrix::zeros(nx, nw),
        DMatrix::zeros(nz, nx),
    );
    let (mut x_next, mut z_pred) = (vec![0.0; nx], vec![0.0; nz]);
    // P_k per unit θ_t, from P_0 = 0
    let mut p_unit = vec![DMatrix::<f64>::zeros(nx, nx); nt];
    let mut windows: VecDeque<Window> = VecDeque::with_capacity(lags);
    for k in 0..m {
        let (uk, zk) = (&u[k * nu..(k + 1) * nu], &z[k * nz..(k + 1) * nz]);
        // C_k at x̂_{k|k-1} and the EKF's gain L_k = P Cᵀ S⁻¹ from P_{k|k-1}
        meas.measure_jacobian(&mut md, est.x.as_slice(), uk, &mut z_pred, &mut c)
            .map_err(|e| at(k, e))?;
        let pct = &est.p * c.transpose();
        let s = &c * &pct + &r_filter;
        let l = s
            .lu()
            .solve(&pct.transpose())
            .ok_or_else(|| {
                at(
                    k,
                    ekf::Error::NotPositiveDefinite {
                        what: "innovation covariance S",
                        kind: "",
                        value: 0.0,
                    },
                )
            })?
            .transpose();
        ekf.update(&mut est, &mut ws, zk, uk)
            .map_err(|e| at(k, e))?;
        let e: Vec<f64> = ekf
            .innovation(&ws)
            .iter()
            .zip(&sc)
            .map(|(v, s)| v * s)
            .collect();
        // A_k, G_k at x̂_{k|k}
        sys.transition_jacobians(
            &mut sd,
            est.x.as_slice(),
            uk,
            &mut x_next,
            &mut a,
            Some(&mut g),
        )
        .map_err(|e| at(k, e))?;
        ekf.predict(&mut est, &mut ws, uk).map_err(|e| at(k, e))?;
        let al = &a * &l;
        let abar = &a - &al * &c;

        // lags j ≥ 1 of the open windows: C_k (Ā_{k-1}⋯Ā_{k'+1} cross_{k'})
        for w in windows.iter_mut() {
            let models: Vec<DMatrix<f64>> = w.z.iter().map(|zt| &c * zt).collect();
            normal.add(&models, &e, &w.e);
            if k - w.start < lags - 1 {
                for zt in w.z.iter_mut() {
                    *zt = &abar * &*zt;
                }
            }
        }
        while windows.front().is_some_and(|w| k - w.start >= lags - 1) {
            windows.pop_front();
        }
        // lag 0, and a new window, at each start sample
        let pct_unit: Vec<DMatrix<f64>> = p_unit.iter().map(|p| p * c.transpose()).collect();
        if k >= settings.burn_in && k <= last_start {
            let models: Vec<DMatrix<f64>> = (0..nt)
                .map(|t| {
                    let mut c0 = &c * &pct_unit[t];
                    if t >= nw {
                        c0[(t - nw, t - nw)] += 1.0;
                    }
                    c0
                })
                .collect();
            normal.add(&models, &e, &e);
            if lags > 1 {
                let z = (0..nt)
                    .map(|t| {
                        let mut cross = &abar * &pct_unit[t];
                        if t >= nw {
                            let i = t - nw;
                            for r in 0..nx {
                                cross[(r, i)] -= al[(r, i)];
                            }
                        }
                        cross
                    })
                    .collect();
                windows.push_back(Window { start: k, e, z });
            }
        }
        // P_{k+1} per unit θ_t
        for (t, p) in p_unit.iter_mut().enumerate() {
            let mut next = &abar * &*p * abar.transpose();
            let col = if t < nw {
                g.column(t)
            } else {
                al.column(t - nw)
            };
            next += col * col.transpose();
            *p = next;
        }
    }

    // unknowns scaled to the guess: θ = s ⊙ φ
    let scale: Vec<f64> = qv_diag.iter().chain(&r_diag).copied().collect();
    let Solution {
        theta,
        residual,
        singular_values,
    } = normal.solve(&scale, nw, settings.trace_penalty, settings.rank_tol)?;
    Ok(AlsTimeVaryingResult {
        qv: DMatrix::from_diagonal(&DVector::from_column_slice(&theta[..nw])),
        r: DMatrix::from_diagonal(&DVector::from_column_slice(&theta[nw..])),
        residual,
        singular_values,
        samples: last_start + 1 - settings.burn_in,
    })
}
