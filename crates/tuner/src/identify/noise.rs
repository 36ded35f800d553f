//! The noise stage of [`identify`](super::identify): groups of the filter's noise
//! standard deviations scaled by one factor each, in the same likelihood, after the
//! physical parameters.

use super::problem::{covariance_and_correlation, Problem};
use super::IdentifySettings;
use crate::error::{Error, Result};
use crate::optim::multistart::{minimize_with, OptimResult};
use crate::optim::sqp::Curvature;
use crate::optim::{Bounds, ProgressFn};
use flexrobot::Robot;
use nalgebra::DMatrix;
use rayon::prelude::*;
use std::sync::atomic::AtomicBool;

/// A group of the filter's noise standard deviations that [`identify`](fn@super::identify)
/// can scale by one factor $s$ (its variances by $s^2$), after the physical parameters: the
/// torque noise $Q_v$ on the arm or motor side, the measurement noise $R$ of the encoders,
/// the accelerometer or the gyro.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NoiseGroup {
    /// $v_a$, the first N rows of $Q_v$.
    ArmTorque,
    /// $v_m$, the last N rows of $Q_v$.
    MotorTorque,
    /// The encoders' rows of $R$.
    Encoder,
    /// The accelerometer's rows of $R$.
    Accelerometer,
    /// The gyro's rows of $R$.
    Gyro,
}

impl NoiseGroup {
    /// Every group, in the order of the docs.
    pub const ALL: [NoiseGroup; 5] = [
        NoiseGroup::ArmTorque,
        NoiseGroup::MotorTorque,
        NoiseGroup::Encoder,
        NoiseGroup::Accelerometer,
        NoiseGroup::Gyro,
    ];

    /// Its name: `"arm_torque"`, `"motor_torque"`, `"encoder"`, `"accelerometer"`,
    /// `"gyro"`.
    pub fn key(self) -> &'static str {
        match self {
            NoiseGroup::ArmTorque => "arm_torque",
            NoiseGroup::MotorTorque => "motor_torque",
            NoiseGroup::Encoder => "encoder",
            NoiseGroup::Accelerometer => "accelerometer",
            NoiseGroup::Gyro => "gyro",
        }
    }

    /// The group called `name` (see [`NoiseGroup::key`]).
    pub fn parse(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|g| g.key() == name.trim().to_ascii_lowercase())
            .ok_or_else(|| Error::InvalidSetting {
                name: "noise group",
                reason: format!(
                    "{name:?}: expected one of {}",
                    Self::ALL.map(|g| g.key()).join(", ")
                ),
            })
    }

    /// Its rows: of $Q_v$ (`true`) or of $R$ (`false`), and which.
    pub(super) fn rows(self, robot: &Robot) -> (bool, std::ops::Range<usize>) {
        let (n, na, nz) = (
            robot.n_joints(),
            robot.sensors().n_accelerometer(),
            robot.n_measurement(),
        );
        match self {
            NoiseGroup::ArmTorque => (true, 0..n),
            NoiseGroup::MotorTorque => (true, n..2 * n),
            NoiseGroup::Encoder => (false, 0..n),
            NoiseGroup::Accelerometer => (false, n..n + na),
            NoiseGroup::Gyro => (false, n + na..nz),
        }
    }
}

/// Check `groups` for `robot` before any search: each once, and rows it has.
pub(super) fn check_noise_groups(robot: &Robot, groups: &[NoiseGroup]) -> Result<()> {
    for (k, g) in groups.iter().enumerate() {
        if groups[..k].contains(g) {
            return Err(Error::InvalidSetting {
                name: "noise group",
                reason: format!("{} is given twice", g.key()),
            });
        }
        if g.rows(robot).1.is_empty() {
            return Err(Error::InvalidSetting {
                name: "noise group",
                reason: format!("{}: the robot has no such rows (no gyro)", g.key()),
            });
        }
    }
    Ok(())
}

/// The noise levels [`identify`](fn@super::identify) estimated
/// ([`IdentifySettings::noise_groups`]).
#[derive(Clone, Debug)]
pub struct NoiseEstimate {
    /// The groups, in order.
    pub groups: Vec<NoiseGroup>,
    /// The factor $\hat s$ on each group's standard deviations.
    pub scale: Vec<f64>,
    /// Standard errors of $\hat s$ (from the outer product of the per-sample scores).
    pub std_error: Vec<f64>,
    /// The filter's $Q_v$ and $R$ with the factors applied.
    pub qv: DMatrix<f64>,
    /// See `qv`.
    pub r: DMatrix<f64>,
    /// $\ell$ after the noise stage (the physical parameters at their estimates).
    pub log_likelihood: f64,
    /// The noise stage's optimiser record.
    pub optimisation: OptimResult,
}

