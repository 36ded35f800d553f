//! The estimators: [`ekf::Ekf`] (the paper's (3.3)–(3.5)) and [`ukf::Ukf`], sharing
//! the Gaussian estimate, the process-noise forms and the masked measurement update.

pub mod ekf;
pub mod ukf;

use crate::check::{check_finite_named, check_len, check_shape, covariance_entry, NotCovariance};
use crate::error::{check_covariance_named, cholesky_failed, Error, Result};
use crate::linalg::{
    all_finite, cholesky_in_place, cholesky_solve_right, copy_lower_to_upper, forward_substitute,
    gemm_nt, gemm_nt_lower, symmetrize,
};
use crate::model::{MeasurementModel, SystemModel};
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
    /// A validated estimate: `x` finite, `p` symmetric positive semi-definite. Errors
    /// call the state entries `x[i]`; [`Gaussian::new_named`] and [`Estimator::prior`]
    /// name them.
    pub fn new(x: &[f64], p: DMatrix<f64>) -> Result<Self> {
        Self::new_named(x, p, |i| format!("x[{i}]"))
    }

    /// [`Gaussian::new`] with `name(i)` saying what state entry `i` is, e.g.
    /// [`SystemModel::state_name`]: "P0 is not positive semi-definite: the variance of
    /// q̇a of joint 1 (row 12) is -1e-5".
    pub fn new_named(x: &[f64], p: DMatrix<f64>, name: impl Fn(usize) -> String) -> Result<Self> {
        check_finite_named("x0", x, &name)?;
        if p.shape() != (x.len(), x.len()) {
            return Err(Error::DimensionMismatch {
                what: "P0",
                expected: format!("shape {n}×{n}, as x0 has length {n}", n = x.len()),
                got: format!("shape {}×{}", p.nrows(), p.ncols()),
            });
        }
        check_covariance_named("P0", &p, x.len(), false, &name)?;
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
    pub(crate) fn validate<S: SystemModel>(&self, sys: &S) -> Result<()> {
        match self {
            ProcessNoise::Additive(q) => {
                check_covariance_named("Q", q, sys.nx(), false, |i| sys.state_name(i))
            }
            ProcessNoise::Input(qv) => {
                if sys.nw() == 0 {
                    return Err(Error::InvalidSetting {
                        name: "process noise",
                        reason: "input-mapped noise needs a model with noise inputs (nw > 0)"
                            .into(),
                    });
                }
                check_covariance_named("Qv", qv, sys.nw(), false, |i| sys.noise_name(i))
            }
        }
    }
}

