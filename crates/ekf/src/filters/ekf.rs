//! The extended Kalman filter of the paper's (3.3)–(3.5).
//!
//! Measurement update (3.4): $K_k = P_{k|k-1}H_k^\top(H_kP_{k|k-1}H_k^\top + R)^{-1}$,
//! $\hat x_{k|k} = \hat x_{k|k-1} + K_k(z_k - h(\hat x_{k|k-1}, u_k))$,
//! $P_{k|k} = P_{k|k-1} - K_kH_kP_{k|k-1}$ (or the Joseph form).
//! Time update (3.5): $\hat x_{k+1|k} = F(\hat x_{k|k}, u_k)$,
//! $P_{k+1|k} = A_kP_{k|k}A_k^\top + Q_k$, with $Q_k$ additive or $B(\hat x)Q_vB(\hat x)^\top$ (4.2).

use super::{
    check_estimate, check_given, check_input, estimator_from_models, Estimator, Gaussian,
    ProcessNoise, UpdateInfo, UpdateScratch, AFTER_PREDICTION,
};
use crate::error::{Error, Result};
use crate::linalg::{copy_lower_to_upper, gemm, gemm_nt, gemm_nt_lower};
use crate::model::{LinearizedMeasurementModel, LinearizedSystemModel};
use nalgebra::DMatrix;

/// Settings of the [`Ekf`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EkfSettings {
    /// Use the Joseph form $P = (I-KH)P(I-KH)^\top + KRK^\top$ (default `true`): a few
    /// more flops, and $P$ stays positive semi-definite under rounding.
    pub joseph: bool,
}

impl Default for EkfSettings {
    fn default() -> Self {
        Self { joseph: true }
    }
}

/// The EKF on a system `S` and a measurement `M` (immutable; state lives in a
/// [`Gaussian`], scratch in an [`EkfWorkspace`]).
#[derive(Clone, Debug)]
pub struct Ekf<S, M> {
    sys: S,
    meas: M,
    noise: ProcessNoise,
    r: DMatrix<f64>,
    settings: EkfSettings,
}

/// Scratch of an [`Ekf`].
pub struct EkfWorkspace<S: LinearizedSystemModel, M: LinearizedMeasurementModel> {
    sys: S::Data,
    meas: M::Data,
    x_next: Vec<f64>,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    bq: DMatrix<f64>,
    ap: DMatrix<f64>,
    h: DMatrix<f64>,
    up: UpdateScratch,
}

// by hand: a derive would ask `S: Clone`, not the workspaces' `S::Data: Clone`
impl<S: LinearizedSystemModel, M: LinearizedMeasurementModel> Clone for EkfWorkspace<S, M>
where
    S::Data: Clone,
    M::Data: Clone,
{
    fn clone(&self) -> Self {
        Self {
            sys: self.sys.clone(),
            meas: self.meas.clone(),
            x_next: self.x_next.clone(),
            a: self.a.clone(),
            b: self.b.clone(),
            bq: self.bq.clone(),
            ap: self.ap.clone(),
            h: self.h.clone(),
            up: self.up.clone(),
        }
    }
}

/// Its sizes (the scratch itself is of no interest), so that a struct holding one can
/// derive `Debug`.
impl<S: LinearizedSystemModel, M: LinearizedMeasurementModel> std::fmt::Debug
    for EkfWorkspace<S, M>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EkfWorkspace")
            .field("nx", &self.x_next.len())
            .field("nw", &self.b.ncols())
            .field("nz", &self.h.nrows())
            .finish_non_exhaustive()
    }
}

impl<S: LinearizedSystemModel, M: LinearizedMeasurementModel> Ekf<S, M> {
    /// Validate sizes and covariances ($Q$ or $Q_v$ PSD, $R$ positive definite).
    pub fn new(
        sys: S, meas: M, noise: ProcessNoise, r: DMatrix<f64>, settings: EkfSettings,
    ) -> Result<Self> {
        super::check_models(&sys, &meas, &noise, &r)?;
        Ok(Self {
            sys,
            meas,
            noise,
            r,
            settings,
        })
    }

    /// The system model.
    pub fn system(&self) -> &S {
        &self.sys
    }
    /// The measurement model.
    pub fn measurement(&self) -> &M {
        &self.meas
    }
    /// The process noise.
    pub fn process_noise(&self) -> &ProcessNoise {
        &self.noise
    }
    /// $R$.
    pub fn r(&self) -> &DMatrix<f64> {
        &self.r
    }
}

