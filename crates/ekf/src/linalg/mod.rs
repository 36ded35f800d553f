//! Small dense kernels that work in place on preallocated storage.
//!
//! nalgebra's decompositions consume their matrix; the real-time path needs the
//! factor to live in a workspace, so the Cholesky factorisation is done here.
//!
//! These are the low level under the filters, for operands the caller sized once from
//! its model: like nalgebra's operators they panic on shapes that do not agree (each
//! says so under *Panics*). Everything in this crate that takes a user's vectors checks
//! their sizes first and reports [`crate::Error::DimensionMismatch`].

use nalgebra::DMatrix;

/// Lower Cholesky factorisation $A = L L^\top$ in place (lower triangle holds $L$,
/// the strict upper triangle is zeroed).
///
/// Returns `Err(j)` if $A$ is not positive definite: the pivot of row `j` (the
/// diagonal entry less what the rows before it explain) is not positive, or NaN. That
/// pivot is then left in `a[(j, j)]`, so that an error can report it.
///
/// # Panics
/// If `a` is not square.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "cholesky_in_place: the matrix must be square");
    let l = a.as_mut_slice();
    // sizes up to 8 (mass matrices, innovation covariances) run the same algorithm with
    // n a constant, which the compiler unrolls: the loop overhead was most of the cost
    macro_rules! fixed {
        ($($nn:literal)*) => {
            match n {
                $($nn => return cholesky_slice(l, $nn),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8);
    #[cfg(target_arch = "x86_64")]
    if let Some(done) = fma::cholesky_slice(l, n) {
        return done;
    }
    cholesky_slice(l, n)
}

/// [`cholesky_in_place`] on a column-major n × n slice: left-looking, column $j$ less
/// $L_{jk}$ times column $k$ for each $k < j$ with $L_{jk} \ne 0$, then one multiply by
/// the pivot's reciprocal. Column $j$ and the columns before it are split once per $j$
/// into slices of length $n$, indexed from there: for a constant $n$ the loops unroll
/// whole, and for any $n$ no bound is checked inside, so the column updates vectorise
/// (checked indices into the whole matrix kept the 24 × 24 factor scalar).
#[inline(always)]
fn cholesky_slice(l: &mut [f64], n: usize) -> Result<(), usize> {
    let l = &mut l[..n * n];
    for j in 0..n {
        let (done, rest) = l.split_at_mut(j * n);
        let cj = &mut rest[..n];
        for ck in done.chunks_exact(n) {
            let ljk = ck[j];
            if ljk != 0.0 {
                for i in j..n {
                    cj[i] -= ljk * ck[i];
                }
            }
        }
        let d = cj[j];
        if !(d.is_finite() && d > 0.0) {
            return Err(j);
        }
        let d = d.sqrt();
        cj[..j].fill(0.0);
        cj[j] = d;
        let inv = 1.0 / d;
        for x in &mut cj[j + 1..] {
            *x *= inv;
        }
    }
    Ok(())
}

/// Solve $L L^\top y = b$ in place on a contiguous slice of length n.
///
/// Each step multiplies by the reciprocal of the pivot rather than dividing by it: the
/// reciprocals depend on $L$ alone, so they leave the dependency chain through $b$ (at
/// these sizes the divisions' latency was most of the solve).
#[inline]
fn cholesky_solve_slice(l: &[f64], n: usize, b: &mut [f64]) {
    macro_rules! fixed {
        ($($nn:literal)*) => {
            match n {
                $($nn => return cholesky_solve_dyn(&l[..$nn * $nn], $nn, &mut b[..$nn]),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6 7 8);
    cholesky_solve_dyn(l, n, b)
}

#[inline(always)]
fn cholesky_solve_dyn(l: &[f64], n: usize, b: &mut [f64]) {
    // L y = b: column-oriented forward substitution
    for k in 0..n {
        let yk = b[k] * (1.0 / l[k * n + k]);
        b[k] = yk;
        if yk != 0.0 {
            for (x, y) in b[k + 1..n].iter_mut().zip(&l[k * n + k + 1..(k + 1) * n]) {
                *x -= yk * y;
            }
        }
    }
    // Lᵀ x = y: row i of Lᵀ is column i of L
    for i in (0..n).rev() {
        let col = &l[i * n + i + 1..(i + 1) * n];
        let s: f64 = col.iter().zip(&b[i + 1..n]).map(|(a, x)| a * x).sum();
        b[i] = (b[i] - s) * (1.0 / l[i * n + i]);
    }
}

/// Solve $L L^\top y = b$ for the column `col` of `b`, rows `row0 .. row0 + n`, in place.
///
/// # Panics
/// If those rows or that column are not in `b`.
pub fn cholesky_solve_column(l: &DMatrix<f64>, b: &mut DMatrix<f64>, row0: usize, col: usize) {
    let n = l.nrows();
    let r = b.nrows();
    assert!(
        row0 + n <= r && col < b.ncols(),
        "cholesky_solve_column: out of range"
    );
    cholesky_solve_slice(
        l.as_slice(),
        n,
        &mut b.as_mut_slice()[col * r + row0..col * r + row0 + n],
    );
}

/// Solve $L L^\top y = b$ for a vector in place.
///
/// # Panics
/// If `b` is shorter than `l` or `l` is not square.
pub fn cholesky_solve_vec(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = l.nrows();
    cholesky_solve_slice(l.as_slice(), n, &mut b[..n]);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A symmetric n × n matrix $B B^\top + \text{shift}\,E$ of a deterministic $B$.
    fn spd(n: usize, shift: f64) -> Vec<f64> {
        let b = DMatrix::from_fn(n, n, |i, j| ((3 * i + 7 * j + 1) % 11) as f64 / 5.0 - 1.0);
        let a = &b * b.transpose() + DMatrix::identity(n, n) * shift;
        a.as_slice().to_vec()
    }

    /// Whether entry (r, c) of an n × n matrix is outside the two diagonal blocks of
    /// [`case_matrix`]'s "blocks".
    fn off_block(n: usize, r: usize, c: usize) -> bool {
        (r < n / 2) != (c < n / 2)
    }

    /// The test matrices of the factorisation, by case: "definite" ([`spd`]); "first",
    /// failing at the first pivot; "last", failing at the last (its diagonal entry
    /// zeroed: the Schur complement there is negative); "blocks", block-diagonal, whose
    /// exact zeros the factorisation skips and keeps.
    fn case_matrix(n: usize, case: &str) -> DMatrix<f64> {
        let mut a =
            DMatrix::from_column_slice(n, n, &spd(n, if case == "first" { -50.0 } else { 0.1 }));
        match case {
            "last" => a[(n - 1, n - 1)] = 0.0,
            "blocks" => {
                a = DMatrix::from_fn(
                    n,
                    n,
                    |r, c| if off_block(n, r, c) { 0.0 } else { a[(r, c)] },
                )
            }
            _ => {}
        }
        a
    }

    #[test]
    fn cholesky_factors_or_reports_the_failed_pivot_at_every_size() {
        // 1..=8 take the constant-size path, 12 the general one ([`case_matrix`])
        for n in (1..=8).chain([12]) {
            for case in ["definite", "first", "last", "blocks"] {
                let a = case_matrix(n, case);
                let mut l = a.clone();
                let result = cholesky_in_place(&mut l);
                let what = format!("n = {n}, {case}");
                match case {
                    "first" => {
                        assert_eq!(result, Err(0), "{what}");
                        assert_eq!(l[(0, 0)], a[(0, 0)], "{what}: the pivot reported");
                    }
                    "last" => {
                        assert_eq!(result, Err(n - 1), "{what}");
                        // the pivot is the Schur complement of the leading block
                        let m = n - 1;
                        let schur = if m == 0 {
                            a[(0, 0)]
                        } else {
                            let lead = a.view((0, 0), (m, m)).into_owned().cholesky().unwrap();
                            let col = a.view((0, m), (m, 1)).into_owned();
                            a[(m, m)] - (col.transpose() * lead.solve(&col))[(0, 0)]
                        };
                        // (n = 1: the zeroed entry itself)
                        assert!(schur <= 0.0, "{what}: {schur}");
                        assert!(
                            (l[(m, m)] - schur).abs() <= 1e-12 * a.amax(),
                            "{what}: {} vs {schur}",
                            l[(m, m)]
                        );
                    }
                    _ => {
                        assert_eq!(result, Ok(()), "{what}");
                        let lower = l.lower_triangle();
                        assert_eq!(l, lower, "{what}: the upper triangle is zero");
                        assert!(
                            (&l * l.transpose() - &a).amax() <= 1e-13 * a.amax(),
                            "{what}"
                        );
                        if case == "blocks" {
                            for r in 0..n {
                                for c in 0..n {
                                    if off_block(n, r, c) {
                                        assert_eq!(l[(r, c)], 0.0, "{what}: L[{r},{c}]");
                                    }
                                }
                            }
                        }
                    }
                }
            }
        }
    }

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
    fn right_solve_gives_x_with_x_s_equal_b() {
        // 3 takes the constant-size path, 12 and 24 the general one
        for n in [3, 12, 24] {
            let a = DMatrix::from_column_slice(n, n, &spd(n, 0.5));
            let mut l = a.clone();
            cholesky_in_place(&mut l).unwrap();
            let b = DMatrix::from_fn(7, n, |i, j| (i as f64) - 0.5 * j as f64 + 0.3);
            let mut x = b.clone();
            cholesky_solve_right(&l, &mut x);
            let scale = a.amax() * x.amax();
            assert!((&x * &a - &b).amax() < 1e-12 * scale, "n = {n}");
        }
        let a = DMatrix::from_row_slice(3, 3, &[4.0, 2.0, 0.4, 2.0, 5.0, 1.0, 0.4, 1.0, 3.0]);
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let mut c = DMatrix::from_fn(6, 2, |i, j| (i + j) as f64);
        let col = DMatrix::from_fn(3, 1, |i, _| i as f64 + 1.0);
        c.view_mut((2, 1), (3, 1)).copy_from(&col);
        cholesky_solve_column(&l, &mut c, 2, 1);
        assert!((&a * c.view((2, 1), (3, 1)) - col).amax() < 1e-13);
    }

    /// The AVX2 builds run the same operations in the same order as the baseline, so
    /// they must give its bits exactly: definite, block-diagonal (the skipped zeros),
    /// and failing at the last pivot after every column before it was computed. (Under
    /// a plain `cargo test`, at opt-level 1, neither build is vectorised; the release
    /// profiles of the benches and CI are.)
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_builds_of_the_factor_and_solve_give_the_baseline_bits() {
        if !std::is_x86_feature_detected!("avx2") {
            return; // nothing to compare on this processor
        }
        for n in [9, 12, 24] {
            for case in ["definite", "blocks", "last"] {
                let a = case_matrix(n, case).as_slice().to_vec();
                let (mut base, mut wide) = (a.clone(), a);
                let r_base = cholesky_slice(&mut base, n);
                let r_wide = fma::cholesky_slice(&mut wide, n).unwrap();
                assert_eq!(r_base, r_wide, "n = {n}, {case}");
                assert_eq!(r_base.is_err(), case == "last", "n = {n}, {case}");
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&base), bits(&wide), "n = {n}, {case}");
                if r_base.is_err() {
                    assert_eq!(r_base, Err(n - 1), "n = {n}: the last pivot fails");
                    continue;
                }
                let m = 7;
                let b: Vec<f64> = (0..m * n).map(|k| (k % 13) as f64 * 0.37 - 2.0).collect();
                let (mut x_base, mut x_wide) = (b.clone(), b);
                solve_right(&base, n, &mut x_base, m);
                assert!(fma::solve_right(&base, n, &mut x_wide, m));
                assert_eq!(bits(&x_base), bits(&x_wide), "solve, n = {n}, {case}");
            }
        }
    }

    #[test]
    fn cholesky_rejects_an_indefinite_matrix() {
        let mut a = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert_eq!(cholesky_in_place(&mut a), Err(1));
    }
}

/// $w \leftarrow L^{-1}w$ by forward substitution with the lower triangle of `l`
/// ($n × n$, $n$ the length of `w`); returns $\lVert L^{-1}w\rVert^2$ (with $L$ the
/// Cholesky factor of $S$, the Mahalanobis distance $w^\top S^{-1}w$) and
/// $\prod_i L_{ii}$ ($= \sqrt{\det S}$).
#[inline]
pub(crate) fn forward_substitute(l: &DMatrix<f64>, w: &mut [f64]) -> (f64, f64) {
    let mut norm2 = 0.0;
    let mut det = 1.0;
    for i in 0..w.len() {
        let mut s = w[i];
        for k in 0..i {
            s -= l[(i, k)] * w[k];
        }
        w[i] = s / l[(i, i)];
        norm2 += w[i] * w[i];
        det *= l[(i, i)];
    }
    (norm2, det)
}

/// $A \leftarrow A + \alpha B$ for matrices of equal shape (checked in debug builds
/// only: it runs once per prediction).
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
///
/// # Panics
/// If the shapes do not agree.
pub fn gemm(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    gemm_dispatch::<false>(c, alpha, a, b, beta, false);
}

/// $C \leftarrow \alpha A B^\top + \beta C$ without allocating.
///
/// # Panics
/// If the shapes do not agree.
pub fn gemm_nt(c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64) {
    gemm_dispatch::<true>(c, alpha, a, b, beta, false);
}

/// The lower triangle of $C \leftarrow \alpha A B^\top + \beta C$ (square $C$), for
/// products known to be symmetric (a covariance's $A P A^\top$, $K P_{xz}^\top$): the
/// panels of rows skip the columns right of their last row, two thirds of [`gemm_nt`]'s
/// work at 24 rows and towards half for larger ones. Entries above the diagonal are left in any state (some
/// are computed, the rest untouched); [`copy_lower_to_upper`] completes $C$.
///
/// # Panics
/// If the shapes do not agree or $C$ is not square.
pub fn gemm_nt_lower(
    c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64,
) {
    assert!(c.is_square(), "gemm_nt_lower: C must be square");
    gemm_dispatch::<true>(c, alpha, a, b, beta, true);
}

/// Copy the strict lower triangle of the square `a` onto its upper triangle, after
/// [`gemm_nt_lower`].
///
/// # Panics
/// If `a` is not square.
pub fn copy_lower_to_upper(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    assert_eq!(
        n,
        a.ncols(),
        "copy_lower_to_upper: the matrix must be square"
    );
    let a = &mut a.as_mut_slice()[..n * n];
    for c in 0..n {
        for r in (c + 1)..n {
            a[r * n + c] = a[c * n + r];
        }
    }
}

/// Column-major $C$ (m × n) $\leftarrow \alpha A B + \beta C$ ($A$: m × k; $B$: k × n, or
/// n × k when `TRANS_B`), after checking those shapes. The rows go in panels of
/// [`GEMM_PANEL`] and one of the remaining m mod [`GEMM_PANEL`], each a kernel with the
/// panel's columns of $C$ held in fixed-size accumulators, which the compiler unrolls and
/// vectorises. The baseline kernels skip the columns of $A$ that a zero entry of $B$
/// multiplies, so for finite $A$ the result is that of the dense product. With `lower`,
/// a panel computes only the columns that reach its rows' part of the lower triangle.
///
/// On x86-64 processors with AVX-512, or AVX2 and FMA (detected once, at run time), the
/// same kernels are compiled for those instructions and take eight or four columns per
/// pass: eight- or four-wide fused multiply–adds, against SSE2's two-wide multiplies
/// and adds of the baseline build. The results differ from the baseline's by rounding
/// only (one rounding per multiply–add instead of two).
fn gemm_dispatch<const TRANS_B: bool>(
    c: &mut DMatrix<f64>, alpha: f64, a: &DMatrix<f64>, b: &DMatrix<f64>, beta: f64, lower: bool,
) {
    let (m, k) = a.shape();
    let (kb, n) = if TRANS_B {
        (b.ncols(), b.nrows())
    } else {
        b.shape()
    };
    assert!(
        kb == k && c.shape() == (m, n),
        "{}: shapes do not agree",
        if TRANS_B { "gemm_nt" } else { "gemm" }
    );
    let (c, a, b) = (c.as_mut_slice(), a.as_slice(), b.as_slice());
    let panel = Panel {
        m,
        k,
        n,
        alpha,
        beta,
        lower,
    };
    #[cfg(target_arch = "x86_64")]
    if fma::gemm_panels::<TRANS_B>(c, a, b, &panel) {
        return;
    }
    gemm_panels::<2, false, TRANS_B>(c, a, b, &panel);
}

/// The AVX-512 and AVX2 + FMA builds of the kernels, and AVX2 builds of the Cholesky
/// factorisation and solve past the sizes that unroll: the crate's only `unsafe`, the
/// call of a function compiled for instructions that are checked to exist first.
#[cfg(target_arch = "x86_64")]
#[allow(unsafe_code)]
mod fma;

/// Every panel of rows of [`gemm_dispatch`]'s product, `NC` columns of $C$ per pass,
/// with fused multiply–adds when `FMA` (only where the target has them: elsewhere
/// `mul_add` is a library call).
#[inline(always)]
fn gemm_panels<const NC: usize, const FMA: bool, const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel,
) {
    let m = panel.m;
    let mut row0 = 0;
    while m - row0 >= GEMM_PANEL {
        gemm_panel::<GEMM_PANEL, NC, FMA, TRANS_B>(c, a, b, panel, row0);
        row0 += GEMM_PANEL;
    }
    macro_rules! rest {
        ($($mm:literal)*) => {
            match m - row0 {
                $($mm => gemm_panel::<$mm, NC, FMA, TRANS_B>(c, a, b, panel, row0),)*
                _ => {}
            }
        };
    }
    rest!(1 2 3 4 5 6 7);
}

/// Rows per panel of [`gemm_dispatch`]: in the baseline build two accumulators of 8 fill
/// half of the 16 vector registers of x86-64's SSE2, so nothing spills (panels of 16
/// did); with AVX2, four of them fill eight of its sixteen; with AVX-512 each is one
/// register, eight of its 32.
const GEMM_PANEL: usize = 8;

/// The shapes and scalars of one [`gemm_dispatch`].
struct Panel {
    m: usize,
    k: usize,
    n: usize,
    alpha: f64,
    beta: f64,
    lower: bool,
}

/// Rows `row0 .. row0 + M` of [`gemm_dispatch`]'s product: blocks of `NC` columns of $C$
/// (each load of $A$'s panel serves all of them; their sums are independent chains, so
/// none waits on its own additions' latency), then one of four (when `NC` is 8), then
/// pairs (baseline build), then single columns.
#[inline(always)]
fn gemm_panel<const M: usize, const NC: usize, const FMA: bool, const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel, row0: usize,
) {
    // with `lower`, the columns up to the panel's last row
    let ncols = if panel.lower {
        panel.n.min(row0 + M)
    } else {
        panel.n
    };
    let mut j = 0;
    while j + NC <= ncols {
        gemm_columns::<M, NC, FMA, TRANS_B>(c, a, b, panel, row0, j);
        j += NC;
    }
    if NC > 4 && j + 4 <= ncols {
        gemm_columns::<M, 4, FMA, TRANS_B>(c, a, b, panel, row0, j);
        j += 4;
    }
    // pairs in the baseline build only: the SIMD builds vectorise a pair's two
    // accumulators across each other (with spills), and run faster column by column
    while !FMA && j + 2 <= ncols {
        gemm_columns::<M, 2, FMA, TRANS_B>(c, a, b, panel, row0, j);
        j += 2;
    }
    while j < ncols {
        gemm_columns::<M, 1, FMA, TRANS_B>(c, a, b, panel, row0, j);
        j += 1;
    }
}

/// Columns `j .. j + NC` of rows `row0 .. row0 + M` of [`gemm_dispatch`]'s product.
#[inline(always)]
fn gemm_columns<const M: usize, const NC: usize, const FMA: bool, const TRANS_B: bool>(
    c: &mut [f64], a: &[f64], b: &[f64], panel: &Panel, row0: usize, j: usize,
) {
    let Panel {
        m,
        k,
        n,
        alpha,
        beta,
        ..
    } = *panel;
    // B(p, j + q): row p of the n × k Bᵀ's block when `TRANS_B` (one slice), else
    // entry p of each of the block's k-long columns of B (bounds checked once each)
    let bcols: [&[f64]; NC] = std::array::from_fn(|q| {
        if TRANS_B {
            &b[..0]
        } else {
            &b[(j + q) * k..(j + q + 1) * k]
        }
    });
    let mut acc = [[0.0; M]; NC];
    for p in 0..k {
        let ap: &[f64; M] = a[p * m + row0..p * m + row0 + M]
            .try_into()
            .expect("M rows");
        let s: [f64; NC] = if TRANS_B {
            b[p * n + j..p * n + j + NC].try_into().expect("NC columns")
        } else {
            std::array::from_fn(|q| bcols[q][p])
        };
        // the Jacobians' structural zeros (half of an Euler Φ, most of the encoder
        // rows of H) cost the baseline build a predictable branch, not a column; in the
        // SIMD builds the branch costs more than the work it skips (twice the time of
        // a dense 24 × 24 product), so they do all of it
        if FMA || s.iter().any(|&s| s != 0.0) {
            for q in 0..NC {
                for i in 0..M {
                    acc[q][i] = if FMA {
                        s[q].mul_add(ap[i], acc[q][i])
                    } else {
                        acc[q][i] + s[q] * ap[i]
                    };
                }
            }
        }
    }
    for (q, acc) in acc.iter().enumerate() {
        let cj = &mut c[(j + q) * m + row0..(j + q) * m + row0 + M];
        for i in 0..M {
            cj[i] = alpha * acc[i] + if beta == 0.0 { 0.0 } else { beta * cj[i] };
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
        // every panel size, one panel and several, plain and transposed
        for m in [1, 3, 8, 16, 17, 24, 36, 40] {
            let a = DMatrix::from_fn(m, 5, |i, j| ((i * 7 + j * 3) % 11) as f64 - 5.0);
            let b = DMatrix::from_fn(5, 4, |i, j| ((i * 5 + j) % 7) as f64 * 0.5 - 1.0);
            let c0 = DMatrix::from_fn(m, 4, |i, j| (i + j) as f64);
            let mut c = c0.clone();
            gemm(&mut c, 0.5, &a, &b, 2.0);
            assert!(
                (&c - (0.5 * &a * &b + 2.0 * &c0)).amax() < 1e-12,
                "gemm m = {m}"
            );
            let bt = b.transpose();
            let mut c = c0.clone();
            gemm_nt(&mut c, -1.0, &a, &bt, 1.0);
            assert!(
                (&c - (-1.0 * &a * &b + &c0)).amax() < 1e-12,
                "gemm_nt m = {m}"
            );
        }
        // every number of columns: blocks of four (AVX2), pairs and a last single one
        for n in 1..=9 {
            let a = DMatrix::from_fn(19, 6, |i, j| ((i * 3 + j * 5) % 7) as f64 - 2.5);
            let b = DMatrix::from_fn(6, n, |i, j| ((i + 2 * j) % 5) as f64 * 0.25 - 0.5);
            let c0 = DMatrix::from_fn(19, n, |i, j| (i as f64) - (j as f64));
            let mut c = c0.clone();
            gemm(&mut c, 1.5, &a, &b, -1.0);
            assert!((&c - (1.5 * &a * &b - &c0)).amax() < 1e-12, "gemm n = {n}");
        }
        // the lower triangle of a symmetric product, completed by copying
        for m in [3, 8, 13, 24, 36] {
            let a = DMatrix::from_fn(m, 7, |i, j| ((i * 5 + j * 3) % 13) as f64 - 6.0);
            let p = DMatrix::from_fn(7, 7, |i, j| 1.0 / (1.0 + i as f64 + j as f64));
            let ap = &a * &p;
            let c0 = DMatrix::from_fn(m, m, |i, j| (i * j) as f64 + (i + j) as f64);
            let mut c = c0.clone();
            gemm_nt_lower(&mut c, 0.5, &ap, &a, 2.0);
            copy_lower_to_upper(&mut c);
            let expect = 0.5 * &ap * a.transpose() + 2.0 * &c0;
            for j in 0..m {
                for i in j..m {
                    assert!(
                        (c[(i, j)] - expect[(i, j)]).abs() < 1e-10,
                        "gemm_nt_lower m = {m}"
                    );
                    assert_eq!(c[(j, i)], c[(i, j)], "copy_lower_to_upper m = {m}");
                }
            }
        }
    }

    /// Both builds of the kernels (baseline SSE2 and, where the processor has them,
    /// AVX2 + FMA) give the dense product, on the filters' sizes.
    #[test]
    fn baseline_and_fma_kernels_both_give_the_product() {
        for (m, k, n) in [
            (8, 8, 8),
            (24, 24, 24),
            (12, 24, 24),
            (24, 24, 12),
            (30, 6, 30),
        ] {
            let a = DMatrix::from_fn(m, k, |i, j| ((i * 7 + j * 3) % 11) as f64 * 0.1 - 0.5);
            let b = DMatrix::from_fn(k, n, |i, j| ((i * 5 + j * 2) % 13) as f64 * 0.2 - 1.0);
            let expect = &a * &b;
            let panel = Panel {
                m,
                k,
                n,
                alpha: 1.0,
                beta: 0.0,
                lower: false,
            };
            let mut c = DMatrix::zeros(m, n);
            gemm_panels::<2, false, false>(c.as_mut_slice(), a.as_slice(), b.as_slice(), &panel);
            assert!((&c - &expect).amax() < 1e-12, "baseline {m}×{k}×{n}");
            #[cfg(target_arch = "x86_64")]
            {
                let mut c = DMatrix::zeros(m, n);
                let ran =
                    fma::gemm_panels::<false>(c.as_mut_slice(), a.as_slice(), b.as_slice(), &panel);
                if ran {
                    assert!((&c - &expect).amax() < 1e-12, "AVX2 + FMA {m}×{k}×{n}");
                }
            }
        }
    }
}

/// Solve $X S = B$ in place (`b` ← $X$, any number of rows), with $S = LL^\top$ given by
/// its factor `l`: the gain $K = P_{xz}S^{-1}$. Column operations only, so contiguous.
///
/// # Panics
/// If `b` does not have as many columns as `l`.
pub fn cholesky_solve_right(l: &DMatrix<f64>, b: &mut DMatrix<f64>) {
    let n = l.nrows();
    let m = b.nrows();
    assert_eq!(b.ncols(), n, "cholesky_solve_right: shapes do not agree");
    let (ls, bs) = (l.as_slice(), b.as_mut_slice());
    // innovation covariances are small: n a constant, the loops unroll
    macro_rules! fixed {
        ($($nn:literal)*) => {
            match n {
                $($nn => return solve_right(&ls[..$nn * $nn], $nn, bs, m),)*
                _ => {}
            }
        };
    }
    fixed!(1 2 3 4 5 6);
    #[cfg(target_arch = "x86_64")]
    if fma::solve_right(ls, n, bs, m) {
        return;
    }
    solve_right(ls, n, bs, m)
}

#[inline(always)]
fn solve_right(ls: &[f64], n: usize, bs: &mut [f64], m: usize) {
    // Y Lᵀ = B: Y[:, i] = (B[:, i] − Σ_{k<i} Y[:, k] L[i, k]) / L[i, i]
    for i in 0..n {
        let (done, rest) = bs.split_at_mut(i * m);
        let bi = &mut rest[..m];
        for k in 0..i {
            let lik = ls[k * n + i];
            if lik != 0.0 {
                for (x, y) in bi.iter_mut().zip(&done[k * m..(k + 1) * m]) {
                    *x -= lik * y;
                }
            }
        }
        let inv = 1.0 / ls[i * n + i];
        bi.iter_mut().for_each(|x| *x *= inv);
    }
    // X L = Y: X[:, i] = (Y[:, i] − Σ_{k>i} X[:, k] L[k, i]) / L[i, i], i descending
    for i in (0..n).rev() {
        let (head, done) = bs.split_at_mut((i + 1) * m);
        let bi = &mut head[i * m..];
        for k in (i + 1)..n {
            let lki = ls[i * n + k];
            if lki != 0.0 {
                let xk = &done[(k - i - 1) * m..(k - i) * m];
                for (x, y) in bi.iter_mut().zip(xk) {
                    *x -= lki * y;
                }
            }
        }
        let inv = 1.0 / ls[i * n + i];
        bi.iter_mut().for_each(|x| *x *= inv);
    }
}

/// $A \leftarrow \tfrac12(A + A^\top)$.
///
/// # Panics
/// If `a` is not square.
pub fn symmetrize(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    assert_eq!(n, a.ncols(), "symmetrize: the matrix must be square");
    let a = &mut a.as_mut_slice()[..n * n];
    for c in 0..n {
        for r in (c + 1)..n {
            let m = 0.5 * (a[c * n + r] + a[r * n + c]);
            a[c * n + r] = m;
            a[r * n + c] = m;
        }
    }
}

/// Whether every entry of `v` is finite, without branching per entry (so that it
/// vectorises); callers find the offending entry only when this says no.
#[inline]
pub fn all_finite(v: &[f64]) -> bool {
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    // an entry is inf or NaN exactly when its exponent bits are all set
    let mut acc = [0u64; 4];
    let (chunks, rest) = v.as_chunks::<4>();
    for c in chunks {
        for i in 0..4 {
            acc[i] |= u64::from(c[i].to_bits() & EXP == EXP);
        }
    }
    let mut any = acc.iter().fold(0, |a, b| a | b);
    for x in rest {
        any |= u64::from(x.to_bits() & EXP == EXP);
    }
    any == 0
}
