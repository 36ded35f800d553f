//! Autocovariance least squares (Odelson, Rajamani & Rawlings, Automatica 2006) for a
//! linear time-invariant system $x_{k+1} = A x_k + G w_k$, $y_k = C x_k + v_k$,
//! $w \sim N(0, Q_w)$, $v \sim N(0, R)$, with **diagonal** $Q_w$ and $R$.
//!
//! A stationary, possibly suboptimal filter with gain $L$,
//! $\hat x_{k+1|k} = A\hat x_{k|k-1} + AL\,\mathcal Y_k$, has innovations
//! $\mathcal Y_k = y_k - C\hat x_{k|k-1}$ whose autocovariances are linear in $(Q_w, R)$:
//! with $\bar A = A - ALC$ and $P = \bar A P \bar A^\top + G Q_w G^\top + AL R L^\top A^\top$,
//! $$\mathcal C_0 = C P C^\top + R,\qquad \mathcal C_j = C\bar A^j P C^\top - C\bar A^{j-1} A L R \quad (j \ge 1).$$
//! Stacking $\mathrm{vec}\,\mathcal C_0 \ldots \mathrm{vec}\,\mathcal C_{N-1}$ gives
//! $\mathcal A\,\theta = b$ with $\theta = (\mathrm{diag}\,Q_w, \mathrm{diag}\,R)$; the
//! sample autocovariances $\hat{\mathcal C}_j = \frac1{M-j}\sum_k \mathcal Y_{k+j}\mathcal Y_k^\top$
//! give $\hat b$, and $\min_{\theta \ge 0} \lVert\mathcal A\theta - \hat b\rVert^2 + \rho\,\mathrm{tr}\,Q_w$
//! is a QP on the nonnegative cone (Clarabel) — [`als_diagonal`].
//!
//! For full symmetric $Q_w$, $R$ ([`als_psd`]) the unknowns are
//! $\theta = (\mathrm{vech}\,Q_w, \mathrm{vech}\,R)$ ([`vech`]; the columns of
//! [`AlsSystem::als_matrix_full`] are the autocovariances of the basis elements
//! $E_{ij} + E_{ji}$) and the constraints $Q_w \succeq 0$, $R \succeq 0$. Clarabel's SDP
//! cone needs BLAS/LAPACK, so this convex problem is solved by an accelerated projected
//! gradient (FISTA with restart) whose projection is a clipped symmetric
//! eigen-decomposition. In both cases, if $\mathcal A$ does not have full column rank the
//! answer is [`Error::NotIdentifiable`], not an arbitrary point.

use crate::error::{check_finite, Error, Result};
use crate::qp::solve_box_qp;
use nalgebra::DMatrix;

/// The LTI system and the filter gain of the ALS.
#[derive(Clone, Debug, PartialEq)]
pub struct AlsSystem {
    /// $A$ ($n × n$).
    pub a: DMatrix<f64>,
    /// $C$ ($p × n$).
    pub c: DMatrix<f64>,
    /// $G$ ($n × g$).
    pub g: DMatrix<f64>,
    /// The filter gain $L$ ($n × p$); $\bar A = A - ALC$ must be stable.
    pub l: DMatrix<f64>,
}

/// Settings of [`als_diagonal`] and [`als_psd`] (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlsSettings {
    /// Lags $N$ [15].
    pub lags: usize,
    /// Innovations dropped at the start (the filter's transient) [100].
    pub burn_in: usize,
    /// $\rho$ of the penalty $\rho\,\mathrm{tr}\,Q_w$ on the column-scaled problem [0].
    pub trace_penalty: f64,
    /// Singular values below `rank_tol` $\sigma_{max}$ of the column-scaled $\mathcal A$
    /// count as zero [1e-8].
    pub rank_tol: f64,
    /// [`als_psd`] stops when both the step and the fixed-point residual
    /// $\lVert z - \Pi(z - \nabla f(z)/L)\rVert$ of the scaled problem are below
    /// `psd_tol` $\max(1, \lVert z\rVert)$ [1e-10].
    pub psd_tol: f64,
    /// Iteration cap of [`als_psd`]'s accelerated projected gradient [100 000].
    pub psd_max_iter: usize,
}

