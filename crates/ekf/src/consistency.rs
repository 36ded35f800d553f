//! Consistency measures: χ² acceptance intervals for the NEES and NIS (Bar-Shalom, Li &
//! Kirubarajan §5.4). A consistent filter's average NEES over R independent samples of a
//! χ²(n) statistic lies in $[\chi^2_{Rn}(0.025), \chi^2_{Rn}(0.975)]/R$ with 95 %
//! probability.

use crate::error::{Error, Result};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The two-sided `prob` interval of the average of `samples` independent χ²(`dof`)
/// variables.
pub fn average_chi2_interval(dof: f64, samples: usize, prob: f64) -> Result<(f64, f64)> {
    if !(dof > 0.0 && samples > 0 && prob > 0.0 && prob < 1.0) {
        return Err(Error::InvalidSetting {
            name: "χ² interval",
            reason: format!(
                "need dof > 0, samples > 0, 0 < prob < 1; got {dof}, {samples}, {prob}"
            ),
        });
    }
    let total = dof * samples as f64;
    let chi = ChiSquared::new(total).map_err(|e| Error::InvalidSetting {
        name: "χ² interval",
        reason: e.to_string(),
    })?;
    let a = 0.5 * (1.0 - prob);
    Ok((
        chi.inverse_cdf(a) / samples as f64,
        chi.inverse_cdf(1.0 - a) / samples as f64,
    ))
}

/// Mean of the finite entries of `v` (the NEES/NIS series of a run).
pub fn mean(v: &[f64]) -> f64 {
    let (s, n) = v
        .iter()
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        s / n as f64
    }
}
