//! Batch filtering: one call runs a whole log, the way Python drives it (one crossing
//! per batch). Arrays are row-major, one row per sample.

use crate::check::check_len;
use crate::error::{cholesky_failed, Error, Result};
use crate::filters::{Estimator, Gaussian};
use crate::model::{NoOutput, OutputModel};
use crate::monitor::{DivergenceMonitor, DivergenceSettings};
use nalgebra::DMatrix;

/// What a batch run stores besides $\hat x_{k|k}$, and when it stops (by default
/// nothing more, and only at a non-finite state).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunOptions {
    /// Store the full $P_{k|k}$ for every sample (large: $M n_x^2$).
    pub store_covariance: bool,
    /// Store what the RTS smoother needs ($\hat x_{k+1|k}$, $P_{k+1|k}$, $A_k$).
    pub store_for_smoother: bool,
    /// Stop with [`Error::Diverged`] (its source [`Error::Inconsistent`]) at the sample
    /// that completes a run of inconsistent innovations ([`crate::monitor`]); `None` (the
    /// default): only non-finite states stop the run. Off by default for a recorded
    /// log, whose estimates are wanted even from an inconsistent filter: an
    /// overconfident one can still track (sim2's EKF-RK4 tuned by ALS has a per-row NIS
    /// around 4·10⁴ and a 0.078 mm mean tool error), so the innovations alone cannot
    /// tell it from a lost one.
    pub divergence: Option<DivergenceSettings>,
}

/// The per-sample outputs of a batch run, row-major.
#[derive(Clone, Debug, Default)]
pub struct RunOutput {
    /// Samples M.
    pub len: usize,
    /// State length.
    pub nx: usize,
    /// Measurement length.
    pub nz: usize,
    /// Output length ($n_y$, 0 without an output model).
    pub ny: usize,
    /// $\hat x_{k|k}$, M × $n_x$.
    pub x: Vec<f64>,
    /// $\mathrm{diag}\,P_{k|k}$, M × $n_x$.
    pub p_diag: Vec<f64>,
    /// $P_{k|k}$, M × $n_x$ × $n_x$ (if stored).
    pub p: Option<Vec<f64>>,
    /// $g(\hat x_{k|k})$ (e.g. the tool position), M × $n_y$.
    pub y: Vec<f64>,
    /// $J P_{k|k} J^\top$, M × $n_y$ × $n_y$.
    pub y_cov: Vec<f64>,
    /// Innovations $y_k$ (NaN on rows not measured), M × $n_z$.
    pub innovation: Vec<f64>,
    /// NIS per sample.
    pub nis: Vec<f64>,
    /// Rows measured per sample (the NIS's degrees of freedom).
    pub n_active: Vec<usize>,
    /// $\log p(z_k\mid z_{1:k-1})$ per sample.
    pub log_likelihood: Vec<f64>,
    /// NEES $(x_k - \hat x_{k|k})^\top P_{k|k}^{-1}(x_k - \hat x_{k|k})$ when the truth is given.
    pub nees: Option<Vec<f64>>,
    /// For the smoother: $\hat x_{k+1|k}$ (M × $n_x$), $P_{k|k}$, $P_{k+1|k}$, $A_k$ (M × $n_x^2$ each).
    pub smoother: Option<SmootherInput>,
}

/// What the RTS smoother needs from the forward pass.
#[derive(Clone, Debug, Default)]
pub struct SmootherInput {
    /// $P_{k|k}$, column-major per sample.
    pub p_filt: Vec<f64>,
    /// $\hat x_{k+1|k}$.
    pub x_pred: Vec<f64>,
    /// $P_{k+1|k}$.
    pub p_pred: Vec<f64>,
    /// $A_k$.
    pub a: Vec<f64>,
}

/// No output model: `run(&ekf, NO_OUTPUT, …)`, where a plain `None` leaves its type
/// unknown.
pub const NO_OUTPUT: Option<&NoOutput> = None;

