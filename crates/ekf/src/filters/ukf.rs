//! The unscented Kalman filter with scaled sigma points (Julier; Van der Merwe's
//! weights), and its augmented form for noise that enters through the dynamics.
//!
//! **Convention** (shared by filterpy, pykalman and dynamax): with $L$ the lower
//! Cholesky factor of $P$ and $\lambda = \alpha^2(n+\kappa) - n$, the $2n+1$ points are
//! $\chi_0 = \hat x$, $\chi_i = \hat x + \sqrt{n+\lambda}\,L_{:,i}$,
//! $\chi_{n+i} = \hat x - \sqrt{n+\lambda}\,L_{:,i}$ ($i = 1..n$), with weights
//! $W^m_0 = \lambda/(n+\lambda)$, $W^c_0 = W^m_0 + 1 - \alpha^2 + \beta$,
//! $W^m_i = W^c_i = 1/(2(n+\lambda))$. Defaults $\alpha = 1$, $\beta = 2$, $\kappa = 0$:
//! $\alpha = 10^{-3}$, common in textbooks, gives $W_0 \approx -10^6$ at these sizes and
//! loses the covariance to cancellation.
//!
//! The UKF never asks for a Jacobian. Process noise is additive ($Q$), or — the
//! augmented UKF — torques $w$ with covariance $Q_v$ that go through $F(x,u,w)$ itself:
//! the sigma points then span $(x, w)$ with covariance $\mathrm{blockdiag}(P, Q_v)$.

use super::{
    check_estimate, check_given, check_input, estimator_from_models, Estimator, Gaussian,
    ProcessNoise, UpdateInfo, UpdateScratch, AFTER_PREDICTION,
};
use crate::check::{check_len, check_shape};
use crate::error::{cholesky_failed, Error, Result};
use crate::linalg::{cholesky_in_place, gemm_nt, symmetrize};
use crate::model::{MeasurementModel, SystemModel};
use nalgebra::DMatrix;

/// Scaling of the sigma points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UkfSettings {
    /// Spread α (> 0), default 1.
    pub alpha: f64,
    /// Prior knowledge β (2 is optimal for Gaussians), default 2.
    pub beta: f64,
    /// Secondary scaling κ, default 0.
    pub kappa: f64,
}

