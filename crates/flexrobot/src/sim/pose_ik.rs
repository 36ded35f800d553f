//! Inverse kinematics of full tool poses for a six-axis robot: the joint angles that put
//! the tool frame at a position $p$ and orientation $R$, and the joint rates and
//! accelerations of a tool motion with constant orientation. Nothing here knows of
//! trajectories; [`super::joint_path::SpatialJointPath`] applies it to one.
//!
//! **Pose error**, world frame, matching the rows of [`Robot::tool_pose_jacobian`]:
//! $$e(q) = \begin{pmatrix} p - p(q) \\ \log\!\big(R\,R(q)^\top\big)^\vee \end{pmatrix},$$
//! the rotation vector $\theta$ of $R\,R(q)^\top$ (so $R = \exp([\theta]_\times)R(q)$,
//! and a small joint step rotates the tool by $J_\omega\,\delta q$ on the left, in
//! world axes). Damped least squares
//! $\delta q = J^\top(JJ^\top + \lambda^2 I)^{-1} e$, $\lambda = 10^{-3}$, iterates to
//! $|p - p(q)| < 10^{-12}$ m and $|\theta| < 10^{-12}$ rad.
//!
//! **Rates.** With $J = (J_v; J_\omega)$ the 6 × 6 pose Jacobian, a tool velocity $v$
//! at constant orientation ($\omega = 0$) needs $\dot q = J^{-1}(v; 0)$, and an
//! acceleration $a$ (with $\dot\omega = 0$) $\ddot q = J^{-1}\big((a; 0) - \dot J\dot q\big)$.
//! The linear part of $\dot J\dot q$ is [`Robot::tool_acceleration_bias`]. The
//! angular part: $\omega = \sum_i z_i\dot q_i$ with $z_i$ the world axis of joint $i$,
//! fixed in the body before it, which turns at $\omega_{i-1} = \sum_{j<i} z_j\dot q_j$;
//! so $\dot z_i = \omega_{i-1}\times z_i$ and
//! $$\dot J_\omega\dot q = \sum_i \dot z_i\,\dot q_i = \sum_i\sum_{j<i}(z_j\times z_i)\,\dot q_j\dot q_i$$
//! ([`pose_acceleration_bias`]).

use crate::error::{Error, Result};
use crate::robot::{Robot, RobotData};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};

/// The smallest singular value of the 6 × 6 pose Jacobian below which
/// [`pose_joint_rates`] calls a pose [`Error::Singular`].
///
/// The Jacobian's singular values are in mixed units (its position rows in m/rad, its
/// angular rows dimensionless), so the limit is a choice of scale, not a physical
/// constant: at 0.02 a tool speed of 1 m/s can need 50 rad/s of joint speed, more than
/// ten times the fastest axis of a KR 210-class robot (about 3.8 rad/s), so nothing
/// near it can be followed, while MODEL6.md's path keeps above 0.4. It equals the
/// planar [`super::ik::is_well_conditioned`]'s 0.02 m.
pub const POSE_SINGULAR_LIMIT: f64 = 0.02;

/// Position and orientation tolerance of [`pose_inverse_kinematics`] (m, rad).
pub const POSE_IK_TOL: f64 = 1e-12;

/// Iterations of damped least squares before a pose is called unreachable.
const MAX_ITERATIONS: usize = 200;
/// $\lambda^2$ of the damped least squares.
const LAMBDA2: f64 = 1e-6;
/// The largest joint step of one iteration (rad): far from the solution the linearised
/// step can be huge; capped, the iteration walks instead of jumping branches.
const MAX_STEP: f64 = 0.5;

fn unreachable(p: &Vector3<f64>, reason: String) -> Error {
    Error::Unreachable {
        point: p.as_slice().to_vec(),
        at: None,
        reason,
    }
}

