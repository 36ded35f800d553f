//! Estimation on robots: the robots as models of the `ekf` crate's filters
//! ([`models`]), the untuned noise and the prior that every published result starts from
//! ([`defaults`], defined here once and read by Rust and Python alike), and an EKF or
//! UKF on a robot built from settings, with or without bias states ([`filter`]) and
//! parameter states ([`joint`]), and the
//! Cramér–Rao floor on the tool's position and orientation ([`bound`]).

pub mod bound;
pub mod defaults;
pub mod filter;
pub mod joint;
pub mod models;
pub mod online;
pub mod soak;

pub use bound::{pose_crb, PoseBound};
pub use defaults::{initial_state, is_spatial_six_axis, DefaultNoise, PriorSettings, Q_FLOOR};
pub use filter::{
    BiasWalk, FilterKind, NoiseForm, ParameterWalk, RobotFilter, RobotFilterSettings,
    RobotFilterWorkspace, RobotOutput, RobotOutputData,
};
pub use joint::{ParameterMeasurement, ParameterSystem};
pub use models::{model_error, ToolPosition};
pub use online::{OnlineFilter, OnlineSettings, Recovery, StepInfo};
pub use soak::{soak, SoakReport, SoakSettings};
