//! The estimators: [`ekf::Ekf`] (the paper's (3.3)–(3.5)) and [`ukf::Ukf`], sharing
//! the Gaussian estimate, the process-noise forms and the masked measurement update.

pub mod ekf;
pub mod ukf;

use crate::check::{check_finite, check_len};
use crate::error::{Error, Result};
use crate::linalg::{all_finite, cholesky_in_place, cholesky_solve_right, gemm_nt, symmetrize};
use nalgebra::{DMatrix, DVector};

/// A Gaussian estimate $\mathcal N(\hat x, P)$.
#[derive(Clone, Debug, PartialEq)]
pub struct Gaussian {
    /// The mean $\hat x$.
    pub x: DVector<f64>,
    /// The covariance $P$.
    pub p: DMatrix<f64>,
}

impl Gaussian {
    /// A validated estimate: `x` finite, `p` symmetric positive semi-definite.
    pub fn new(x: &[f64], p: DMatrix<f64>) -> Result<Self> {
        check_finite("x0", x)?;
        crate::error::check_covariance("P0", &p, x.len(), false)?;
        Ok(Self {
            x: DVector::from_column_slice(x),
            p,
        })
    }
}

/// How process noise enters the prediction.
#[derive(Clone, Debug, PartialEq)]
pub enum ProcessNoise {
    /// The paper's (3.3a): $Q_k = Q$, a constant $n_x × n_x$ matrix.
    Additive(DMatrix<f64>),
    /// The paper's (4.2): $Q_k = B(\hat x_k) Q_v B(\hat x_k)^\top$ with $B = \partial F/\partial w$
    /// and $Q_v$ the $n_w × n_w$ covariance of the noise inputs (torques).
    Input(DMatrix<f64>),
}

impl ProcessNoise {
    pub(crate) fn validate(&self, nx: usize, nw: usize) -> Result<()> {
        match self {
            ProcessNoise::Additive(q) => crate::error::check_covariance("Q", q, nx, false),
            ProcessNoise::Input(qv) => {
                if nw == 0 {
                    return Err(Error::InvalidSetting {
                        name: "process noise",
                        reason: "input-mapped noise needs a model with noise inputs (nw > 0)"
                            .into(),
                    });
                }
                crate::error::check_covariance("Qv", qv, nw, false)
            }
        }
    }
}

/// The checks every filter makes at construction: the models agree on the state, the
/// process noise fits the system, $R$ is a positive definite $n_z × n_z$ covariance.
pub(crate) fn check_models<S: crate::model::SystemModel, M: crate::model::MeasurementModel>(
    sys: &S,
    meas: &M,
    noise: &ProcessNoise,
    r: &DMatrix<f64>,
) -> Result<()> {
    if meas.nx() != sys.nx() {
        return Err(Error::DimensionMismatch {
            what: "measurement model state",
            expected: format!("length {} (the system's)", sys.nx()),
            got: format!("length {}", meas.nx()),
        });
    }
    noise.validate(sys.nx(), sys.nw())?;
    crate::error::check_covariance("R", r, meas.nz(), true)
}

/// What one measurement update did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct UpdateInfo {
    /// Normalised innovation squared $y^\top S^{-1} y$.
    pub nis: f64,
    /// Rows measured this sample (NaN rows of $z$ are left out).
    pub n_active: usize,
    /// $\log p(z_k \mid z_{1:k-1}) = -\tfrac12(\mathrm{NIS} + \log\det S + m\log 2\pi)$.
    pub log_likelihood: f64,
}

/// A recursive estimator: a measurement update then a time update per sample.
pub trait Estimator {
    /// Scratch space; after it exists, `update` and `predict` allocate nothing.
    type Workspace;
    /// State length.
    fn nx(&self) -> usize;
    /// Input length.
    fn nu(&self) -> usize;
    /// Measurement length.
    fn nz(&self) -> usize;
    /// A workspace for this estimator.
    fn new_workspace(&self) -> Self::Workspace;
    /// Measurement update (3.4) with $z_k$ (NaN = not measured) and $u_k$.
    fn update(
        &self,
        est: &mut Gaussian,
        ws: &mut Self::Workspace,
        z: &[f64],
        u: &[f64],
    ) -> Result<UpdateInfo>;
    /// Time update (3.5) with $u_k$.
    fn predict(&self, est: &mut Gaussian, ws: &mut Self::Workspace, u: &[f64]) -> Result<()>;
    /// The innovation $y_k$ of the last update (0 on rows not measured).
    fn innovation<'a>(&self, ws: &'a Self::Workspace) -> &'a [f64];
    /// The innovation covariance $S_k$ of the last update.
    fn innovation_covariance<'a>(&self, ws: &'a Self::Workspace) -> &'a DMatrix<f64>;
    /// $A_k = \partial F/\partial x$ at the last prediction, if the estimator linearises.
    fn transition_jacobian<'a>(&self, ws: &'a Self::Workspace) -> Option<&'a DMatrix<f64>>;
}

/// Scratch of the shared measurement update.
#[derive(Clone, Debug)]
pub(crate) struct UpdateScratch {
    pub z_pred: Vec<f64>,
    pub y: Vec<f64>,
    pub active: Vec<bool>,
    /// $S$ (without $R$ on entry to [`UpdateScratch::apply`], with it after).
    pub s: DMatrix<f64>,
    pub l: DMatrix<f64>,
    /// Cross covariance $P_{xz}$ ($= PH^\top$ for the EKF).
    pub pxz: DMatrix<f64>,
    pub k: DMatrix<f64>,
    pub ikh: DMatrix<f64>,
    pub tmp: DMatrix<f64>,
    pub kr: DMatrix<f64>,
    pub w: Vec<f64>,
}

