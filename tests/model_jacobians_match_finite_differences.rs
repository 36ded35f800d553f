//! The analytic Jacobians ∂f/∂x, ∂f/∂w (and so ∂f/∂u) and ∂h/∂x equal central finite
//! differences at random states, inputs and disturbances: on the two-axis robot (closed
//! form) and on the six-axis default with its IMU (a URDF chain, whose derivatives are
//! the world-frame analytic ones of the RNEA and the specific force).

mod common;
use common::*;
use flexrobot::sim::Scenario;
use flexrobot::{Robot, RobotData};
use nalgebra::DMatrix;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// `check(robot, d, x, u, rng)` at random states (`random_state`): 40 of the nominal
/// two-axis robot and 40 of it with sim3's mounted, rotated, biased accelerometer (which
/// exercises every term of (3.7)); 10 of the six-axis default and 10 of it with six3's
/// offset, rotated, biased accelerometer and gyro.
fn at_random_states(
    seed: u64, mut check: impl FnMut(&Robot, &mut RobotData, &[f64], &[f64], &mut ChaCha8Rng),
) {
    let nominal = Robot::two_axis_nominal();
    let mounted = nominal
        .with_sensors(Scenario::sim3_sensors(nominal.sensors()))
        .unwrap();
    let six = Scenario::six3();
    let mut rng = rng(seed);
    for (robot, states) in [
        (nominal, 40),
        (mounted, 40),
        (six.nominal, 10),
        (six.truth, 10),
    ] {
        let mut d = robot.new_data();
        for _ in 0..states {
            let (x, u) = random_state(&robot, &mut rng);
            check(&robot, &mut d, &x, &u, &mut rng);
        }
    }
}

#[test]
fn dynamics_jacobians_match_central_differences() {
    at_random_states(1, |robot, d, x, u, rng| {
        let (nx, nw) = (robot.n_state(), robot.n_disturbance());
        let w: Vec<f64> = (0..nw).map(|_| rng.random_range(-10.0..10.0)).collect();
        let mut xdot = vec![0.0; nx];
        let mut fx = DMatrix::zeros(nx, nx);
        let mut fw = DMatrix::zeros(nx, nw);
        robot
            .dynamics_jacobians(d, x, u, Some(&w), &mut xdot, &mut fx, Some(&mut fw))
            .unwrap();
        let mut d2 = robot.new_data();
        let fd_x = fd_jacobian(x, nx, &state_steps(robot.n_joints()), |x, out| {
            robot.dynamics(&mut d2, x, u, Some(&w), out).unwrap()
        });
        assert_columns_close("∂f/∂x", &fx, &fd_x, 1e-6);
        let fd_w = fd_jacobian(&w, nx, &vec![1e-3; nw], |w, out| {
            robot.dynamics(&mut d2, x, u, Some(w), out).unwrap()
        });
        assert_columns_close("∂f/∂w", &fw, &fd_w, 1e-6);
        let fd_u = fd_jacobian(u, nx, &vec![1e-3; robot.n_input()], |u, out| {
            robot.dynamics(&mut d2, x, u, Some(&w), out).unwrap()
        });
        let fu = fw.columns(robot.n_joints(), robot.n_joints()).into_owned();
        assert_columns_close("∂f/∂u", &fu, &fd_u, 1e-6);
    });
}

#[test]
fn measurement_jacobian_matches_central_differences() {
    at_random_states(2, |robot, d, x, u, _| {
        let (nx, nz) = (robot.n_state(), robot.n_measurement());
        let mut z = vec![0.0; nz];
        let mut hx = DMatrix::zeros(nz, nx);
        robot
            .measurement_jacobian(d, x, u, &mut z, &mut hx)
            .unwrap();
        let mut z2 = vec![0.0; nz];
        robot.measurement(d, x, u, &mut z2).unwrap();
        assert_eq!(z, z2, "h from measurement_jacobian and measurement differ");
        let fd = fd_jacobian(x, nz, &state_steps(robot.n_joints()), |x, out| {
            robot.measurement(d, x, u, out).unwrap()
        });
        assert_columns_close("∂h/∂x", &hx, &fd, 1e-6);
    });
}

#[test]
fn tool_jacobian_and_acceleration_bias_match_differentiated_kinematics() {
    let (robot, mut d) = nominal();
    let mut rng = rng(3);
    for _ in 0..50 {
        let q: Vec<f64> = (0..2).map(|_| rng.random_range(-1.5..1.5)).collect();
        let qd: Vec<f64> = (0..2).map(|_| rng.random_range(-2.0..2.0)).collect();
        let mut j = DMatrix::zeros(2, 2);
        robot.tool_jacobian(&mut d, &q, &mut j).unwrap();
        let mut d2 = robot.new_data();
        let fd = fd_jacobian(&q, 2, &[1e-6; 2], |q, p| {
            robot.tool_position(&mut d2, q, p).unwrap()
        });
        assert_columns_close("J", &j, &fd, 1e-8);
        // J̇q̇ = d/dt (J q̇) along q(t) = q + t q̇
        let mut b = [0.0; 2];
        robot
            .tool_acceleration_bias(&mut d, &q, &qd, &mut b)
            .unwrap();
        let e = 1e-6;
        let qp: Vec<f64> = q.iter().zip(&qd).map(|(a, v)| a + e * v).collect();
        let qm: Vec<f64> = q.iter().zip(&qd).map(|(a, v)| a - e * v).collect();
        let (mut jp, mut jm) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        robot.tool_jacobian(&mut d, &qp, &mut jp).unwrap();
        robot.tool_jacobian(&mut d, &qm, &mut jm).unwrap();
        let v = nalgebra::DVector::from_column_slice(&qd);
        let fd_b = (jp * &v - jm * &v) / (2.0 * e);
        for k in 0..2 {
            assert!(
                (b[k] - fd_b[k]).abs() < 1e-6 * (1.0 + fd_b[k].abs()),
                "J̇q̇[{k}] {} vs {}",
                b[k],
                fd_b[k]
            );
        }
    }
}

#[test]
fn closed_form_tool_position_is_that_of_model_md() {
    let (robot, mut d) = nominal();
    let mut rng = rng(4);
    for _ in 0..20 {
        let (q1, q2): (f64, f64) = (rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        let mut p = [0.0; 2];
        robot.tool_position(&mut d, &[q1, q2], &mut p).unwrap();
        let x = 1.10 * q1.sin() + 1.40 * (q1 + q2).cos();
        let z = 1.10 * q1.cos() - 1.40 * (q1 + q2).sin();
        assert!((p[0] - x).abs() < 1e-14 && (p[1] - z).abs() < 1e-14);
    }
    let mut p = [0.0; 2];
    robot.tool_position(&mut d, &[0.0, 0.0], &mut p).unwrap();
    assert_eq!(p, [1.40, 1.10], "zero position is (l2, l1)");
}
