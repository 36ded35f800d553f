//! # flexrobot
//!
//! Models of flexible-joint industrial robots for tool position estimation: the
//! rigid arm (closed form or a URDF serial chain), elastic gears with nonlinear
//! stiffness, damping and friction (the paper's (3.2)), a tool-mounted accelerometer
//! ((3.6)–(3.7)), and discretisations (Euler, RK4, sub-steps) with exact Jacobians
//! and the state-dependent process noise of (4.1)–(4.2).
//!
//! Models are immutable; evaluations take a workspace made once from the model, so the
//! real-time path allocates nothing.
//!
//! ```
//! use flexrobot::Robot;
//! let robot = Robot::two_axis_nominal();
//! let mut data = robot.new_data();
//! let (mut x, mut u) = (vec![0.0; 8], vec![0.0; 2]);
//! robot.static_equilibrium(&mut data, &[0.3, -0.2], &mut x, &mut u).unwrap();
//! let mut xdot = vec![0.0; 8];
//! robot.dynamics(&mut data, &x, &u, None, &mut xdot).unwrap();
//! assert!(xdot.iter().all(|v| v.abs() < 1e-9)); // at rest with the holding torque
//! ```

pub mod arm;
pub mod discretize;
pub mod error;
pub mod estimation;
pub mod parallel;
pub mod params;
pub mod physical;
pub mod robot;
pub mod sim;
pub mod study;
pub mod urdf;

pub use arm::{Arm, ArmData, SerialChain, TwoAxisArm, TwoAxisParams};
pub use discretize::{DiscreteData, DiscreteRobot, Discretization, ParameterData, Scheme};
/// The filters these robots plug into, re-exported so that a user depends on one version.
pub use ekf;
/// The linear algebra of every matrix in this crate's API, re-exported so that a user
/// depends on the same version (`flexrobot::nalgebra::DMatrix`).
pub use ekf::nalgebra;
pub use error::{Error, Result};
pub use estimation::ToolPosition;
pub use params::{Accelerometer, Gyro, JointParams, Sensors};
pub use physical::{PhysicalParameter, Quantity};
pub use robot::{Mode, PoseError, Robot, RobotData, ANGLE_LIMIT, RATE_LIMIT};

/// The README's Rust example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;
