//! The steady-state Kalman gain of the prediction Riccati equation.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// The steady-state Kalman gain $L = PC^\top(CPC^\top + R)^{-1}$ of the prediction
/// Riccati equation with $GQ_wG^\top$ = `q` ($n × n$), by iteration (a convenient
/// suboptimal gain: call it with wrong `q`, `r`).
pub fn steady_state_gain(
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    let n = a.nrows();
    let mut p = q.clone() + DMatrix::identity(n, n) * 1e-12;
    for _ in 0..100_000 {
        let s = c * &p * c.transpose() + r;
        let si = s.try_inverse().ok_or(Error::InvalidSetting {
            name: "R",
            reason: "C P Cᵀ + R is singular".into(),
        })?;
        let l = &p * c.transpose() * &si;
        let pf = &p - &l * c * &p;
        let pn = a * &pf * a.transpose() + q;
        let d = (&pn - &p).amax();
        p = pn;
        if d <= 1e-14 * p.amax() {
            break;
        }
    }
    let s = c * &p * c.transpose() + r;
    Ok(&p * c.transpose() * s.try_inverse().expect("checked above"))
}
