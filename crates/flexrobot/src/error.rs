//! The structured error of the `flexrobot` crate.

/// Everything that can go wrong when building or evaluating a robot model.
///
/// Each variant carries what a user needs to fix the input that caused it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A vector or matrix had the wrong size.
    #[error("{what} has {got}, expected {expected}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// The size the model needs, e.g. "length 8".
        expected: String,
        /// The size that was given.
        got: String,
    },
    /// A value was NaN or infinite.
    #[error("{what} is not finite{}", ekf::check::NonFiniteEntry::of(.name, .index, .value))]
    NonFinite {
        /// Which argument or result.
        what: &'static str,
        /// Index of the first offending entry (column-major for matrices).
        index: usize,
        /// What that entry is, e.g. "q̇a of joint 1" ([`crate::Robot::state_name`]), where
        /// the entries have names.
        name: Option<String>,
        /// Its value.
        value: f64,
    },
    /// A physical parameter is out of its admissible range.
    #[error("invalid parameter {name} = {value}: {reason}")]
    InvalidParameter {
        /// Parameter name, e.g. "joint 2 gear ratio".
        name: String,
        /// The offending value.
        value: f64,
        /// What it must satisfy.
        reason: &'static str,
    },
    /// A setting (scheme, sample time, sub-steps, …) is impossible.
    #[error("invalid setting {name}: {reason}")]
    InvalidSetting {
        /// Setting name.
        name: &'static str,
        /// Why it is rejected.
        reason: String,
    },
    /// The arm's mass matrix is not positive definite at this configuration.
    #[error("mass matrix is not positive definite (pivot {pivot})")]
    MassMatrixNotPositiveDefinite {
        /// The pivot at which the Cholesky factorisation failed.
        pivot: usize,
    },
    /// A robot description (URDF or flexibility file) could not be used.
    #[error("robot description {source_name}: {reason}")]
    Description {
        /// File name or "<string>".
        source_name: String,
        /// What is wrong, naming the link, joint or field.
        reason: String,
    },
    /// The URDF parser rejected the file.
    #[error("URDF could not be parsed: {0}")]
    Urdf(#[from] urdf_rs::UrdfError),
    /// The flexibility parameter file is not valid TOML of the expected shape.
    #[error("flexibility file could not be parsed: {0}")]
    Toml(#[from] toml::de::Error),
    /// A log lacks what a computation needs (no samples, no sample with the encoders).
    #[error("missing data: {what}")]
    MissingData {
        /// What is missing, and what to give instead.
        what: String,
    },
    /// A file could not be read.
    #[error("could not read {path}: {source}")]
    Io {
        /// The path.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A failed check of [`ekf::check`] as this crate's error.
impl From<ekf::check::Invalid<'static>> for Error {
    fn from(e: ekf::check::Invalid<'static>) -> Self {
        use ekf::check::Invalid;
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
            Invalid::NonFinite {
                what,
                index,
                name,
                value,
            } => Error::NonFinite {
                what,
                index,
                name,
                value,
            },
        }
    }
}

/// [`ekf::check::check_len`], where the simulator's call sites look for it.
pub(crate) use ekf::check::check_len;
