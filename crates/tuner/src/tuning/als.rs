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
//! is a QP on the nonnegative cone (Clarabel). A full PSD $Q_w$ would need Clarabel's
//! SDP cone, which needs BLAS/LAPACK; it is not offered here. If $\mathcal A$ does not
//! have full column rank the answer is [`Error::NotIdentifiable`], not an arbitrary point.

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

/// Settings of [`als_diagonal`] (defaults in brackets).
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
}

impl Default for AlsSettings {
    fn default() -> Self {
        Self {
            lags: 15,
            burn_in: 100,
            trace_penalty: 0.0,
            rank_tol: 1e-8,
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
        let (n, p, gq) = (self.a.nrows(), self.c.nrows(), self.g.ncols());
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
        let mut m = DMatrix::zeros(lags * p * p, gq + p);
        for col in 0..gq + p {
            let (w, rmat) = if col < gq {
                let gi = self.g.column(col).into_owned();
                (&gi * gi.transpose(), DMatrix::zeros(p, p))
            } else {
                let mut r = DMatrix::zeros(p, p);
                r[(col - gq, col - gq)] = 1.0;
                (&al * &r * al.transpose(), r)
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
    let p = sys.c.nrows();
    if e.is_empty() || !e.len().is_multiple_of(p) {
        return Err(Error::LengthMismatch {
            what: "innovations".into(),
            expected: format!("M × {p} values, M > 0"),
            got: format!("{} values", e.len()),
        });
    }
    check_finite("innovations", e)?;
    let gq = sys.g.ncols();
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
        samples: m - settings.burn_in,
    })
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