/// Run `est` over M samples: at each k the measurement update with $z_k$ and $u_k$
/// (3.4), then the time update with $u_k$ (3.5), from the prior $(x_0, P_0)$ at $k = 0$.
/// `u` is M × $n_u$ (empty for a model without inputs: M is then that of `z`), `z`
/// M × $n_z$ (NaN = not measured), `truth` (optional) M × $n_x$; `output` the quantity
/// to report with its covariance, or [`NO_OUTPUT`].
/// A failure at sample k is reported as [`Error::Diverged`] with k, as is a run of
/// inconsistent innovations completed at k (see [`RunOptions::divergence`]).
pub fn run<E: Estimator, O: OutputModel>(
    est: &E, output: Option<&O>, prior: &Gaussian, u: &[f64], z: &[f64], truth: Option<&[f64]>,
    opts: RunOptions,
) -> Result<RunOutput> {
    let (nx, nu, nz) = (est.nx(), est.nu(), est.nz());
    check_len("x0", prior.x.as_slice(), nx)?;
    let m = samples(u, nu, ("z", z, nz))?;
    check_len("z (M × nz)", z, m * nz)?;
    if let Some(t) = truth {
        check_len("truth (M × nx)", t, m * nx)?;
    }
    let ny = output.map_or(0, |o| o.ny());
    let mut out = RunOutput {
        len: m,
        nx,
        nz,
        ny,
        x: Vec::with_capacity(m * nx),
        p_diag: Vec::with_capacity(m * nx),
        p: opts
            .store_covariance
            .then(|| Vec::with_capacity(m * nx * nx)),
        y: Vec::with_capacity(m * ny),
        y_cov: Vec::with_capacity(m * ny * ny),
        innovation: Vec::with_capacity(m * nz),
        nis: Vec::with_capacity(m),
        n_active: Vec::with_capacity(m),
        log_likelihood: Vec::with_capacity(m),
        nees: truth.map(|_| Vec::with_capacity(m)),
        smoother: opts.store_for_smoother.then(|| SmootherInput {
            p_filt: Vec::with_capacity(m * nx * nx),
            x_pred: Vec::with_capacity(m * nx),
            p_pred: Vec::with_capacity(m * nx * nx),
            a: Vec::with_capacity(m * nx * nx),
        }),
    };
    if opts.store_for_smoother && est.transition_jacobian(&est.new_workspace()).is_none() {
        return Err(Error::InvalidSetting {
            name: "store_for_smoother",
            reason: "the extended RTS smoother needs an estimator that linearises (the EKF)".into(),
        });
    }
    let mut monitor = opts.divergence.map(DivergenceMonitor::new).transpose()?;
    let mut g = prior.clone();
    let mut ws = est.new_workspace();
    let mut od = output.map(|o| o.new_data());
    let mut yv = vec![0.0; ny];
    let mut jy = DMatrix::zeros(ny, nx);
    let mut jp = DMatrix::zeros(ny, nx);
    let mut l = DMatrix::zeros(nx, nx);
    let mut e = vec![0.0; nx];
    for k in 0..m {
        let uk = &u[k * nu..(k + 1) * nu];
        let zk = &z[k * nz..(k + 1) * nz];
        let info = est
            .update(&mut g, &mut ws, zk, uk)
            .map_err(|e| diverged(k, e))?;
        out.x.extend_from_slice(g.x.as_slice());
        out.p_diag.extend((0..nx).map(|i| g.p[(i, i)]));
        if let Some(p) = out.p.as_mut() {
            p.extend_from_slice(g.p.as_slice());
        }
        let y = est.innovation(&ws);
        out.innovation.extend(
            y.iter()
                .zip(zk)
                .map(|(&v, z)| if z.is_nan() { f64::NAN } else { v }),
        );
        if let Some(mon) = monitor.as_mut() {
            mon.observe(&info).map_err(|e| diverged(k, e))?;
        }
        out.nis.push(info.nis);
        out.n_active.push(info.n_active);
        out.log_likelihood.push(info.log_likelihood);
        if let (Some(o), Some(d)) = (output, od.as_mut()) {
            o.output(d, g.x.as_slice(), &mut yv, Some(&mut jy))
                .map_err(|e| diverged(k, e))?;
            out.y.extend_from_slice(&yv);
            crate::linalg::gemm(&mut jp, 1.0, &jy, &g.p, 0.0);
            for c in 0..ny {
                for r in 0..ny {
                    let mut s = 0.0;
                    for i in 0..nx {
                        s += jp[(r, i)] * jy[(c, i)];
                    }
                    out.y_cov.push(s);
                }
            }
        }
        if let (Some(t), Some(nees)) = (truth, out.nees.as_mut()) {
            for i in 0..nx {
                e[i] = t[k * nx + i] - g.x[i];
            }
            nees.push(
                mahalanobis(&g.p, &mut l, &mut e, |i| est.state_name(i))
                    .map_err(|e| diverged(k, e))?,
            );
        }
        if let Some(s) = out.smoother.as_mut() {
            s.p_filt.extend_from_slice(g.p.as_slice());
        }
        est.predict(&mut g, &mut ws, uk)
            .map_err(|e| diverged(k, e))?;
        if let Some(s) = out.smoother.as_mut() {
            s.x_pred.extend_from_slice(g.x.as_slice());
            s.p_pred.extend_from_slice(g.p.as_slice());
            let a = est.transition_jacobian(&ws).ok_or(Error::InvalidSetting {
                name: "store_for_smoother",
                reason: "the estimator stopped giving its transition Jacobian".into(),
            })?;
            s.a.extend_from_slice(a.as_slice());
        }
    }
    Ok(out)
}

