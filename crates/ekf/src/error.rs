//! The structured error of the `ekf` crate.

/// What can go wrong building or running an estimator.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vector or matrix has the wrong size.
    #[error("{what} has {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// The size needed.
        expected: String,
        /// The size given.
        got: String,
    },
    /// A value is NaN or infinite.
    #[error("{what} is not finite (entry {index} is {value})")]
    NonFinite {
        /// Which argument or result.
        what: &'static str,
        /// First offending entry (column-major for matrices).
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A covariance that must be positive (semi-)definite is not.
    #[error("{what} is not positive {kind}definite (smallest eigenvalue or pivot {value:e})")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
        /// "" or "semi-".
        kind: &'static str,
        /// The offending eigenvalue or pivot.
        value: f64,
    },
    /// A covariance is not symmetric.
    #[error("{what} is not symmetric (largest |A − Aᵀ| is {asymmetry:e})")]
    NotSymmetric {
        /// Which matrix.
        what: &'static str,
        /// $\max|A - A^\top|$.
        asymmetry: f64,
    },
    /// A setting is impossible.
    #[error("invalid setting {name}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// The filter diverged: a NaN, an overflow or a covariance that lost definiteness.
    #[error("the filter diverged at sample {step}: {source}")]
    Diverged {
        /// The sample index.
        step: usize,
        /// What failed there.
        source: Box<Error>,
    },
    /// The model failed to evaluate: the model's own error (a robot model's
    /// `flexrobot::Error`, say), kept whole so that a caller can downcast it.
    #[error("model: {0}")]
    Model(Box<dyn std::error::Error + Send + Sync + 'static>),
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl From<crate::check::Invalid<'static>> for Error {
    fn from(e: crate::check::Invalid<'static>) -> Self {
        use crate::check::Invalid;
        match e {
            Invalid::DimensionMismatch {
                what,
                expected,
                got,
            } => Error::DimensionMismatch {
                what,
                expected,
                got,
            },
            Invalid::NonFinite { what, index, value } => Error::NonFinite { what, index, value },
        }
    }
}

/// Check that `m` is a finite, symmetric, positive semi-definite (or, with `strict`,
/// definite) `n × n` covariance. Allocates: for construction, not for the loop.
pub fn check_covariance(
    what: &'static str,
    m: &nalgebra::DMatrix<f64>,
    n: usize,
    strict: bool,
) -> Result<()> {
    crate::check::check_shape(what, m, n, n)?;
    crate::check::check_finite(what, m.as_slice())?;
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let asymmetry = (m - m.transpose()).amax();
    if asymmetry > 1e-9 * scale {
        return Err(Error::NotSymmetric { what, asymmetry });
    }
    if n == 0 {
        return Ok(());
    }
    let min = m.clone().symmetric_eigenvalues().min();
    let ok = if strict {
        min > 0.0
    } else {
        min >= -1e-12 * scale
    };
    if ok {
        Ok(())
    } else {
        Err(Error::NotPositiveDefinite {
            what,
            kind: if strict { "" } else { "semi-" },
            value: min,
        })
    }
}
