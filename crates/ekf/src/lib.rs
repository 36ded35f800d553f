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
//! ```
//! use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise};
//! use ekf::robot::{RobotMeasurement, RobotSystem};
//! use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
//! use nalgebra::DMatrix;
//!
//! let robot = Robot::two_axis_nominal();
//! let sys = RobotSystem(DiscreteRobot::new(robot.clone(), Discretization::new(Scheme::Rk4, 0.5e-3, 1)?)?);
//! let r = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1e-12, 1e-12, 2.5e-3, 2.5e-3]));
//! let qv = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![4.0, 4.0, 25.0, 25.0]));
//! let ekf = Ekf::new(sys, RobotMeasurement(robot.clone()), ProcessNoise::Input(qv), r, EkfSettings::default())?;
//! let mut ws = ekf.new_workspace();                       // allocates, once
//! let (mut x0, mut u) = (vec![0.0; 8], vec![0.0; 2]);
//! robot.static_equilibrium(&mut robot.new_data(), &[0.3, -0.2], &mut x0, &mut u)?;
//! let mut est = Gaussian::new(&x0, DMatrix::identity(8, 8) * 1e-8)?;
//! let mut z = vec![0.0; 4];
//! robot.measurement(&mut robot.new_data(), &x0, &u, &mut z)?;
//! let info = ekf.update(&mut est, &mut ws, &z, &u)?;   // (3.4), no allocation
//! ekf.predict(&mut est, &mut ws, &u)?;                  // (3.5), no allocation
//! assert!(info.nis < 1e-6);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bias;
pub mod bound;
pub mod consistency;
pub mod error;
pub mod filters;
pub mod linear;
pub mod model;
pub mod robot;
pub mod run;
pub mod smoother;

pub use error::{Error, Result};
pub use filters::ekf::{Ekf, EkfSettings, EkfWorkspace};
pub use filters::ukf::{sigma_points, SigmaWeights, Ukf, UkfSettings, UkfWorkspace};
pub use filters::{Estimator, Gaussian, ProcessNoise, UpdateInfo};
pub use model::{MeasurementModel, OutputModel, SystemModel};
