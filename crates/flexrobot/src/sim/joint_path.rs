//! A task-space [`Trajectory`] seen by a robot: its joint-space reference
//! ([`JointTrajectory`]), whether the robot can follow it ([`check_reachable`]), and
//! random moves between points the robot reaches well ([`random_moves`]).
//!
//! A [`SpatialTrajectory`] seen by a six-axis robot is a [`SpatialJointPath`]: the
//! joint reference of the tool pose, with the smallest singular value of the pose
//! Jacobian along it.
//!
//! This is where trajectories meet the inverse kinematics of [`super::ik`] and
//! [`super::pose_ik`]: the trajectories themselves are pure task-space objects and the
//! IK knows no trajectory.

use super::ik::{inverse_kinematics, is_well_conditioned, joint_rates, located};
use super::pose_ik::{pose_inverse_kinematics_with, pose_joint_rates};
use super::spatial::SpatialTrajectory;
use super::trajectory::{Trajectory, TrajectorySettings};
use crate::error::{Error, Result};
use crate::robot::Robot;
use nalgebra::DMatrix;

/// The joint-space reference of a [`Trajectory`]: $q$, $\dot q$, $\ddot q$, each M × N
/// row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectory {
    /// Number of joints N.
    pub n_joints: usize,
    /// $q_a$ (M × N).
    pub q: Vec<f64>,
    /// $\dot q_a$ (M × N).
    pub qd: Vec<f64>,
    /// $\ddot q_a$ (M × N).
    pub qdd: Vec<f64>,
}

impl JointTrajectory {
    /// `m` samples of `n` joints, all zero, to be filled in.
    fn zeros(n: usize, m: usize) -> Self {
        let z = vec![0.0; m * n];
        Self {
            n_joints: n,
            q: z.clone(),
            qd: z.clone(),
            qdd: z,
        }
    }

    /// Inverse kinematics of every sample of `traj` ([`inverse_kinematics`], each Newton
    /// solve starting from the previous sample's angles) and its rates
    /// ([`super::ik::joint_rates`]).
    ///
    /// Errors: [`Error::Unreachable`] or [`Error::Singular`] for the first sample that
    /// cannot be followed, its `at` naming the sample and its time.
    pub fn new(robot: &Robot, traj: &Trajectory) -> Result<Self> {
        if robot.n_task() != 2 {
            return Err(Error::DimensionMismatch {
                what: "robot task axes (the trajectory is in the x–z plane)",
                expected: "2 task axes".into(),
                got: format!("{} task axes", robot.n_task()),
            });
        }
        let n = robot.n_joints();
        let m = traj.len();
        let mut out = Self::zeros(n, m);
        let mut d = robot.new_data();
        let mut prev: Option<Vec<f64>> = None;
        for k in 0..m {
            let at = |e: Error| located(e, format!("sample {k} (t = {:.4} s)", traj.t[k]));
            let p = traj.p(k);
            let q = inverse_kinematics(robot, p, prev.as_deref()).map_err(at)?;
            let pd = [traj.velocity[2 * k], traj.velocity[2 * k + 1]];
            let pdd = [traj.acceleration[2 * k], traj.acceleration[2 * k + 1]];
            let r = k * n..(k + 1) * n;
            let (qd, qdd) = (&mut out.qd[r.clone()], &mut out.qdd[r.clone()]);
            joint_rates(robot, &mut d, &q, pd, pdd, qd, qdd).map_err(at)?;
            out.q[r].copy_from_slice(&q);
            prev = Some(q);
        }
        Ok(out)
    }

    /// The joint reference of a spatial trajectory, without the conditioning report:
    /// [`SpatialJointPath::new`] from its default guess.
    pub fn from_spatial(robot: &Robot, traj: &SpatialTrajectory) -> Result<Self> {
        SpatialJointPath::new(robot, traj, None).map(|p| p.joints)
    }

    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.q.len() / self.n_joints
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.q.is_empty()
    }
}

/// Check that `robot` can follow `traj`: every waypoint is reachable and every sample
/// has joint angles and rates ([`JointTrajectory::new`] succeeds).
///
/// Errors: [`Error::Unreachable`] naming the first waypoint out of reach ("waypoint i"),
/// else the first sample that cannot be followed, as [`JointTrajectory::new`].
///
/// ```
/// use flexrobot::sim::{check_reachable, Trajectory};
/// use flexrobot::Robot;
/// let robot = Robot::two_axis_nominal();
/// let far = Trajectory::polyline(&[[1.2, 1.0], [3.0, 1.0]], &Default::default()).unwrap();
/// let e = check_reachable(&robot, &far).unwrap_err();
/// assert!(e.to_string().contains("waypoint 1"), "{e}");
/// ```
pub fn check_reachable(robot: &Robot, traj: &Trajectory) -> Result<()> {
    for (i, &w) in traj.waypoints.iter().enumerate() {
        inverse_kinematics(robot, w, None).map_err(|e| located(e, format!("waypoint {i}")))?;
    }
    JointTrajectory::new(robot, traj).map(|_| ())
}

