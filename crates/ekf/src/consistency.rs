//! Consistency measures: χ² acceptance intervals for the NEES and NIS (Bar-Shalom, Li &
//! Kirubarajan §5.4). A consistent filter's average NEES over R independent samples of a
//! χ²(n) statistic lies in $[\chi^2_{Rn}(0.025), \chi^2_{Rn}(0.975)]/R$ with 95 %
//! probability.
//!
//! **Independent** samples: the R of a Monte Carlo test are runs, one NEES per run and
//! sample time. The NEES series of one run is not that: its samples are correlated
//! over the filter's time constants, so their time average spreads far wider than this
//! interval says (a consistent 2-state filter's average over 1800 samples of one run
//! fell outside its 95 % interval in 88 of 100 runs). Average over runs, or take R as
//! the run's length over its correlation time.

use crate::error::{Error, Result};
use statrs::distribution::{ChiSquared, ContinuousCDF, Normal};

/// Degrees of freedom above which [`average_chi2_interval`] uses the Wilson–Hilferty
/// quantiles: there they are exact to ~1e-11, and the incomplete gamma function's
/// inversion no longer converges (it fails beyond ~1e15 and never returns at 1e300).
pub const WILSON_HILFERTY_DOF: f64 = 1e10;

/// The fewest degrees of freedom in all (`dof` × `samples`) that
/// [`average_chi2_interval`] takes: a χ² statistic is a sum of squared components, at
/// least one. Below one the incomplete gamma function's inversion loses its accuracy
/// (the ends of a narrow interval came out swapped at k = 0.07) and, below ~1e-320, its
/// footing (it panicked).
pub const MIN_DOF: f64 = 1.0;

/// The two-sided `prob` interval of the average of `samples` independent χ²(`dof`)
/// variables: $[\chi^2_{Rn}(a), \chi^2_{Rn}(1 - a)]/R$ with $a = (1 - p)/2$, $R$ =
/// `samples`, $n$ = `dof`. Above [`WILSON_HILFERTY_DOF`] total degrees of freedom $k$
/// the quantiles are Wilson–Hilferty's,
/// $\chi^2_k(p) \approx k\,(1 - \tfrac{2}{9k} + z_p\sqrt{2/9k})^3$.
///
/// Errors: [`Error::InvalidSetting`] unless `dof` is finite and > 0, `samples` > 0,
/// `dof` × `samples` ≥ [`MIN_DOF`] and 0 < `prob` < 1, or if the interval's ends are not
/// finite numbers (a `prob` within 1e-16 of 1).
pub fn average_chi2_interval(dof: f64, samples: usize, prob: f64) -> Result<(f64, f64)> {
    let invalid = |reason: String| Error::InvalidSetting {
        name: "χ² interval",
        reason,
    };
    if !(dof.is_finite() && dof > 0.0 && samples > 0 && prob > 0.0 && prob < 1.0) {
        return Err(invalid(format!(
            "need finite dof > 0, samples > 0, 0 < prob < 1; got {dof}, {samples}, {prob}"
        )));
    }
    let total = dof * samples as f64;
    if total < MIN_DOF {
        return Err(invalid(format!(
            "{samples} × χ²({dof}) has {total:e} degrees of freedom in all, fewer than \
             {MIN_DOF}: a χ² statistic sums at least one squared component"
        )));
    }
    let a = 0.5 * (1.0 - prob);
    let (lo, hi) = if total <= WILSON_HILFERTY_DOF {
        let chi = ChiSquared::new(total).map_err(|e| invalid(e.to_string()))?;
        (chi.inverse_cdf(a), chi.inverse_cdf(1.0 - a))
    } else {
        let z = Normal::standard().inverse_cdf(1.0 - a);
        let s = (2.0 / (9.0 * total)).sqrt();
        let m = 1.0 - s * s;
        (total * (m - z * s).powi(3), total * (m + z * s).powi(3))
    };
    let (lo, hi) = (lo / samples as f64, hi / samples as f64);
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(invalid(format!(
            "the interval of probability {prob} is [{lo}, {hi}]: a probability this close to \
             1 has no finite upper end"
        )));
    }
    Ok((lo, hi))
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
