//! # ekf
//!
//! Estimators for any discrete model ([`model::SystemModel`],
//! [`model::MeasurementModel`]): the EKF of the paper's (3.3)–(3.5)
//! ([`filters::ekf::Ekf`]), the UKF and the augmented UKF ([`filters::ukf::Ukf`]), the
//! extended RTS smoother ([`smoother`]), bias states ([`bias`]), consistency measures
//! ([`consistency`]) and the posterior Cramér–Rao bound ([`bound`]).
//!
//! Models are immutable; a filter's state is a [`Gaussian`] and its scratch a workspace
//! made once, so `update` and `predict` allocate nothing (the 2 kHz loop's API).
//! [`run::run`] filters a whole log in one call (the experimenter's API).
//!
//! Sizes are checked at the door and errors name what was wrong ([`check`], defined here
//! once for the whole workspace); a model may name its entries
//! ([`model::SystemModel::state_name`], …) so that a filter's errors say which component
//! failed ("P0 is not positive semi-definite: the variance of q̇a of joint 1 (row 4) is
//! -1e-5").
//!
//! The robots of the `flexrobot` crate implement these traits (as any user's model
//! would); this crate knows nothing of robots. A linear model ([`linear`]) is included
//! for tests and examples:
//!
//! ```
//! use ekf::linear::{LinearMeasurement, LinearSystem};
//! use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise};
//! use nalgebra::{dmatrix, DMatrix};
//!
//! // a constant-velocity target, position measured
//! let ts = 0.01;
//! let sys = LinearSystem::new(dmatrix![1.0, ts; 0.0, 1.0], DMatrix::zeros(2, 0), DMatrix::identity(2, 2))?;
//! let meas = LinearMeasurement::new(dmatrix![1.0, 0.0], DMatrix::zeros(1, 0))?;
//! let q = DMatrix::identity(2, 2) * 1e-6;
//! let r = dmatrix![1e-4];
//! let ekf = Ekf::new(sys, meas, ProcessNoise::Additive(q), r, EkfSettings::default())?;
//! let mut ws = ekf.new_workspace();                 // allocates, once
//! let mut est = Gaussian::new(&[0.0, 1.0], DMatrix::identity(2, 2))?;
//! let info = ekf.update(&mut est, &mut ws, &[0.02], &[])?; // (3.4), no allocation
//! ekf.predict(&mut est, &mut ws, &[])?;                   // (3.5), no allocation
//! assert!(info.nis.is_finite() && est.p[(0, 0)] < 1e-3);
//! # Ok::<(), ekf::Error>(())
//! ```

//! ## Cost per sample
//!
//! One measurement update and one time update, from the criterion benches
//! (`cargo bench --bench filters` for the closed-form row, `cargo bench --bench
//! filters_scaling` for the URDF rows), on the project's 2-core x86_64 VM: medians of one
//! run of each at 19:13 on 2026-12-21 (load 1.5), but for the six-axis UKF on two
//! threads, the median of 17 runs at 19:09–19:21. On this shared machine one bench's
//! runs spread from −15 % to +50 % about their median, and the machine was slower that
//! day than on 2026-12-15: the benches of that day's code, rebuilt, took 3.4–4.8× the
//! times this table showed then. The work grows with the state length $n$ roughly as
//! $n^3$ for the covariance products and, for the UKF, as $2n+1$ model evaluations; for a
//! URDF chain the robot's own $f$ and its analytic Jacobians dominate.
//!
//! | model | $n$ | EKF-Euler, additive | EKF-RK4, B(x) (4.2) | UKF-RK4, additive | UKF-RK4, augmented |
//! |---|---|---|---|---|---|
//! | two-axis robot, closed form | 8 | 2.9 µs | 6.3 µs | 20 µs | 28 µs |
//! | two-axis robot, URDF chain | 8 | | 15 µs | 56 µs | |
//! | six-axis KR 210-like URDF chain | 24 | | 75 µs | 404 µs; on two threads 272 µs (231–403) | |
//!
//! The six-axis UKF splits its sigma points over two threads when it runs on a rayon
//! pool (`flexrobot::parallel`). In instructions, which do not depend on the load
//! (callgrind, `filters_scaling`, 2026-12-21 22:00), the six-axis UKF-RK4 takes 1.80 M
//! per sample and the EKF-RK4 B(x) 414 k; the two-axis robot's closed form 94 k and
//! 33 k, and its URDF chain 220 k and 65 k. The UKF's sigma points that keep the mean's
//! arm configuration reuse what the robot computed there (the two-axis UKFs took 98 k
//! and 257 k before its closed form and two-joint chains did too; the same numbers).
//!
//! At 2 kHz a sample lasts 500 µs; the project's budget for a filter there is 250 µs.

pub mod bias;
pub mod bound;
pub mod check;
pub mod consistency;
pub mod error;
pub mod filters;
pub mod linalg;
pub mod linear;
pub mod model;
pub mod monitor;
pub mod run;
pub mod smoother;

pub use error::{Error, Result};
pub use filters::ekf::{Ekf, EkfSettings, EkfWorkspace};
pub use filters::ukf::{sigma_points, SigmaWeights, Ukf, UkfSettings, UkfWorkspace};
pub use filters::{Estimator, Gaussian, ProcessNoise, UpdateInfo};
pub use model::{
    LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, NoOutput, OutputModel,
    SystemModel,
};
pub use monitor::{DivergenceMonitor, DivergenceSettings};
/// The linear algebra of every matrix in this crate's API, re-exported so that a user
/// depends on the same version.
pub use nalgebra;