impl UpdateScratch {
    pub fn new(nx: usize, nz: usize) -> Self {
        Self {
            z_pred: vec![0.0; nz],
            y: vec![0.0; nz],
            active: vec![false; nz],
            s: DMatrix::zeros(nz, nz),
            l: DMatrix::zeros(nz, nz),
            pxz: DMatrix::zeros(nx, nz),
            k: DMatrix::zeros(nx, nz),
            ikh: DMatrix::zeros(nx, nx),
            tmp: DMatrix::zeros(nx, nx),
            kr: DMatrix::zeros(nx, nz),
            w: vec![0.0; nz],
        }
    }

    /// Check `z` and mark its measured rows; `NaN` means "not measured".
    pub fn mark(&mut self, z: &[f64], u: &[f64], nz: usize, nu: usize) -> Result<()> {
        check_len("z", z, nz)?;
        check_len("u", u, nu)?;
        check_finite("u", u)?;
        for (i, &v) in z.iter().enumerate() {
            if v.is_infinite() {
                return Err(Error::NonFinite {
                    what: "z",
                    index: i,
                    value: v,
                });
            }
            self.active[i] = !v.is_nan();
        }
        Ok(())
    }

    /// The update from $S_0$ (in `s`), $P_{xz}$ (in `pxz`) and $\hat z$ (in `z_pred`):
    /// $S = S_0 + R$, $K = P_{xz}S^{-1}$, $\hat x \mathrel{+}= K y$ and
    /// $P \mathrel{-}= K P_{xz}^\top$ — or, with `joseph = Some(H)`, the Joseph form
    /// $P = (I-KH)P(I-KH)^\top + KRK^\top$, which stays symmetric positive semi-definite
    /// under rounding. Rows not measured get $y_i = 0$, $S_{ii} = 1$ and no coupling, so
    /// they change nothing.
    pub fn apply(
        &mut self,
        est: &mut Gaussian,
        z: &[f64],
        r: &DMatrix<f64>,
        joseph: Option<&DMatrix<f64>>,
    ) -> Result<UpdateInfo> {
        let (nx, nz) = (est.x.len(), z.len());
        let mut m = 0;
        for i in 0..nz {
            if self.active[i] {
                m += 1;
                self.y[i] = z[i] - self.z_pred[i];
                for j in 0..nz {
                    if self.active[j] {
                        self.s[(i, j)] += r[(i, j)];
                    }
                }
            } else {
                self.y[i] = 0.0;
                for j in 0..nz {
                    self.s[(i, j)] = 0.0;
                    self.s[(j, i)] = 0.0;
                }
                self.s[(i, i)] = 1.0;
                for c in 0..nx {
                    self.pxz[(c, i)] = 0.0;
                }
            }
        }
        symmetrize(&mut self.s);
        self.l.copy_from(&self.s);
        cholesky_in_place(&mut self.l).map_err(|pivot| Error::NotPositiveDefinite {
            what: "innovation covariance S",
            kind: "",
            value: self.s[(pivot, pivot)],
        })?;
        // NIS and log det S from the factor
        self.w.copy_from_slice(&self.y);
        let mut nis = 0.0;
        let mut det_l = 1.0;
        for i in 0..nz {
            let mut s = self.w[i];
            for k in 0..i {
                s -= self.l[(i, k)] * self.w[k];
            }
            self.w[i] = s / self.l[(i, i)];
            nis += self.w[i] * self.w[i];
            det_l *= self.l[(i, i)];
        }
        // log det S = 2 log Π L_ii: one logarithm, not nz, unless the product left the
        // normal range
        let logdet = if det_l.is_normal() {
            2.0 * det_l.ln()
        } else {
            (0..nz).map(|i| 2.0 * self.l[(i, i)].ln()).sum()
        };
        // K = Pxz S⁻¹
        self.k.copy_from(&self.pxz);
        cholesky_solve_right(&self.l, &mut self.k);
        for row in 0..nx {
            let mut dx = 0.0;
            for i in 0..nz {
                dx += self.k[(row, i)] * self.y[i];
            }
            est.x[row] += dx;
        }
        match joseph {
            None => gemm_nt(&mut est.p, -1.0, &self.k, &self.pxz, 1.0),
            Some(h) => {
                // I − K H
                crate::linalg::gemm(&mut self.ikh, -1.0, &self.k, h, 0.0);
                for i in 0..nx {
                    self.ikh[(i, i)] += 1.0;
                }
                crate::linalg::gemm(&mut self.tmp, 1.0, &self.ikh, &est.p, 0.0);
                gemm_nt(&mut est.p, 1.0, &self.tmp, &self.ikh, 0.0);
                crate::linalg::gemm(&mut self.kr, 1.0, &self.k, r, 0.0);
                gemm_nt(&mut est.p, 1.0, &self.kr, &self.k, 1.0);
            }
        }
        symmetrize(&mut est.p);
        check_estimate(est)?;
        let log_likelihood = -0.5 * (nis + logdet + m as f64 * (2.0 * std::f64::consts::PI).ln());
        Ok(UpdateInfo {
            nis,
            n_active: m,
            log_likelihood,
        })
    }
}

/// A finite mean and a covariance with a positive diagonal, or the reason why not.
pub(crate) fn check_estimate(est: &Gaussian) -> Result<()> {
    if !(all_finite(est.x.as_slice()) && all_finite(est.p.as_slice())) {
        check_finite("x̂", est.x.as_slice())?;
        check_finite("P", est.p.as_slice())?;
    }
    for i in 0..est.x.len() {
        // NaN was caught above, so a failed `>= 0` is a negative variance
        if est.p[(i, i)] < 0.0 {
            return Err(Error::NotPositiveDefinite {
                what: "P",
                kind: "semi-",
                value: est.p[(i, i)],
            });
        }
    }
    Ok(())
}