impl Default for AlsSettings {
    fn default() -> Self {
        Self {
            lags: 15,
            burn_in: 100,
            trace_penalty: 0.0,
            rank_tol: 1e-8,
            psd_tol: 1e-10,
            psd_max_iter: 100_000,
        }
    }
}

/// The estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct AlsResult {
    /// $Q_w$ (diagonal, $g × g$).
    pub q: DMatrix<f64>,
    /// $R$ (diagonal, $p × p$).
    pub r: DMatrix<f64>,
    /// $\lVert\mathcal A\theta - \hat b\rVert$.
    pub residual: f64,
    /// Singular values of the column-scaled $\mathcal A$ (descending).
    pub singular_values: Vec<f64>,
    /// Innovations used.
    pub samples: usize,
}

impl AlsSystem {
    /// Check the shapes and that $\bar A$ is stable.
    pub fn new(a: DMatrix<f64>, c: DMatrix<f64>, g: DMatrix<f64>, l: DMatrix<f64>) -> Result<Self> {
        let n = a.nrows();
        let shape = |what: &str, m: &DMatrix<f64>, r: usize, cc: usize| -> Result<()> {
            if m.nrows() != r || m.ncols() != cc {
                return Err(Error::LengthMismatch {
                    what: what.into(),
                    expected: format!("{r} × {cc}"),
                    got: format!("{} × {}", m.nrows(), m.ncols()),
                });
            }
            check_finite(what, m.as_slice())
        };
        if n == 0 {
            return Err(Error::EmptyData { what: "A" });
        }
        shape("A", &a, n, n)?;
        shape("C", &c, c.nrows().max(1), n)?;
        shape("G", &g, n, g.ncols().max(1))?;
        shape("L", &l, n, c.nrows())?;
        let s = Self { a, c, g, l };
        let abar = s.a_bar();
        let rho = abar
            .clone()
            .complex_eigenvalues()
            .iter()
            .map(|e| e.norm())
            .fold(0.0, f64::max);
        if rho >= 1.0 {
            return Err(Error::InvalidSetting {
                name: "L",
                reason: format!(
                    "A − ALC has spectral radius {rho:.4} ≥ 1: the filter is not stable"
                ),
            });
        }
        Ok(s)
    }

    /// $\bar A = A - ALC$.
    pub fn a_bar(&self) -> DMatrix<f64> {
        &self.a - &self.a * &self.l * &self.c
    }

    /// The innovations $\mathcal Y_k$ of the filter over measurements `y` (M × p
    /// row-major) from $\hat x_{0|-1} = 0$.
    pub fn innovations(&self, y: &[f64]) -> Result<Vec<f64>> {
        let (n, p) = (self.a.nrows(), self.c.nrows());
        if y.is_empty() {
            return Err(Error::EmptyData {
                what: "measurements y",
            });
        }
        if !y.len().is_multiple_of(p) {
            return Err(Error::LengthMismatch {
                what: "y".into(),
                expected: format!("M × {p} values"),
                got: format!("{} values", y.len()),
            });
        }
        check_finite("y", y)?;
        let al = &self.a * &self.l;
        let mut x = nalgebra::DVector::zeros(n);
        let mut out = Vec::with_capacity(y.len());
        for yk in y.chunks(p) {
            let e = nalgebra::DVector::from_column_slice(yk) - &self.c * &x;
            out.extend_from_slice(e.as_slice());
            x = &self.a * &x + &al * &e;
        }
        Ok(out)
    }

    /// The ALS matrix $\mathcal A$ ($N p^2 × (g + p)$): column $i$ is the stacked
    /// autocovariance for $Q_w = e_ie_i^\top$, $R = 0$ ($i < g$) or $Q_w = 0$, $R = e_je_j^\top$.
    pub fn als_matrix(&self, lags: usize) -> DMatrix<f64> {
        let (p, gq) = (self.c.nrows(), self.g.ncols());
        let mut basis = Vec::with_capacity(gq + p);
        for i in 0..gq {
            basis.push(Basis::Q(i, i));
        }
        for i in 0..p {
            basis.push(Basis::R(i, i));
        }
        self.autocovariance_columns(lags, &basis)
    }