/// Check the robot has 6 joints and reports the tool position as (x, y, z).
fn check_six_axis(robot: &Robot) -> Result<()> {
    if robot.n_joints() != 6 {
        return Err(Error::DimensionMismatch {
            what: "robot joints (the pose inverse kinematics solves the square 6 × 6 case)",
            expected: "6 joints".into(),
            got: format!("{} joints", robot.n_joints()),
        });
    }
    if robot.task_axes() != [0, 1, 2] {
        return Err(Error::DimensionMismatch {
            what: "robot task axes (a spatial path needs the tool position in x, y, z)",
            expected: "the 3 task axes [0, 1, 2]".into(),
            got: format!("task axes {:?}", robot.task_axes()),
        });
    }
    Ok(())
}

/// The rotation vector $\theta = \log(A)^\vee$ of a rotation matrix $A$, $|\theta| \le \pi$.
///
/// $\sin|\theta|\,\hat\theta = \operatorname{vee}(A - A^\top)/2$ and
/// $\cos|\theta| = (\operatorname{tr}A - 1)/2$; the angle by atan2 keeps full precision
/// near 0 (the arccos of the trace loses half the digits there). Near $\pi$ the skew
/// part vanishes and the axis comes from the symmetric part
/// $(A + A^\top)/2 - \cos|\theta|\,I = (1 - \cos|\theta|)\,\hat\theta\hat\theta^\top$.
pub fn rotation_vector(a: &Matrix3<f64>) -> Vector3<f64> {
    let w = 0.5
        * Vector3::new(
            a[(2, 1)] - a[(1, 2)],
            a[(0, 2)] - a[(2, 0)],
            a[(1, 0)] - a[(0, 1)],
        );
    let (s, c) = (w.norm(), 0.5 * (a.trace() - 1.0));
    let angle = s.atan2(c);
    if s == 0.0 && c > 0.0 {
        return Vector3::zeros();
    }
    if c > -0.9 {
        // θ/sin θ is bounded away from the pole at π here
        return w * (angle / s);
    }
    let b = 0.5 * (a + a.transpose()) - Matrix3::identity() * c;
    let k = (0..3)
        .max_by(|&i, &j| b[(i, i)].total_cmp(&b[(j, j)]))
        .expect("three diagonal entries");
    let mut axis = b.column(k) / (b[(k, k)] * (1.0 - c)).sqrt();
    if axis.dot(&w) < 0.0 {
        axis = -axis;
    }
    axis.normalize() * angle
}

/// `x` wrapped into $(-\pi, \pi]$.
fn wrap(x: f64) -> f64 {
    use std::f64::consts::PI;
    PI - (PI - x).rem_euclid(2.0 * PI)
}

/// Joint angles $q$ (length 6) with tool pose $(R(q), p(q)) = (R, p)$
/// ([`Robot::tool_pose`]), by damped least squares on the pose error (see the module
/// docs) from `guess` (length 6; zeros if `None`), to [`POSE_IK_TOL`].
///
/// The answer is the representative nearest the guess: each $q_i$ is
/// $g_i + \operatorname{wrap}(q_i - g_i)$ with wrap into $(-\pi, \pi]$ (without a guess,
/// $q_i$ itself wrapped). Which of a six-axis robot's up to eight solutions it finds
/// depends on the guess: give one on the branch wanted (elbow up, wrist sign).
///
/// Errors: [`Error::Unreachable`] if $p$ or $R$ is not finite or the iteration does not
/// converge in 200 steps (the pose is out of reach or out of the guess's basin),
/// [`Error::DimensionMismatch`] unless the robot has 6 joints and task axes x, y, z
/// or the guess has length 6.
///
/// ```
/// use flexrobot::nalgebra::Vector3;
/// use flexrobot::sim::{pose_ik::pose_inverse_kinematics, SpatialTrajectory};
/// use flexrobot::Robot;
/// let robot = Robot::six_axis();
/// let (p, r) = (Vector3::new(1.8, 0.0, 1.0), SpatialTrajectory::model6_orientation());
/// let guess = [0.0, -1.3, 1.4, 0.0, 1.4, 0.0];
/// let q = pose_inverse_kinematics(&robot, p, &r, Some(&guess)).unwrap();
/// let (r_q, p_q) = robot.tool_pose(&mut robot.new_data(), &q).unwrap();
/// assert!((p_q - p).norm() < 1e-12 && (r_q - r).norm() < 1e-12);
/// ```
pub fn pose_inverse_kinematics(
    robot: &Robot, p: Vector3<f64>, r: &Matrix3<f64>, guess: Option<&[f64]>,
) -> Result<Vec<f64>> {
    check_six_axis(robot)?;
    let mut d = robot.new_data();
    let mut j = DMatrix::zeros(6, 6);
    pose_inverse_kinematics_with(robot, &mut d, &mut j, p, r, guess)
}

