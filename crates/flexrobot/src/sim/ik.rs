//! Inverse kinematics in the task plane (x, z): joint angles, rates and accelerations
//! that put the tool centre point on given tool positions. Nothing here knows of
//! trajectories; [`super::joint_path`] applies it to one.
//!
//! For the closed-form two-axis arm, $|p|^2 = l_1^2 + l_2^2 - 2l_1l_2\sin q_2$ gives
//! $q_2 = -\arcsin\big((x^2+z^2-l_1^2-l_2^2)/(2l_1l_2)\big)$ on the [`Elbow::Reference`]
//! branch ($|q_2| \le \pi/2$, the zero position $(l_2, l_1)$ and MODEL.md's path), or
//! $\pi - q_2$ on the other; then $p = R(q_1)v$ with $v = (l_2\cos q_2, l_1 - l_2\sin q_2)$,
//! so $q_1 = \operatorname{atan2}(v_z, v_x) - \operatorname{atan2}(z, x)$. Other arms use
//! damped Newton on [`Robot::tool_position`].
//!
//! Rates: $\dot q = J^{+}\dot p$ and $\ddot q = J^{+}(\ddot p - \dot J\dot q)$ with
//! [`Robot::tool_jacobian`] and [`Robot::tool_acceleration_bias`] ($J^{+} = J^{-1}$ for a
//! square Jacobian, the minimum-norm pseudo-inverse otherwise).

use crate::arm::{Arm, TwoAxisParams};
use crate::error::{Error, Result};
use crate::robot::{Robot, RobotData};
use nalgebra::{DMatrix, DVector};

/// The elbow branch of the two-axis arm's closed-form inverse kinematics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Elbow {
    /// $|q_2| \le \pi/2$: the branch of the zero position and of MODEL.md's path.
    #[default]
    Reference,
    /// $q_2 = \pi - q_2^{\text{ref}}$: the elbow folded the other way.
    Flipped,
}

fn unreachable(p: [f64; 2], reason: String) -> Error {
    Error::Unreachable {
        point: p.to_vec(),
        at: None,
        reason,
    }
}

/// The smallest singular value of the tool Jacobian (m/rad) below which
/// [`joint_rates`] calls a point [`Error::Singular`].
pub const SINGULAR_LIMIT: f64 = 1e-6;

/// `e` with its place on a path: `at` set on [`Error::Unreachable`] and
/// [`Error::Singular`], other errors unchanged.
pub(crate) fn located(e: Error, place: String) -> Error {
    match e {
        Error::Unreachable { point, reason, .. } => Error::Unreachable {
            point,
            at: Some(place),
            reason,
        },
        Error::Singular {
            point,
            sigma_min,
            limit,
            ..
        } => Error::Singular {
            point,
            at: Some(place),
            sigma_min,
            limit,
        },
        other => other,
    }
}

