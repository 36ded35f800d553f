//! The extended Rauch–Tung–Striebel smoother, for offline use (estimation-based ILC,
//! identification): from the filter's forward pass,
//! $G_k = P_{k|k}A_k^\top P_{k+1|k}^{-1}$,
//! $\hat x_{k|M} = \hat x_{k|k} + G_k(\hat x_{k+1|M} - \hat x_{k+1|k})$,
//! $P_{k|M} = P_{k|k} + G_k(P_{k+1|M} - P_{k+1|k})G_k^\top$.

use crate::check::check_len;
use crate::error::{cholesky_failed, Error, Result};
use crate::model::OutputModel;
use crate::run::RunOutput;
use nalgebra::DMatrix;

/// Smoothed means ($M × n_x$, row-major) and covariances ($M × n_x × n_x$, column-major
/// per sample) from a run made with `store_for_smoother`.
#[derive(Clone, Debug)]
pub struct Smoothed {
    /// Samples $M$.
    pub len: usize,
    /// State length $n_x$.
    pub nx: usize,
    /// $\hat x_{k|M}$.
    pub x: Vec<f64>,
    /// $P_{k|M}$.
    pub p: Vec<f64>,
}

impl Smoothed {
    /// The diagonals of $P_{k|M}$ ($M × n_x$, row-major).
    pub fn p_diag(&self) -> Vec<f64> {
        let n = self.nx;
        self.p
            .chunks_exact(n * n)
            .flat_map(|p| (0..n).map(move |i| p[i * n + i]))
            .collect()
    }

    /// The output $y_k = g(\hat x_{k|M})$ of every smoothed state ($M × n_y$,
    /// row-major), e.g. the smoothed tool position.
    pub fn outputs<O: OutputModel>(&self, output: &O) -> Result<Vec<f64>> {
        let (m, n, ny) = (self.len, self.nx, output.ny());
        check_len("smoothed x (M × nx)", &self.x, m * n)?;
        let mut d = output.new_data();
        let mut y = vec![0.0; m * ny];
        if ny == 0 {
            return Ok(y);
        }
        for k in 0..m {
            let yk = &mut y[k * ny..(k + 1) * ny];
            output.output(&mut d, &self.x[k * n..(k + 1) * n], yk, None)?;
        }
        Ok(y)
    }
}

/// Run the backward pass over a forward run; an error names state `i` as `x[i]`
/// ([`rts_smooth_named`] takes the model's names).
pub fn rts_smooth(run: &RunOutput) -> Result<Smoothed> {
    rts_smooth_named(run, |i| format!("x[{i}]"))
}

/// [`rts_smooth`], with `name(i)` saying what state `i` is in its errors (e.g. the
/// estimator's [`crate::Estimator::state_name`]).
pub fn rts_smooth_named(run: &RunOutput, name: impl Fn(usize) -> String) -> Result<Smoothed> {
    let s = run.smoother.as_ref().ok_or(Error::InvalidSetting {
        name: "smoother",
        reason: "the run was made without store_for_smoother".into(),
    })?;
    let (m, n) = (run.len, run.nx);
    // the fields are public: a run assembled by hand may not fit together
    check_len("run x (M × nx)", &run.x, m * n)?;
    check_len("p_filt (M × nx²)", &s.p_filt, m * n * n)?;
    check_len("x_pred (M × nx)", &s.x_pred, m * n)?;
    check_len("p_pred (M × nx²)", &s.p_pred, m * n * n)?;
    check_len("a (M × nx²)", &s.a, m * n * n)?;
    let mut xs = run.x.clone();
    let mut ps = s.p_filt.clone();
    if m == 0 {
        return Ok(Smoothed {
            len: m,
            nx: n,
            x: xs,
            p: ps,
        });
    }
    let mat =
        |v: &[f64], k: usize| DMatrix::from_column_slice(n, n, &v[k * n * n..(k + 1) * n * n]);
    for k in (0..m - 1).rev() {
        let p_f = mat(&s.p_filt, k);
        let a = mat(&s.a, k);
        let p_pred = mat(&s.p_pred, k);
        // G = P A ᵀ P_pred⁻¹  ⇔  P_pred Gᵀ = A P
        let chol = p_pred
            .clone()
            .cholesky()
            .ok_or_else(|| not_positive_definite("P_{k+1|k} (smoother)", &p_pred, &name))?;
        let g = chol.solve(&(&a * &p_f)).transpose();
        let dx: Vec<f64> = (0..n)
            .map(|i| xs[(k + 1) * n + i] - s.x_pred[k * n + i])
            .collect();
        for i in 0..n {
            let mut v = 0.0;
            for j in 0..n {
                v += g[(i, j)] * dx[j];
            }
            xs[k * n + i] += v;
        }
        let p_next = mat(&ps, k + 1);
        let mut p_s = &p_f + &g * (p_next - p_pred) * g.transpose();
        crate::linalg::symmetrize(&mut p_s);
        ps[k * n * n..(k + 1) * n * n].copy_from_slice(p_s.as_slice());
    }
    Ok(Smoothed {
        len: m,
        nx: n,
        x: xs,
        p: ps,
    })
}

/// Why nalgebra's Cholesky factorisation of `p` failed: the pivot at which ours fails
/// too ([`Error::CholeskyFailed`]), or, where rounding lets ours through, the smallest
/// eigenvalue ([`Error::NotPositiveDefinite`]). For the error path only: it allocates.
fn not_positive_definite(
    what: &'static str, p: &DMatrix<f64>, name: &impl Fn(usize) -> String,
) -> Error {
    let mut l = p.clone();
    match crate::linalg::cholesky_in_place(&mut l) {
        Err(pivot) => cholesky_failed(what, &l, pivot, name),
        Ok(()) => Error::NotPositiveDefinite {
            what,
            kind: "",
            value: p.clone().symmetric_eigenvalues().min(),
        },
    }
}
