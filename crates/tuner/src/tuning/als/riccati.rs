//! The steady-state Kalman filter of an LTI system: the stabilising solution of the
//! prediction (filter) discrete algebraic Riccati equation
//! $$P = APA^\top - APC^\top(CPC^\top + R)^{-1}CPA^\top + Q,$$
//! $P$ the covariance of $x_k - \hat x_{k|k-1}$, and the gain
//! $L = PC^\top(CPC^\top + R)^{-1}$ of $\hat x_{k|k} = \hat x_{k|k-1} + L\mathcal Y_k$.
//!
//! **Solver.** The structure-preserving doubling algorithm (SDA; Chu, Fan, Lin & Wang,
//! Int. J. Control 2004; convergence: Lin & Xu, SIAM J. Matrix Anal. Appl. 2006). The
//! equation is the control-form DARE $X = \mathcal A^\top X(I + \mathcal G X)^{-1}\mathcal A + \mathcal H$
//! with $\mathcal A = A^\top$, $\mathcal G = C^\top R^{-1}C$, $\mathcal H = Q$; from
//! $(\mathcal A_0, \mathcal G_0, \mathcal H_0) = (\mathcal A, \mathcal G, \mathcal H)$ and
//! $W_k = I + \mathcal G_k\mathcal H_k$,
//! $$\mathcal A_{k+1} = \mathcal A_k W_k^{-1}\mathcal A_k,\quad
//! \mathcal G_{k+1} = \mathcal G_k + \mathcal A_k W_k^{-1}\mathcal G_k\mathcal A_k^\top,\quad
//! \mathcal H_{k+1} = \mathcal H_k + \mathcal A_k^\top\mathcal H_k W_k^{-1}\mathcal A_k.$$
//! $\mathcal H_k$ is the Riccati recursion's $P$ after $2^k$ steps, so it converges
//! quadratically, $\lVert\mathcal H_k - P\rVert = O(\rho^{2^{k+1}})$ with $\rho$ the spectral
//! radius of $A - ALC$, to the stabilising solution whenever $(A, C)$ is detectable and
//! $(A, Q^{1/2})$ stabilisable — the classic conditions under which the Kalman filter
//! settles to a stable steady state from any $P_0 \succeq 0$ (here from $P_0 = 0$).
//! ($W_k$ is invertible for positive semi-definite $\mathcal G_k$, $\mathcal H_k$.)
//!
//! **Checks.** The answer is accepted only if the DARE residual is small,
//! $\lVert P - \mathrm{Ric}(P)\rVert_F \le$ [`RICCATI_TOL`] $\max(\lVert P\rVert_F, \lVert Q\rVert_F)$,
//! and $A - ALC$ is stable. Otherwise the error is named: iterates that overflow or a
//! closed loop with spectral radius $\ge 1$ are [`Error::NoStabilisingSolution`] (an
//! unstable mode that $C$ does not see, or a mode on or outside the unit circle that
//! $Q$ does not excite), a recursion that does not settle within [`MAX_DOUBLINGS`]
//! doublings (e.g. an unobserved random walk, whose $P$ grows without bound) or whose
//! residual stays large is [`Error::NotConverged`]. No gain is returned that the checks
//! did not pass.

use super::spectral_radius;
use crate::error::{check_matrix, Error, Result};
use nalgebra::DMatrix;

/// The largest accepted relative DARE residual
/// $\lVert P - \mathrm{Ric}(P)\rVert_F / \max(\lVert P\rVert_F, \lVert Q\rVert_F)$.
pub const RICCATI_TOL: f64 = 1e-9;

/// The doubling steps allowed: $2^{64}$ steps of the Riccati recursion, enough for any
/// closed loop with spectral radius below $1 - 10^{-16}$.
pub const MAX_DOUBLINGS: usize = 64;

/// The stabilising solution of the prediction DARE (see the [module docs](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSolution {
    /// $P$ ($n × n$), symmetric positive semi-definite: the steady-state
    /// $\mathrm{cov}(x_k - \hat x_{k|k-1})$.
    pub p: DMatrix<f64>,
    /// $L = PC^\top(CPC^\top + R)^{-1}$ ($n × p$).
    pub l: DMatrix<f64>,
    /// The relative DARE residual (at most [`RICCATI_TOL`]).
    pub residual: f64,
    /// The spectral radius of $A - ALC$ (below 1).
    pub spectral_radius: f64,
    /// Doubling steps taken.
    pub iterations: usize,
}

/// Check that `m` is a symmetric ($n × n$) covariance, positive definite if `strict`,
/// with the `ekf` crate's definition, reported as the tuner's errors.
fn check_cov(what: &'static str, m: &DMatrix<f64>, n: usize, strict: bool) -> Result<()> {
    ekf::error::check_covariance(what, m, n, strict).map_err(|e| match e {
        ekf::Error::DimensionMismatch { expected, got, .. } => Error::LengthMismatch {
            what: what.into(),
            expected,
            got,
        },
        ekf::Error::NonFinite { index, value, .. } => Error::NonFinite {
            what: what.into(),
            index,
            value,
        },
        ekf::Error::NotCovariance(c) => Error::NotCovariance(c),
        other => Error::InvalidSetting {
            name: what,
            reason: other.to_string(),
        },
    })
}