    /// The ALS matrix for full symmetric $Q_w$ and $R$ ($N p^2 × (g(g+1)/2 + p(p+1)/2)$):
    /// $\mathcal A\,[\mathrm{vech}\,Q_w; \mathrm{vech}\,R] = b$, with
    /// [`vech`] the column-major lower triangle. The column of the unknown $(Q_w)_{ij}$,
    /// $i \ge j$, is the stacked autocovariance for $Q_w = E_{ij} + E_{ji}$ ($E_{ii}$ if
    /// $i = j$), $R = 0$, and likewise for $R$; the diagonal columns are those of
    /// [`als_matrix`](Self::als_matrix).
    pub fn als_matrix_full(&self, lags: usize) -> DMatrix<f64> {
        let (p, gq) = (self.c.nrows(), self.g.ncols());
        let mut basis = Vec::with_capacity(gq * (gq + 1) / 2 + p * (p + 1) / 2);
        for j in 0..gq {
            for i in j..gq {
                basis.push(Basis::Q(i, j));
            }
        }
        for j in 0..p {
            for i in j..p {
                basis.push(Basis::R(i, j));
            }
        }
        self.autocovariance_columns(lags, &basis)
    }

    /// One column per basis element: $\mathrm{vec}\,\mathcal C_0 \ldots \mathrm{vec}\,\mathcal C_{N-1}$
    /// for $(Q_w, R) = $ that element.
    fn autocovariance_columns(&self, lags: usize, basis: &[Basis]) -> DMatrix<f64> {
        let (n, p) = (self.a.nrows(), self.c.nrows());
        let abar = self.a_bar();
        let al = &self.a * &self.l;
        // (I − Ā⊗Ā) vec P = vec W, column-major vec
        let kron = abar.kronecker(&abar);
        let lhs = DMatrix::<f64>::identity(n * n, n * n) - kron;
        let lu = lhs.lu();
        let lyap = |w: &DMatrix<f64>| -> DMatrix<f64> {
            let v = nalgebra::DVector::from_column_slice(w.as_slice());
            let p = lu.solve(&v).expect("I − Ā⊗Ā is invertible for a stable Ā");
            DMatrix::from_column_slice(n, n, p.as_slice())
        };
        let sym = |k: usize, i: usize, j: usize| -> DMatrix<f64> {
            let mut e = DMatrix::zeros(k, k);
            e[(i, j)] = 1.0;
            e[(j, i)] = 1.0;
            e
        };
        let mut m = DMatrix::zeros(lags * p * p, basis.len());
        for (col, b) in basis.iter().enumerate() {
            let (w, rmat) = match *b {
                Basis::Q(i, j) => {
                    let e = sym(self.g.ncols(), i, j);
                    (&self.g * e * self.g.transpose(), DMatrix::zeros(p, p))
                }
                Basis::R(i, j) => {
                    let r = sym(p, i, j);
                    (&al * &r * al.transpose(), r)
                }
            };
            let pm = lyap(&w);
            let pct = &pm * self.c.transpose();
            let mut apow = DMatrix::<f64>::identity(n, n); // Ā^j
            let mut apow_prev = DMatrix::<f64>::identity(n, n); // Ā^(j−1)
            for j in 0..lags {
                let mut cj = &self.c * &apow * &pct;
                if j == 0 {
                    cj += &rmat;
                } else {
                    cj -= &self.c * &apow_prev * &al * &rmat;
                }
                for (k, v) in cj.as_slice().iter().enumerate() {
                    m[(j * p * p + k, col)] = *v;
                }
                apow_prev.copy_from(&apow);
                apow = &abar * &apow;
            }
        }
        m
    }
}

/// A symmetric basis element $E_{ij} + E_{ji}$ ($E_{ii}$ if $i = j$) of $Q_w$ or of $R$.
#[derive(Clone, Copy)]
enum Basis {
    Q(usize, usize),
    R(usize, usize),
}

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