/// [`pose_inverse_kinematics`] with the caller's workspace `d` and a 6 × 6 scratch `j`.
pub(crate) fn pose_inverse_kinematics_with(
    robot: &Robot, d: &mut RobotData, j: &mut DMatrix<f64>, p: Vector3<f64>, r: &Matrix3<f64>,
    guess: Option<&[f64]>,
) -> Result<Vec<f64>> {
    check_six_axis(robot)?;
    if !(p.iter().all(|v| v.is_finite()) && r.iter().all(|v| v.is_finite())) {
        return Err(unreachable(&p, "the pose is not finite".into()));
    }
    super::spatial::check_rotation(r)?;
    if let Some(g) = guess {
        ekf::check::check_finite("pose IK guess", g)?;
    }
    let mut q = match guess {
        Some(g) if g.len() == 6 => DVector::from_column_slice(g),
        Some(g) => {
            return Err(Error::DimensionMismatch {
                what: "pose IK guess",
                expected: "length 6".into(),
                got: format!("length {}", g.len()),
            })
        }
        None => DVector::zeros(6),
    };
    let (mut ep, mut er) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..MAX_ITERATIONS {
        let (r_q, p_q) = robot.tool_pose(d, q.as_slice())?;
        let dp = p - p_q;
        let dr = rotation_vector(&(r * r_q.transpose()));
        (ep, er) = (dp.norm(), dr.norm());
        if !(ep.is_finite() && er.is_finite()) {
            break;
        }
        if ep < POSE_IK_TOL && er < POSE_IK_TOL {
            let wrapped = match guess {
                Some(g) => q
                    .iter()
                    .zip(g)
                    .map(|(&qi, &gi)| gi + wrap(qi - gi))
                    .collect(),
                None => q.iter().map(|&qi| wrap(qi)).collect(),
            };
            return Ok(wrapped);
        }
        robot.tool_pose_jacobian(d, q.as_slice(), j)?;
        let e = Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z);
        let a = &*j * j.transpose() + DMatrix::identity(6, 6) * LAMBDA2;
        // JJᵀ + λ²I is positive definite: Cholesky fails only on non-finite entries
        let Some(chol) = a.cholesky() else { break };
        let y = chol.solve(&DVector::from_column_slice(e.as_slice()));
        let mut dq = j.transpose() * y;
        let n = dq.amax();
        if n > MAX_STEP {
            dq *= MAX_STEP / n;
        }
        q += dq;
    }
    Err(unreachable(
        &p,
        format!(
            "damped least squares on the pose error did not converge in {MAX_ITERATIONS} \
             iterations (left at {ep:.3e} m and {er:.3e} rad; the pose is out of reach or \
             the guess is on no branch that reaches it)"
        ),
    ))
}

