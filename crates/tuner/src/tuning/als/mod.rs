//! Autocovariance least squares (Odelson, Rajamani & Rawlings, Automatica 2006) for a
//! linear time-invariant system $x_{k+1} = A x_k + G w_k$, $y_k = C x_k + v_k$,
//! $w \sim N(0, Q_w)$, $v \sim N(0, R)$, with **diagonal** $Q_w$ and $R$.
//!
//! A stationary, possibly suboptimal filter with gain $L$,
//! $\hat x_{k+1|k} = A\hat x_{k|k-1} + AL\,\mathcal Y_k$, has innovations
//! $\mathcal Y_k = y_k - C\hat x_{k|k-1}$ whose autocovariances are linear in $(Q_w, R)$:
//! with $\bar A = A - ALC$ and $P = \bar A P \bar A^\top + G Q_w G^\top + AL R L^\top A^\top$,
//! $$\mathcal C_0 = C P C^\top + R,\qquad \mathcal C_j = C\bar A^j P C^\top - C\bar A^{j-1} A L R \quad (j \ge 1).$$
//! Stacking $\mathrm{vec}\,\mathcal C_0 \ldots \mathrm{vec}\,\mathcal C_{N-1}$ gives
//! $\mathcal A\,\theta = b$ with $\theta = (\mathrm{diag}\,Q_w, \mathrm{diag}\,R)$; the
//! sample autocovariances $\hat{\mathcal C}_j = \frac1{M-j}\sum_k \mathcal Y_{k+j}\mathcal Y_k^\top$
//! give $\hat b$, and $\min_{\theta \ge 0} \lVert\mathcal A\theta - \hat b\rVert^2 + \rho\,\mathrm{tr}\,Q_w$
//! is a QP on the nonnegative cone (Clarabel) — [`als_diagonal`].
//!
//! For full symmetric $Q_w$, $R$ ([`als_psd`]) the unknowns are
//! $\theta = (\mathrm{vech}\,Q_w, \mathrm{vech}\,R)$ ([`vech`](fn@vech); the columns of
//! [`AlsSystem::als_matrix_full`] are the autocovariances of the basis elements
//! $E_{ij} + E_{ji}$) and the constraints $Q_w \succeq 0$, $R \succeq 0$. Clarabel's SDP
//! cone needs BLAS/LAPACK, so this convex problem is solved by an accelerated projected
//! gradient (FISTA with restart) whose projection is a clipped symmetric
//! eigen-decomposition. In both cases, if $\mathcal A$ does not have full column rank the
//! answer is [`Error::NotIdentifiable`](crate::Error::NotIdentifiable), not an arbitrary point.
//!
//! For a nonlinear system ([`als_time_varying`]) the same fit is made along the
//! trajectory of an EKF with deliberately wrong covariances: its linearisations
//! $A_k, G_k, C_k$ and gains $L_k$ give the expected lagged innovation products sample by
//! sample, for any model of the `ekf` crate ([`als_time_varying_robot`] for a robot with
//! its default guess and prior). The suboptimal gain of the stationary form is the
//! steady-state Kalman gain of the wrong guess ([`steady_state_gain`], by doubling).
//!
//! Modules (their items are re-exported here): [`AlsSystem`] and the ALS matrices
//! ([`system`]), sample autocovariances ([`autocovariance`]), the two stationary solvers
//! ([`diagonal`], [`psd`]), half-vectorisation ([`vech`](mod@vech)), the steady-state Kalman
//! filter ([`riccati`]) and the time-varying ALS ([`time_varying`]).

pub mod autocovariance;
pub mod diagonal;
pub mod psd;
pub mod riccati;
pub mod system;
pub mod time_varying;
pub mod vech;

pub use autocovariance::sample_autocovariances;
pub use diagonal::{als_diagonal, als_diagonal_from_innovations, AlsResult};
pub use psd::{als_psd, als_psd_from_innovations, AlsPsdResult};
pub use riccati::{solve_dare, steady_state_gain, RiccatiSolution, MAX_DOUBLINGS, RICCATI_TOL};
pub use system::AlsSystem;
pub use time_varying::{
    als_time_varying, als_time_varying_robot, AlsTimeVaryingResult, AlsTimeVaryingSettings,
};
pub use vech::{unvech, vech};

/// Settings of [`als_diagonal`] and [`als_psd`] (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlsSettings {
    /// Lags $N$ \[15\].
    pub lags: usize,
    /// Innovations dropped at the start (the filter's transient) \[100\].
    pub burn_in: usize,
    /// $\rho$ of the penalty $\rho\,\mathrm{tr}\,Q_w$ on the column-scaled problem \[0\].
    pub trace_penalty: f64,
    /// Singular values below `rank_tol` $\sigma_{max}$ of the column-scaled $\mathcal A$
    /// count as zero [1e-8].
    pub rank_tol: f64,
    /// [`als_psd`] stops when both the step and the fixed-point residual
    /// $\lVert z - \Pi(z - \nabla f(z)/L)\rVert$ of the scaled problem are below
    /// `psd_tol` $\max(1, \lVert z\rVert)$ [1e-10].
    pub psd_tol: f64,
    /// Iteration cap of [`als_psd`]'s accelerated projected gradient [100 000].
    pub psd_max_iter: usize,
}

impl Default for AlsSettings {
    fn default() -> Self {
        Self {
            lags: 15,
            burn_in: 100,
            trace_penalty: 0.0,
            rank_tol: 1e-8,
            psd_tol: 1e-10,
            psd_max_iter: 100_000,
        }
    }
}

/// The singular values (descending) of the column-scaled ALS matrix `m`, or
/// [`Error::NotIdentifiable`](crate::Error::NotIdentifiable) if fewer than `parameters`
/// lie above `rank_tol` $\sigma_{max}$: the identifiability test of both stationary
/// solvers.
fn identifiable_singular_values(
    m: &nalgebra::DMatrix<f64>, parameters: usize, rank_tol: f64,
) -> crate::Result<Vec<f64>> {
    let mut svs: Vec<f64> = m.clone().singular_values().iter().copied().collect();
    svs.sort_by(|x, y| y.total_cmp(x));
    let smax = svs.first().copied().unwrap_or(0.0);
    let rank = svs.iter().filter(|&&s| s > rank_tol * smax).count();
    if rank < parameters {
        return Err(crate::Error::NotIdentifiable { rank, parameters });
    }
    Ok(svs)
}

/// Check that a log `what` of `m` samples is longer than `burn_in + lags`, so that
/// products at every lag start after the filter's transient.
fn check_log_length(what: &str, m: usize, burn_in: usize, lags: usize) -> crate::Result<()> {
    let need = burn_in.saturating_add(lags);
    if m <= need {
        return Err(crate::Error::LengthMismatch {
            what: what.into(),
            expected: format!("more than burn_in + lags = {need} samples"),
            got: format!("{m} samples"),
        });
    }
    Ok(())
}

/// The spectral radius $\max_i \lvert\lambda_i\rvert$ of the square matrix `m`: below 1
/// for a stable filter or closed loop.
fn spectral_radius(m: &nalgebra::DMatrix<f64>) -> f64 {
    m.complex_eigenvalues()
        .iter()
        .map(|e| e.norm())
        .fold(0.0, f64::max)
}

/// $\lVert\mathcal A\theta - b\rVert$.
fn residual(a: &nalgebra::DMatrix<f64>, theta: &[f64], b: &nalgebra::DVector<f64>) -> f64 {
    (a * nalgebra::DVector::from_column_slice(theta) - b).norm()
}