/// The stacked sample autocovariances $\hat b$ of innovations `e` (M × p), lags 0..N−1.
pub fn sample_autocovariances(e: &[f64], p: usize, lags: usize) -> Vec<f64> {
    let m = e.len() / p;
    let mut b = vec![0.0; lags * p * p];
    for j in 0..lags.min(m) {
        let norm = 1.0 / (m - j) as f64;
        for k in 0..m - j {
            let (yj, y0) = (&e[(k + j) * p..(k + j + 1) * p], &e[k * p..(k + 1) * p]);
            // column-major p × p: entry (r, c) = Y_{k+j}[r] Y_k[c]
            for c in 0..p {
                for r in 0..p {
                    b[j * p * p + c * p + r] += norm * yj[r] * y0[c];
                }
            }
        }
    }
    b
}

/// The diagonal ALS from measurements `y` (M × p row-major) of `sys`.
pub fn als_diagonal(sys: &AlsSystem, y: &[f64], settings: &AlsSettings) -> Result<AlsResult> {
    let e = sys.innovations(y)?;
    als_diagonal_from_innovations(sys, &e, settings)
}

/// The diagonal ALS from innovations `e` (M × p row-major) that a stationary filter with
/// the gain `sys.l` produced — e.g. a nonlinear filter $\hat x^+ = \hat x + L\mathcal Y$,
/// $\hat x_{k+1|k} = F(\hat x^+_k, u_k)$ on a robot, with `sys` its linearisation.
pub fn als_diagonal_from_innovations(
    sys: &AlsSystem,
    e: &[f64],
    settings: &AlsSettings,
) -> Result<AlsResult> {
    let (b, samples) = checked_autocovariances(sys, e, settings)?;
    let gq = sys.g.ncols();
    let p = sys.c.nrows();
    let a = sys.als_matrix(settings.lags);
    // column scaling: the unknowns may differ by many orders of magnitude
    let np = gq + p;
    let scale: Vec<f64> = (0..np)
        .map(|i| {
            let n = a.column(i).norm();
            if n > 0.0 {
                1.0 / n
            } else {
                1.0
            }
        })
        .collect();
    let mut as_ = a.clone();
    for i in 0..np {
        as_.column_mut(i).scale_mut(scale[i]);
    }
    let sv = as_.clone().singular_values();
    let mut svs: Vec<f64> = sv.iter().copied().collect();
    svs.sort_by(|x, y| y.total_cmp(x));
    let smax = svs.first().copied().unwrap_or(0.0);
    let rank = svs
        .iter()
        .filter(|&&s| s > settings.rank_tol * smax)
        .count();
    if rank < np {
        return Err(Error::NotIdentifiable {
            rank,
            parameters: np,
        });
    }
    let bv = nalgebra::DVector::from_column_slice(&b);
    let bscale = bv.norm().max(f64::MIN_POSITIVE);
    let bn = &bv / bscale;
    let hess = as_.transpose() * &as_ * 2.0;
    let mut q: Vec<f64> = (as_.transpose() * &bn * -2.0).iter().copied().collect();
    for qi in q.iter_mut().take(gq) {
        *qi += settings.trace_penalty;
    }
    let phi = solve_box_qp(&hess, &q, &vec![0.0; np], &vec![f64::INFINITY; np])?;
    let theta: Vec<f64> = (0..np).map(|i| phi[i] * scale[i] * bscale).collect();
    let th = nalgebra::DVector::from_column_slice(&theta);
    let residual = (&a * &th - &bv).norm();
    Ok(AlsResult {
        q: DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&theta[..gq])),
        r: DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&theta[gq..])),
        residual,
        singular_values: svs,
        samples,
    })
}