/// The checks every filter makes at construction: the models agree on the state, the
/// process noise fits the system, $R$ is a positive definite $n_z × n_z$ covariance.
pub(crate) fn check_models<S: SystemModel, M: MeasurementModel>(
    sys: &S, meas: &M, noise: &ProcessNoise, r: &DMatrix<f64>,
) -> Result<()> {
    if sys.nx() == 0 {
        return Err(Error::InvalidSetting {
            name: "system model",
            reason: "it has no states: there is nothing to estimate".into(),
        });
    }
    if meas.nx() != sys.nx() {
        return Err(Error::DimensionMismatch {
            what: "measurement model state",
            expected: format!("length {} (the system's)", sys.nx()),
            got: format!("length {}", meas.nx()),
        });
    }
    noise.validate(sys)?;
    check_covariance_named("R", r, meas.nz(), true, |i| meas.measurement_name(i))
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
        &self, est: &mut Gaussian, ws: &mut Self::Workspace, z: &[f64], u: &[f64],
    ) -> Result<UpdateInfo>;
    /// Time update (3.5) with $u_k$.
    fn predict(&self, est: &mut Gaussian, ws: &mut Self::Workspace, u: &[f64]) -> Result<()>;
    /// The innovation $y_k$ of the last update (0 on rows not measured).
    fn innovation<'a>(&self, ws: &'a Self::Workspace) -> &'a [f64];
    /// The innovation covariance $S_k$ of the last update.
    fn innovation_covariance<'a>(&self, ws: &'a Self::Workspace) -> &'a DMatrix<f64>;
    /// $A_k = \partial F/\partial x$ at the last prediction, if the estimator linearises.
    fn transition_jacobian<'a>(&self, ws: &'a Self::Workspace) -> Option<&'a DMatrix<f64>>;
    /// What state entry `i` is, for error messages (the system model's
    /// [`SystemModel::state_name`]; default `x[i]`).
    fn state_name(&self, i: usize) -> String {
        format!("x[{i}]")
    }
    /// What measurement row `i` is, for error messages (the measurement model's
    /// [`MeasurementModel::measurement_name`]; default `z[i]`).
    fn measurement_name(&self, i: usize) -> String {
        format!("z[{i}]")
    }
    /// The largest magnitude state entry `i` can physically have (the system model's
    /// [`SystemModel::state_limit`]; default unbounded).
    fn state_limit(&self, _i: usize) -> f64 {
        f64::INFINITY
    }
    /// A validated prior $\mathcal N(x_0, P_0)$ for this estimator: `x` of length
    /// [`Estimator::nx`] and finite, `p` symmetric positive semi-definite, and every
    /// $|x_{0,i}|$ and $\sqrt{P_{0,ii}}$ within [`Estimator::state_limit`]; errors name
    /// the state entries with [`Estimator::state_name`].
    fn prior(&self, x: &[f64], p: DMatrix<f64>) -> Result<Gaussian> {
        check_len("x0", x, self.nx())?;
        let g = Gaussian::new_named(x, p, |i| self.state_name(i))?;
        for i in 0..x.len() {
            let limit = self.state_limit(i);
            for (what, value) in [
                ("x0", x[i]),
                ("the standard deviation of P0", g.p[(i, i)].sqrt()),
            ] {
                if value.abs() > limit {
                    return Err(Error::Unphysical {
                        what,
                        name: self.state_name(i),
                        index: i,
                        value,
                        limit,
                    });
                }
            }
        }
        Ok(g)
    }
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
    /// Cross covariance $P_{xz}$ ($= PH^\top$ for the EKF); the Joseph form of
    /// [`UpdateScratch::apply`] reuses it as scratch.
    pub pxz: DMatrix<f64>,
    pub k: DMatrix<f64>,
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
            tmp: DMatrix::zeros(nx, nx),
            kr: DMatrix::zeros(nx, nz),
            w: vec![0.0; nz],
        }
    }

    /// Check `z` and mark its measured rows; `NaN` means "not measured".
    pub fn mark<S: SystemModel, M: MeasurementModel>(
        &mut self, z: &[f64], u: &[f64], sys: &S, meas: &M,
    ) -> Result<()> {
        check_len("z", z, meas.nz())?;
        check_input(u, sys)?;
        for (i, &v) in z.iter().enumerate() {
            if v.is_infinite() {
                return Err(Error::NonFinite {
                    what: "z",
                    index: i,
                    name: Some(meas.measurement_name(i)),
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
    /// they change nothing. Errors name the rows with `sys`'s and `meas`'s names.
    pub fn apply<S: SystemModel, M: MeasurementModel>(
        &mut self, est: &mut Gaussian, z: &[f64], r: &DMatrix<f64>, joseph: Option<&DMatrix<f64>>,
        sys: &S, meas: &M,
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
        // a prediction ẑ that is not finite on a measured row (rows not measured are 0)
        check_finite_named("innovation y = z − ẑ", &self.y, |i| {
            meas.measurement_name(i)
        })?;
        symmetrize(&mut self.s);
        self.l.copy_from(&self.s);
        cholesky_in_place(&mut self.l).map_err(|pivot| {
            cholesky_failed("innovation covariance S", &self.l, pivot, |i| {
                meas.measurement_name(i)
            })
        })?;
        // NIS and log det S from the factor
        self.w.copy_from_slice(&self.y);
        let (nis, det_l) = forward_substitute(&self.l, &mut self.w);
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
            // P − K Pxzᵀ and the Joseph form's products are symmetric: lower triangles only
            None => gemm_nt_lower(&mut est.p, -1.0, &self.k, &self.pxz, 1.0),
            Some(h) => {
                // (I − KH) P (I − KH)ᵀ + K R Kᵀ with (I − KH) P formed as P − K Pxzᵀ
                // (Pxz = P Hᵀ) and then (I − KH)ᵀ applied as − (·) Hᵀ Kᵀ: the same
                // congruence, a third fewer flops than forming I − KH (Pxz is free after
                // the gain)
                self.tmp.copy_from(&est.p);
                gemm_nt(&mut self.tmp, -1.0, &self.k, &self.pxz, 1.0);
                gemm_nt(&mut self.pxz, 1.0, &self.tmp, h, 0.0);
                est.p.copy_from(&self.tmp);
                gemm_nt_lower(&mut est.p, -1.0, &self.pxz, &self.k, 1.0);
                crate::linalg::gemm(&mut self.kr, 1.0, &self.k, r, 0.0);
                gemm_nt_lower(&mut est.p, 1.0, &self.kr, &self.k, 1.0);
            }
        }
        copy_lower_to_upper(&mut est.p);
        check_estimate(est, sys, AFTER_UPDATE)?;
        let log_likelihood = -0.5 * (nis + logdet + m as f64 * (2.0 * std::f64::consts::PI).ln());
        Ok(UpdateInfo {
            nis,
            n_active: m,
            log_likelihood,
        })
    }
}

/// The names of the estimate after the update.
pub(crate) const AFTER_UPDATE: (&str, &str) = ("x̂ after the update", "P after the update");
/// The names of the estimate after the prediction.
pub(crate) const AFTER_PREDICTION: (&str, &str) =
    ("x̂ after the prediction", "P after the prediction");

/// The estimate a step is given: sizes of the system, finite, no negative variance (its
/// fields are public, so it may not be what the last step left). Only the diagonal is
/// checked here, in O(n); an indefinite P with a positive diagonal is found at the next
/// factorisation that needs it (the UKF's sigma points, the EKF's innovation covariance
/// or its updated P), and named there.
pub(crate) fn check_given<S: SystemModel>(est: &Gaussian, sys: &S) -> Result<()> {
    let nx = sys.nx();
    check_len("x̂", est.x.as_slice(), nx)?;
    check_shape("P", &est.p, nx, nx)?;
    check_finite_estimate(est, sys, ("x̂", "P"))?;
    // a negative variance named at its state, before the products it would spoil blame
    // a measurement row (n comparisons; the tolerance of `crate::error::check_covariance`)
    if (0..nx).all(|i| est.p[(i, i)] >= 0.0) {
        return Ok(());
    }
    let scale = (0..nx).fold(f64::MIN_POSITIVE, |m, i| m.max(est.p[(i, i)].abs()));
    match (0..nx).find(|&i| est.p[(i, i)] < -1e-12 * scale) {
        None => Ok(()),
        Some(index) => Err(Error::from(NotCovariance::NegativeVariance {
            what: "P",
            kind: "semi-",
            index,
            name: sys.state_name(index),
            value: est.p[(index, index)],
        })),
    }
}

/// The input a step is given: of the system's length, finite.
#[inline]
pub(crate) fn check_input<S: SystemModel>(u: &[f64], sys: &S) -> Result<()> {
    check_len("u", u, sys.nu())?;
    Ok(check_finite_named("u", u, |i| sys.input_name(i))?)
}

/// The [`Estimator`] methods that a filter of this module answers from its models
/// (`self.sys`, `self.meas`) and its workspace's [`UpdateScratch`] (`ws.up`), written
/// once for the EKF and the UKF.
macro_rules! estimator_from_models {
    () => {
        fn nx(&self) -> usize {
            self.sys.nx()
        }
        fn nu(&self) -> usize {
            self.sys.nu()
        }
        fn nz(&self) -> usize {
            self.meas.nz()
        }
        fn innovation<'a>(&self, ws: &'a Self::Workspace) -> &'a [f64] {
            &ws.up.y
        }
        fn innovation_covariance<'a>(&self, ws: &'a Self::Workspace) -> &'a DMatrix<f64> {
            &ws.up.s
        }
        fn state_name(&self, i: usize) -> String {
            self.sys.state_name(i)
        }
        fn state_limit(&self, i: usize) -> f64 {
            self.sys.state_limit(i)
        }
        fn measurement_name(&self, i: usize) -> String {
            self.meas.measurement_name(i)
        }
    };
}
pub(crate) use estimator_from_models;

