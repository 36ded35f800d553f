//! The simulated truth of MODEL.md: reference trajectories, inverse kinematics, the
//! motor-side tracking controller and the closed-loop simulation of a true robot with
//! sensor and torque noise, giving the data sets a filter is run on.
//!
//! - [`trajectory`]: jerk-limited rest-to-rest moves (the reference polygon, circle,
//!   figure-eight, random moves), sampled at $T_s$;
//! - [`ik`]: inverse kinematics of tool positions (the closed-form two-axis one, damped
//!   Newton for other arms, a batch along a path) and joint rates;
//! - [`spatial`]: tool paths in space with a held orientation (MODEL6.md's path, a
//!   planar trajectory embedded in a [`Plane`], 3-D polylines and circles);
//! - [`pose_ik`]: inverse kinematics of full tool poses for six-axis robots, and the
//!   joint rates of a motion at constant orientation;
//! - [`joint_path`]: a trajectory seen by a robot: its joint reference, reachability,
//!   random reachable moves; a spatial one's joint reference with its conditioning;
//! - [`excitation`]: multisine joint references for identification, within joint and
//!   torque limits;
//! - [`controller`]: feedforward with static deflection compensation plus PD on $q_m$,
//!   its gains checked against the sampled loop;
//! - [`mod@simulate`]: [`Scenario`] (the paper's Sim1–Sim3) and [`simulate()`].
//!
//! ```
//! use flexrobot::sim::{simulate, Scenario, Trajectory};
//! let scenario = Scenario::sim2();
//! let path = Trajectory::reference_path(scenario.ts).unwrap();
//! let data = simulate(&scenario, &path, 42).unwrap();
//! assert_eq!(data.z.shape(), (path.len(), 4)); // (qm1, qm2, a_x, a_z)
//! assert_eq!(data.x_true.shape(), (path.len(), 8));
//! ```

use crate::{Error, Result};

/// The most samples a trajectory, an excitation or a simulation may have: $10^7$, 83
/// minutes at 2 kHz. A longer one is refused before anything is allocated: its arrays
/// alone would take gigabytes (a six-axis simulation keeps some 70 numbers per sample),
/// and a sample time or speed limit that makes a short path that long is a mistake.
/// Split a longer experiment into several.
pub const MAX_SAMPLES: usize = 10_000_000;

/// The sample count `samples` of a signal of `duration` s sampled at `ts` s, or an error
/// naming `what` if it is not finite or above [`MAX_SAMPLES`].
pub(crate) fn checked_samples(
    what: &'static str, samples: f64, duration: f64, ts: f64,
) -> Result<usize> {
    if samples.is_finite() && samples >= 0.0 && samples <= MAX_SAMPLES as f64 {
        Ok(samples as usize)
    } else {
        Err(Error::InvalidSetting {
            name: what,
            reason: format!(
                "{duration} s sampled at ts = {ts} s is {samples:.3e} samples, more than the \
                 {MAX_SAMPLES} a signal may have (83 min at 2 kHz)"
            ),
        })
    }
}

pub mod controller;
pub mod excitation;
pub mod ik;
pub mod joint_path;
pub mod pose_ik;
pub mod simulate;
pub mod spatial;
pub mod trajectory;

pub use controller::{Controller, ControllerReference, ControllerSettings};
pub use excitation::{default_center, multisine, Excitation, JointLimits, MultisineSettings};
pub use ik::{inverse_kinematics, inverse_kinematics_path, two_axis_ik, Elbow};
pub use joint_path::{check_reachable, random_moves, JointTrajectory, SpatialJointPath};
pub use pose_ik::{pose_inverse_kinematics, pose_joint_rates};
pub use simulate::{
    simulate, simulate_reference, AxisSigma, DataSet, NoiseLevels, Reference, Scenario, Series,
};
pub use spatial::{Plane, SpatialTrajectory};
pub use trajectory::{JerkLimits, SCurve, Segment, Trajectory, TrajectorySettings};