/// Check the innovations and the settings shared by both ALS variants; return $\hat b$
/// and the number of innovations after the burn-in.
fn checked_autocovariances(
    sys: &AlsSystem,
    e: &[f64],
    settings: &AlsSettings,
) -> Result<(Vec<f64>, usize)> {
    let p = sys.c.nrows();
    if e.is_empty() || !e.len().is_multiple_of(p) {
        return Err(Error::LengthMismatch {
            what: "innovations".into(),
            expected: format!("M × {p} values, M > 0"),
            got: format!("{} values", e.len()),
        });
    }
    check_finite("innovations", e)?;
    if settings.lags == 0 {
        return Err(Error::InvalidSetting {
            name: "lags",
            reason: "need at least lag 0".into(),
        });
    }
    if !(settings.trace_penalty >= 0.0 && settings.trace_penalty.is_finite()) {
        return Err(Error::InvalidSetting {
            name: "trace_penalty",
            reason: format!("must be finite and >= 0, is {}", settings.trace_penalty),
        });
    }
    let m = e.len() / p;
    if m <= settings.burn_in + settings.lags {
        return Err(Error::LengthMismatch {
            what: "y".into(),
            expected: format!(
                "more than burn_in + lags = {} samples",
                settings.burn_in + settings.lags
            ),
            got: format!("{m} samples"),
        });
    }
    let e = &e[settings.burn_in * p..];
    let b = sample_autocovariances(e, p, settings.lags);
    Ok((b, m - settings.burn_in))
}

/// The estimate of [`als_psd`].
#[derive(Clone, Debug, PartialEq)]
pub struct AlsPsdResult {
    /// $Q_w$ (symmetric positive semi-definite, $g × g$).
    pub q: DMatrix<f64>,
    /// $R$ (symmetric positive semi-definite, $p × p$).
    pub r: DMatrix<f64>,
    /// $\lVert\mathcal A\,[\mathrm{vech}\,Q_w; \mathrm{vech}\,R] - \hat b\rVert$ with
    /// $\mathcal A$ = [`AlsSystem::als_matrix_full`].
    pub residual: f64,
    /// Singular values of the scaled $\mathcal A$ (descending; see [`als_psd`]).
    pub singular_values: Vec<f64>,
    /// Innovations used.
    pub samples: usize,
    /// Iterations of the accelerated projected gradient.
    pub iterations: usize,
    /// Whether the stopping test (`psd_tol`) was met within `psd_max_iter` iterations;
    /// if not, `q` and `r` are the last (positive semi-definite) iterate.
    pub converged: bool,
}

/// The full ALS from measurements `y` (M × p row-major) of `sys`: symmetric positive
/// semi-definite $Q_w$ and $R$ (see [`als_psd_from_innovations`]).
pub fn als_psd(sys: &AlsSystem, y: &[f64], settings: &AlsSettings) -> Result<AlsPsdResult> {
    let e = sys.innovations(y)?;
    als_psd_from_innovations(sys, &e, settings)
}

