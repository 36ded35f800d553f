//! The online filter of a real-time loop: one [`OnlineFilter::step`] per sample, with
//! divergence detection and an optional recovery.
//!
//! Each step is the measurement update with $z_k$ and the time update with $u_k$ of a
//! [`RobotFilter`], returning $\hat x_{k|k}$. After the update a
//! [`DivergenceMonitor`] watches the innovations ([`ekf::monitor`]); a run of
//! inconsistent ones, or a step that fails (a non-finite state, a covariance that lost
//! definiteness), is a divergence at sample k. What happens then is the
//! [`Recovery`] policy's:
//!
//! - [`Recovery::Fail`] (the default): the step returns [`ekf::Error::Diverged`] with
//!   k and the cause; the estimate is dropped and the next step needs a
//!   [`OnlineFilter::reset`];
//! - [`Recovery::Inflate`]: $P_{k|k} \leftarrow c\,P_{k|k}$ so that the filter trusts
//!   the measurements again and re-converges (a failed step, whose estimate is not
//!   finite, is re-initialised instead);
//! - [`Recovery::Reinitialize`]: $(\hat x_{k|k}, P_{k|k})$ from $z_k$ alone, as the
//!   default prior is made ([`RobotFilter::default_prior`]: the arm at the deflection
//!   that holds it, biases zero) with the recovery's prior variances.
//!
//! Either recovery is recorded ([`OnlineFilter::recoveries`]) and the loop goes on.
//! Nothing allocates per step but a recovery itself (a re-initialisation builds its
//! prior; the record of recoveries grows).

use super::defaults::PriorSettings;
use super::filter::{RobotFilter, RobotFilterWorkspace};
use ekf::{DivergenceMonitor, DivergenceSettings, Error, Estimator, Gaussian, Result};

/// What [`OnlineFilter::step`] does on a divergence (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Recovery {
    /// Report it; the estimate is dropped.
    Fail,
    /// Multiply the covariance by `factor` (> 1) and go on.
    Inflate {
        /// $c$.
        factor: f64,
    },
    /// Re-initialise from the sample's measurement with `prior`'s variances and go on.
    Reinitialize {
        /// The variances of the new prior (its rates are unknown while the robot moves:
        /// [`Recovery::reinitialize`] gives them 1 (rad/s)²).
        prior: PriorSettings,
    },
}

impl Recovery {
    /// Re-initialisation with the default prior's angle and bias variances and a rate
    /// variance of 1 (rad/s)² (the robot may be moving).
    pub fn reinitialize() -> Self {
        Recovery::Reinitialize {
            prior: Self::moving_prior(),
        }
    }

    /// The default prior's variances with rates of 1 (rad/s)².
    fn moving_prior() -> PriorSettings {
        PriorSettings {
            rate_variance: 1.0,
            ..PriorSettings::default()
        }
    }

    /// The prior a re-initialisation under this policy uses: its own, else
    /// [`Self::moving_prior`] (an inflation that cannot help a non-finite estimate).
    fn prior(self) -> PriorSettings {
        match self {
            Recovery::Reinitialize { prior } => prior,
            _ => Self::moving_prior(),
        }
    }
}

/// How an [`OnlineFilter`] watches for and handles divergence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OnlineSettings {
    /// The innovation monitor; `None`: only failed steps are divergences.
    pub divergence: Option<DivergenceSettings>,
    /// What a divergence does.
    pub recovery: Recovery,
}

impl Default for OnlineSettings {
    fn default() -> Self {
        Self {
            divergence: Some(DivergenceSettings::default()),
            recovery: Recovery::Fail,
        }
    }
}

/// What one [`OnlineFilter::step`] did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepInfo {
    /// The sample index k (0 at the first step after a reset).
    pub sample: usize,
    /// NIS of the update.
    pub nis: f64,
    /// Rows measured.
    pub n_active: usize,
    /// Whether this step recovered from a divergence.
    pub recovered: bool,
}

/// One sample at a time: a [`RobotFilter`], its estimate and workspace, the monitor.
pub struct OnlineFilter {
    filter: RobotFilter,
    settings: OnlineSettings,
    ws: RobotFilterWorkspace,
    est: Option<Gaussian>,
    monitor: Option<DivergenceMonitor>,
    posterior: Vec<f64>,
    sample: usize,
    recoveries: Vec<usize>,
}