/// The steady-state Kalman filter of $x_{k+1} = Ax_k + w_k$, $y_k = Cx_k + v_k$,
/// $\mathrm{cov}\,w = Q$ (`q`, e.g. $GQ_wG^\top$, $n × n$, symmetric positive
/// semi-definite), $\mathrm{cov}\,v = R$ (`r`, $p × p$, symmetric positive definite);
/// `a` is $n × n$, `c` $p × n$. By doubling, with a residual check (module docs).
///
/// ```
/// use nalgebra::dmatrix;
/// use tuner::tuning::als::solve_dare;
/// // a random walk seen in unit noise: P² − P − 1 = 0, P = golden ratio
/// let s = solve_dare(&dmatrix![1.0], &dmatrix![1.0], &dmatrix![1.0], &dmatrix![1.0])?;
/// assert!((s.p[(0, 0)] - (1.0 + 5f64.sqrt()) / 2.0).abs() < 1e-12);
/// # Ok::<(), tuner::Error>(())
/// ```
pub fn solve_dare(
    a: &DMatrix<f64>, c: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
) -> Result<RiccatiSolution> {
    let n = a.nrows();
    if n == 0 {
        return Err(Error::EmptyData { what: "A" });
    }
    let p = c.nrows();
    check_matrix("A", a, n, n)?;
    check_matrix("C", c, p, n)?;
    check_cov("Q", q, n, false)?;
    check_cov("R", r, p, true)?;
    let q = (q + q.transpose()) * 0.5;
    let r = (r + r.transpose()) * 0.5;
    let r_chol = r.clone().cholesky().ok_or_else(|| Error::InvalidSetting {
        name: "R",
        reason: "is not positive definite".into(),
    })?;
    let eye = DMatrix::<f64>::identity(n, n);
    // SDA on the dual (control-form) equation
    let mut ak = a.transpose();
    let mut gk = c.transpose() * r_chol.solve(c);
    gk = (&gk + gk.transpose()) * 0.5;
    let mut hk = q.clone();
    let mut iterations = 0;
    let mut converged = false;
    let mut change = f64::INFINITY;
    while iterations < MAX_DOUBLINGS {
        iterations += 1;
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let (wa, wg) = match (lu.solve(&ak), lu.solve(&gk)) {
            (Some(wa), Some(wg)) => (wa, wg),
            _ => return Err(diverged(iterations)),
        };
        let a_next = &ak * &wa;
        let g_next = &gk + &ak * wg * ak.transpose();
        let h_next = &hk + ak.transpose() * &hk * &wa;
        let (g_next, h_next) = (
            (&g_next + g_next.transpose()) * 0.5,
            (&h_next + h_next.transpose()) * 0.5,
        );
        if !(a_next.iter().chain(g_next.iter()).chain(h_next.iter())).all(|v| v.is_finite()) {
            return Err(diverged(iterations));
        }
        change = (&h_next - &hk).norm() / h_next.norm().max(f64::MIN_POSITIVE);
        (ak, gk, hk) = (a_next, g_next, h_next);
        // quadratic convergence: once the change is at round-off it is zero next time
        if change <= 1e-13 || hk.norm() == 0.0 {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(Error::NotConverged {
            what: "Riccati equation (doubling)",
            iterations,
            residual: change,
        });
    }
    let pm = hk;
    let s = c * &pm * c.transpose() + &r;
    let s_chol = s.cholesky().ok_or_else(|| diverged(iterations))?;
    // L = P Cᵀ S⁻¹ = (S⁻¹ C P)ᵀ, P and S symmetric
    let l = s_chol.solve(&(c * &pm)).transpose();
    let apa = a * &pm * a.transpose();
    let ric = &apa - a * &l * c * &pm * a.transpose() + &q;
    let residual = (&pm - ric).norm() / pm.norm().max(q.norm()).max(f64::MIN_POSITIVE);
    if residual.is_nan() || residual > RICCATI_TOL {
        return Err(Error::NotConverged {
            what: "Riccati equation (DARE residual)",
            iterations,
            residual,
        });
    }
    let spectral_radius = spectral_radius(&(a - a * &l * c));
    if spectral_radius.is_nan() || spectral_radius >= 1.0 {
        return Err(Error::NoStabilisingSolution {
            what: "Riccati equation",
            reason: format!(
                "the limit of the filter recursion leaves A − ALC with spectral radius \
                 {spectral_radius:.6} ≥ 1: (A, C) is not detectable or (A, Q^½) not \
                 stabilisable (a mode on or outside the unit circle that Q does not excite)"
            ),
        });
    }
    Ok(RiccatiSolution {
        p: pm,
        l,
        residual,
        spectral_radius,
        iterations,
    })
}

fn diverged(iterations: usize) -> Error {
    Error::NoStabilisingSolution {
        what: "Riccati equation",
        reason: format!(
            "the doubling iterates overflowed at step {iterations}: \
             (A, C) is not detectable (an unstable mode that C does not see)"
        ),
    }
}

/// The steady-state Kalman gain $L = PC^\top(CPC^\top + R)^{-1}$ of the prediction
/// Riccati equation with $GQ_wG^\top$ = `q` ($n × n$): [`solve_dare`]'s `l` (a
/// convenient suboptimal gain for the ALS: call it with wrong `q`, `r`).
pub fn steady_state_gain(
    a: &DMatrix<f64>, c: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    Ok(solve_dare(a, c, q, r)?.l)
}
