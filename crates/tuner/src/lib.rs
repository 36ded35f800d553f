//! # tuner
//!
//! Tuning of the noise covariances of the flexrobot EKF.
//!
//! - [`tuning::lambda`]: the paper's section 3.2. $(Q, R)$ are parameterised around an
//!   initial guess $(\tilde Q, \tilde R)$ ([`tuning::NoiseModel`]: the five λ of
//!   $\tilde Q_\lambda = \mathrm{blockdiag}(\lambda_1 I, \lambda_2 I, \lambda_3 I, \lambda_4 I)\tilde Q$,
//!   $\tilde R_\lambda = \mathrm{blockdiag}(\lambda_5 I_N, I_{n_a})\tilde R$; a free diagonal;
//!   torque noise $Q_v$; a log-Cholesky full $Q$), the EKF is run over data sets with a
//!   known truth, and a norm of the tool error is minimised in $\log\lambda$.
//! - [`identify`](mod@identify): grey-box identification of the robot's physical parameters
//!   (gear stiffness, damping, friction, motor inertia, link mass, accelerometer bias) from
//!   its own logs, by maximum likelihood on the EKF's innovations, with standard errors.
//! - [`optim`]: the minimiser, a bounded quasi-Newton SQP (damped BFGS, Clarabel QPs,
//!   Armijo line search, parallel finite differences) with a seeded multi-start.
//! - [`tuning::als`]: autocovariance least squares (Odelson, Rajamani & Rawlings 2006) for
//!   diagonal $(Q_w, R)$ of an LTI system (a nonnegative QP), and for full positive
//!   semi-definite $(Q_w, R)$ (accelerated projected gradient onto the PSD cone), each
//!   with an identifiability test.
//!
//! ```
//! use flexrobot::sim::{simulate, Scenario, Trajectory};
//! use flexrobot::Scheme;
//! use nalgebra::DMatrix;
//! use tuner::tuning::lambda::{tune, RobotProblem, TuneSettings, TuningData};
//! use tuner::tuning::{NoiseModel, Parameterisation};
//!
//! let sc = Scenario::sim1();
//! let ds = simulate(&sc, &Trajectory::reference_path(sc.ts)?, 1)?;
//! let data = TuningData::from_dataset(&sc.nominal, &ds)?.head(400, 2, 4, 2);
//! let noise = NoiseModel::robot_default(&sc.nominal, sc.ts, Parameterisation::Lambda)?;
//! let problem = RobotProblem::robot(&sc.nominal, Scheme::Euler, sc.ts, vec![data], noise)?;
//! let mut settings = TuneSettings::default();
//! settings.optimiser.max_evals = 60; // a tiny budget for the example
//! let t = tune(&problem, None, &settings, None, None)?;
//! assert!(t.objective <= t.initial_objective);
//! println!("λ = {:?} ({:?}, {} evaluations)", t.params, t.result.stop, t.result.evaluations);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod error;
pub mod identify;
pub mod optim;
pub mod qp;
pub mod tuning;

pub use error::{Error, Result};
pub use identify::{
    identify, information, IdentifyLog, IdentifyResult, IdentifySettings, Information,
    NoiseEstimate, NoiseGroup, PhysicalParameter, Quantity,
};
pub use optim::multistart::{
    minimize, minimize_with, LocalMinimum, MultiStartSettings, OptimResult, Sampling,
};
pub use optim::sqp::{
    minimize_local, minimize_local_with, Curvature, FiniteDifference, LocalResult, SqpSettings,
};
pub use optim::{Bounds, Phase, Progress, StopReason};
pub use tuning::als::{
    als_diagonal, als_diagonal_from_innovations, als_psd, als_psd_from_innovations,
    als_time_varying, als_time_varying_robot, steady_state_gain, AlsPsdResult, AlsResult,
    AlsSettings, AlsSystem, AlsTimeVaryingResult, AlsTimeVaryingSettings,
};
pub use tuning::lambda::{
    tune, EkfProblem, ErrorStats, Metric, RobotProblem, StateOutput, TuneSettings, Tuning,
    TuningData,
};
pub use tuning::{NoiseModel, Parameterisation};