impl OnlineFilter {
    /// The filter, not yet started ([`Self::reset`] gives it its prior).
    ///
    /// # Errors
    /// Divergence settings out of range, an inflation factor that is not > 1, or a
    /// re-initialisation prior whose variances (of the states the filter has) are not
    /// finite and > 0.
    pub fn new(filter: RobotFilter, settings: OnlineSettings) -> Result<Self> {
        let monitor = settings
            .divergence
            .map(DivergenceMonitor::new)
            .transpose()?;
        if let Recovery::Inflate { factor } = settings.recovery {
            if !(factor.is_finite() && factor > 1.0) {
                return Err(Error::InvalidSetting {
                    name: "recovery inflation factor",
                    reason: format!("{factor} is not a factor > 1"),
                });
            }
        }
        if let Recovery::Reinitialize { prior } = settings.recovery {
            // checked here, not at the first recovery inside the loop; the bias variances
            // only where the filter has bias states
            let bias = filter.n_bias() > 0;
            let gyro = bias && filter.robot().sensors().gyro.is_some();
            for (name, v, used) in [
                ("angle_variance", prior.angle_variance, true),
                ("rate_variance", prior.rate_variance, true),
                ("bias_variance", prior.bias_variance, bias),
                ("gyro_bias_variance", prior.gyro_bias_variance, gyro),
            ] {
                if !used {
                    continue;
                }
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::InvalidSetting {
                        name: "recovery prior",
                        reason: format!("{name} = {v} is not a variance > 0"),
                    });
                }
            }
        }
        Ok(Self {
            ws: filter.new_workspace(),
            posterior: vec![0.0; filter.nx()],
            filter,
            settings,
            est: None,
            monitor,
            sample: 0,
            recoveries: Vec::new(),
        })
    }

    /// The filter.
    pub fn filter(&self) -> &RobotFilter {
        &self.filter
    }

    /// Start from `prior` (checked by [`Estimator::prior`]: finite, symmetric PSD, within
    /// the state's physical limits) at sample 0; the record of recoveries is cleared.
    ///
    /// # Errors
    /// The prior's.
    pub fn reset(&mut self, x0: &[f64], p0: ekf::nalgebra::DMatrix<f64>) -> Result<()> {
        let prior = self.filter.prior(x0, p0)?;
        self.est = Some(prior);
        self.sample = 0;
        self.recoveries.clear();
        if let Some(m) = self.monitor.as_mut() {
            m.reset();
        }
        Ok(())
    }

    /// The samples at which a divergence was recovered from, since the last reset.
    pub fn recoveries(&self) -> &[usize] {
        &self.recoveries
    }

    /// The current estimate ($\hat x_{k+1|k}$ after a step), if started.
    pub fn estimate(&self) -> Option<&Gaussian> {
        self.est.as_ref()
    }

    /// One sample: the update with `z` ($n_z$, NaN = not measured) and `u` ($n_u$), the
    /// divergence check, the time update with `u`; returns $\hat x_{k|k}$ and what
    /// happened.
    ///
    /// # Errors
    /// Not started (no [`Self::reset`]); `z` or `u` of the wrong length, a non-finite `u`
    /// or an infinite `z` (the estimate is kept); a divergence under [`Recovery::Fail`],
    /// or one a re-initialisation cannot recover from (no encoder measured at that
    /// sample), as [`ekf::Error::Diverged`] with the sample index (the estimate is
    /// dropped).
    pub fn step(&mut self, z: &[f64], u: &[f64]) -> Result<(&[f64], StepInfo)> {
        let Some(est) = self.est.as_mut() else {
            return Err(Error::InvalidSetting {
                name: "online filter",
                reason: "call reset(x0, P0) before the first step".into(),
            });
        };
        ekf::check::check_len("z", z, self.filter.nz())?;
        ekf::check::check_len("u", u, self.filter.nu())?;
        // bad input is the caller's error, not a divergence: the estimate is kept
        ekf::check::check_finite("u", u)?;
        check_measurement(&self.filter, z, false)?;
        let k = self.sample;
        let f = &self.filter;
        let mut info = ekf::UpdateInfo {
            nis: f64::NAN,
            n_active: 0,
            log_likelihood: f64::NAN,
        };
        let outcome = f.update(est, &mut self.ws, z, u).and_then(|i| {
            info = i;
            match self.monitor.as_mut() {
                Some(m) => m.observe(&i),
                None => Ok(()),
            }
        });
        let mut recovered = false;
        if let Err(cause) = outcome {
            let failed = !matches!(cause, Error::Inconsistent { .. });
            match self.settings.recovery {
                Recovery::Fail => {
                    self.est = None;
                    return Err(Error::Diverged {
                        step: k,
                        source: Box::new(cause),
                    });
                }
                Recovery::Inflate { factor } if !failed => {
                    est.p *= factor;
                }
                recovery => match f.default_prior(&recovery.prior(), z) {
                    Ok(prior) => *est = prior,
                    Err(why) => {
                        // no measurement to start from (no encoder measured at k): the
                        // filter cannot go on by itself
                        self.est = None;
                        return Err(cannot_recover(k, cause, why));
                    }
                },
            }
            if let Some(m) = self.monitor.as_mut() {
                m.reset();
            }
            self.recoveries.push(k);
            recovered = true;
        }
        self.posterior.copy_from_slice(est.x.as_slice());
        if let Err(cause) = f.predict(est, &mut self.ws, u) {
            if self.settings.recovery == Recovery::Fail {
                self.est = None;
                return Err(Error::Diverged {
                    step: k,
                    source: Box::new(cause),
                });
            }
            // the prediction from the recovered (or this sample's) estimate failed:
            // start the next sample from this one's measurement
            match f.default_prior(&self.settings.recovery.prior(), z) {
                Ok(prior) => *est = prior,
                Err(why) => {
                    self.est = None;
                    return Err(cannot_recover(k, cause, why));
                }
            }
            if !recovered {
                self.recoveries.push(k);
                recovered = true;
            }
        }
        self.sample += 1;
        Ok((
            &self.posterior,
            StepInfo {
                sample: k,
                nis: info.nis,
                n_active: info.n_active,
                recovered,
            },
        ))
    }

    /// [`Self::step`] over a batch of `n` samples in a row: `z` is $n \times n_z$ and `u`
    /// $n \times n_u$, row-major (a row per sample); $\hat x_{k|k}$ of each sample goes
    /// to row $k$ of `x_out` ($n \times n_x$) and its NIS to `nis_out[k]` ($n$). For a
    /// caller whose samples arrive in blocks, or a binding that crosses into Rust once
    /// per block; the same numbers as `n` calls of [`Self::step`].
    ///
    /// Every sample's input is checked before the first step, so bad input changes
    /// nothing. A divergence at sample `k` of the batch stops it there: rows before `k`
    /// are written, the error is [`Self::step`]'s (its sample index counts from the last
    /// reset) and, under [`Recovery::Fail`], the filter needs a new [`Self::reset`].
    ///
    /// # Errors
    /// Not started; `z`, `u` or `x_out` not `n` rows for `n = nis_out.len()`; a non-finite
    /// `u` or an infinite `z` (naming the batch row and entry); [`Self::step`]'s.
    pub fn step_batch(
        &mut self, z: &[f64], u: &[f64], x_out: &mut [f64], nis_out: &mut [f64],
    ) -> Result<()> {
        let f = &self.filter;
        let (nz, nu, nx, n) = (f.nz(), f.nu(), f.nx(), nis_out.len());
        ekf::check::check_len("z (n × nz, row-major)", z, n * nz)?;
        ekf::check::check_len("u (n × nu, row-major)", u, n * nu)?;
        ekf::check::check_len("x_out (n × nx, row-major)", x_out, n * nx)?;
        let entry = |i: usize, m: usize, what: &str| format!("row {}, {what} {}", i / m, i % m);
        ekf::check::check_finite_named("u", u, |i| entry(i, nu, "input"))?;
        check_measurement(f, z, true)?;
        let rows = z.chunks_exact(nz).zip(u.chunks_exact(nu));
        for ((k, (zk, uk)), xk) in rows.enumerate().zip(x_out.chunks_exact_mut(nx)) {
            let (x, info) = self.step(zk, uk)?;
            xk.copy_from_slice(x);
            nis_out[k] = info.nis;
        }
        Ok(())
    }
}

/// `z`, one sample's measurement or a `block` of them row-major, may hold NaN (a row not
/// measured) but no infinity; the error names the entry, and the row of a block.
fn check_measurement(f: &RobotFilter, z: &[f64], block: bool) -> Result<()> {
    let Some(i) = z.iter().position(|v| v.is_infinite()) else {
        return Ok(());
    };
    let nz = f.nz();
    let name = f.measurement_name(i % nz);
    Err(Error::NonFinite {
        what: "z (NaN marks a row not measured; an infinity is an error)",
        index: i,
        name: Some(if block {
            format!("row {}, {name}", i / nz)
        } else {
            name
        }),
        value: z[i],
    })
}

/// The divergence at sample `k` (from `cause`) that a re-initialisation could not
/// recover from (`why`: its prior failed, e.g. no encoder measured at `k`).
fn cannot_recover(k: usize, cause: Error, why: crate::Error) -> Error {
    Error::Diverged {
        step: k,
        source: Box::new(Error::Model(Box::new(crate::Error::InvalidSetting {
            name: "online recovery",
            reason: format!("{cause}; re-initialising from this sample failed: {why}"),
        }))),
    }
}
