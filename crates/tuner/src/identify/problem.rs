//! The likelihood of [`identify`](super::identify): the filter's runs over the logs at
//! given parameters, their sensitivities, the Gauss–Newton matrix and the accuracy.

use super::{signed_bound, IdentifyLog, IdentifySettings, PhysicalParameter};
use crate::error::{Error, Result};
use crate::optim::Bounds;
use ekf::Estimator;
use flexrobot::estimation::{
    DefaultNoise, FilterKind, NoiseForm, PriorSettings, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, Robot, Scheme};
use nalgebra::DMatrix;
use rayon::prelude::*;

/// The identification problem: the nominal robot, the logs and how they are filtered.
pub(super) struct Problem<'a> {
    pub(super) nominal: &'a Robot,
    pub(super) logs: &'a [IdentifyLog],
    pub(super) params: &'a [PhysicalParameter],
    pub(super) disc: Discretization,
    pub(super) qv: DMatrix<f64>,
    pub(super) r: DMatrix<f64>,
    pub(super) samples: usize,
}

impl Problem<'_> {
    /// θ from the identification coordinates φ.
    pub(super) fn theta(&self, phi: &[f64]) -> Vec<f64> {
        self.params
            .iter()
            .zip(phi)
            .map(|(p, &v)| if p.quantity.is_positive() { v.exp() } else { v })
            .collect()
    }

    pub(super) fn robot(&self, phi: &[f64]) -> Result<Robot> {
        let mut robot = self.nominal.clone();
        for (p, v) in self.params.iter().zip(self.theta(phi)) {
            robot = p.apply(&robot, v)?;
        }
        Ok(robot)
    }

    /// The filter's run over every log at `phi`: $\ell_k$ of every sample in order, and
    /// the whitened innovations $e_k = L_k^{-1}\nu_k$ ($S_k = L_kL_k^\top$ over the rows
    /// measured; 0 on the others), M × $n_z$ row-major.
    pub(super) fn run(&self, phi: &[f64]) -> Result<Run> {
        let robot = self.robot(phi)?;
        let filter = RobotFilter::new(
            &robot,
            RobotFilterSettings {
                kind: FilterKind::Ekf { joseph: true },
                discretization: self.disc,
                noise: NoiseForm::Torque(self.qv.clone()),
                r: self.r.clone(),
                bias_walk: None,
                estimate: None,
            },
        )?;
        let (nu, nz) = (robot.n_input(), robot.n_measurement());
        let mut out = Run {
            l: Vec::with_capacity(self.samples),
            e: Vec::with_capacity(self.samples * nz),
        };
        let mut ws = filter.new_workspace();
        let mut l = DMatrix::zeros(nz, nz);
        let mut rows = Vec::with_capacity(nz);
        for log in self.logs {
            let mut est = PriorSettings::default().prior(&robot, &log.z, 0)?;
            for (k, (u, z)) in log
                .u
                .chunks_exact(nu)
                .zip(log.z.chunks_exact(nz))
                .enumerate()
            {
                let info = filter
                    .update(&mut est, &mut ws, z, u)
                    .map_err(|e| diverged(e, k))?;
                out.l.push(info.log_likelihood);
                rows.clear();
                rows.extend((0..nz).filter(|&i| z[i].is_finite()));
                let (y, sk) = (filter.innovation(&ws), filter.innovation_covariance(&ws));
                let m = rows.len();
                let mut lm = l.view_mut((0, 0), (m, m));
                for (a, &i) in rows.iter().enumerate() {
                    for (b, &j) in rows.iter().enumerate() {
                        lm[(a, b)] = sk[(i, j)];
                    }
                }
                let start = out.e.len();
                out.e.resize(start + nz, 0.0);
                let chol = lm
                    .clone_owned()
                    .cholesky()
                    .ok_or_else(|| Error::InvalidSetting {
                        name: "identification",
                        reason: format!(
                            "the innovation covariance at sample {k} is not positive definite"
                        ),
                    })?;
                let w = chol
                    .l()
                    .solve_lower_triangular(&nalgebra::DVector::from_iterator(
                        m,
                        rows.iter().map(|&i| y[i]),
                    ))
                    .expect("a Cholesky factor has a nonzero diagonal");
                for (a, &i) in rows.iter().enumerate() {
                    out.e[start + i] = w[a];
                }
                filter
                    .predict(&mut est, &mut ws, u)
                    .map_err(|e| diverged(e, k))?;
            }
        }
        Ok(out)
    }

    /// The scores $g_k = \partial\ell_k/\partial\varphi$ and the whitened innovations'
    /// sensitivities $\partial e_k/\partial\varphi$ by central differences of step `h`,
    /// one row per coordinate (of M, and of M × $n_z$), the 2P runs in parallel.
    fn sensitivities(&self, phi: &[f64], h: f64) -> Result<Vec<(Vec<f64>, Vec<f64>)>> {
        let diff = |a: &[f64], b: &[f64]| -> Vec<f64> {
            a.iter().zip(b).map(|(a, b)| (a - b) / (2.0 * h)).collect()
        };
        (0..phi.len())
            .into_par_iter()
            .map(|i| -> Result<_> {
                let (mut up, mut down) = (phi.to_vec(), phi.to_vec());
                up[i] += h;
                down[i] -= h;
                let (a, b) = (self.run(&up)?, self.run(&down)?);
                Ok((diff(&a.l, &b.l), diff(&a.e, &b.e)))
            })
            .collect()
    }

    /// The objective's gradient $-\sum_k g_k/M$ and its Gauss–Newton matrix
    /// $\sum_k (\partial e_k/\partial\varphi)^\top(\partial e_k/\partial\varphi)/M$ (the
    /// prediction-error method's, $\sum_k \psi_k S_k^{-1}\psi_k^\top$; it leaves out how
    /// $\log\det S_k$ bends) at `phi`, for the SQP's steps (`None` where a run fails).
    pub(super) fn curvature(&self, phi: &[f64], h: f64) -> Option<(Vec<f64>, DMatrix<f64>)> {
        let sens = self.sensitivities(phi, h).ok()?;
        let f = gauss_newton(&sens) / self.samples as f64;
        Some((self.gradient(&sens, &f), f))
    }

    /// The objective's gradient $-\sum_k g_k/M$ from [`Self::sensitivities`], `f` their
    /// Gauss–Newton matrix.
    fn gradient(&self, sens: &[(Vec<f64>, Vec<f64>)], f: &DMatrix<f64>) -> Vec<f64> {
        // a coordinate the innovations do not depend on (an unmeasured sensor axis) has
        // no curvature; its gradient (rounding of the log-determinant's differences)
        // would move it without meaning, so it stays where it is
        let fmax = f.diagonal().amax();
        let m = self.samples as f64;
        sens.iter()
            .enumerate()
            .map(|(i, (g, _))| {
                if f[(i, i)] <= NO_INFORMATION * fmax {
                    0.0
                } else {
                    -g.iter().sum::<f64>() / m
                }
            })
            .collect()
    }

    /// $-\ell/M$ (M samples in all), $+\infty$ where the filter fails.
    pub(super) fn objective(&self, phi: &[f64]) -> f64 {
        match self.run(phi) {
            Ok(r) => {
                let s: f64 = -r.l.iter().sum::<f64>() / self.samples as f64;
                if s.is_finite() {
                    s
                } else {
                    f64::INFINITY
                }
            }
            Err(_) => f64::INFINITY,
        }
    }
}

