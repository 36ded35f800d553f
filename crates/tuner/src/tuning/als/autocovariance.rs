//! The data side of the stationary ALS: sample autocovariances of the innovations.

use super::{AlsSettings, AlsSystem};
use crate::error::{check_finite, Error, Result};

/// The stacked sample autocovariances $\hat b$ of innovations `e` (M × p), lags 0..N−1.
pub fn sample_autocovariances(e: &[f64], p: usize, lags: usize) -> Vec<f64> {
    let m = e.len() / p;
    let mut b = vec![0.0; lags * p * p];
    for j in 0..lags.min(m) {
        let norm = 1.0 / (m - j) as f64;
        for k in 0..m - j {
            let (yj, y0) = (&e[(k + j) * p..(k + j + 1) * p], &e[k * p..(k + 1) * p]);
            // column-major p × p: entry (r, c) = Y_{k+j}[r] Y_k[c]
            for c in 0..p {
                for r in 0..p {
                    b[j * p * p + c * p + r] += norm * yj[r] * y0[c];
                }
            }
        }
    }
    b
}

/// Check the innovations and the settings shared by both ALS variants; return $\hat b$
/// and the number of innovations after the burn-in.
pub(super) fn checked_autocovariances(
    sys: &AlsSystem,
    e: &[f64],
    settings: &AlsSettings,
) -> Result<(Vec<f64>, usize)> {
    let p = sys.c.nrows();
    if e.is_empty() || !e.len().is_multiple_of(p) {
        return Err(Error::LengthMismatch {
            what: "innovations".into(),
            expected: format!("M × {p} values, M > 0"),
            got: format!("{} values", e.len()),
        });
    }
    check_finite("innovations", e)?;
    if settings.lags == 0 {
        return Err(Error::InvalidSetting {
            name: "lags",
            reason: "need at least lag 0".into(),
        });
    }
    if !(settings.trace_penalty >= 0.0 && settings.trace_penalty.is_finite()) {
        return Err(Error::InvalidSetting {
            name: "trace_penalty",
            reason: format!("must be finite and >= 0, is {}", settings.trace_penalty),
        });
    }
    let m = e.len() / p;
    if m <= settings.burn_in + settings.lags {
        return Err(Error::LengthMismatch {
            what: "y".into(),
            expected: format!(
                "more than burn_in + lags = {} samples",
                settings.burn_in + settings.lags
            ),
            got: format!("{m} samples"),
        });
    }
    let e = &e[settings.burn_in * p..];
    let b = sample_autocovariances(e, p, settings.lags);
    Ok((b, m - settings.burn_in))
}