impl Default for UkfSettings {
    fn default() -> Self {
        Self {
            alpha: 1.0,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

/// Weights of the $2n+1$ scaled sigma points.
#[derive(Clone, Debug, PartialEq)]
pub struct SigmaWeights {
    /// State dimension n.
    pub n: usize,
    /// $\sqrt{n+\lambda}$.
    pub gamma: f64,
    /// Mean weights $W^m$.
    pub wm: Vec<f64>,
    /// Covariance weights $W^c$.
    pub wc: Vec<f64>,
}

impl SigmaWeights {
    /// The weights for dimension `n` (errors if $n + \lambda \le 0$).
    pub fn new(n: usize, s: &UkfSettings) -> Result<Self> {
        if !(s.alpha.is_finite() && s.alpha > 0.0 && s.beta.is_finite() && s.kappa.is_finite()) {
            return Err(Error::InvalidSetting {
                name: "UKF α, β, κ",
                reason: format!(
                    "need finite values and α > 0, got α = {}, β = {}, κ = {}",
                    s.alpha, s.beta, s.kappa
                ),
            });
        }
        let nf = n as f64;
        let lambda = s.alpha * s.alpha * (nf + s.kappa) - nf;
        if nf + lambda <= 0.0 {
            return Err(Error::InvalidSetting {
                name: "UKF κ",
                reason: format!("n + λ = {} must be > 0", nf + lambda),
            });
        }
        let w = 1.0 / (2.0 * (nf + lambda));
        let mut wm = vec![w; 2 * n + 1];
        let mut wc = vec![w; 2 * n + 1];
        wm[0] = lambda / (nf + lambda);
        wc[0] = wm[0] + 1.0 - s.alpha * s.alpha + s.beta;
        // α²(n + κ) overflows for κ near f64::MAX: finite settings, infinite spread
        if !(w.is_finite() && w > 0.0 && wm[0].is_finite() && wc[0].is_finite()) {
            return Err(Error::InvalidSetting {
                name: "UKF α, β, κ",
                reason: format!(
                    "α = {}, β = {}, κ = {} give sigma-point weights that are not finite \
                     (λ = {lambda})",
                    s.alpha, s.beta, s.kappa
                ),
            });
        }
        Ok(Self {
            n,
            gamma: (nf + lambda).sqrt(),
            wm,
            wc,
        })
    }
}

/// Sigma points of $\mathcal N(x, P)$ into the columns of `chi` ($n × (2n+1)$), using
/// `l` ($n × n$) for the Cholesky factor; `x` has length $n$ = `w.n`, `p` is $n × n$.
/// Errors call the state entries `x[i]`.
pub fn sigma_points(
    x: &[f64], p: &DMatrix<f64>, w: &SigmaWeights, l: &mut DMatrix<f64>, chi: &mut DMatrix<f64>,
) -> Result<()> {
    sigma_points_named(x, p, w, l, chi, |i| format!("x[{i}]"))
}

/// [`sigma_points`] with `name(i)` saying what state entry `i` is.
fn sigma_points_named(
    x: &[f64], p: &DMatrix<f64>, w: &SigmaWeights, l: &mut DMatrix<f64>, chi: &mut DMatrix<f64>,
    name: impl FnOnce(usize) -> String,
) -> Result<()> {
    let n = w.n;
    check_len("x (the sigma points' mean)", x, n)?;
    check_shape("P (the sigma points' covariance)", p, n, n)?;
    check_shape("l (the Cholesky factor's storage)", l, n, n)?;
    check_shape("chi (the sigma points)", chi, n, 2 * n + 1)?;
    if w.wm.len() != 2 * n + 1 || w.wc.len() != 2 * n + 1 {
        return Err(Error::DimensionMismatch {
            what: "sigma weights",
            expected: format!("2n + 1 = {} mean and covariance weights", 2 * n + 1),
            got: format!("{} and {}", w.wm.len(), w.wc.len()),
        });
    }
    l.copy_from(p);
    cholesky_in_place(l)
        .map_err(|pivot| cholesky_failed("P (for the sigma points)", l, pivot, name))?;
    let (c0, rest) = chi.as_mut_slice().split_at_mut(n);
    let (plus, minus) = rest.split_at_mut(n * n);
    c0.copy_from_slice(x);
    for ((lc, pc), mc) in l
        .as_slice()
        .chunks_exact(n)
        .zip(plus.chunks_exact_mut(n))
        .zip(minus.chunks_exact_mut(n))
    {
        for r in 0..n {
            let d = w.gamma * lc[r];
            pc[r] = x[r] + d;
            mc[r] = x[r] - d;
        }
    }
    Ok(())
}

/// The UKF on a system `S` and a measurement `M`.
#[derive(Clone, Debug)]
pub struct Ukf<S, M> {
    sys: S,
    meas: M,
    noise: ProcessNoise,
    r: DMatrix<f64>,
    w: SigmaWeights,
    /// Weights over the augmented $(x, w)$ (input noise only).
    w_aug: Option<SigmaWeights>,
}

/// Scratch of a [`Ukf`].
pub struct UkfWorkspace<S: SystemModel, M: MeasurementModel> {
    sys: S::Data,
    meas: M::Data,
    l: DMatrix<f64>,
    chi: DMatrix<f64>,
    y: DMatrix<f64>,
    zs: DMatrix<f64>,
    p_aug: DMatrix<f64>,
    l_aug: DMatrix<f64>,
    chi_aug: DMatrix<f64>,
    mean: Vec<f64>,
    /// The weighted deviations $W^c_i(\mathcal Y_i - \bar y)$ and $W^c_i(\mathcal Z_i - \hat z)$,
    /// so that each covariance is one product.
    wy: DMatrix<f64>,
    wz: DMatrix<f64>,
    up: UpdateScratch,
}

// by hand: a derive would ask `S: Clone`, not the workspaces' `S::Data: Clone`
impl<S: SystemModel, M: MeasurementModel> Clone for UkfWorkspace<S, M>
where
    S::Data: Clone,
    M::Data: Clone,
{
    fn clone(&self) -> Self {
        Self {
            sys: self.sys.clone(),
            meas: self.meas.clone(),
            l: self.l.clone(),
            chi: self.chi.clone(),
            y: self.y.clone(),
            zs: self.zs.clone(),
            p_aug: self.p_aug.clone(),
            l_aug: self.l_aug.clone(),
            chi_aug: self.chi_aug.clone(),
            mean: self.mean.clone(),
            wy: self.wy.clone(),
            wz: self.wz.clone(),
            up: self.up.clone(),
        }
    }
}

/// Its sizes (the scratch itself is of no interest), so that a struct holding one can
/// derive `Debug`.
impl<S: SystemModel, M: MeasurementModel> std::fmt::Debug for UkfWorkspace<S, M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("UkfWorkspace")
            .field("nx", &self.chi.nrows())
            .field("sigma_points", &self.chi.ncols())
            .field("nz", &self.zs.nrows())
            .finish_non_exhaustive()
    }
}

impl<S: SystemModel, M: MeasurementModel> Ukf<S, M> {
    /// With [`ProcessNoise::Additive`] the plain UKF; with [`ProcessNoise::Input`] the
    /// augmented UKF.
    pub fn new(
        sys: S, meas: M, noise: ProcessNoise, r: DMatrix<f64>, settings: UkfSettings,
    ) -> Result<Self> {
        super::check_models(&sys, &meas, &noise, &r)?;
        if let ProcessNoise::Input(qv) = &noise {
            // the augmented sigma points factorise blockdiag(P, Qv): Qv must be definite
            crate::error::check_covariance_named("Qv (augmented UKF)", qv, sys.nw(), true, |i| {
                sys.noise_name(i)
            })?;
        }
        let w = SigmaWeights::new(sys.nx(), &settings)?;
        let w_aug = match noise {
            ProcessNoise::Input(_) => Some(SigmaWeights::new(sys.nx() + sys.nw(), &settings)?),
            ProcessNoise::Additive(_) => None,
        };
        Ok(Self {
            sys,
            meas,
            noise,
            r,
            w,
            w_aug,
        })
    }