/// The number of samples M of a row-major M × `nu` input array; for a model without
/// inputs (`nu` = 0, `u` empty), of `rows`, the other M × `width` array (`name`) that
/// the call takes.
pub(crate) fn samples(u: &[f64], nu: usize, rows: (&'static str, &[f64], usize)) -> Result<usize> {
    let mismatch = |what, expected: String, got: usize| Error::DimensionMismatch {
        what,
        expected,
        got: format!("{got} values"),
    };
    let (name, rows, width) = rows;
    if nu > 0 {
        if !u.len().is_multiple_of(nu) {
            return Err(mismatch("u", format!("M × {nu} values"), u.len()));
        }
        return Ok(u.len() / nu);
    }
    if !u.is_empty() {
        return Err(mismatch(
            "u",
            "no values (the model has no inputs)".into(),
            u.len(),
        ));
    }
    if width == 0 {
        return Err(Error::InvalidSetting {
            name: "run",
            reason: "a model with neither inputs nor measurements has no samples to count".into(),
        });
    }
    if !rows.len().is_multiple_of(width) {
        return Err(mismatch(name, format!("M × {width} values"), rows.len()));
    }
    Ok(rows.len() / width)
}

fn diverged(step: usize, e: Error) -> Error {
    match e {
        Error::Diverged { .. } => e,
        e => Error::Diverged {
            step,
            source: Box::new(e),
        },
    }
}

/// $e^\top P^{-1} e$ via the Cholesky factor of $P$ (in `l`); `e` is overwritten.
/// `name(i)` says what state entry `i` is.
pub(crate) fn mahalanobis(
    p: &DMatrix<f64>, l: &mut DMatrix<f64>, e: &mut [f64], name: impl FnOnce(usize) -> String,
) -> Result<f64> {
    l.copy_from(p);
    crate::linalg::cholesky_in_place(l)
        .map_err(|pivot| cholesky_failed("P (for the NEES)", l, pivot, name))?;
    Ok(crate::linalg::forward_substitute(l, e).0)
}