/// The problem, its starting point φ₀ (the nominal values) and its search box, after
/// checking the logs, parameters and settings.
pub(super) fn setup<'a>(
    nominal: &'a Robot, logs: &'a [IdentifyLog], params: &'a [PhysicalParameter],
    settings: &IdentifySettings,
) -> Result<(Problem<'a>, Vec<f64>, Bounds)> {
    if logs.is_empty() {
        return Err(Error::EmptyData {
            what: "identification logs",
        });
    }
    if params.is_empty() {
        return Err(Error::EmptyData {
            what: "identification parameters",
        });
    }
    let (nu, nz) = (nominal.n_input(), nominal.n_measurement());
    let mut samples = 0;
    for (k, log) in logs.iter().enumerate() {
        let m = log.u.len() / nu.max(1);
        if m == 0 || log.u.len() != m * nu || log.z.len() != m * nz {
            return Err(Error::LengthMismatch {
                what: format!("log {k} (u M × {nu}, z M × {nz})"),
                expected: format!("u of a multiple of {nu} and z of M × {nz} entries"),
                got: format!("{} and {}", log.u.len(), log.z.len()),
            });
        }
        samples += m;
    }
    for (name, v, ok) in [
        (
            "bound_factor",
            settings.bound_factor,
            settings.bound_factor > 1.0,
        ),
        ("bias_bound", settings.bias_bound, settings.bias_bound > 0.0),
        (
            "offset_bound",
            settings.offset_bound,
            settings.offset_bound > 0.0,
        ),
        (
            "rotation_bound",
            settings.rotation_bound,
            settings.rotation_bound > 0.0,
        ),
        ("score_step", settings.score_step, settings.score_step > 0.0),
        (
            "max_relative_std",
            settings.max_relative_std,
            settings.max_relative_std > 0.0,
        ),
    ] {
        if !(v.is_finite() && ok) {
            return Err(Error::InvalidSetting {
                name,
                reason: format!("{v} is out of range (bound_factor > 1, the others > 0)"),
            });
        }
    }
    let (qv, r) = match &settings.noise {
        Some((qv, r)) => (qv.clone(), r.clone()),
        None => {
            let d = DefaultNoise::for_robot(nominal, settings.ts)?;
            (d.qv, d.r)
        }
    };
    let problem = Problem {
        nominal,
        logs,
        params,
        disc: Discretization::new(Scheme::Rk4, settings.ts, settings.substeps)?,
        qv,
        r,
        samples,
    };
    let nominal_values = params
        .iter()
        .map(|p| p.value(nominal))
        .collect::<flexrobot::Result<Vec<f64>>>()?;
    let mut phi0 = Vec::with_capacity(params.len());
    let (mut lo, mut hi) = (Vec::new(), Vec::new());
    for (p, &v) in params.iter().zip(&nominal_values) {
        if p.quantity.is_positive() {
            if v.is_nan() || v <= 0.0 {
                return Err(Error::InvalidSetting {
                    name: "identification parameter",
                    reason: format!(
                        "{p} is {v} in the nominal robot; a positive parameter needs a \
                         positive nominal value to search around"
                    ),
                });
            }
            let c = v.ln();
            phi0.push(c);
            lo.push(c - settings.bound_factor.ln());
            hi.push(c + settings.bound_factor.ln());
        } else {
            phi0.push(v);
            let b = signed_bound(p.quantity, settings);
            lo.push(v - b);
            hi.push(v + b);
        }
    }
    Ok((problem, phi0, Bounds::new(lo, hi)?))
}