    /// The sigma-point weights over the state.
    pub fn weights(&self) -> &SigmaWeights {
        &self.w
    }

    /// The sigma points of the estimate (over the state alone) into `chi`, errors
    /// naming the state entries.
    #[inline]
    fn state_sigma_points(
        &self, est: &Gaussian, l: &mut DMatrix<f64>, chi: &mut DMatrix<f64>,
    ) -> Result<()> {
        sigma_points_named(est.x.as_slice(), &est.p, &self.w, l, chi, |i| {
            self.sys.state_name(i)
        })
    }

    /// Weighted mean of the columns of `pts` (rows `0..n`) into `mean`.
    #[inline]
    fn weighted_mean(pts: &DMatrix<f64>, wm: &[f64], mean: &mut [f64]) {
        mean.fill(0.0);
        let n = pts.nrows();
        if n == 0 {
            return; // a measurement of no rows
        }
        for (col, &w) in pts.as_slice().chunks_exact(n).zip(wm) {
            for (m, v) in mean.iter_mut().zip(col) {
                *m += w * v;
            }
        }
    }
}

impl<S: SystemModel, M: MeasurementModel> UkfWorkspace<S, M> {
    /// Whether this workspace has the sizes of `(nx, na, nz)` (one of another filter
    /// of the same type may not).
    fn fits(&self, nx: usize, na: usize, nz: usize) -> Result<()> {
        if self.l.nrows() == nx && self.p_aug.nrows() == na && self.zs.nrows() == nz {
            Ok(())
        } else {
            Err(Error::InvalidSetting {
                name: "workspace",
                reason: format!(
                    "made for nx = {}, {} augmented states, nz = {}, this filter has nx = \
                     {nx}, {na} augmented states, nz = {nz} (use this filter's new_workspace)",
                    self.l.nrows(),
                    self.p_aug.nrows(),
                    self.zs.nrows()
                ),
            })
        }
    }
}

impl<S: SystemModel, M: MeasurementModel> Ukf<S, M> {
    /// The augmented length: $n_x + n_w$ with input noise, 0 without.
    fn n_augmented(&self) -> usize {
        if self.w_aug.is_some() {
            self.sys.nx() + self.sys.nw()
        } else {
            0
        }
    }
}

impl<S: SystemModel, M: MeasurementModel> Estimator for Ukf<S, M> {
    type Workspace = UkfWorkspace<S, M>;

    estimator_from_models!();

    fn new_workspace(&self) -> Self::Workspace {
        let (nx, nz) = (self.sys.nx(), self.meas.nz());
        let na = self.n_augmented();
        let npts = 2 * nx.max(na) + 1;
        UkfWorkspace {
            sys: self.sys.new_data(),
            meas: self.meas.new_data(),
            l: DMatrix::zeros(nx, nx),
            chi: DMatrix::zeros(nx, 2 * nx + 1),
            y: DMatrix::zeros(nx, npts),
            zs: DMatrix::zeros(nz, 2 * nx + 1),
            p_aug: DMatrix::zeros(na, na),
            l_aug: DMatrix::zeros(na, na),
            chi_aug: DMatrix::zeros(na, 2 * na + 1),
            mean: vec![0.0; nx],
            wy: DMatrix::zeros(nx, npts),
            wz: DMatrix::zeros(nz, 2 * nx + 1),
            up: UpdateScratch::new(nx, nz),
        }
    }

