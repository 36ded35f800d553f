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
    #[error("{what} is not finite{}", crate::check::NonFiniteEntry::of(.name, .index, .value))]
    NonFinite {
        /// Which argument or result.
        what: &'static str,
        /// First offending entry (column-major for matrices).
        index: usize,
        /// What that entry is, from the model's names ([`crate::SystemModel::state_name`],
        /// [`crate::MeasurementModel::measurement_name`]), e.g. "q̇a of joint 1" or "the
        /// variance of `x[3]`"; `None` where nothing names the entries.
        name: Option<String>,
        /// Its value.
        value: f64,
    },
    /// A covariance has a negative variance, is not symmetric, or correlates two rows
    /// beyond ±1 ([`crate::check::NotCovariance`]).
    #[error(transparent)]
    NotCovariance(Box<crate::check::NotCovariance>),
    /// The Cholesky factorisation of a covariance failed: the pivot at `index` (the
    /// diagonal entry less what the rows before it explain) is not positive.
    #[error(
        "{what} is not positive definite: the Cholesky pivot of {name} (row {index}) is {value:e}"
    )]
    CholeskyFailed {
        /// Which matrix.
        what: &'static str,
        /// The row of the failed pivot.
        index: usize,
        /// What that row is, e.g. "q̇a of joint 1".
        name: String,
        /// The pivot (≤ 0 or NaN).
        value: f64,
    },
    /// A covariance that must be positive (semi-)definite is not: its smallest eigenvalue
    /// is negative (or not positive), though every variance is.
    #[error("{what} is not positive {kind}definite (smallest eigenvalue {value:e})")]
    NotPositiveDefinite {
        /// Which matrix.
        what: &'static str,
        /// "" or "semi-".
        kind: &'static str,
        /// The smallest eigenvalue.
        value: f64,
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
    /// A prior beyond what the state can physically be ([`crate::SystemModel::state_limit`]).
    #[error(
        "{what}: {name} (entry {index}) is {value:e}, beyond the physical limit ±{limit:e}; \
         a prior that far from any state the model can be in is an input error"
    )]
    Unphysical {
        /// "x0" or "the standard deviation of P0".
        what: &'static str,
        /// The state entry's name.
        name: String,
        /// Its index.
        index: usize,
        /// The value given.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// The innovations have been inconsistent with their covariance for too long
    /// ([`crate::monitor::DivergenceMonitor`]): the filter has lost the state.
    #[error(
        "the innovations have been inconsistent with their covariance for {samples} samples \
         (NIS per measured row {nis_per_row:.3e} now, {peak:.3e} at most, threshold {threshold:e})"
    )]
    Inconsistent {
        /// Consecutive inconsistent samples.
        samples: usize,
        /// The last sample's NIS per measured row.
        nis_per_row: f64,
        /// The largest over the run.
        peak: f64,
        /// The threshold it exceeded.
        threshold: f64,
    },
    /// The model failed to evaluate: the model's own error (a robot model's
    /// `flexrobot::Error`, say), kept whole so that a caller can downcast it.
    #[error("model: {0}")]
    Model(Box<dyn std::error::Error + Send + Sync + 'static>),
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

crate::impl_from_invalid!(Error);

impl From<crate::check::NotCovariance> for Error {
    fn from(c: crate::check::NotCovariance) -> Self {
        Self::NotCovariance(Box::new(c))
    }
}

/// Check that `m` is a finite, symmetric, positive semi-definite (or, with `strict`,
/// definite) `n × n` covariance. Allocates: for construction, not for the loop. Its
/// rows are called "row i" in errors; [`check_covariance_named`] names them.
pub fn check_covariance(
    what: &'static str, m: &nalgebra::DMatrix<f64>, n: usize, strict: bool,
) -> Result<()> {
    check_covariance_named(what, m, n, strict, |i| format!("row {i}"))
}

/// [`check_covariance`] with `name(i)` saying what row `i` is ("q̇a of joint 1"): a
/// NaN is [`Error::NonFinite`] naming the (co)variance, a negative variance or
/// asymmetry (at the pair that differs most) [`Error::NotCovariance`], and only a matrix whose variances are all admissible
/// is decomposed, its smallest eigenvalue reported as [`Error::NotPositiveDefinite`].
pub fn check_covariance_named(
    what: &'static str, m: &nalgebra::DMatrix<f64>, n: usize, strict: bool,
    name: impl Fn(usize) -> String,
) -> Result<()> {
    let scale = crate::check::check_variances_and_symmetry(what, m, n, strict, &name)?;
    let kind = if strict { "" } else { "semi-" };
    // the variances' tolerance: what they accept, the eigenvalue test accepts too
    let floor = if strict { 0.0 } else { -1e-12 * scale };
    if n == 0 {
        return Ok(());
    }
    let min = m.clone().symmetric_eigenvalues().min();
    let ok = if strict { min > 0.0 } else { min >= floor };
    if ok {
        Ok(())
    } else {
        Err(Error::NotPositiveDefinite {
            what,
            kind,
            value: min,
        })
    }
}

/// [`Error::CholeskyFailed`] for a factorisation by [`crate::linalg::cholesky_in_place`]
/// that stopped at `pivot`, leaving the failed pivot on the diagonal of `l`.
pub(crate) fn cholesky_failed(
    what: &'static str, l: &nalgebra::DMatrix<f64>, pivot: usize,
    name: impl FnOnce(usize) -> String,
) -> Error {
    Error::CholeskyFailed {
        what,
        index: pivot,
        name: name(pivot),
        value: l[(pivot, pivot)],
    }
}
