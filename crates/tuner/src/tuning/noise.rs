//! Parameterisations of $(Q, R)$ by a vector $\theta$ of logarithms, $\theta = 0$ being
//! the initial guess $(\tilde Q, \tilde R)$.

use crate::error::{Error, Result};
use ekf::ProcessNoise;
use nalgebra::{DMatrix, DVector};

/// Which covariances the parameters scale.
#[derive(Clone, Debug, PartialEq)]
pub enum Parameterisation {
    /// The paper's section 3.2: $\tilde Q_\lambda = \mathrm{blockdiag}(\lambda_1 I, \lambda_2 I,
    /// \lambda_3 I, \lambda_4 I)\,\tilde Q$ over the blocks $(q_a, q_m, \dot q_a, \dot q_m)$
    /// of $N$ states each, $\tilde R_\lambda = \mathrm{blockdiag}(\lambda_5 I_N, I_{n_a})\tilde R$;
    /// $\theta = \log\lambda$, length 5.
    Lambda,
    /// A free multiplier per diagonal entry: $Q = D_q^{1/2}\tilde Q D_q^{1/2}$,
    /// $R = D_r^{1/2}\tilde R D_r^{1/2}$, $\theta = (\log D_q, \log D_r)$, length $n_x + n_z$.
    DiagonalQR,
    /// Torque noise (the paper's (4.2), [`ProcessNoise::Input`]):
    /// $Q_v = D^{1/2}\tilde Q_v D^{1/2}$ with one multiplier per noise input (per joint on
    /// the arm side, then on the motor side), and $\lambda_5$ on the encoder rows of $R$
    /// as in [`Parameterisation::Lambda`]; length $n_w + 1$.
    TorqueNoise,
    /// A full $Q = S\,\mathcal L\mathcal L^\top S$ with $S = \mathrm{diag}(\tilde Q)^{1/2}$ and
    /// $\mathcal L$ lower triangular, its diagonal $e^{\theta}$ and its strict lower part
    /// $\theta$ (log-Cholesky; row by row), then $\lambda_5$ on the encoder rows of $R$;
    /// length $n_x(n_x+1)/2 + 1$. $\theta = 0$ gives $\mathrm{diag}(\tilde Q)$.
    LogCholesky,
}

/// $(\tilde Q, \tilde R)$ and how $\theta$ scales them.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseModel {
    kind: Parameterisation,
    n_joints: usize,
    q_tilde: DMatrix<f64>,
    r_tilde: DMatrix<f64>,
}

/// `r_tilde` square, its first `n_joints > 0` rows the encoders' (for the
/// parameterisations that act on the encoder rows alone).
fn check_encoder_rows(r_tilde: &DMatrix<f64>, n_joints: usize) -> Result<()> {
    check_square("R̃", r_tilde)?;
    if n_joints == 0 || r_tilde.nrows() < n_joints {
        return Err(Error::LengthMismatch {
            what: "R̃".into(),
            expected: format!("at least the {n_joints} encoder rows (N > 0)"),
            got: format!("{} rows", r_tilde.nrows()),
        });
    }
    Ok(())
}

fn check_square(what: &str, m: &DMatrix<f64>) -> Result<()> {
    if m.nrows() != m.ncols() || m.nrows() == 0 {
        return Err(Error::LengthMismatch {
            what: what.into(),
            expected: "a non-empty square matrix".into(),
            got: format!("{} × {}", m.nrows(), m.ncols()),
        });
    }
    Ok(ekf::check::check_finite(what, m.as_slice())?)
}

impl NoiseModel {
    /// The paper's five λ: `q_tilde` is $4N × 4N$ (the state $(q_a, q_m, \dot q_a, \dot q_m)$),
    /// `r_tilde` is $(N + n_a) × (N + n_a)$, encoders first.
    pub fn lambda(q_tilde: DMatrix<f64>, r_tilde: DMatrix<f64>, n_joints: usize) -> Result<Self> {
        check_square("Q̃", &q_tilde)?;
        check_square("R̃", &r_tilde)?;
        if n_joints == 0 || q_tilde.nrows() != 4 * n_joints {
            return Err(Error::LengthMismatch {
                what: "Q̃".into(),
                expected: format!(
                    "4N × 4N = {0} × {0} for N = {n_joints} joints",
                    4 * n_joints
                ),
                got: format!("{} × {}", q_tilde.nrows(), q_tilde.ncols()),
            });
        }
        if r_tilde.nrows() < n_joints {
            return Err(Error::LengthMismatch {
                what: "R̃".into(),
                expected: format!("at least the {n_joints} encoder rows"),
                got: format!("{} rows", r_tilde.nrows()),
            });
        }
        Ok(Self {
            kind: Parameterisation::Lambda,
            n_joints,
            q_tilde,
            r_tilde,
        })
    }

