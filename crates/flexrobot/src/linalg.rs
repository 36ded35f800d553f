//! Small dense kernels that work in place on preallocated storage.
//!
//! nalgebra's decompositions consume their matrix; the real-time path needs the
//! factor to live in a workspace, so the Cholesky factorisation is done here.

use nalgebra::DMatrix;

/// Lower Cholesky factorisation $A = L L^\top$ in place (lower triangle holds $L$,
/// the strict upper triangle is zeroed).
///
/// Returns `Err(pivot)` if $A$ is not positive definite.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    debug_assert_eq!(n, a.ncols());
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d.is_finite() && d > 0.0) {
            return Err(j);
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in (j + 1)..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
        for i in 0..j {
            a[(i, j)] = 0.0;
        }
    }
    Ok(())
}

/// Solve $L L^\top y = b$ for the column `col` of `b`, rows `row0 .. row0 + n`, in place.
pub fn cholesky_solve_column(l: &DMatrix<f64>, b: &mut DMatrix<f64>, row0: usize, col: usize) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[(row0 + i, col)];
        for k in 0..i {
            s -= l[(i, k)] * b[(row0 + k, col)];
        }
        b[(row0 + i, col)] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[(row0 + i, col)];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[(row0 + k, col)];
        }
        b[(row0 + i, col)] = s / l[(i, i)];
    }
}

/// Solve $L L^\top y = b$ for a vector in place.
pub fn cholesky_solve_vec(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[(i, k)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[k];
        }
        b[i] = s / l[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_a_spd_system() {
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0]);
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        assert!((&l * l.transpose() - &a).norm() < 1e-14);
        let mut b = [1.0, -2.0, 0.5];
        cholesky_solve_vec(&l, &mut b);
        let y = nalgebra::DVector::from_column_slice(&b);
        let r = &a * y - nalgebra::DVector::from_column_slice(&[1.0, -2.0, 0.5]);
        assert!(r.norm() < 1e-14);
    }

    #[test]
    fn cholesky_rejects_an_indefinite_matrix() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(cholesky_in_place(&mut a), Err(1));
    }
}

/// $A \leftarrow A + \alpha B$ for matrices of equal shape.
#[inline]
pub fn add_scaled(a: &mut DMatrix<f64>, alpha: f64, b: &DMatrix<f64>) {
    debug_assert_eq!(a.shape(), b.shape());
    for (x, y) in a.as_mut_slice().iter_mut().zip(b.as_slice()) {
        *x += alpha * y;
    }
}

/// $C \leftarrow \alpha A B + \beta C$ without allocating (nalgebra's `gemm` packs its
/// operands into fresh buffers through matrixmultiply; at these sizes a plain
/// column-major loop is both allocation-free and faster).
pub fn gemm(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.ncols());
    assert!(
        b.nrows() == k && c.nrows() == m && c.ncols() == n,
        "gemm: shapes do not agree"
    );
    let (a, bs) = (a.as_slice(), b.as_slice());
    let cs = c.as_mut_slice();
    for j in 0..n {
        let cj = &mut cs[j * m..(j + 1) * m];
        if beta == 0.0 {
            cj.fill(0.0);
        } else if beta != 1.0 {
            cj.iter_mut().for_each(|v| *v *= beta);
        }
        for p in 0..k {
            let s = alpha * bs[j * k + p];
            if s != 0.0 {
                let ap = &a[p * m..(p + 1) * m];
                for (ci, ai) in cj.iter_mut().zip(ap) {
                    *ci += s * ai;
                }
            }
        }
    }
}

#[cfg(test)]
mod gemm_tests {
    use super::*;

    #[test]
    fn gemm_equals_the_matrix_product() {
        let a = DMatrix::from_fn(5, 3, |i, j| (i as f64 + 1.0) * 0.3 - j as f64);
        let b = DMatrix::from_fn(3, 4, |i, j| (i * j) as f64 - 0.7 * i as f64 + 0.1);
        let c0 = DMatrix::from_fn(5, 4, |i, j| (i + 2 * j) as f64);
        for (alpha, beta) in [(1.0, 0.0), (0.5, 1.0), (-2.0, 0.25)] {
            let mut c = c0.clone();
            gemm(&mut c, alpha, &a, &b, beta);
            let expect = alpha * &a * &b + beta * &c0;
            assert!((c - expect).amax() < 1e-13);
        }
    }
}

/// $C \leftarrow \alpha A B^\top + \beta C$ without allocating.
pub fn gemm_nt(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    let (m, k, n) = (a.nrows(), a.ncols(), b.nrows());
    assert!(b.ncols() == k && c.nrows() == m && c.ncols() == n, "gemm_nt: shapes do not agree");
    for j in 0..n {
        for i in 0..m {
            let mut s = 0.0;
            for p in 0..k {
                s += a[(i, p)] * b[(j, p)];
            }
            c[(i, j)] = alpha * s + if beta == 0.0 { 0.0 } else { beta * c[(i, j)] };
        }
    }
}

/// Solve $x S = b$ for row `row` of `b` in place, with $S = LL^\top$ symmetric (so the
/// row solves like a column): used for gains $K = P H^\top S^{-1}$.
pub fn cholesky_solve_row(l: &DMatrix<f64>, b: &mut DMatrix<f64>, row: usize) {
    let n = l.nrows();
    for i in 0..n {
        let mut s = b[(row, i)];
        for k in 0..i {
            s -= l[(i, k)] * b[(row, k)];
        }
        b[(row, i)] = s / l[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[(row, i)];
        for k in (i + 1)..n {
            s -= l[(k, i)] * b[(row, k)];
        }
        b[(row, i)] = s / l[(i, i)];
    }
}

/// $A \leftarrow \tfrac12(A + A^\top)$.
pub fn symmetrize(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    for c in 0..n {
        for r in (c + 1)..n {
            let m = 0.5 * (a[(r, c)] + a[(c, r)]);
            a[(r, c)] = m;
            a[(c, r)] = m;
        }
    }
}
