//! Products with the state Jacobian $\partial f/\partial x$ by its structure, for the
//! RK4 stages' chain rule: most of its rows are copies or four-entry sums, and only the
//! N arm rows are dense.

use super::{Robot, RobotData};
use ekf::linalg::gemm;
use nalgebra::DMatrix;

/// From this many joints on the N dense arm rows are one product $\partial\ddot q_a/
/// \partial x\cdot X$ by [`gemm`], whose kernels take four or eight columns per
/// fused multiply–add where the processor has them; below, the unrolled loop of
/// [`state_jacobian_times`] is faster (two joints: 2 × 8 rows by 8 columns).
const GEMM_JOINTS: usize = 3;

impl Robot {
    /// $C \leftarrow C + \alpha\,(\partial f/\partial x)\,X$ (`x`, `c`: 4N × m) for the
    /// $\partial f/\partial x$ that [`Self::dynamics_jacobians`] left in `fx` (and its arm
    /// rows $\partial\ddot q_a/\partial x$ in `d`), by its structure: the identity rows
    /// copy, the motor rows have four entries each; only the N arm rows are a dense
    /// product, into `arm` (N × m) first from [`GEMM_JOINTS`] joints on.
    pub(crate) fn add_state_jacobian_times(
        &self, d: &RobotData, fx: &DMatrix<f64>, alpha: f64, x: &DMatrix<f64>,
        c: &mut DMatrix<f64>, arm: &mut DMatrix<f64>,
    ) {
        let n = self.n_joints();
        let nx = 4 * n;
        assert!(
            fx.shape() == (nx, nx)
                && x.nrows() == nx
                && c.shape() == x.shape()
                && arm.shape() == (n, x.ncols()),
            "add_state_jacobian_times: shapes do not agree"
        );
        debug_assert!(
            (0..nx).all(|col| (0..n).all(|r| fx[(2 * n + r, col)] == d.dqdd_dx[(r, col)])),
            "the arm rows of fx are the ∂q̈a/∂x of the same evaluation"
        );
        if n >= GEMM_JOINTS {
            gemm(arm, alpha, &d.dqdd_dx, x, 0.0);
        }
        // the two- and six-axis sizes with n a constant, which the compiler unrolls
        let (f, x, c) = (fx.as_slice(), x.as_slice(), c.as_mut_slice());
        let arm = (n >= GEMM_JOINTS).then_some(arm.as_slice());
        match n {
            2 => state_jacobian_times(2, f, alpha, x, c, None),
            6 => state_jacobian_times(6, f, alpha, x, c, arm),
            n => state_jacobian_times(n, f, alpha, x, c, arm),
        }
    }
}

/// [`Robot::add_state_jacobian_times`] on column-major slices, N joints; `arm`, if
/// given, holds $\alpha$ times the arm rows' product (N × m), else (N below
/// [`GEMM_JOINTS`]) the arm rows are summed here.
#[inline(always)]
fn state_jacobian_times(
    n: usize, f: &[f64], alpha: f64, x: &[f64], c: &mut [f64], arm: Option<&[f64]>,
) {
    let nx = 4 * n;
    for (j, (xj, cj)) in x.chunks_exact(nx).zip(c.chunks_exact_mut(nx)).enumerate() {
        // (0 I) rows: q̇ of x
        for r in 0..2 * n {
            cj[r] += alpha * xj[2 * n + r];
        }
        if let Some(arm) = arm {
            for (cr, a) in cj[2 * n..3 * n].iter_mut().zip(&arm[j * n..(j + 1) * n]) {
                *cr += a;
            }
        } else {
            // arm rows: read down the columns of ∂f/∂x (contiguous) into N sums that
            // each add their terms in the order of the dense product
            let mut acc = [0.0; GEMM_JOINTS];
            for (p, &xp) in xj.iter().enumerate() {
                let fp = &f[p * nx + 2 * n..p * nx + 3 * n];
                for (a, fr) in acc.iter_mut().zip(fp) {
                    *a += fr * xp;
                }
            }
            for (cr, a) in cj[2 * n..3 * n].iter_mut().zip(&acc) {
                *cr += alpha * a;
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
