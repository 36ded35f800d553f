//! The full 6 × N tool Jacobian is the derivative of the tool pose (position rows: central
//! differences of $p(q_a)$; angular rows: $\operatorname{vee}(\dot R R^\top)$ along each
//! joint), the pose error measures known rotations and offsets exactly, and the pose
//! covariance $J P J^\top$ of a rank-one $P = \delta\delta^\top$ is the outer product of
//! the pose change $\delta$ causes.

use crate::common::*;
use flexrobot::{PoseError, Robot};
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};
use rand::Rng;

fn vee_of_skew_part(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(
        m[(2, 1)] - m[(1, 2)],
        m[(0, 2)] - m[(2, 0)],
        m[(1, 0)] - m[(0, 1)],
    )
}

fn random_qa(n: usize, rng: &mut impl Rng) -> Vec<f64> {
    (0..n).map(|_| rng.random_range(-1.5..1.5)).collect()
}

#[test]
fn pose_jacobian_columns_are_the_derivatives_of_position_and_rotation() {
    for robot in [Robot::six_axis(), Robot::two_axis_nominal()] {
        let n = robot.n_joints();
        let mut d = robot.new_data();
        let mut rng = rng(21);
        for _ in 0..10 {
            let qa = random_qa(n, &mut rng);
            let mut j = DMatrix::zeros(6, n);
            robot.tool_pose_jacobian(&mut d, &qa, &mut j).unwrap();
            let h = 1e-6;
            let mut fd = DMatrix::zeros(6, n);
            for c in 0..n {
                let mut q = qa.clone();
                q[c] = qa[c] + h;
                let (rp, pp) = robot.tool_pose(&mut d, &q).unwrap();
                q[c] = qa[c] - h;
                let (rm, pm) = robot.tool_pose(&mut d, &q).unwrap();
                let (r0, _) = robot.tool_pose(&mut d, &qa).unwrap();
                let dp = (pp - pm) / (2.0 * h);
                let w = vee_of_skew_part(&((rp - rm) / (2.0 * h) * r0.transpose()));
                for r in 0..3 {
                    fd[(r, c)] = dp[r];
                    fd[(3 + r, c)] = w[r];
                }
            }
            assert_columns_close("tool pose Jacobian", &j, &fd, 1e-7);
        }
    }
}

#[test]
fn pose_error_is_the_offset_and_the_rotation_angle() {
    let r = *Rotation3::from_euler_angles(0.4, -1.1, 2.0).matrix();
    let p = Vector3::new(1.8, -0.2, 1.0);
    for angle in [0.0, 1e-9, 3e-6, 0.01, 1.0, 3.0] {
        let axis = Vector3::new(1.0, -2.0, 0.5).normalize();
        let truth =
            *Rotation3::from_axis_angle(&nalgebra::Unit::new_normalize(axis), angle).matrix() * r;
        let offset = Vector3::new(3e-4, -4e-4, 0.0);
        let e = PoseError::between((&r, &p), (&truth, &(p + offset)));
        assert!((e.position - 5e-4).abs() < 1e-15, "position {}", e.position);
        assert!(
            (e.orientation - angle).abs() <= 1e-15 + 1e-12 * angle,
            "angle {angle}: measured {:e}",
            e.orientation
        );
    }
}

#[test]
fn pose_covariance_of_a_rank_one_state_covariance_is_the_pose_change_squared() {
    let robot = Robot::six_axis();
    let (n, nx) = (robot.n_joints(), robot.n_state());
    let mut d = robot.new_data();
    let mut rng = rng(22);
    for _ in 0..5 {
        let qa = random_qa(n, &mut rng);
        let delta: Vec<f64> = (0..n).map(|_| rng.random_range(-1e-7..1e-7)).collect();
        // P over the whole state, with δ on the arm angles and noise elsewhere
        let mut x_dir = vec![0.0; nx];
        x_dir[..n].copy_from_slice(&delta);
        for v in &mut x_dir[n..] {
            *v = rng.random_range(-1.0..1.0);
        }
        let v = nalgebra::DVector::from_vec(x_dir);
        let p = &v * v.transpose();
        let mut cov = DMatrix::zeros(6, 6);
        robot
            .tool_pose_covariance(&mut d, &qa, &p, &mut cov)
            .unwrap();
        let moved: Vec<f64> = qa.iter().zip(&delta).map(|(q, e)| q + e).collect();
        let (r0, p0) = robot.tool_pose(&mut d, &qa).unwrap();
        let (r1, p1) = robot.tool_pose(&mut d, &moved).unwrap();
        let theta = vee_of_skew_part(&(r1 * r0.transpose()));
        let e = nalgebra::Vector6::new(
            p1.x - p0.x,
            p1.y - p0.y,
            p1.z - p0.z,
            theta.x,
            theta.y,
            theta.z,
        );
        let expected = e * e.transpose();
        let scale = expected.amax();
        assert!(
            (cov.clone() - DMatrix::from_iterator(6, 6, expected.iter().copied())).amax()
                < 1e-6 * scale,
            "J P Jᵀ = {cov}\nvs e eᵀ = {expected}"
        );
        let err = PoseError::between((&r0, &p0), (&r1, &p1));
        assert!((err.position - e.fixed_rows::<3>(0).norm()).abs() < 1e-6 * err.position);
        assert!((err.orientation - theta.norm()).abs() < 1e-6 * err.orientation);
    }
    // a P too small for the arm angles is a named shape error
    let small = DMatrix::zeros(3, 3);
    let mut cov = DMatrix::zeros(6, 6);
    let e = robot
        .tool_pose_covariance(&mut d, &[0.0; 6], &small, &mut cov)
        .unwrap_err();
    assert!(e.to_string().contains('P'), "{e}");
}
