//! The six-axis pose inverse kinematics: IK then forward kinematics gives back the pose
//! at random reachable poses; along MODEL6.md's path the joint rates and accelerations
//! are the time derivatives of the joint angles, the Jacobian maps them back to the
//! tool's motion, and the robot stays well-conditioned (σ_min ≈ 0.43, the value the
//! design script found with Pinocchio); unreachable and wrist-singular poses are
//! refused by name.

use crate::common::rng;
use flexrobot::nalgebra::{DMatrix, Vector3, Vector6};
use flexrobot::sim::pose_ik::{pose_acceleration_bias, pose_inverse_kinematics, pose_joint_rates};
use flexrobot::sim::{JointTrajectory, SpatialJointPath, SpatialTrajectory};
use flexrobot::{Error, Robot};
use rand::Rng;

fn random_pose_q(rng: &mut impl Rng) -> [f64; 6] {
    [
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.6..-0.8),
        rng.random_range(0.9..1.9),
        rng.random_range(-1.5..1.5),
        rng.random_range(0.4..1.8), // wrist away from A5 = 0
        rng.random_range(-1.5..1.5),
    ]
}

#[test]
fn ik_then_forward_kinematics_returns_the_pose() {
    let robot = Robot::six_axis();
    let mut d = robot.new_data();
    let mut rng = rng(6);
    let mut unguided = 0;
    for i in 0..20 {
        let q_true = random_pose_q(&mut rng);
        let (r, p) = robot.tool_pose(&mut d, &q_true).unwrap();
        // from the elbow-up guess: some solution, wrapped to within π of the guess
        let g = SpatialJointPath::ELBOW_UP_GUESS;
        let q = pose_inverse_kinematics(&robot, p, &r, Some(&g)).unwrap();
        let (r_q, p_q) = robot.tool_pose(&mut d, &q).unwrap();
        assert!(
            (p_q - p).norm() < 1e-10 && (r_q - r).norm() < 1e-10,
            "pose {i}"
        );
        assert!(q
            .iter()
            .zip(&g)
            .all(|(a, b)| (a - b).abs() <= std::f64::consts::PI));
        // from a nearby guess shifted by 2π on A4: the same angles, the guess's turn
        let mut near = q_true;
        near.iter_mut()
            .for_each(|x| *x += rng.random_range(-0.05..0.05));
        near[3] += 2.0 * std::f64::consts::TAU / 2.0;
        let q = pose_inverse_kinematics(&robot, p, &r, Some(&near)).unwrap();
        for j in 0..6 {
            let expect = q_true[j] + if j == 3 { std::f64::consts::TAU } else { 0.0 };
            assert!(
                (q[j] - expect).abs() < 1e-9,
                "pose {i} joint {j}: {q:?} vs {q_true:?}"
            );
        }
        // without a guess, angles in (−π, π]
        if let Ok(q) = pose_inverse_kinematics(&robot, p, &r, None) {
            assert!(q
                .iter()
                .all(|x| -std::f64::consts::PI < *x && *x <= std::f64::consts::PI));
            unguided += 1;
        }
    }
    // the wrap check above must have run: q = 0 reaches some of the poses
    assert!(unguided > 0, "no pose was solved without a guess");
}

#[test]
fn the_rectangle_centre_has_the_design_scripts_elbow_up_solution() {
    // scripts/design_six_axis.py (Pinocchio): (0, −1.3402, 1.4562, 0, 1.4548, 0) rad
    let robot = Robot::six_axis();
    let (p, r) = (
        Vector3::new(1.8, 0.0, 1.0),
        SpatialTrajectory::model6_orientation(),
    );
    let q = pose_inverse_kinematics(&robot, p, &r, Some(&[0.0, -1.3, 1.4, 0.0, 1.4, 0.0])).unwrap();
    let expect = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];
    for j in 0..6 {
        assert!((q[j] - expect[j]).abs() < 1e-4, "{q:?}");
    }
}

#[test]
fn pose_acceleration_bias_is_the_derivative_of_the_jacobian_along_qdot() {
    let robot = Robot::six_axis();
    let mut d = robot.new_data();
    let mut rng = rng(7);
    for _ in 0..10 {
        let q = random_pose_q(&mut rng);
        let qd: Vec<f64> = (0..6).map(|_| rng.random_range(-2.0..2.0)).collect();
        let bias = pose_acceleration_bias(&robot, &mut d, &q, &qd).unwrap();
        let h = 1e-6;
        let jac_at = |s: f64, d: &mut _| {
            let qs: Vec<f64> = (0..6).map(|i| q[i] + s * qd[i]).collect();
            let mut j = DMatrix::zeros(6, 6);
            robot.tool_pose_jacobian(d, &qs, &mut j).unwrap();
            j
        };
        let dj = (jac_at(h, &mut d) - jac_at(-h, &mut d)) / (2.0 * h);
        let fd = dj * flexrobot::nalgebra::DVector::from_column_slice(&qd);
        for r in 0..6 {
            assert!(
                (fd[r] - bias[r]).abs() < 1e-6 * (1.0 + bias.amax()),
                "row {r}"
            );
        }
    }
}