impl<S: LinearizedSystemModel, M: LinearizedMeasurementModel> EkfWorkspace<S, M> {
    /// Whether this workspace has the sizes of `(nx, nw, nz)` (one of another filter
    /// of the same type may not).
    fn fits(&self, nx: usize, nw: usize, nz: usize) -> Result<()> {
        if self.a.nrows() == nx && self.b.ncols() == nw && self.h.nrows() == nz {
            Ok(())
        } else {
            Err(Error::InvalidSetting {
                name: "workspace",
                reason: format!(
                    "made for nx = {}, nw = {}, nz = {}, this filter has nx = {nx}, nw = {nw}, \
                     nz = {nz} (use this filter's new_workspace)",
                    self.a.nrows(),
                    self.b.ncols(),
                    self.h.nrows()
                ),
            })
        }
    }
}

impl<S: LinearizedSystemModel, M: LinearizedMeasurementModel> Estimator for Ekf<S, M> {
    type Workspace = EkfWorkspace<S, M>;

    estimator_from_models!();

    fn new_workspace(&self) -> Self::Workspace {
        let (nx, nw, nz) = (self.sys.nx(), self.sys.nw(), self.meas.nz());
        EkfWorkspace {
            sys: self.sys.new_data(),
            meas: self.meas.new_data(),
            x_next: vec![0.0; nx],
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nw),
            bq: DMatrix::zeros(nx, nw),
            ap: DMatrix::zeros(nx, nx),
            h: DMatrix::zeros(nz, nx),
            up: UpdateScratch::new(nx, nz),
        }
    }

    fn update(
        &self, est: &mut Gaussian, ws: &mut Self::Workspace, z: &[f64], u: &[f64],
    ) -> Result<UpdateInfo> {
        ws.fits(self.sys.nx(), self.sys.nw(), self.meas.nz())?;
        check_given(est, &self.sys)?;
        ws.up.mark(z, u, &self.sys, &self.meas)?;
        self.meas.measure_jacobian(
            &mut ws.meas,
            est.x.as_slice(),
            u,
            &mut ws.up.z_pred,
            &mut ws.h,
        )?;
        // Pxz = P Hᵀ, S0 = H P Hᵀ
        gemm_nt(&mut ws.up.pxz, 1.0, &est.p, &ws.h, 0.0);
        gemm(&mut ws.up.s, 1.0, &ws.h, &ws.up.pxz, 0.0);
        let joseph = self.settings.joseph.then_some(&ws.h);
        ws.up.apply(est, z, &self.r, joseph, &self.sys, &self.meas)
    }

    fn predict(&self, est: &mut Gaussian, ws: &mut Self::Workspace, u: &[f64]) -> Result<()> {
        ws.fits(self.sys.nx(), self.sys.nw(), self.meas.nz())?;
        check_given(est, &self.sys)?;
        check_input(u, &self.sys)?;
        let want_b = matches!(self.noise, ProcessNoise::Input(_));
        self.sys.transition_jacobians(
            &mut ws.sys,
            est.x.as_slice(),
            u,
            &mut ws.x_next,
            &mut ws.a,
            if want_b { Some(&mut ws.b) } else { None },
        )?;
        est.x.as_mut_slice().copy_from_slice(&ws.x_next);
        // P ← A P Aᵀ + Q as (P Aᵀ)ᵀ Aᵀ (P is symmetric): A then enters both products
        // as the right factor, whose zeros the kernel skips (half of an Euler step's A);
        // the symmetric results only in their lower triangles, then copied up
        gemm_nt(&mut ws.ap, 1.0, &est.p, &ws.a, 0.0);
        ws.ap.transpose_mut();
        gemm_nt_lower(&mut est.p, 1.0, &ws.ap, &ws.a, 0.0);
        match &self.noise {
            ProcessNoise::Additive(q) => crate::linalg::add_scaled(&mut est.p, 1.0, q),
            ProcessNoise::Input(qv) => {
                gemm(&mut ws.bq, 1.0, &ws.b, qv, 0.0);
                gemm_nt_lower(&mut est.p, 1.0, &ws.bq, &ws.b, 1.0);
            }
        }
        copy_lower_to_upper(&mut est.p);
        check_estimate(est, &self.sys, AFTER_PREDICTION)
    }

    fn transition_jacobian<'a>(&self, ws: &'a Self::Workspace) -> Option<&'a DMatrix<f64>> {
        Some(&ws.a)
    }
}
