//! Products with the state Jacobian $\partial f/\partial x$ by its structure, for the
//! RK4 stages' chain rule: most of its rows are copies or four-entry sums, and only the
//! N arm rows are dense.

use super::Robot;
use nalgebra::DMatrix;

impl Robot {
    /// $C \leftarrow C + \alpha\,(\partial f/\partial x)\,X$ (`x`, `c`: 4N × m) for the
    /// $\partial f/\partial x$ that [`Self::dynamics_jacobians`] left in `fx`, by its
    /// structure: the identity rows copy, the motor rows have four entries each; only the
    /// N arm rows are a dense product. Each entry sums the same nonzero terms in the same
    /// order as the dense product.
    pub(crate) fn add_state_jacobian_times(
        &self, fx: &DMatrix<f64>, alpha: f64, x: &DMatrix<f64>, c: &mut DMatrix<f64>,
    ) {
        let n = self.n_joints();
        let nx = 4 * n;
        assert!(
            fx.shape() == (nx, nx) && x.nrows() == nx && c.shape() == x.shape(),
            "add_state_jacobian_times: shapes do not agree"
        );
        // the two- and six-axis sizes with n a constant, which the compiler unrolls
        let (f, x, c) = (fx.as_slice(), x.as_slice(), c.as_mut_slice());
        match n {
            2 => state_jacobian_times(2, f, alpha, x, c),
            6 => state_jacobian_times(6, f, alpha, x, c),
            n => state_jacobian_times(n, f, alpha, x, c),
        }
    }
}

/// Robots up to this many joints keep the arm rows' sums in a fixed-size array.
const MAX_ARM_ROWS: usize = 8;

/// [`Robot::add_state_jacobian_times`] on column-major slices, N joints.
#[inline(always)]
fn state_jacobian_times(n: usize, f: &[f64], alpha: f64, x: &[f64], c: &mut [f64]) {
    let nx = 4 * n;
    for (xj, cj) in x.chunks_exact(nx).zip(c.chunks_exact_mut(nx)) {
        // (0 I) rows: q̇ of x
        for r in 0..2 * n {
            cj[r] += alpha * xj[2 * n + r];
        }
        // arm rows: dense, read down the columns of ∂f/∂x (contiguous) into N sums
        // that each add their terms in the order of the dense product
        if n <= MAX_ARM_ROWS {
            let mut acc = [0.0; MAX_ARM_ROWS];
            for (p, &xp) in xj.iter().enumerate() {
                let fp = &f[p * nx + 2 * n..p * nx + 3 * n];
                for (a, fr) in acc.iter_mut().zip(fp) {
                    *a += fr * xp;
                }
            }
            for (cr, a) in cj[2 * n..3 * n].iter_mut().zip(&acc) {
                *cr += alpha * a;
            }
        } else {
            for r in 2 * n..3 * n {
                let mut s = 0.0;
                for p in 0..nx {
                    s += f[p * nx + r] * xj[p];
                }
                cj[r] += alpha * s;
            }
        }
        // motor rows: diagonal blocks
        for i in 0..n {
            let r = 3 * n + i;
            let s = f[i * nx + r] * xj[i]
                + f[(n + i) * nx + r] * xj[n + i]
                + f[(2 * n + i) * nx + r] * xj[2 * n + i]
                + f[(3 * n + i) * nx + r] * xj[3 * n + i];
            cj[r] += alpha * s;
        }
    }
}
