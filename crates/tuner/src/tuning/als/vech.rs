//! Half-vectorisation of symmetric matrices, the unknowns of the full ALS.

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

/// The symmetric $k × k$ matrix whose [`vech`] is `v` (length $k(k+1)/2$).
///
/// # Panics
/// If `v.len()` is not $k(k+1)/2$.
pub fn unvech(v: &[f64], k: usize) -> DMatrix<f64> {
    assert_eq!(v.len(), k * (k + 1) / 2, "vech of a {k} × {k} matrix");
    let mut s = DMatrix::zeros(k, k);
    let mut it = v.iter();
    for j in 0..k {
        for i in j..k {
            let x = *it.next().expect("length checked");
            s[(i, j)] = x;
            s[(j, i)] = x;
        }
    }
    s
}