/// Standard errors and what is not identifiable at φ, from the Fisher information there.
pub(super) struct Accuracy {
    pub(super) fisher: DMatrix<f64>,
    /// The objective's gradient at the point (≈ 0 at a converged estimate).
    pub(super) gradient: Vec<f64>,
    /// Standard errors of θ̂ from the sandwich $F^{-1} J F^{-1}$ (see
    /// [`score_covariance`]), which holds when the filter's model is not the truth.
    pub(super) robust_std_error: Vec<f64>,
    pub(super) std_error: Vec<f64>,
    pub(super) correlation: DMatrix<f64>,
    pub(super) not_identifiable: Vec<String>,
}

impl Problem<'_> {
    /// The Fisher information, standard errors, correlations and gradient at `phi`, and
    /// with `robust` the sandwich standard errors (NaN without).
    pub(super) fn accuracy(
        &self, phi: &[f64], settings: &IdentifySettings, robust: bool,
    ) -> Result<Accuracy> {
        let sens = self.sensitivities(phi, settings.score_step)?;
        let fisher = gauss_newton(&sens);
        let gradient = self.gradient(&sens, &fisher);
        let (cov_phi, correlation) = covariance_and_correlation(&fisher);
        let theta = self.theta(phi);
        let lag = settings
            .score_lag
            .unwrap_or_else(|| newey_west_lag(self.samples));
        let sandwich = cov_phi.as_ref().filter(|_| robust).map(|c| {
            // a coordinate with no information has NaN rows in C: it takes no part in the
            // others' variances (its own stays NaN, below)
            let c0 = c.map(|v| if v.is_nan() { 0.0 } else { v });
            let mut s = &c0 * score_covariance(&sens, lag) * &c0;
            for i in 0..s.nrows() {
                if c[(i, i)].is_nan() {
                    s[(i, i)] = f64::NAN;
                }
            }
            s
        });
        let robust_std_error = self
            .params
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let s_phi = match &sandwich {
                    Some(c) if !c[(i, i)].is_nan() => c[(i, i)].max(0.0).sqrt(),
                    _ => f64::NAN,
                };
                if p.quantity.is_positive() {
                    theta[i] * s_phi
                } else {
                    s_phi
                }
            })
            .collect();
        let mut std_error = Vec::with_capacity(phi.len());
        let mut not_identifiable = Vec::new();
        for (i, p) in self.params.iter().enumerate() {
            // (f64::max would turn a NaN variance into 0)
            let s_phi = match &cov_phi {
                Some(c) if !c[(i, i)].is_nan() => c[(i, i)].max(0.0).sqrt(),
                _ => f64::NAN,
            };
            let (s, relative) = if p.quantity.is_positive() {
                (theta[i] * s_phi, s_phi)
            } else {
                (s_phi, s_phi / signed_bound(p.quantity, settings))
            };
            std_error.push(s);
            // NaN (a singular F) counts as not identifiable
            if relative.is_nan() || relative > settings.max_relative_std {
                not_identifiable.push(p.to_string());
            }
        }
        Ok(Accuracy {
            fisher,
            gradient,
            robust_std_error,
            std_error,
            correlation,
            not_identifiable,
        })
    }
}

