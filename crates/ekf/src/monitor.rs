//! Divergence detection from the innovations.
//!
//! A consistent filter's normalised innovation squared $\epsilon_k = y_k^\top S_k^{-1}
//! y_k$ is $\chi^2$ with $m_k$ degrees of freedom ($m_k$ rows measured), so
//! $\epsilon_k/m_k$ is about 1. A filter that has lost the state — a sensor fault it
//! believed, a model far from the plant, a covariance collapsed to overconfidence —
//! shows it as $\epsilon_k/m_k$ orders of magnitude above 1, sample after sample. The
//! [`DivergenceMonitor`] counts the consecutive samples with
//! $\epsilon_k/m_k >$ [`DivergenceSettings::nis_per_row`] and reports a divergence
//! ([`Error::Inconsistent`]) when the run reaches [`DivergenceSettings::samples`]; a
//! non-finite state or covariance is caught by the filters themselves.
//!
//! The defaults (per-row NIS above $10^4$ for 100 consecutive samples, 50 ms at 2 kHz)
//! are far above what model error alone produces: on sim2 (stiffness, damping,
//! friction and inertia off by 5–30 %) the nominal filters' per-row NIS peaks near 350.
//! Inconsistency is not always a lost state, though: a filter whose covariances are far
//! too small can still track (sim2's EKF-RK4 tuned by ALS runs at a per-row NIS near
//! $4\cdot 10^4$ with a 0.078 mm mean tool error). So the online filter monitors by default
//! (the robot crate's online filter),
//! where a controller must know, and a batch run over a recorded log only when asked
//! ([`crate::run::RunOptions::divergence`]).

use crate::error::{Error, Result};
use crate::filters::UpdateInfo;

/// When a run of inconsistent innovations counts as a divergence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DivergenceSettings {
    /// A sample is inconsistent when its NIS per measured row exceeds this (> 1).
    pub nis_per_row: f64,
    /// This many consecutive inconsistent samples are a divergence (≥ 1).
    pub samples: usize,
}

impl Default for DivergenceSettings {
    fn default() -> Self {
        Self {
            nis_per_row: 1e4,
            samples: 100,
        }
    }
}

impl DivergenceSettings {
    /// Check the threshold is finite and above 1 and the run at least one sample.
    pub fn validate(&self) -> Result<()> {
        if !(self.nis_per_row.is_finite() && self.nis_per_row > 1.0) {
            return Err(Error::InvalidSetting {
                name: "divergence nis_per_row",
                reason: format!(
                    "{} is not a threshold above 1 (a consistent filter's NIS per row is about 1)",
                    self.nis_per_row
                ),
            });
        }
        if self.samples == 0 {
            return Err(Error::InvalidSetting {
                name: "divergence samples",
                reason: "0: at least one inconsistent sample makes a divergence".into(),
            });
        }
        Ok(())
    }
}

/// Counts consecutive inconsistent samples (see the module docs). Allocates nothing.
#[derive(Clone, Debug)]
pub struct DivergenceMonitor {
    settings: DivergenceSettings,
    run: usize,
    peak: f64,
}

impl DivergenceMonitor {
    /// A monitor with `settings`, checked.
    ///
    /// # Errors
    /// [`DivergenceSettings::validate`]'s.
    pub fn new(settings: DivergenceSettings) -> Result<Self> {
        settings.validate()?;
        Ok(Self {
            settings,
            run: 0,
            peak: 0.0,
        })
    }

    /// The settings.
    pub fn settings(&self) -> &DivergenceSettings {
        &self.settings
    }

    /// Consecutive inconsistent samples so far.
    pub fn run_length(&self) -> usize {
        self.run
    }

    /// Start counting afresh (after a recovery).
    pub fn reset(&mut self) {
        self.run = 0;
        self.peak = 0.0;
    }

    /// Take one sample's update. A sample with nothing measured (every row of z NaN,
    /// `n_active` = 0) is no evidence either way and leaves the count as it is: a
    /// sensor stuck at NaN is not seen here; watch `n_active` for that.
    ///
    /// # Errors
    /// [`Error::Inconsistent`] when this sample completes a run of
    /// [`DivergenceSettings::samples`] inconsistent ones (the count starts again after).
    pub fn observe(&mut self, info: &UpdateInfo) -> Result<()> {
        if info.n_active == 0 {
            return Ok(()); // nothing measured: no evidence either way
        }
        let per_row = info.nis / info.n_active as f64;
        // a NaN NIS is inconsistent too (the filters report non-finite states first)
        if per_row > self.settings.nis_per_row || per_row.is_nan() {
            self.run += 1;
            self.peak = self.peak.max(per_row);
            if self.run >= self.settings.samples {
                let err = Error::Inconsistent {
                    samples: self.run,
                    nis_per_row: per_row,
                    peak: self.peak,
                    threshold: self.settings.nis_per_row,
                };
                self.reset();
                return Err(err);
            }
        } else {
            self.reset();
        }
        Ok(())
    }
}
