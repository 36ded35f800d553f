//! Convex QPs through Clarabel with nonnegative cones only (no BLAS, no SDP):
//! $\min_x \tfrac12 x^\top P x + q^\top x$ s.t. $lo_i \le x_i \le hi_i$ (infinite
//! bounds left out).

use crate::error::{Error, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus,
};
use nalgebra::DMatrix;

/// Solve the box-constrained QP; `p` must be symmetric positive semi-definite
/// (only its upper triangle is read). Returns the minimiser.
pub fn solve_box_qp(p: &DMatrix<f64>, q: &[f64], lo: &[f64], hi: &[f64]) -> Result<Vec<f64>> {
    let n = q.len();
    for (what, len) in [
        ("P rows", p.nrows()),
        ("P columns", p.ncols()),
        ("lo", lo.len()),
        ("hi", hi.len()),
    ] {
        if len != n {
            return Err(Error::LengthMismatch {
                what: what.into(),
                expected: format!("{n} (the length of q)"),
                got: format!("{len}"),
            });
        }
    }
    ekf::check::check_finite("q", q)?;
    ekf::check::check_finite("P", p.as_slice())?;
    // infinite bounds are left out of the QP; NaN or lo > hi is an error
    if let Some(i) = (0..n).find(|&i| lo[i].is_nan() || hi[i].is_nan() || lo[i] > hi[i]) {
        return Err(Error::InvalidBounds {
            index: i,
            lo: lo[i],
            hi: hi[i],
        });
    }
    // upper triangle in CSC
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            let v = p[(i, j)];
            if v != 0.0 || i == j {
                rowval.push(i);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    let pm = CscMatrix::new(n, n, colptr, rowval, nzval);
    // A x + s = b, s >= 0:  x_i <= hi_i  ->  ( e_i, hi_i );  -x_i <= -lo_i
    let (mut ti, mut tj, mut tv, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for i in 0..n {
        if hi[i].is_finite() {
            ti.push(b.len());
            tj.push(i);
            tv.push(1.0);
            b.push(hi[i]);
        }
        if lo[i].is_finite() {
            ti.push(b.len());
            tj.push(i);
            tv.push(-1.0);
            b.push(-lo[i]);
        }
    }
    let m = b.len();
    let am = CscMatrix::new_from_triplets(m, n, ti, tj, tv);
    let cones = if m > 0 {
        vec![NonnegativeConeT(m)]
    } else {
        vec![]
    };
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .build()
        .map_err(|e| Error::Qp {
            reason: e.to_string(),
        })?;
    let mut solver =
        DefaultSolver::new(&pm, q, &am, &b, &cones, settings).map_err(|e| Error::Qp {
            reason: e.to_string(),
        })?;
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => {
            // clip the interior-point answer onto the box
            let mut x = solver.solution.x.clone();
            for i in 0..n {
                x[i] = x[i].clamp(lo[i], hi[i]);
            }
            Ok(x)
        }
        s => Err(Error::Qp {
            reason: format!("status {s:?}"),
        }),
    }
}