/// A diagonal entry of the Fisher information below this fraction of the largest is no
/// information: the finite differences' rounding, not a sensitivity (an unmeasured
/// sensor axis, or a second-order effect at exactly zero).
const NO_INFORMATION: f64 = 1e-14;

/// Newey & West's (1994) rule for the lag of [`score_covariance`]:
/// $\lfloor 4 (M/100)^{2/9} \rfloor$ for M samples.
fn newey_west_lag(m: usize) -> usize {
    (4.0 * (m as f64 / 100.0).powf(2.0 / 9.0)).floor() as usize
}

/// The long-run covariance of the per-sample scores $s_k = \partial\ell_k/\partial\varphi$
/// (from [`Problem::sensitivities`]) with Bartlett weights (Newey & West 1987):
/// $J = \Gamma_0 + \sum_{l=1}^{L} (1 - \tfrac{l}{L+1})(\Gamma_l + \Gamma_l^\top)$,
/// $\Gamma_l = \sum_k s_k s_{k-l}^\top$. If the filter's model were the truth, the scores
/// would be uncorrelated and $J = F$ (the information equality), so $F^{-1}JF^{-1} = F^{-1}$;
/// a model that is not (its noise, its discretisation) makes the innovations, and so the
/// scores, correlated and $F^{-1}$ too optimistic.
fn score_covariance(sens: &[(Vec<f64>, Vec<f64>)], lag: usize) -> DMatrix<f64> {
    let p = sens.len();
    let m = sens.first().map_or(0, |s| s.0.len());
    let mut j = DMatrix::zeros(p, p);
    for l in 0..=lag.min(m.saturating_sub(1)) {
        let w = 1.0 - l as f64 / (lag + 1) as f64;
        for a in 0..p {
            for b in 0..p {
                let (x, y) = (&sens[a].0, &sens[b].0);
                let c: f64 = (l..m).map(|k| x[k] * y[k - l]).sum();
                if l == 0 {
                    j[(a, b)] += c;
                } else {
                    j[(a, b)] += w * c;
                    j[(b, a)] += w * c;
                }
            }
        }
    }
    j
}

/// $\sum_k (\partial e_k/\partial\varphi)^\top(\partial e_k/\partial\varphi)$ from
/// [`Problem::sensitivities`]: the Fisher information of the prediction-error method.
fn gauss_newton(sens: &[(Vec<f64>, Vec<f64>)]) -> DMatrix<f64> {
    let n = sens.len();
    DMatrix::from_fn(n, n, |i, j| {
        sens[i].1.iter().zip(&sens[j].1).map(|(a, b)| a * b).sum()
    })
}

