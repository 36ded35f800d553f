//! Half-vectorisation of symmetric matrices, the unknowns of the full ALS.

use crate::error::{Error, Result};
use nalgebra::DMatrix;

/// $\mathrm{vech}\,S$: the lower triangle of a square `s` ($k × k$), column by column
/// ($s_{00}, s_{10}, \ldots, s_{k-1,0}, s_{11}, \ldots$), length $k(k+1)/2$.
pub fn vech(s: &DMatrix<f64>) -> Vec<f64> {
    let k = s.nrows();
    let mut v = Vec::with_capacity(k * (k + 1) / 2);
    for j in 0..k {
        for i in j..k {
            v.push(s[(i, j)]);
        }
    }
    v
}

/// The symmetric $k × k$ matrix whose [`vech`] is `v` (length $k(k+1)/2$, else
/// [`Error::LengthMismatch`]).
pub fn unvech(v: &[f64], k: usize) -> Result<DMatrix<f64>> {
    let len = k * (k + 1) / 2;
    if v.len() != len {
        return Err(Error::LengthMismatch {
            what: format!("vech of a {k} × {k} matrix"),
            expected: format!("length {len}"),
            got: format!("length {}", v.len()),
        });
    }
    let mut s = DMatrix::zeros(k, k);
    let mut idx = 0;
    for j in 0..k {
        for i in j..k {
            s[(i, j)] = v[idx];
            s[(j, i)] = v[idx];
            idx += 1;
        }
    }
    Ok(s)
}
