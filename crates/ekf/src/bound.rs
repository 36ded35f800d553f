//! The posterior Cramér–Rao bound (Tichavský, Muravchik & Nehorai 1998) along a true
//! trajectory: the floor on the error covariance of any estimator on the given data.
//!
//! For $x_{k+1} = F(x_k,u_k) + v_k$, $v_k \sim \mathcal N(0, Q_k)$ and
//! $z_k = h(x_k,u_k) + e_k$, $e_k \sim \mathcal N(0,R)$, the information recursion is
//! $J_{k+1} = D^{22}\_k - D^{21}\_k(J_k + D^{11}\_k)^{-1}D^{12}\_k$ with
//! $D^{11} = A^\top Q^{-1}A$, $D^{12} = -A^\top Q^{-1}$, $D^{22} = Q^{-1} + H^\top R^{-1}H$.
//! By the matrix inversion lemma this is $J_{k+1} = (A J_k^{-1}A^\top + Q)^{-1} + H^\top R^{-1} H$:
//! the Riccati recursion of the Kalman filter with $A_k$, $H_k$ taken at the *true*
//! states. That covariance form is what is computed here, so a singular $Q_k$ — the
//! torque noise $B(x)Q_vB(x)^\top$ of (4.2) has rank 2N of 4N — needs no inverse. The
//! expectations over trajectories in Tichavský's $D$ terms are evaluated on the one given
//! true trajectory (exact for linear models).

use crate::check::check_len;
use crate::error::{Error, Result};
use crate::filters::{Estimator, Gaussian};
use crate::model::OutputModel;
use nalgebra::DMatrix;

/// The bound per sample.
#[derive(Clone, Debug, Default)]
pub struct Bound {
    /// Samples M.
    pub len: usize,
    /// $\mathrm{diag}\,J_k^{-1}$, M × $n_x$ (the bound after the update with $z_k$).
    pub p_diag: Vec<f64>,
    /// Output bound $G J_k^{-1} G^\top$, M × $n_y$ × $n_y$.
    pub y_cov: Vec<f64>,
    /// $\sqrt{\mathrm{tr}(G J_k^{-1}G^\top)}$: the floor on the RMS output error (e.g. the tool
    /// position error in m), M.
    pub y_rms: Vec<f64>,
}

/// The bound with the linearisation of the EKF `est` (its models and noise), prior
/// covariance $P_0$, true states `truth` (M × $n_x$) and inputs `u` (M × $n_u$).
pub fn posterior_crb<E: Estimator, O: OutputModel>(
    est: &E, output: Option<&O>, p0: &DMatrix<f64>, truth: &[f64], u: &[f64],
) -> Result<Bound> {
    let (nx, nu, nz) = (est.nx(), est.nu(), est.nz());
    if est.transition_jacobian(&est.new_workspace()).is_none() {
        return Err(Error::InvalidSetting {
            name: "bound",
            reason: "needs a linearising estimator (the EKF)".into(),
        });
    }
    let m = crate::run::samples(u, nu, ("truth", truth, nx))?;
    check_len("truth (M × nx)", truth, m * nx)?;
    crate::error::check_covariance_named("P0", p0, nx, false, |i| est.state_name(i))?;
    let ny = output.map_or(0, |o| o.ny());
    let mut g = Gaussian {
        x: nalgebra::DVector::from_column_slice(&truth[..nx.min(truth.len())]),
        p: p0.clone(),
    };
    let mut ws = est.new_workspace();
    let mut od = output.map(|o| o.new_data());
    let (mut yv, mut jy, mut jp) = (
        vec![0.0; ny],
        DMatrix::zeros(ny, nx),
        DMatrix::zeros(ny, nx),
    );
    let z = vec![0.0; nz];
    let mut b = Bound {
        len: m,
        ..Default::default()
    };
    for k in 0..m {
        let xk = &truth[k * nx..(k + 1) * nx];
        let uk = &u[k * nu..(k + 1) * nu];
        g.x.as_mut_slice().copy_from_slice(xk);
        est.update(&mut g, &mut ws, &z, uk)
            .map_err(|e| Error::Diverged {
                step: k,
                source: Box::new(e),
            })?;
        b.p_diag.extend((0..nx).map(|i| g.p[(i, i)]));
        if let (Some(o), Some(d)) = (output, od.as_mut()) {
            o.output(d, xk, &mut yv, Some(&mut jy))?;
            crate::linalg::gemm(&mut jp, 1.0, &jy, &g.p, 0.0);
            let mut tr = 0.0;
            for c in 0..ny {
                for r in 0..ny {
                    let s: f64 = (0..nx).map(|i| jp[(r, i)] * jy[(c, i)]).sum();
                    b.y_cov.push(s);
                    if r == c {
                        tr += s;
                    }
                }
            }
            b.y_rms.push(tr.max(0.0).sqrt());
        }
        g.x.as_mut_slice().copy_from_slice(xk);
        est.predict(&mut g, &mut ws, uk)
            .map_err(|e| Error::Diverged {
                step: k,
                source: Box::new(e),
            })?;
    }
    Ok(b)
}