/// One run of the filter over the logs: per-sample log-likelihoods and whitened
/// innovations.
pub(super) struct Run {
    pub(super) l: Vec<f64>,
    e: Vec<f64>,
}

/// A filter error at sample `k` as the filter's own error (a divergence names k).
fn diverged(e: ekf::Error, k: usize) -> Error {
    match e {
        ekf::Error::Diverged { .. } => Error::Ekf(e),
        other => Error::Ekf(ekf::Error::Diverged {
            step: k,
            source: Box::new(other),
        }),
    }
}

/// $F^{-1}$ and the correlation matrix from the Fisher information `f`, by its
/// eigen-decomposition: an eigenvalue below $10^{-14}\lambda_{\max}$ (a direction the logs
/// do not excite) is raised to that floor, so the parameters along it get huge variances
/// and are named not identifiable, rather than an inverse failing for all. A coordinate
/// with no information (below [`NO_INFORMATION`] of the largest diagonal) gets NaN, as do
/// its correlations.
pub(super) fn covariance_and_correlation(f: &DMatrix<f64>) -> (Option<DMatrix<f64>>, DMatrix<f64>) {
    let n = f.nrows();
    if !f.iter().all(|v| v.is_finite()) {
        return (None, DMatrix::from_element(n, n, f64::NAN));
    }
    let eig = f.clone().symmetric_eigen();
    let floor = 1e-14 * eig.eigenvalues.max().max(f64::MIN_POSITIVE);
    let inv = eig.eigenvalues.map(|l| 1.0 / l.max(floor));
    let mut cov = &eig.eigenvectors * DMatrix::from_diagonal(&inv) * eig.eigenvectors.transpose();
    let fmax = f.diagonal().amax();
    for i in 0..n {
        if f[(i, i)] <= NO_INFORMATION * fmax {
            cov.row_mut(i).fill(f64::NAN);
            cov.column_mut(i).fill(f64::NAN);
        }
    }
    let corr = DMatrix::from_fn(n, n, |i, j| {
        cov[(i, j)] / (cov[(i, i)] * cov[(j, j)]).sqrt()
    });
    (Some(cov), corr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// AR(1) scores $s_k = \rho s_{k-1} + \epsilon_k$, $\epsilon \sim \mathcal N(0, 1)$.
    fn ar1(rho: f64, m: usize, seed: u64) -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut s = 0.0;
        (0..m)
            .map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                s = rho * s + e;
                s
            })
            .collect()
    }

    #[test]
    fn the_long_run_covariance_of_correlated_scores_is_the_ar1_spectrum_at_zero() {
        // for AR(1) the long-run variance is σ²/(1 − ρ)², the lag-0 variance σ²/(1 − ρ²):
        // with ρ = 0.5 that is 4 against 4/3; white scores keep their variance, 1
        let m = 200_000;
        for (rho, want) in [(0.0, 1.0), (0.5, 4.0)] {
            let s = ar1(rho, m, 7);
            let j = score_covariance(&[(s.clone(), Vec::new())], 100)[(0, 0)] / m as f64;
            assert!(
                (j / want - 1.0).abs() < 0.05,
                "ρ = {rho}: J/M = {j}, want {want}"
            );
            let j0 = score_covariance(&[(s, Vec::new())], 0)[(0, 0)] / m as f64;
            let v = 1.0 / (1.0 - rho * rho);
            assert!(
                (j0 / v - 1.0).abs() < 0.03,
                "ρ = {rho}: Γ0/M = {j0}, want {v}"
            );
        }
        // two scores: J is symmetric, the cross terms counted once per lag each way
        let (a, b) = (ar1(0.5, 20_000, 1), ar1(0.5, 20_000, 2));
        let j = score_covariance(&[(a, Vec::new()), (b, Vec::new())], 20);
        assert!((j[(0, 1)] - j[(1, 0)]).abs() <= 1e-12 * j[(0, 0)], "{j}");
        assert_eq!(newey_west_lag(12_000), 11);
    }
}
