//! The AVX-512 and AVX2 + FMA builds of the kernels, and AVX2 builds of the Cholesky
//! factorisation and solve past the sizes that unroll: the crate's only `unsafe`, the
//! call of a function compiled for instructions that are checked to exist first.

use super::Panel;

/// [`super::cholesky_slice`] compiled for AVX2, when this processor has it: its
/// column updates four wide instead of SSE2's two, the same operations in the same
/// order (no fused multiply–add), so the same result. `None`, having done nothing,
/// without AVX2.
#[inline]
pub(super) fn cholesky_slice(l: &mut [f64], n: usize) -> Option<Result<(), usize>> {
    if !std::is_x86_feature_detected!("avx2") {
        return None;
    }
    // SAFETY: the processor has the instruction set the function is compiled for
    Some(unsafe { cholesky_slice_avx2(l, n) })
}

#[target_feature(enable = "avx2")]
unsafe fn cholesky_slice_avx2(l: &mut [f64], n: usize) -> Result<(), usize> {
    super::cholesky_slice(l, n)
}

/// [`super::solve_right`] compiled for AVX2, as [`cholesky_slice`] is; `false`,
/// having done nothing, without AVX2.
#[inline]
pub(super) fn solve_right(ls: &[f64], n: usize, bs: &mut [f64], m: usize) -> bool {
    if !std::is_x86_feature_detected!("avx2") {
        return false;
    }
    // SAFETY: the processor has the instruction set the function is compiled for
    unsafe { solve_right_avx2(ls, n, bs, m) };
    true
}

#[target_feature(enable = "avx2")]
unsafe fn solve_right_avx2(ls: &[f64], n: usize, bs: &mut [f64], m: usize) {
    super::solve_right(ls, n, bs, m)
}

/// [`super::gemm_panels`] with AVX-512, else AVX2 + FMA, when this processor has
/// them (the standard library caches the answer, so asking costs a load); `false`,
/// having done nothing, when it has neither.
#[inline]
pub(super) fn gemm_panels<const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel,
) -> bool {
    if std::is_x86_feature_detected!("avx512f") {
        // SAFETY: the processor has the instruction set the function is compiled for
        unsafe { gemm_panels_avx512::<TRANS_B>(c, a, b, panel) };
        return true;
    }
    if !(std::is_x86_feature_detected!("avx2") && std::is_x86_feature_detected!("fma")) {
        return false;
    }
    // SAFETY: the processor has both instruction sets the function is compiled for
    unsafe { gemm_panels_avx2::<TRANS_B>(c, a, b, panel) };
    true
}

/// Eight columns per pass: each column of a panel of 8 rows is one eight-wide
/// register, eight accumulators of the 32.
#[target_feature(enable = "avx512f")]
unsafe fn gemm_panels_avx512<const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel,
) {
    super::gemm_panels::<8, true, TRANS_B>(c, a, b, panel);
}

/// Four columns per pass: eight four-wide accumulators, two registers of $A$'s panel
/// and a broadcast of $B$ fit the sixteen vector registers.
#[target_feature(enable = "avx2,fma")]
unsafe fn gemm_panels_avx2<const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel,
) {
    super::gemm_panels::<4, true, TRANS_B>(c, a, b, panel);
}