/// $\dot J(q,\dot q)\dot q$ of the full 6 × 6 pose Jacobian (world frame): rows 0–2
/// [`Robot::tool_acceleration_bias`], rows 3–5
/// $\sum_i\sum_{j<i}(z_j\times z_i)\,\dot q_j\dot q_i$ with $z_i$ column $i$ of the
/// angular Jacobian (derived in the module docs). `q`, `qd` have length 6.
pub fn pose_acceleration_bias(
    robot: &Robot, d: &mut RobotData, q: &[f64], qd: &[f64],
) -> Result<Vector6<f64>> {
    check_six_axis(robot)?;
    let mut j = DMatrix::zeros(6, 6);
    robot.tool_pose_jacobian(d, q, &mut j)?;
    pose_acceleration_bias_with(robot, d, &j, q, qd)
}

fn pose_acceleration_bias_with(
    robot: &Robot, d: &mut RobotData, j: &DMatrix<f64>, q: &[f64], qd: &[f64],
) -> Result<Vector6<f64>> {
    let mut lin = [0.0; 3];
    robot.tool_acceleration_bias(d, q, qd, &mut lin)?;
    let z = |i: usize| Vector3::new(j[(3, i)], j[(4, i)], j[(5, i)]);
    // ω_{i-1} accumulated: the angular velocity of the body carrying joint i's axis
    let mut w_prev = Vector3::zeros();
    let mut ang = Vector3::zeros();
    for i in 0..q.len() {
        ang += w_prev.cross(&z(i)) * qd[i];
        w_prev += z(i) * qd[i];
    }
    Ok(Vector6::new(lin[0], lin[1], lin[2], ang.x, ang.y, ang.z))
}

/// Joint rates $\dot q = J^{-1}(v; 0)$ and accelerations
/// $\ddot q = J^{-1}\big((a; 0) - \dot J\dot q\big)$ of a tool velocity `v` and
/// acceleration `a` (world frame) at constant orientation, at the joint angles `q`
/// (each length 6); returns the smallest singular value of the pose Jacobian $J$ there.
///
/// Errors: [`Error::Singular`] if that singular value is below [`POSE_SINGULAR_LIMIT`]
/// (naming the tool position), [`Error::DimensionMismatch`] unless the robot has 6
/// joints and task axes x, y, z (for N > 6 the rates are not unique, for N < 6 a
/// general pose motion has none).
pub fn pose_joint_rates(
    robot: &Robot, d: &mut RobotData, q: &[f64], v: &Vector3<f64>, a: &Vector3<f64>,
    qd: &mut [f64], qdd: &mut [f64],
) -> Result<f64> {
    check_six_axis(robot)?;
    ekf::check::check_len("qd", qd, 6)?;
    ekf::check::check_len("qdd", qdd, 6)?;
    let mut j = DMatrix::zeros(6, 6);
    robot.tool_pose_jacobian(d, q, &mut j)?;
    let sigma_min = j.singular_values().min();
    // NaN (a non-finite Jacobian) is refused too
    if sigma_min.is_nan() || sigma_min < POSE_SINGULAR_LIMIT {
        let (_, p) = robot.tool_pose(d, q)?;
        return Err(Error::Singular {
            point: p.as_slice().to_vec(),
            at: None,
            sigma_min,
            limit: POSE_SINGULAR_LIMIT,
        });
    }
    let lu = j.clone().lu();
    let rhs = DVector::from_column_slice(&[v.x, v.y, v.z, 0.0, 0.0, 0.0]);
    let x = lu
        .solve(&rhs)
        .expect("J is regular above the singular limit");
    qd.copy_from_slice(x.as_slice());
    let bias = pose_acceleration_bias_with(robot, d, &j, q, qd)?;
    let rhs = DVector::from_column_slice(&[
        a.x - bias[0],
        a.y - bias[1],
        a.z - bias[2],
        -bias[3],
        -bias[4],
        -bias[5],
    ]);
    let x = lu
        .solve(&rhs)
        .expect("J is regular above the singular limit");
    qdd.copy_from_slice(x.as_slice());
    Ok(sigma_min)
}