    fn update(
        &self, est: &mut Gaussian, ws: &mut Self::Workspace, z: &[f64], u: &[f64],
    ) -> Result<UpdateInfo> {
        let (nx, nz) = (self.sys.nx(), self.meas.nz());
        ws.fits(nx, self.n_augmented(), nz)?;
        check_given(est, &self.sys)?;
        ws.up.mark(z, u, &self.sys, &self.meas)?;
        self.state_sigma_points(est, &mut ws.l, &mut ws.chi)?;
        let npts = 2 * nx + 1;
        // each point is a column of χ and its image a column of Z: no copies
        self.meas
            .measure_columns(&mut ws.meas, &ws.chi, u, &mut ws.zs)?;
        Self::weighted_mean(&ws.zs, &self.w.wm, &mut ws.up.z_pred);
        // S₀ = Σ Wᶜ_i dz_i dz_iᵀ and P_xz = Σ Wᶜ_i dx_i dz_iᵀ as products with the
        // weighted deviations: the sigma points become their deviations in place
        for c in 0..npts {
            let wc = self.w.wc[c];
            let zc = &mut ws.zs.as_mut_slice()[c * nz..(c + 1) * nz];
            let wzc = &mut ws.wz.as_mut_slice()[c * nz..(c + 1) * nz];
            for i in 0..nz {
                zc[i] -= ws.up.z_pred[i];
                wzc[i] = wc * zc[i];
            }
            let xc = &mut ws.chi.as_mut_slice()[c * nx..(c + 1) * nx];
            for (v, m) in xc.iter_mut().zip(est.x.as_slice()) {
                *v -= m;
            }
        }
        gemm_nt(&mut ws.up.s, 1.0, &ws.wz, &ws.zs, 0.0);
        gemm_nt(&mut ws.up.pxz, 1.0, &ws.chi, &ws.wz, 0.0);
        ws.up.apply(est, z, &self.r, None, &self.sys, &self.meas)
    }

    fn predict(&self, est: &mut Gaussian, ws: &mut Self::Workspace, u: &[f64]) -> Result<()> {
        let nx = self.sys.nx();
        ws.fits(nx, self.n_augmented(), self.meas.nz())?;
        check_given(est, &self.sys)?;
        check_input(u, &self.sys)?;
        let (w, npts) = match (&self.noise, &self.w_aug) {
            (ProcessNoise::Input(qv), Some(wa)) => {
                // sigma points over (x, w) ~ N((x̂, 0), blockdiag(P, Qv))
                let nw = self.sys.nw();
                let na = nx + nw;
                ws.p_aug.fill(0.0);
                ws.p_aug.view_mut((0, 0), (nx, nx)).copy_from(&est.p);
                ws.p_aug.view_mut((nx, nx), (nw, nw)).copy_from(qv);
                // the augmented mean is (x̂, 0)
                ws.l_aug.copy_from(&ws.p_aug);
                cholesky_in_place(&mut ws.l_aug).map_err(|pivot| {
                    cholesky_failed(
                        "blockdiag(P, Qv) (for the sigma points)",
                        &ws.l_aug,
                        pivot,
                        |i| match i.checked_sub(nx) {
                            None => self.sys.state_name(i),
                            Some(k) => self.sys.noise_name(k),
                        },
                    )
                })?;
                for r in 0..na {
                    let m = if r < nx { est.x[r] } else { 0.0 };
                    ws.chi_aug[(r, 0)] = m;
                    for c in 0..na {
                        let d = wa.gamma * ws.l_aug[(r, c)];
                        ws.chi_aug[(r, 1 + c)] = m + d;
                        ws.chi_aug[(r, 1 + na + c)] = m - d;
                    }
                }
                let npts = 2 * na + 1;
                self.sys
                    .transition_noise_columns(&mut ws.sys, &ws.chi_aug, u, &mut ws.y)?;
                (wa, npts)
            }
            _ => {
                self.state_sigma_points(est, &mut ws.l, &mut ws.chi)?;
                let npts = 2 * nx + 1;
                // without augmentation Y has the 2n + 1 columns of χ
                self.sys
                    .transition_columns(&mut ws.sys, &ws.chi, u, &mut ws.y)?;
                (&self.w, npts)
            }
        };
        Self::weighted_mean(&ws.y, &w.wm[..npts], &mut ws.mean);
        // P = Σ Wᶜ_i (Y_i − ȳ)(Y_i − ȳ)ᵀ, one product with the weighted deviations
        debug_assert_eq!(ws.y.ncols(), npts);
        for c in 0..npts {
            let wc = w.wc[c];
            let yc = &mut ws.y.as_mut_slice()[c * nx..(c + 1) * nx];
            let wyc = &mut ws.wy.as_mut_slice()[c * nx..(c + 1) * nx];
            for i in 0..nx {
                yc[i] -= ws.mean[i];
                wyc[i] = wc * yc[i];
            }
        }
        gemm_nt(&mut est.p, 1.0, &ws.y, &ws.wy, 0.0);
        if let ProcessNoise::Additive(q) = &self.noise {
            crate::linalg::add_scaled(&mut est.p, 1.0, q);
        }
        est.x.as_mut_slice().copy_from_slice(&ws.mean);
        symmetrize(&mut est.p);
        check_estimate(est, &self.sys, AFTER_PREDICTION)
    }

    fn transition_jacobian<'a>(&self, _: &'a Self::Workspace) -> Option<&'a DMatrix<f64>> {
        None
    }
}
