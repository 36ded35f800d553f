//! Inverse kinematics: closed form and Newton round-trip through the forward kinematics;
//! joint rates and accelerations consistent with the Cartesian ones.

use flexrobot::sim::{ik, two_axis_ik, Elbow, JointTrajectory, Trajectory};
use flexrobot::{Error, Robot, TwoAxisParams};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[test]
fn closed_form_ik_round_trips_on_both_branches() {
    let robot = Robot::two_axis_nominal();
    let mut d = robot.new_data();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut p = [0.0; 2];
    for _ in 0..500 {
        let target = [rng.random_range(0.5..2.0), rng.random_range(-0.5..1.8)];
        for elbow in [Elbow::Reference, Elbow::Flipped] {
            let Ok(q) = two_axis_ik(&TwoAxisParams::NOMINAL, target, elbow) else {
                continue;
            };
            robot.tool_position(&mut d, &q, &mut p).unwrap();
            assert!(
                (p[0] - target[0]).hypot(p[1] - target[1]) < 1e-12,
                "{elbow:?} {target:?}: {p:?}"
            );
            if elbow == Elbow::Reference {
                assert!(q[1].abs() <= std::f64::consts::FRAC_PI_2);
            }
        }
    }
    // the zero position is the reference branch's solution at (l2, l1)
    let q = two_axis_ik(&TwoAxisParams::NOMINAL, [1.4, 1.1], Elbow::Reference).unwrap();
    assert!(q[0].abs() < 1e-12 && q[1].abs() < 1e-12, "{q:?}");
}

#[test]
fn newton_ik_on_the_urdf_chain_agrees_with_the_closed_form() {
    let chain = flexrobot::urdf::two_axis_from_urdf().unwrap();
    let closed = Robot::two_axis_nominal();
    for &w in &Trajectory::REFERENCE_WAYPOINTS {
        let q0 = ik::inverse_kinematics(&closed, w, None).unwrap();
        let q1 = ik::inverse_kinematics(&chain, w, None).unwrap();
        for i in 0..2 {
            assert!((q0[i] - q1[i]).abs() < 1e-9, "{w:?}: {q0:?} vs {q1:?}");
        }
    }
}

#[test]
fn unreachable_points_are_named() {
    let robot = Robot::two_axis_nominal();
    let e = ik::inverse_kinematics(&robot, [2.6, 0.0], None).unwrap_err();
    // the reach of the nominal arm: |l1 - l2| = 0.3 m to l1 + l2 = 2.5 m
    assert!(
        matches!(&e, Error::Unreachable { point, at: None, .. } if point == &[2.6, 0.0]),
        "{e:?}"
    );
    assert!(
        e.to_string().contains("(2.6, 0)") && e.to_string().contains(", 2.5] m"),
        "{e}"
    );
    let tr = Trajectory::polyline(&[[1.2, 1.0], [0.1, 0.0]], &Default::default()).unwrap();
    let e = JointTrajectory::new(&robot, &tr).unwrap_err();
    let Error::Unreachable {
        point,
        at: Some(at),
        ..
    } = &e
    else {
        panic!("expected Unreachable at a sample, got {e:?}");
    };
    // the first sample inside |p| < 0.3 m of the shoulder
    assert!(point[0].hypot(point[1]) < 0.3, "{point:?}");
    assert!(at.starts_with("sample ") && at.contains("t = "), "{at}");
    assert!(e.to_string().contains("not reachable"), "{e}");
}

#[test]
fn a_path_through_the_stretched_arm_is_singular() {
    // (2.5, 0) is the arm stretched: reachable, but no joint rate moves the tool outwards
    let robot = Robot::two_axis_nominal();
    let tr = Trajectory::polyline(&[[2.0, 0.0], [2.5, 0.0]], &Default::default()).unwrap();
    let e = JointTrajectory::new(&robot, &tr).unwrap_err();
    let Error::Singular {
        point,
        at: Some(at),
        sigma_min,
        limit,
    } = &e
    else {
        panic!("expected Singular, got {e:?}");
    };
    assert!(sigma_min < limit && (point[0] - 2.5).abs() < 1e-6, "{e}");
    assert!(at.starts_with("sample "), "{at}");
}

#[test]
fn a_batch_of_points_is_solved_in_order_and_names_the_failing_one() {
    let robot = Robot::two_axis_nominal();
    let pts = Trajectory::REFERENCE_WAYPOINTS;
    let q = ik::inverse_kinematics_path(&robot, &pts, None).unwrap();
    let mut d = robot.new_data();
    let mut p = [0.0; 2];
    for (k, w) in pts.iter().enumerate() {
        robot
            .tool_position(&mut d, &q[2 * k..2 * k + 2], &mut p)
            .unwrap();
        assert!((p[0] - w[0]).hypot(p[1] - w[1]) < 1e-12, "point {k}");
    }
    let e = ik::inverse_kinematics_path(&robot, &[pts[0], pts[1], [0.0, 3.0]], None).unwrap_err();
    assert!(
        matches!(&e, Error::Unreachable { at: Some(at), .. } if at == "point 2"),
        "{e:?}"
    );
}

#[test]
fn joint_rates_map_back_to_cartesian_rates() {
    let robot = Robot::two_axis_nominal();
    let tr = Trajectory::reference_path(5e-4).unwrap();
    let jt = JointTrajectory::new(&robot, &tr).unwrap();
    let mut d = robot.new_data();
    let mut j = DMatrix::zeros(2, 2);
    let mut bias = [0.0; 2];
    for k in (0..tr.len()).step_by(7) {
        let r = 2 * k..2 * k + 2;
        let (q, qd, qdd) = (&jt.q[r.clone()], &jt.qd[r.clone()], &jt.qdd[r.clone()]);
        robot.tool_jacobian(&mut d, q, &mut j).unwrap();
        robot
            .tool_acceleration_bias(&mut d, q, qd, &mut bias)
            .unwrap();
        for c in 0..2 {
            let v = j[(c, 0)] * qd[0] + j[(c, 1)] * qd[1];
            let a = j[(c, 0)] * qdd[0] + j[(c, 1)] * qdd[1] + bias[c];
            assert!((v - tr.velocity[2 * k + c]).abs() < 1e-12, "sample {k}");
            assert!((a - tr.acceleration[2 * k + c]).abs() < 1e-10, "sample {k}");
        }
    }
    // and q̇ is the derivative of q (central differences, error ~ q⃛ Ts²/6)
    let ts = tr.ts;
    for k in 1..tr.len() - 1 {
        for i in 0..2 {
            let dq = (jt.q[2 * (k + 1) + i] - jt.q[2 * (k - 1) + i]) / (2.0 * ts);
            assert!((dq - jt.qd[2 * k + i]).abs() < 1e-4, "sample {k} joint {i}");
        }
    }
}