    /// A multiplier per diagonal entry of $Q$ ($n_x × n_x$) and $R$ ($n_z × n_z$).
    pub fn diagonal(q_tilde: DMatrix<f64>, r_tilde: DMatrix<f64>) -> Result<Self> {
        check_square("Q̃", &q_tilde)?;
        check_square("R̃", &r_tilde)?;
        Ok(Self {
            kind: Parameterisation::DiagonalQR,
            n_joints: 0,
            q_tilde,
            r_tilde,
        })
    }

    /// Torque noise: `qv_tilde` is $n_w × n_w$ ($2N$ for the robot: arm side, motor side),
    /// `r_tilde` $(N + n_a) × (N + n_a)$.
    pub fn torque(qv_tilde: DMatrix<f64>, r_tilde: DMatrix<f64>, n_joints: usize) -> Result<Self> {
        check_square("Q̃v", &qv_tilde)?;
        check_encoder_rows(&r_tilde, n_joints)?;
        Ok(Self {
            kind: Parameterisation::TorqueNoise,
            n_joints,
            q_tilde: qv_tilde,
            r_tilde,
        })
    }

    /// Log-Cholesky full $Q$ around $\mathrm{diag}(\tilde Q)$ (`q_tilde` $n_x × n_x$,
    /// only its diagonal used) and $\lambda_5$ on the `n_joints` encoder rows of $\tilde R$.
    pub fn log_cholesky(
        q_tilde: DMatrix<f64>, r_tilde: DMatrix<f64>, n_joints: usize,
    ) -> Result<Self> {
        check_square("Q̃", &q_tilde)?;
        check_encoder_rows(&r_tilde, n_joints)?;
        Ok(Self {
            kind: Parameterisation::LogCholesky,
            n_joints,
            q_tilde,
            r_tilde,
        })
    }

    /// The parameterisation `kind` around an initial guess: `q_tilde` is $\tilde Q_v$
    /// ($2N × 2N$) for [`Parameterisation::TorqueNoise`], else $\tilde Q$ ($4N × 4N$);
    /// `r_tilde` is $(N + n_a) × (N + n_a)$, encoders first. The constructor of each
    /// kind checks the sizes.
    pub fn of_kind(
        kind: Parameterisation, q_tilde: DMatrix<f64>, r_tilde: DMatrix<f64>, n_joints: usize,
    ) -> Result<Self> {
        match kind {
            Parameterisation::TorqueNoise => Self::torque(q_tilde, r_tilde, n_joints),
            Parameterisation::Lambda => Self::lambda(q_tilde, r_tilde, n_joints),
            Parameterisation::LogCholesky => Self::log_cholesky(q_tilde, r_tilde, n_joints),
            Parameterisation::DiagonalQR => Self::diagonal(q_tilde, r_tilde),
        }
    }

    /// The parameterisation.
    pub fn kind(&self) -> &Parameterisation {
        &self.kind
    }

    /// $\tilde Q$ (or $\tilde Q_v$).
    pub fn q_tilde(&self) -> &DMatrix<f64> {
        &self.q_tilde
    }

    /// $\tilde R$.
    pub fn r_tilde(&self) -> &DMatrix<f64> {
        &self.r_tilde
    }

    /// Length of $\theta$.
    pub fn dim(&self) -> usize {
        match self.kind {
            Parameterisation::Lambda => 5,
            Parameterisation::DiagonalQR => self.q_tilde.nrows() + self.r_tilde.nrows(),
            Parameterisation::TorqueNoise => self.q_tilde.nrows() + 1,
            Parameterisation::LogCholesky => {
                let n = self.q_tilde.nrows();
                n * (n + 1) / 2 + 1
            }
        }
    }

