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
    /// A tool position the arm cannot reach: outside its reach, not finite, or one where
    /// the inverse kinematics does not converge.
    #[error(
        "tool position {}{} is not reachable: {reason}",
        fmt_point(point),
        fmt_at(at)
    )]
    Unreachable {
        /// The tool position in the robot's task axes, e.g. (x, z) (m).
        point: Vec<f64>,
        /// Where it lies on a path or in a batch ("waypoint 1", "sample 120 (t = 0.0600 s)",
        /// "point 3"), if it came from one.
        at: Option<String>,
        /// Why, with the arm's reach where that is the reason.
        reason: String,
    },
    /// The tool Jacobian loses rank at a point of a path: the arm is stretched or folded
    /// there, and no finite joint rate gives the path's tool velocity.
    #[error(
        "tool position {}{} is singular: the tool Jacobian's smallest singular value is \
         {sigma_min:e} m, below {limit:e} m (the arm is stretched or folded there)",
        fmt_point(point),
        fmt_at(at)
    )]
    Singular {
        /// The tool position in the robot's task axes (m).
        point: Vec<f64>,
        /// Where it lies on a path, as for [`Error::Unreachable`].
        at: Option<String>,
        /// The smallest singular value of the tool Jacobian there (m/rad).
        sigma_min: f64,
        /// The smallest singular value accepted (m/rad).
        limit: f64,
    },
    /// The sampled motor-side PD loop of the simulator's controller is unstable: a mode
    /// of the closed loop, linearised at the reference's first pose, grows by
    /// `spectral_radius` per sample (see [`crate::sim::controller`]).
    #[error(
        "the controller is unstable at Ts = {ts} s: the sampled closed loop grows by a \
         factor {spectral_radius:.4} per sample, led by joint {joint}, whose gains have a \
         bandwidth of {bandwidth_hz:.3} Hz; scaled at the same damping ratio they are \
         stable up to {limit_hz:.3} Hz (lower the bandwidth or the sample time)"
    )]
    UnstableController {
        /// The joint (numbered from 1) whose motor moves most in the growing mode.
        joint: usize,
        /// Bandwidth of that joint's gains (Hz): the `bandwidth_hz` setting for the default
        /// gains, $\sqrt{K_p/J}/2\pi$ for gains given explicitly.
        bandwidth_hz: f64,
        /// The largest bandwidth (Hz) at which the same gains, scaled at the same damping
        /// ratio ($K_p s^2$, $K_d s$), keep the sampled loop stable; 0 if none does.
        limit_hz: f64,
        /// Spectral radius of the sampled closed loop (> 1).
        spectral_radius: f64,
        /// The sample time (s).
        ts: f64,
    },
    /// A matrix that must be a covariance is not one: a negative variance, asymmetry or
    /// a correlation beyond ±1 ([`ekf::check::check_covariance_entries`]).
    #[error(transparent)]
    NotCovariance(Box<ekf::check::NotCovariance>),
    /// The arm's mass matrix is not positive definite at this configuration.
    #[error("mass matrix is not positive definite (pivot {pivot})")]
    MassMatrixNotPositiveDefinite {
        /// The pivot at which the Cholesky factorisation failed.
        pivot: usize,
    },
    /// A robot description (URDF or flexibility file) could not be used.
    #[error("robot description {source_name}: {reason}")]
    Description {
        /// File name or `"<string>"`.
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

fn fmt_point(p: &[f64]) -> String {
    let v: Vec<String> = p.iter().map(|x| x.to_string()).collect();
    format!("({})", v.join(", "))
}

fn fmt_at(at: &Option<String>) -> String {
    at.as_ref().map_or_else(String::new, |a| format!(" at {a}"))
}

/// `Result` with the crate's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

// A failed check of [`ekf::check`] as this crate's error.
ekf::impl_from_invalid!(Error);