impl Problem<'_> {
    /// The same problem with the filter's noise standard deviations of `groups` scaled by
    /// $e^{\psi_g}$ (their variances, and covariances with other rows, accordingly).
    fn with_noise(&self, groups: &[NoiseGroup], psi: &[f64]) -> Problem<'_> {
        let (mut sv, mut sr) = (vec![1.0; self.qv.nrows()], vec![1.0; self.r.nrows()]);
        for (g, &p) in groups.iter().zip(psi) {
            let (of_qv, rows) = g.rows(self.nominal);
            for i in rows {
                if of_qv {
                    sv[i] = p.exp();
                } else {
                    sr[i] = p.exp();
                }
            }
        }
        let scaled = |m: &DMatrix<f64>, s: &[f64]| {
            DMatrix::from_fn(m.nrows(), m.ncols(), |i, j| m[(i, j)] * s[i] * s[j])
        };
        Problem {
            nominal: self.nominal,
            logs: self.logs,
            params: self.params,
            disc: self.disc,
            qv: scaled(&self.qv, &sv),
            r: scaled(&self.r, &sr),
            samples: self.samples,
        }
    }

    /// The scores $g_k = \partial\ell_k/\partial\psi$ of the noise factors at ψ by central
    /// differences (2G runs in parallel): the gradient of $-\ell/M$ and the outer product
    /// of the scores $\sum_k g_kg_k^\top/M$ (BHHH), the Fisher information of the noise
    /// levels (the Gauss–Newton matrix of the whitened innovations leaves out how
    /// $\log\det S_k$ bends, which is all a noise level moves).
    fn noise_scores(
        &self, phi: &[f64], groups: &[NoiseGroup], psi: &[f64], h: f64,
    ) -> Result<(Vec<f64>, DMatrix<f64>)> {
        let scores: Vec<Vec<f64>> = (0..psi.len())
            .into_par_iter()
            .map(|i| -> Result<Vec<f64>> {
                let (mut up, mut down) = (psi.to_vec(), psi.to_vec());
                up[i] += h;
                down[i] -= h;
                let a = self.with_noise(groups, &up).run(phi)?;
                let b = self.with_noise(groups, &down).run(phi)?;
                Ok(a.l
                    .iter()
                    .zip(&b.l)
                    .map(|(a, b)| (a - b) / (2.0 * h))
                    .collect())
            })
            .collect::<Result<_>>()?;
        let g = psi.len();
        let m = self.samples as f64;
        let grad = scores.iter().map(|s| -s.iter().sum::<f64>() / m).collect();
        let f = DMatrix::from_fn(g, g, |i, j| {
            scores[i]
                .iter()
                .zip(&scores[j])
                .map(|(a, b)| a * b)
                .sum::<f64>()
        });
        Ok((grad, f))
    }

    /// The noise stage: the factors $\psi = \ln s$ of [`IdentifySettings::noise_groups`]
    /// that maximise the same likelihood with the physical parameters at φ, within a
    /// factor 10 either side of the robot description's levels.
    pub(super) fn noise_stage(
        &self, phi: &[f64], settings: &IdentifySettings, progress: Option<ProgressFn<'_>>,
        cancel: Option<&AtomicBool>,
    ) -> Result<NoiseEstimate> {
        let groups = &settings.noise_groups;
        let h = settings.score_step;
        let f = |psi: &[f64]| self.with_noise(groups, psi).objective(phi);
        let model = |psi: &[f64]| {
            self.noise_scores(phi, groups, psi, h)
                .ok()
                .map(|(g, f)| (g, f / self.samples as f64))
        };
        let curvature = Curvature {
            model: &model,
            cost: 2 * groups.len(),
        };
        let bounds = Bounds::new(
            vec![-(10f64.ln()); groups.len()],
            vec![10f64.ln(); groups.len()],
        )?;
        let mut optimiser = settings.optimiser;
        optimiser.local.max_evals = optimiser.max_evals;
        let optimisation = minimize_with(
            &f,
            Some(&curvature),
            &bounds,
            &[vec![0.0; groups.len()]],
            &optimiser,
            progress,
            cancel,
        )?;
        let psi = optimisation.x.clone();
        let (_, fisher) = self.noise_scores(phi, groups, &psi, h)?;
        let (cov, _) = covariance_and_correlation(&fisher);
        let scale: Vec<f64> = psi.iter().map(|p| p.exp()).collect();
        let std_error = (0..groups.len())
            .map(|i| match &cov {
                Some(c) if !c[(i, i)].is_nan() => scale[i] * c[(i, i)].max(0.0).sqrt(),
                _ => f64::NAN,
            })
            .collect();
        let best = self.with_noise(groups, &psi);
        Ok(NoiseEstimate {
            groups: groups.clone(),
            scale,
            std_error,
            qv: best.qv,
            r: best.r,
            log_likelihood: -optimisation.f * self.samples as f64,
            optimisation,
        })
    }
}