#[test]
fn along_the_model6_path_rates_are_derivatives_and_the_jacobian_maps_them_back() {
    let robot = Robot::six_axis();
    let path = SpatialTrajectory::model6_path(5e-4).unwrap();
    let sp = SpatialJointPath::new(&robot, &path, None).unwrap();
    let jt = &sp.joints;
    assert_eq!((jt.len(), jt.n_joints), (path.len(), 6));
    eprintln!(
        "sigma_min {:.4} at sample {} (t = {:.4} s); duration {:.4} s, {} samples",
        sp.sigma_min,
        sp.sigma_min_sample,
        path.t[sp.sigma_min_sample],
        path.duration(),
        path.len()
    );
    assert!(sp.sigma_min > 0.3 && sp.sigma_min < 0.5, "{}", sp.sigma_min);
    let mut d = robot.new_data();
    let r = path.orientation;
    let row = |v: &[f64], k: usize| v[6 * k..6 * k + 6].to_vec();
    let h = 1e-5;
    let (mut err_qd, mut err_qdd) = (0.0f64, 0.0f64);
    for k in (0..path.len()).step_by(7) {
        let (q, qd, qdd) = (row(&jt.q, k), row(&jt.qd, k), row(&jt.qdd, k));
        let (r_q, p_q) = robot.tool_pose(&mut d, &q).unwrap();
        assert!((p_q - path.p(k)).norm() < 1e-10 && (r_q - r).norm() < 1e-10);
        // elbow up and wrist positive all along: A3 > 0, A5 > 0
        assert!(q[2] > 0.0 && q[4] > 0.0, "sample {k}: {q:?}");
        // J q̇ = (v, 0) and J q̈ + J̇q̇ = (a, 0)
        let mut j = DMatrix::zeros(6, 6);
        robot.tool_pose_jacobian(&mut d, &q, &mut j).unwrap();
        let jqd = &j * flexrobot::nalgebra::DVector::from_column_slice(&qd);
        let bias = pose_acceleration_bias(&robot, &mut d, &q, &qd).unwrap();
        let jqdd = &j * flexrobot::nalgebra::DVector::from_column_slice(&qdd);
        let (v, a) = (path.v(k), path.a(k));
        let want_v = Vector6::new(v.x, v.y, v.z, 0.0, 0.0, 0.0);
        let want_a = Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0);
        for i in 0..6 {
            assert!((jqd[i] - want_v[i]).abs() < 1e-12, "sample {k} row {i}");
            assert!(
                (jqdd[i] + bias[i] - want_a[i]).abs() < 1e-10,
                "sample {k} row {i}"
            );
        }
        // q̇ and q̈ are the time derivatives: IK and rates at t ± h of the continuous path
        let t = path.t[k];
        let at = |s: f64, d: &mut _| {
            let [p, v, a, _] = path.eval(t + s);
            let q = pose_inverse_kinematics(&robot, p, &r, Some(&q)).unwrap();
            let (mut qd, mut qdd) = ([0.0; 6], [0.0; 6]);
            pose_joint_rates(&robot, d, &q, &v, &a, &mut qd, &mut qdd).unwrap();
            (q, qd)
        };
        let ((qp, qdp), (qm, qdm)) = (at(h, &mut d), at(-h, &mut d));
        let scale_qd = qd.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        let scale_qdd = qdd.iter().fold(1.0f64, |m, x| m.max(x.abs()));
        for i in 0..6 {
            let e = ((qp[i] - qm[i]) / (2.0 * h) - qd[i]).abs() / scale_qd;
            err_qd = err_qd.max(e);
            let e = ((qdp[i] - qdm[i]) / (2.0 * h) - qdd[i]).abs() / scale_qdd;
            err_qdd = err_qdd.max(e);
        }
    }
    eprintln!("max relative FD error: qd {err_qd:.2e}, qdd {err_qdd:.2e}");
    assert!(err_qd < 1e-5, "{err_qd}");
    // q̈'s difference crosses the profile's jerk switches, where q̈ has a kink: h |Δq⃛|/4
    assert!(err_qdd < 1e-2, "{err_qdd}");
    assert_eq!(
        JointTrajectory::from_spatial(&robot, &path).unwrap(),
        sp.joints
    );
}