    /// Names of the parameters (`"λ1"`, …, `"q3"`, `"r1"`, `"σ²_a1"`, …).
    pub fn names(&self) -> Vec<String> {
        match self.kind {
            Parameterisation::Lambda => (1..=5).map(|i| format!("λ{i}")).collect(),
            Parameterisation::DiagonalQR => (1..=self.q_tilde.nrows())
                .map(|i| format!("q{i}"))
                .chain((1..=self.r_tilde.nrows()).map(|i| format!("r{i}")))
                .collect(),
            Parameterisation::TorqueNoise => {
                let nw = self.q_tilde.nrows();
                let n = self.n_joints;
                (0..nw)
                    .map(|i| {
                        if nw == 2 * n {
                            let side = if i < n { "a" } else { "m" };
                            format!("σ²_{side}{}", i % n + 1)
                        } else {
                            format!("w{}", i + 1)
                        }
                    })
                    .chain(std::iter::once("λ5".to_string()))
                    .collect()
            }
            Parameterisation::LogCholesky => {
                let n = self.q_tilde.nrows();
                (0..n)
                    .flat_map(|r| {
                        (0..=r).map(move |c| {
                            if r == c {
                                format!("log L{r}{c}")
                            } else {
                                format!("L{r}{c}")
                            }
                        })
                    })
                    .chain(std::iter::once("λ5".to_string()))
                    .collect()
            }
        }
    }

    /// $(Q, R)$ at $\theta$ (of length [`NoiseModel::dim`]).
    pub fn noise(&self, theta: &[f64]) -> Result<(ProcessNoise, DMatrix<f64>)> {
        ekf::check::check_len("θ", theta, self.dim())?;
        ekf::check::check_finite("θ", theta)?;
        let (nq, nr) = (self.q_tilde.nrows(), self.r_tilde.nrows());
        let n = self.n_joints;
        if self.kind == Parameterisation::LogCholesky {
            let mut l = DMatrix::zeros(nq, nq);
            let mut k = 0;
            for r in 0..nq {
                for c in 0..=r {
                    l[(r, c)] = if r == c { theta[k].exp() } else { theta[k] };
                    k += 1;
                }
            }
            let sd = self.q_tilde.diagonal().map(|v| v.max(0.0).sqrt());
            let mut q = &l * l.transpose();
            for c in 0..nq {
                for r in 0..nq {
                    q[(r, c)] *= sd[r] * sd[c];
                }
            }
            let sr: Vec<f64> = (0..nr)
                .map(|i| if i < n { theta[k] } else { 0.0 })
                .collect();
            return Ok((ProcessNoise::Additive(q), scale(&self.r_tilde, &sr)));
        }
        let (sq, sr): (Vec<f64>, Vec<f64>) = match self.kind {
            Parameterisation::Lambda => (
                (0..nq).map(|i| theta[i / n]).collect(),
                (0..nr)
                    .map(|i| if i < n { theta[4] } else { 0.0 })
                    .collect(),
            ),
            Parameterisation::DiagonalQR => (theta[..nq].to_vec(), theta[nq..].to_vec()),
            Parameterisation::TorqueNoise => (
                theta[..nq].to_vec(),
                (0..nr)
                    .map(|i| if i < n { theta[nq] } else { 0.0 })
                    .collect(),
            ),
            Parameterisation::LogCholesky => unreachable!("handled above"),
        };
        let q = scale(&self.q_tilde, &sq);
        let r = scale(&self.r_tilde, &sr);
        let noise = match self.kind {
            Parameterisation::TorqueNoise => ProcessNoise::Input(q),
            _ => ProcessNoise::Additive(q),
        };
        Ok((noise, r))
    }
}

/// $D^{1/2} M D^{1/2}$ with $D = \mathrm{diag}(e^{\theta})$ (symmetric; $= DM$ for diagonal $M$).
fn scale(m: &DMatrix<f64>, log_d: &[f64]) -> DMatrix<f64> {
    let h = DVector::from_iterator(log_d.len(), log_d.iter().map(|t| (0.5 * t).exp()));
    let mut out = m.clone();
    for c in 0..m.ncols() {
        for r in 0..m.nrows() {
            out[(r, c)] *= h[r] * h[c];
        }
    }
    out
}