/// The full ALS from innovations `e` (M × p row-major) of a stationary filter with the
/// gain `sys.l`:
/// $$\min_{Q_w \succeq 0,\ R \succeq 0}\ \lVert\mathcal A\,[\mathrm{vech}\,Q_w; \mathrm{vech}\,R] - \hat b\rVert^2 + \rho\,\mathrm{tr}\,\tilde Q_w$$
/// with $\mathcal A$ = [`AlsSystem::als_matrix_full`] and $\rho$ = `trace_penalty`.
///
/// **Scaling.** A diagonal congruence $Q_w = D_Q \tilde Q_w D_Q$, $R = D_R\tilde R D_R$
/// with $d_i = \lVert a_{ii}\rVert^{-1/2}$ ($a_{ii}$ the column of the diagonal entry)
/// gives the diagonal columns unit norm, as the column scaling of [`als_diagonal`]
/// does, and maps the PSD cone onto itself ($\tilde Q_w \succeq 0 \iff Q_w \succeq 0$);
/// so $\rho\,\mathrm{tr}\,\tilde Q_w$ is the penalty of the diagonal version. $\hat b$ is
/// divided by $\lVert\hat b\rVert$. The unknowns are $z = [\mathrm{svec}\,\tilde Q_w;
/// \mathrm{svec}\,\tilde R]$, the lower triangles with off-diagonal entries times
/// $\sqrt 2$, so that $\lVert z\rVert_2$ is the Frobenius norm and the Euclidean
/// projection $\Pi$ onto the constraint set is, block by block, the projection onto
/// the PSD cone: $S = V\Lambda V^\top \mapsto V\max(\Lambda, 0)V^\top$.
///
/// **Identifiability.** If the scaled $\mathcal A$ ($= M$) has fewer than
/// $g(g+1)/2 + p(p+1)/2$ singular values above `rank_tol` $\sigma_{max}$ the answer is
/// [`Error::NotIdentifiable`], before any iteration.
///
/// **Solver.** $f(z) = \lVert Mz - \hat b\rVert^2 + \rho\,t^\top z$ is convex with an
/// $L$-Lipschitz gradient $\nabla f = 2M^\top(Mz - \hat b) + \rho t$, $L = 2\lambda_{max}(M^\top M)$.
/// FISTA (Beck & Teboulle 2009) with step $1/L$,
/// $z_{k+1} = \Pi(y_k - \nabla f(y_k)/L)$, $y_{k+1} = z_{k+1} + \tfrac{t_k - 1}{t_{k+1}}(z_{k+1} - z_k)$,
/// restarts its momentum when $(y_k - z_{k+1})^\top(z_{k+1} - z_k) > 0$
/// (O'Donoghue & Candès 2015), which makes it linearly convergent on this strongly
/// convex problem. It starts from the projected unconstrained least-squares solution
/// and stops when $\lVert z_{k+1} - z_k\rVert$ and the fixed-point residual
/// $\lVert z_{k+1} - \Pi(z_{k+1} - \nabla f(z_{k+1})/L)\rVert$ (zero exactly at the
/// minimiser) are both at most `psd_tol` $\max(1, \lVert z_{k+1}\rVert)$, or after
/// `psd_max_iter` iterations.
pub fn als_psd_from_innovations(
    sys: &AlsSystem,
    e: &[f64],
    settings: &AlsSettings,
) -> Result<AlsPsdResult> {
    let (b, samples) = checked_autocovariances(sys, e, settings)?;
    if !(settings.psd_tol > 0.0 && settings.psd_tol.is_finite()) {
        return Err(Error::InvalidSetting {
            name: "psd_tol",
            reason: format!("must be finite and > 0, is {}", settings.psd_tol),
        });
    }
    if settings.psd_max_iter == 0 {
        return Err(Error::InvalidSetting {
            name: "psd_max_iter",
            reason: "need at least one iteration".into(),
        });
    }
    let (gq, p) = (sys.g.ncols(), sys.c.nrows());
    let (nq, nr) = (gq * (gq + 1) / 2, p * (p + 1) / 2);
    let np = nq + nr;
    let a = sys.als_matrix_full(settings.lags);
    // the lower-triangle entries (block, i, j) in the column order of als_matrix_full
    let mut entries = Vec::with_capacity(np);
    for (blk, k) in [(0, gq), (1, p)] {
        for j in 0..k {
            for i in j..k {
                entries.push((blk, i, j));
            }
        }
    }
    let diag_col = |blk: usize, i: usize| {
        entries
            .iter()
            .position(|&x| x == (blk, i, i))
            .expect("every diagonal entry has a column")
    };
    let d: Vec<Vec<f64>> = [(0, gq), (1, p)]
        .iter()
        .map(|&(blk, k)| {
            (0..k)
                .map(|i| {
                    let n = a.column(diag_col(blk, i)).norm();
                    if n > 0.0 {
                        1.0 / n.sqrt()
                    } else {
                        1.0
                    }
                })
                .collect()
        })
        .collect();
    // θ = scale ⊙ z (entries of Q_w, R from svec of the scaled matrices)
    let scale: Vec<f64> = entries
        .iter()
        .map(|&(blk, i, j)| {
            let s = d[blk][i] * d[blk][j];
            if i == j {
                s
            } else {
                s * std::f64::consts::FRAC_1_SQRT_2
            }
        })
        .collect();
    let mut ms = a.clone();
    for (k, s) in scale.iter().enumerate() {
        ms.column_mut(k).scale_mut(*s);
    }
    let mut svs: Vec<f64> = ms.clone().singular_values().iter().copied().collect();
    svs.sort_by(|x, y| y.total_cmp(x));
    let smax = svs.first().copied().unwrap_or(0.0);
    let rank = svs
        .iter()
        .filter(|&&s| s > settings.rank_tol * smax)
        .count();
    if rank < np {
        return Err(Error::NotIdentifiable {
            rank,
            parameters: np,
        });
    }
    let bv = nalgebra::DVector::from_column_slice(&b);
    let bscale = bv.norm().max(f64::MIN_POSITIVE);
    let h = ms.transpose() * &ms;
    let mtb = ms.transpose() * (&bv / bscale);
    let t = nalgebra::DVector::from_iterator(
        np,
        entries
            .iter()
            .map(|&(blk, i, j)| if blk == 0 && i == j { 1.0 } else { 0.0 }),
    );
    // ∇f(z) = 2(Hz − Mᵀb̂) + ρt
    let lin = &mtb * 2.0 - &t * settings.trace_penalty;
    let grad = |z: &nalgebra::DVector<f64>| -> nalgebra::DVector<f64> { &h * z * 2.0 - &lin };
    let lip = 2.0
        * h.clone()
            .symmetric_eigenvalues()
            .iter()
            .copied()
            .fold(0.0, f64::max);
    let project = |z: &nalgebra::DVector<f64>| -> nalgebra::DVector<f64> {
        let mut out = z.clone();
        let mut off = 0;
        for k in [gq, p] {
            let len = k * (k + 1) / 2;
            let proj = project_psd_svec(&z.as_slice()[off..off + len], k);
            out.as_mut_slice()[off..off + len].copy_from_slice(&proj);
            off += len;
        }
        out
    };
    // start: the projected unconstrained minimiser (H is positive definite: full rank)
    let z_ls = h
        .clone()
        .cholesky()
        .map(|ch| ch.solve(&(&lin * 0.5)))
        .unwrap_or_else(|| nalgebra::DVector::zeros(np));
    let mut z = project(&z_ls);
    let mut y = z.clone();
    let mut tk = 1.0_f64;
    let (mut iterations, mut converged) = (0, false);
    while iterations < settings.psd_max_iter {
        iterations += 1;
        let z_new = project(&(&y - grad(&y) / lip));
        let step = &z_new - &z;
        let tol = settings.psd_tol * z_new.norm().max(1.0);
        if step.norm() <= tol {
            let fp = &z_new - project(&(&z_new - grad(&z_new) / lip));
            if fp.norm() <= tol {
                z = z_new;
                converged = true;
                break;
            }
        }
        if (&y - &z_new).dot(&step) > 0.0 {
            // momentum points uphill: restart
            tk = 1.0;
            y = z_new.clone();
        } else {
            let t_new = 0.5 * (1.0 + (1.0 + 4.0 * tk * tk).sqrt());
            y = &z_new + &step * ((tk - 1.0) / t_new);
            tk = t_new;
        }
        z = z_new;
    }
    let theta: Vec<f64> = (0..np).map(|k| z[k] * scale[k] * bscale).collect();
    let th = nalgebra::DVector::from_column_slice(&theta);
    let residual = (&a * &th - &bv).norm();
    Ok(AlsPsdResult {
        q: unvech(&theta[..nq], gq),
        r: unvech(&theta[nq..], p),
        residual,
        singular_values: svs,
        samples,
        iterations,
        converged,
    })
}

/// The Frobenius projection onto the PSD cone of the $k × k$ symmetric matrix with
/// svec `v` (lower triangle, off-diagonals times $\sqrt 2$), returned as svec.
fn project_psd_svec(v: &[f64], k: usize) -> Vec<f64> {
    if k == 0 {
        return Vec::new();
    }
    let mut s = DMatrix::zeros(k, k);
    let mut it = v.iter();
    for j in 0..k {
        for i in j..k {
            let x = *it.next().expect("svec length");
            let x = if i == j {
                x
            } else {
                x * std::f64::consts::FRAC_1_SQRT_2
            };
            s[(i, j)] = x;
            s[(j, i)] = x;
        }
    }
    let eig = s.symmetric_eigen();
    let lam = eig.eigenvalues.map(|l| l.max(0.0));
    let psd = &eig.eigenvectors * DMatrix::from_diagonal(&lam) * eig.eigenvectors.transpose();
    let mut out = Vec::with_capacity(v.len());
    for j in 0..k {
        for i in j..k {
            let x = 0.5 * (psd[(i, j)] + psd[(j, i)]);
            out.push(if i == j {
                x
            } else {
                x * std::f64::consts::SQRT_2
            });
        }
    }
    out
}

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