/// A finite mean and a covariance with a non-negative diagonal, or the reason why not,
/// naming the state entries with `sys`'s names; `what` names $\hat x$ and $P$.
pub(crate) fn check_estimate<S: SystemModel>(
    est: &Gaussian, sys: &S, what: (&'static str, &'static str),
) -> Result<()> {
    check_finite_estimate(est, sys, what)?;
    for i in 0..est.x.len() {
        // NaN was caught above, so a failed `>= 0` is a negative variance
        if est.p[(i, i)] < 0.0 {
            return Err(Error::from(NotCovariance::NegativeVariance {
                what: what.1,
                kind: "semi-",
                index: i,
                name: sys.state_name(i),
                value: est.p[(i, i)],
            }));
        }
    }
    Ok(())
}

#[inline]
fn check_finite_estimate<S: SystemModel>(
    est: &Gaussian, sys: &S, what: (&'static str, &'static str),
) -> Result<()> {
    if !(all_finite(est.x.as_slice()) && all_finite(est.p.as_slice())) {
        let n = est.x.len();
        check_finite_named(what.0, est.x.as_slice(), |i| sys.state_name(i))?;
        check_finite_named(what.1, est.p.as_slice(), |i| {
            covariance_entry(|k| sys.state_name(k), n, i)
        })?;
    }
    Ok(())
}