#[test]
fn out_of_reach_and_wrist_singular_poses_are_refused_by_name() {
    let robot = Robot::six_axis();
    let r = SpatialTrajectory::model6_orientation();
    let far = Vector3::new(5.0, 0.0, 1.0);
    let e = pose_inverse_kinematics(&robot, far, &r, None).unwrap_err();
    assert!(matches!(e, Error::Unreachable { .. }), "{e}");
    let nan = Vector3::new(f64::NAN, 0.0, 1.0);
    let e = pose_inverse_kinematics(&robot, nan, &r, None).unwrap_err();
    assert!(matches!(e, Error::Unreachable { .. }), "{e}");
    // a path starting out of reach fails at its first sample, named
    let path =
        SpatialTrajectory::polyline(&[[5.0, 0.0, 1.0], [5.1, 0.0, 1.0]], &r, &Default::default())
            .unwrap();
    match SpatialJointPath::new(&robot, &path, None).unwrap_err() {
        Error::Unreachable { at: Some(at), .. } => assert!(at.contains("sample 0"), "{at}"),
        e => panic!("{e}"),
    }
    // one running out towards it is refused before the edge of reach, where the arm
    // stretches (reach 2.70 m to the wrist centre; the tool hangs 0.4 m below it)
    let path =
        SpatialTrajectory::polyline(&[[1.8, 0.0, 1.0], [5.0, 0.0, 1.0]], &r, &Default::default())
            .unwrap();
    match SpatialJointPath::new(&robot, &path, None).unwrap_err() {
        Error::Singular {
            at: Some(at),
            point,
            ..
        } => {
            assert!(
                at.contains("sample") && point[0] > 2.0 && point[0] < 2.9,
                "{at} {point:?}"
            )
        }
        e => panic!("{e}"),
    }
    // A5 = 0: axes 4 and 6 align and the 6 × 6 Jacobian loses rank
    let q_s = [0.2, -1.2, 1.4, 0.3, 0.0, -0.3];
    let mut d = robot.new_data();
    let (r_s, p_s) = robot.tool_pose(&mut d, &q_s).unwrap();
    let (mut qd, mut qdd) = ([0.0; 6], [0.0; 6]);
    let v = Vector3::new(0.1, 0.0, 0.0);
    let e = pose_joint_rates(&robot, &mut d, &q_s, &v, &v, &mut qd, &mut qdd).unwrap_err();
    match e {
        Error::Singular {
            sigma_min, limit, ..
        } => assert!(sigma_min < 1e-9 && limit > 0.0),
        e => panic!("{e}"),
    }
    let start: [f64; 3] = p_s.into();
    let end = [start[0] + 0.05, start[1], start[2]];
    let path = SpatialTrajectory::polyline(&[start, end], &r_s, &Default::default()).unwrap();
    match SpatialJointPath::new(&robot, &path, Some(&q_s)).unwrap_err() {
        Error::Singular { at: Some(at), .. } => assert!(at.contains("sample 0"), "{at}"),
        e => panic!("{e}"),
    }
    // a planar robot is refused at the door
    let path = SpatialTrajectory::model6_path(5e-4).unwrap();
    let e = SpatialJointPath::new(&Robot::two_axis_nominal(), &path, None).unwrap_err();
    assert!(matches!(e, Error::DimensionMismatch { .. }), "{e}");
}

#[test]
fn a_hand_edited_spatial_trajectory_gets_a_named_error_not_a_panic() {
    let robot = Robot::six_axis();
    // every case is refused before the inverse kinematics runs
    let good = SpatialTrajectory::model6_path(5e-4).unwrap();
    let mut short = good.clone();
    short.position.truncate(short.position.len() - 3);
    match SpatialJointPath::new(&robot, &short, None) {
        Err(Error::DimensionMismatch { what, .. }) => assert!(what.contains("position"), "{what}"),
        other => panic!("a truncated position: {other:?}"),
    }
    let mut nan = good.clone();
    nan.velocity[4] = f64::NAN;
    assert!(matches!(
        SpatialJointPath::new(&robot, &nan, None),
        Err(Error::NonFinite { .. })
    ));
    let mut skew = good.clone();
    skew.orientation[(0, 1)] += 0.1;
    assert!(matches!(
        SpatialJointPath::new(&robot, &skew, None),
        Err(Error::InvalidParameter { .. })
    ));
    assert!(matches!(
        SpatialJointPath::new(&robot, &good, Some(&[0.0; 5])),
        Err(Error::DimensionMismatch { .. })
    ));
}
