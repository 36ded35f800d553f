//! The errors of the tuner.

/// Everything that can go wrong while tuning; each variant names what to fix.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A required collection was empty.
    #[error("{what} is empty")]
    EmptyData {
        /// What was empty.
        what: &'static str,
    },
    /// Two lengths or shapes that must agree do not.
    #[error("{what}: expected {expected}, got {got}")]
    LengthMismatch {
        /// What has the wrong size.
        what: String,
        /// The size it should have.
        expected: String,
        /// The size it has.
        got: String,
    },
    /// A box with a lower bound above its upper bound (or a bound that is not finite).
    #[error("bound {index}: lo = {lo} and hi = {hi} do not satisfy -inf < lo <= hi < inf")]
    InvalidBounds {
        /// The coordinate.
        index: usize,
        /// Lower bound.
        lo: f64,
        /// Upper bound.
        hi: f64,
    },
    /// A NaN or infinity where a finite number is needed.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// The input.
        what: String,
        /// The index of the offending value.
        index: usize,
        /// The value.
        value: f64,
    },
    /// The ALS matrix does not have full column rank: the data cannot determine the
    /// asked-for covariance parameters (use fewer parameters, more lags or a penalty).
    #[error("not identifiable: the ALS matrix has rank {rank} < {parameters} parameters")]
    NotIdentifiable {
        /// Numerical rank found.
        rank: usize,
        /// Number of unknowns.
        parameters: usize,
    },
    /// A matrix that must be a covariance is not one, as [`ekf::check`] found it (a
    /// negative variance, asymmetry or a correlation beyond one; the message names the
    /// entries).
    #[error(transparent)]
    NotCovariance(Box<ekf::check::NotCovariance>),
    /// A setting outside its valid range.
    #[error("invalid setting {name}: {reason}")]
    InvalidSetting {
        /// The setting.
        name: &'static str,
        /// Why.
        reason: String,
    },
    /// An iterative solver stopped before its convergence test was met; `residual` is
    /// the quantity that was still too large (relative change or equation residual).
    #[error("{what} did not converge in {iterations} iterations (residual {residual:.3e})")]
    NotConverged {
        /// The equation or solver.
        what: &'static str,
        /// Iterations taken.
        iterations: usize,
        /// The last relative residual.
        residual: f64,
    },
    /// The Riccati recursion of a Kalman filter does not settle to a stabilising
    /// solution: the system has an unstable mode its measurements do not see ($(A, C)$
    /// not detectable), or a mode on or outside the unit circle its noise does not
    /// excite ($(A, Q^{1/2})$ not stabilisable).
    #[error("{what} has no stabilising solution: {reason}")]
    NoStabilisingSolution {
        /// The equation.
        what: &'static str,
        /// What was found.
        reason: String,
    },
    /// The quadratic-programming solver (Clarabel) failed.
    #[error("QP solver failed: {reason}")]
    Qp {
        /// Clarabel's status or error.
        reason: String,
    },
    /// A run's output error grew past the problem's divergence threshold (or became NaN):
    /// the covariances being tried make the filter diverge.
    #[error("the filter diverged at sample {step}: its output error {error:e} exceeds the divergence threshold {threshold:e}")]
    OutputDiverged {
        /// The sample index.
        step: usize,
        /// $\lVert y_k - g(\hat x_{k|k})\rVert$ there (the output's units).
        error: f64,
        /// The threshold.
        threshold: f64,
    },
    /// A filter error outside the optimisation (e.g. building a filter at the result).
    #[error(transparent)]
    Ekf(#[from] ekf::Error),
    /// A robot-model error.
    #[error(transparent)]
    Model(#[from] flexrobot::Error),
}

/// `Result` with the tuner's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// A failed check of [`ekf::check`] as the tuner's error: its `what` is owned, since
/// the tuner's checks name data sets and coordinates by number.
impl From<ekf::check::Invalid<'_>> for Error {
    fn from(e: ekf::check::Invalid<'_>) -> Self {
        use ekf::check::Invalid;
        match e {
            Invalid::DimensionMismatch {
                what,
                expected,
                got,
            } => Error::LengthMismatch {
                what: what.into(),
                expected,
                got,
            },
            Invalid::NonFinite {
                what,
                index,
                name: None,
                value,
            } => Error::NonFinite {
                what: what.into(),
                index,
                value,
            },
            Invalid::NonFinite {
                what,
                index,
                name: Some(name),
                value,
            } => Error::NonFinite {
                what: format!("{what} ({name})"),
                index,
                value,
            },
            Invalid::NotCovariance(c) => Error::NotCovariance(c),
        }
    }
}

/// [`ekf::check::check_finite`] with the tuner's `Result`, for call sites that return it
/// as is rather than through `?`.
pub(crate) fn check_finite(what: &str, v: &[f64]) -> Result<()> {
    Ok(ekf::check::check_finite(what, v)?)
}

/// Check that `m` is a finite `rows × cols` matrix.
pub(crate) fn check_matrix(
    what: &str, m: &nalgebra::DMatrix<f64>, rows: usize, cols: usize,
) -> Result<()> {
    if m.shape() != (rows, cols) {
        return Err(Error::LengthMismatch {
            what: what.into(),
            expected: format!("{rows} × {cols}"),
            got: format!("{} × {}", m.nrows(), m.ncols()),
        });
    }
    check_finite(what, m.as_slice())
}