/// `n_moves` rest-to-rest moves between seeded random points drawn uniformly in the box
/// `lo`–`hi` (x, z), each reachable by `robot` away from singularities
/// ([`super::ik::is_well_conditioned`]); see [`Trajectory::random_moves_where`].
pub fn random_moves(
    robot: &Robot, lo: [f64; 2], hi: [f64; 2], n_moves: usize, settings: &TrajectorySettings,
    seed: u64,
) -> Result<Trajectory> {
    Trajectory::random_moves_where(
        lo,
        hi,
        n_moves,
        settings,
        seed,
        "reachable, well-conditioned",
        |p| is_well_conditioned(robot, p),
    )
}

/// The joint-space reference of a [`SpatialTrajectory`] for a six-axis robot, and how
/// well-conditioned the robot is along it.
#[derive(Clone, Debug, PartialEq)]
pub struct SpatialJointPath {
    /// $q$, $\dot q$, $\ddot q$ (each M × 6).
    pub joints: JointTrajectory,
    /// The smallest singular value of the 6 × 6 pose Jacobian over the samples (mixed
    /// units, see [`super::pose_ik::POSE_SINGULAR_LIMIT`]).
    pub sigma_min: f64,
    /// The sample where it is smallest.
    pub sigma_min_sample: usize,
}

impl SpatialJointPath {
    /// The first guess of the pose inverse kinematics when none is given: the shipped
    /// six-axis robot's ([`Robot::six_axis`]) elbow-up, wrist-positive (A5 > 0) solution
    /// at MODEL6.md's rectangle centre with the tool pointing down,
    /// $q = (0, -1.3402, 1.4562, 0, 1.4548, 0)$ rad (`six_axis.flex.toml`). From it the
    /// iteration stays on that branch across the robot's front work area; other robots
    /// or branches need their own guess.
    pub const ELBOW_UP_GUESS: [f64; 6] = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];

    /// Pose inverse kinematics of every sample of `traj` (position `traj.p(k)`,
    /// orientation `traj.orientation`), each solve warm-started from the previous
    /// sample's angles and the first from `guess` (length 6; [`Self::ELBOW_UP_GUESS`]
    /// if `None`), and the rates of [`pose_joint_rates`].
    ///
    /// Errors: [`Error::DimensionMismatch`] unless the robot has 6 joints and the task
    /// axes x, y, z; for the first sample that cannot be followed
    /// [`Error::Unreachable`] (the IK fails) or [`Error::Singular`] (the pose
    /// Jacobian's smallest singular value is below [`super::pose_ik::POSE_SINGULAR_LIMIT`]), its `at`
    /// naming the sample and its time.
    ///
    /// ```no_run
    /// use flexrobot::sim::{SpatialJointPath, SpatialTrajectory};
    /// let path = SpatialTrajectory::model6_path(5e-4).unwrap();
    /// let joints = SpatialJointPath::new(&flexrobot::Robot::six_axis(), &path, None).unwrap();
    /// assert!(joints.sigma_min > 0.3);
    /// ```
    pub fn new(robot: &Robot, traj: &SpatialTrajectory, guess: Option<&[f64]>) -> Result<Self> {
        traj.validate()?;
        if let Some(g) = guess {
            ekf::check::check_len("joint-angle guess", g, 6)?;
        }
        if robot.task_axes() != [0, 1, 2] {
            return Err(Error::DimensionMismatch {
                what: "robot task axes (the trajectory is in x, y, z)",
                expected: "the 3 task axes [0, 1, 2]".into(),
                got: format!("task axes {:?}", robot.task_axes()),
            });
        }
        let n = robot.n_joints();
        if n != 6 {
            return Err(Error::DimensionMismatch {
                what:
                    "robot joints (a spatial path with a held orientation needs a six-axis robot)",
                expected: "6 joints".into(),
                got: format!("{n} joints"),
            });
        }
        let m = traj.len();
        let mut joints = JointTrajectory::zeros(n, m);
        let mut d = robot.new_data();
        let mut jac = DMatrix::zeros(6, n);
        let (mut sigma_min, mut sigma_min_sample) = (f64::INFINITY, 0);
        let mut prev: Vec<f64> = guess.unwrap_or(&Self::ELBOW_UP_GUESS).to_vec();
        for k in 0..m {
            let at = |e: Error| located(e, format!("sample {k} (t = {:.4} s)", traj.t[k]));
            let q = pose_inverse_kinematics_with(
                robot,
                &mut d,
                &mut jac,
                traj.p(k),
                &traj.orientation,
                Some(&prev),
            )
            .map_err(at)?;
            let r = k * n..(k + 1) * n;
            let (qd, qdd) = (&mut joints.qd[r.clone()], &mut joints.qdd[r.clone()]);
            let s =
                pose_joint_rates(robot, &mut d, &q, &traj.v(k), &traj.a(k), qd, qdd).map_err(at)?;
            if s < sigma_min {
                (sigma_min, sigma_min_sample) = (s, k);
            }
            joints.q[r].copy_from_slice(&q);
            prev = q;
        }
        Ok(Self {
            joints,
            sigma_min,
            sigma_min_sample,
        })
    }
}