/// Closed-form inverse kinematics of the two-axis arm: $q_a$ with $p(q_a) = p$ (see the
/// module docs), $q_1$ wrapped into $(-\pi, \pi]$. The project's only closed form:
/// everything that needs the two-axis arm's angles at a tool position calls it.
///
/// Errors: [`Error::Unreachable`] if $|p|$ is outside $[|l_1 - l_2|, l_1 + l_2]$ (the
/// message names both).
///
/// ```
/// use flexrobot::sim::ik::{two_axis_ik, Elbow};
/// use flexrobot::TwoAxisParams;
/// // the zero position: link 1 up, link 2 forward, the tool at (l2, l1)
/// let q = two_axis_ik(&TwoAxisParams::NOMINAL, [1.40, 1.10], Elbow::Reference).unwrap();
/// assert!(q[0].abs() < 1e-12 && q[1].abs() < 1e-12);
/// ```
pub fn two_axis_ik(params: &TwoAxisParams, p: [f64; 2], elbow: Elbow) -> Result<[f64; 2]> {
    let (l1, l2) = (params.l1, params.l2);
    let r2 = p[0] * p[0] + p[1] * p[1];
    let s = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
    if s.is_nan() || s.abs() > 1.0 {
        return Err(unreachable(
            p,
            format!(
                "its distance {:.6} m from the shoulder is outside the arm's reach [{}, {}] m",
                r2.sqrt(),
                (l1 - l2).abs(),
                l1 + l2
            ),
        ));
    }
    let q2 = match elbow {
        Elbow::Reference => -s.asin(),
        Elbow::Flipped => std::f64::consts::PI + s.asin(),
    };
    let v = [l2 * q2.cos(), l1 - l2 * q2.sin()];
    let q1 = v[1].atan2(v[0]) - p[1].atan2(p[0]);
    // wrap q1 into (−π, π]
    let q1 =
        (q1 + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
    Ok([q1, q2])
}

fn check_planar(robot: &Robot) -> Result<()> {
    if robot.n_task() != 2 {
        return Err(Error::DimensionMismatch {
            what: "robot task axes (the inverse kinematics is in the x–z plane)",
            expected: "2 task axes".into(),
            got: format!("{} task axes", robot.n_task()),
        });
    }
    Ok(())
}

/// Joint angles $q_a$ (length N) with $p(q_a) = p$ in the robot's two task axes.
///
/// The two-axis arm with task axes (x, z) is solved in closed form on the
/// [`Elbow::Reference`] branch; any other robot by damped Newton
/// $q \leftarrow q + J^\top(JJ^\top + \lambda^2 I)^{-1}(p - p(q))$, $\lambda = 10^{-3}$, from
/// `guess` (zeros if `None`), to $10^{-12}$ m.
pub fn inverse_kinematics(robot: &Robot, p: [f64; 2], guess: Option<&[f64]>) -> Result<Vec<f64>> {
    check_planar(robot)?;
    if !(p[0].is_finite() && p[1].is_finite()) {
        return Err(unreachable(p, "it is not finite".into()));
    }
    if let Arm::TwoAxis(a) = robot.arm() {
        if robot.task_axes() == [0, 2] {
            return Ok(two_axis_ik(a.params(), p, Elbow::Reference)?.to_vec());
        }
    }
    let n = robot.n_joints();
    if let Some(g) = guess {
        ekf::check::check_finite("IK guess", g)?;
    }
    let mut q = match guess {
        Some(g) if g.len() == n => DVector::from_column_slice(g),
        Some(g) => {
            return Err(Error::DimensionMismatch {
                what: "IK guess",
                expected: format!("length {n}"),
                got: format!("length {}", g.len()),
            })
        }
        None => DVector::zeros(n),
    };
    let mut d = robot.new_data();
    let mut j = DMatrix::zeros(2, n);
    let mut pq = [0.0; 2];
    let lambda2 = 1e-6;
    for _ in 0..500 {
        robot.tool_position(&mut d, q.as_slice(), &mut pq)?;
        let e = DVector::from_column_slice(&[p[0] - pq[0], p[1] - pq[1]]);
        if e.norm() < 1e-12 {
            return Ok(q.as_slice().to_vec());
        }
        robot.tool_jacobian(&mut d, q.as_slice(), &mut j)?;
        let a = &j * j.transpose() + DMatrix::identity(2, 2) * lambda2;
        let Some(y) = a.lu().solve(&e) else {
            return Err(Error::Singular {
                point: p.to_vec(),
                at: None,
                sigma_min: j.singular_values().min(),
                limit: SINGULAR_LIMIT,
            });
        };
        q += j.transpose() * y;
    }
    Err(unreachable(
        p,
        "damped Newton did not converge in 500 iterations".into(),
    ))
}

/// Whether `p` is reachable and the tool Jacobian's smallest singular value there is at
/// least 0.02 m (away from the stretched and folded singularities).
pub fn is_well_conditioned(robot: &Robot, p: [f64; 2]) -> bool {
    let Ok(q) = inverse_kinematics(robot, p, None) else {
        return false;
    };
    let mut d = robot.new_data();
    let mut j = DMatrix::zeros(2, robot.n_joints());
    if robot.tool_jacobian(&mut d, &q, &mut j).is_err() {
        return false;
    }
    j.singular_values().min() >= 0.02
}

/// Joint rates $\dot q = J^{+}\dot p$ and accelerations $\ddot q = J^{+}(\ddot p - \dot J\dot q)$
/// at $q$ (each length N).
///
/// Errors: [`Error::Singular`] near a singularity (smallest singular value of $J$ below
/// [`SINGULAR_LIMIT`]), naming the tool position there.
pub fn joint_rates(
    robot: &Robot, d: &mut RobotData, q: &[f64], pd: [f64; 2], pdd: [f64; 2], qd: &mut [f64],
    qdd: &mut [f64],
) -> Result<()> {
    check_planar(robot)?;
    let n = robot.n_joints();
    let mut j = DMatrix::zeros(2, n);
    robot.tool_jacobian(d, q, &mut j)?;
    let svd = j.clone().svd(true, true);
    let sigma_min = svd.singular_values.min();
    let singular = |p: [f64; 2]| Error::Singular {
        point: p.to_vec(),
        at: None,
        sigma_min,
        limit: SINGULAR_LIMIT,
    };
    if sigma_min < SINGULAR_LIMIT || sigma_min.is_nan() {
        let mut p = [0.0; 2];
        robot.tool_position(d, q, &mut p)?;
        return Err(singular(p));
    }
    // pseudo_inverse fails only for a negative tolerance
    let jp = svd.pseudo_inverse(1e-12).map_err(|_| {
        let mut p = [0.0; 2];
        match robot.tool_position(d, q, &mut p) {
            Ok(()) => singular(p),
            Err(e) => e,
        }
    })?;
    let v = &jp * DVector::from_column_slice(&pd);
    qd.copy_from_slice(v.as_slice());
    let mut bias = [0.0; 2];
    robot.tool_acceleration_bias(d, q, qd, &mut bias)?;
    let a = &jp * DVector::from_column_slice(&[pdd[0] - bias[0], pdd[1] - bias[1]]);
    qdd.copy_from_slice(a.as_slice());
    Ok(())
}

/// Inverse kinematics of a batch of tool positions `points` (M, each (x, z)): the joint
/// angles, M × N row-major. Each damped-Newton solve starts from the previous point's
/// angles (the first from `guess`, length N, or zeros), so a path stays on one branch.
///
/// Errors: those of [`inverse_kinematics`], the first failing point named as
/// "point k" in [`Error::Unreachable`]'s or [`Error::Singular`]'s `at`.
///
/// ```
/// use flexrobot::{sim::ik::inverse_kinematics_path, Robot};
/// let robot = Robot::two_axis_nominal();
/// let q = inverse_kinematics_path(&robot, &[[1.2, 1.05], [1.45, 0.8]], None).unwrap();
/// assert_eq!(q.len(), 2 * 2);
/// let e = inverse_kinematics_path(&robot, &[[1.2, 1.05], [5.0, 0.0]], None).unwrap_err();
/// assert!(e.to_string().contains("point 1"), "{e}");
/// ```
pub fn inverse_kinematics_path(
    robot: &Robot, points: &[[f64; 2]], guess: Option<&[f64]>,
) -> Result<Vec<f64>> {
    check_planar(robot)?;
    let mut out = Vec::with_capacity(points.len() * robot.n_joints());
    let mut prev: Option<Vec<f64>> = guess.map(<[f64]>::to_vec);
    for (k, &p) in points.iter().enumerate() {
        let q = inverse_kinematics(robot, p, prev.as_deref())
            .map_err(|e| located(e, format!("point {k}")))?;
        out.extend_from_slice(&q);
        prev = Some(q);
    }
    Ok(out)
}
