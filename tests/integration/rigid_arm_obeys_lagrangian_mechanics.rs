//! Physics of the rigid two-axis arm: M symmetric positive definite, Ṁ − 2C skew,
//! G = ∂V/∂q, inverse dynamics equal to M q̈ + C q̇ + G, and the accelerometer at rest
//! reads gravity.

use crate::common::*;
use flexrobot::{Arm, ArmData, Robot};
use nalgebra::{DMatrix, DVector};
use rand::Rng;

/// The rigid arm of the nominal two-axis robot and a workspace for it.
fn nominal_arm() -> (Arm, ArmData) {
    let arm = Robot::two_axis_nominal().arm().clone();
    let d = arm.new_data();
    (arm, d)
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let (arm, mut d) = nominal_arm();
    let mut rng = rng(10);
    let mut m = DMatrix::zeros(2, 2);
    for _ in 0..200 {
        let q = [rng.random_range(-3.2..3.2), rng.random_range(-3.2..3.2)];
        arm.mass_matrix(&mut d, &q, &mut m);
        assert_eq!(m[(0, 1)], m[(1, 0)]);
        let eig = m.clone().symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "M not positive definite at {q:?}: {eig}");
    }
}

#[test]
fn mass_matrix_derivative_minus_twice_coriolis_is_skew() {
    let (arm, mut d) = nominal_arm();
    let mut rng = rng(11);
    let (mut mp, mut mm, mut c) = (
        DMatrix::zeros(2, 2),
        DMatrix::zeros(2, 2),
        DMatrix::zeros(2, 2),
    );
    for _ in 0..100 {
        let q = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        let qd = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
        let e = 1e-6;
        arm.mass_matrix(&mut d, &[q[0] + e * qd[0], q[1] + e * qd[1]], &mut mp);
        arm.mass_matrix(&mut d, &[q[0] - e * qd[0], q[1] - e * qd[1]], &mut mm);
        let mdot = (&mp - &mm) / (2.0 * e);
        arm.coriolis_matrix(&mut d, &q, &qd, &mut c);
        let n = &mdot - 2.0 * &c;
        assert!((&n + n.transpose()).amax() < 1e-6, "Ṁ − 2C not skew: {n}");
    }
}

#[test]
fn gravity_is_the_gradient_of_potential_energy_and_inverse_dynamics_adds_up() {
    let (arm, mut d) = nominal_arm();
    let mut rng = rng(12);
    for _ in 0..100 {
        let q = [rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0)];
        let qd = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
        let qdd = [rng.random_range(-20.0..20.0), rng.random_range(-20.0..20.0)];
        let mut g = [0.0; 2];
        arm.gravity_torque(&mut d, &q, &mut g);
        for k in 0..2 {
            let mut qp = q;
            let mut qm = q;
            qp[k] += 1e-6;
            qm[k] -= 1e-6;
            let dv = (arm.potential_energy(&mut d, &qp) - arm.potential_energy(&mut d, &qm)) / 2e-6;
            assert!(
                (dv - g[k]).abs() < 1e-6 * (1.0 + g[k].abs()),
                "G[{k}] {} vs ∂V/∂q {dv}",
                g[k]
            );
        }
        let (mut m, mut c) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 2));
        arm.mass_matrix(&mut d, &q, &mut m);
        arm.coriolis_matrix(&mut d, &q, &qd, &mut c);
        let expect = &m * DVector::from_column_slice(&qdd)
            + &c * DVector::from_column_slice(&qd)
            + DVector::from_column_slice(&g);
        let mut tau = [0.0; 2];
        arm.inverse_dynamics(&mut d, &q, &qd, &qdd, &mut tau);
        for k in 0..2 {
            assert!((tau[k] - expect[k]).abs() < 1e-9 * (1.0 + expect[k].abs()));
        }
    }
}

#[test]
fn kinetic_energy_is_that_of_the_two_links() {
    // ½ Σ (m |v_com|² + I ω²) computed from the link geometry directly
    let (arm, mut d) = nominal_arm();
    let mut m = DMatrix::zeros(2, 2);
    let mut rng = rng(13);
    let (l1, l2, m1, m2, i1, i2) = (1.10, 1.40, 90.0, 80.0, 12.0, 15.0);
    for _ in 0..50 {
        let (q1, q2): (f64, f64) = (rng.random_range(-3.0..3.0), rng.random_range(-3.0..3.0));
        let (w1, w2): (f64, f64) = (rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0));
        let phi = q1 + q2;
        let v1 = (0.5 * l1 * w1 * q1.cos(), -0.5 * l1 * w1 * q1.sin());
        let v2 = (
            l1 * w1 * q1.cos() - 0.5 * l2 * (w1 + w2) * phi.sin(),
            -l1 * w1 * q1.sin() - 0.5 * l2 * (w1 + w2) * phi.cos(),
        );
        let t = 0.5 * (m1 * (v1.0 * v1.0 + v1.1 * v1.1) + i1 * w1 * w1)
            + 0.5 * (m2 * (v2.0 * v2.0 + v2.1 * v2.1) + i2 * (w1 + w2) * (w1 + w2));
        arm.mass_matrix(&mut d, &[q1, q2], &mut m);
        let qd = DVector::from_column_slice(&[w1, w2]);
        let t_m = 0.5 * (qd.transpose() * &m * &qd)[(0, 0)];
        assert!((t - t_m).abs() < 1e-10 * t.max(1.0), "T {t} vs ½q̇ᵀMq̇ {t_m}");
    }
}

#[test]
fn accelerometer_at_rest_reads_gravity_in_link_axes() {
    // at rest the specific force is (0, g) in the world x–z plane, rotated into link 2
    at_random_rest_poses(14, 20, 1.0, |robot, d, qa, x, u| {
        let mut z = vec![0.0; 4];
        robot.measurement(d, x, u, &mut z).unwrap();
        let phi: f64 = qa[0] + qa[1];
        let (ax, az) = (-9.81 * phi.sin(), 9.81 * phi.cos());
        assert!(
            (z[2] - ax).abs() < 1e-9 && (z[3] - az).abs() < 1e-9,
            "{z:?} vs ({ax}, {az})"
        );
        assert_eq!(&z[..2], &x[2..4], "the encoders read qm");
    });
}

#[test]
fn rigid_terms_that_overflow_are_errors_not_infinities() {
    // rates of 1e155 rad/s square to infinity: the robot's checked terms say so where
    // the arm's own functions (the model's inner loop) return the infinite numbers
    for robot in [
        Robot::two_axis_nominal(),
        Robot::two_axis_from_urdf().unwrap(),
        Robot::six_axis(),
    ] {
        let n = robot.n_joints();
        let mut d = robot.new_data();
        let (qa, fast, huge) = (vec![0.3; n], vec![1e155; n], vec![1.7e308; n]);
        let mut m = DMatrix::zeros(n, n);
        let mut v = vec![0.0; n];
        let mut p = vec![0.0; robot.n_task()];
        robot.mass_matrix(&mut d, &qa, &mut m).unwrap();
        robot.gravity_torque(&mut d, &qa, &mut v).unwrap();
        assert!(robot
            .coriolis_matrix(&mut d, &qa, &vec![1.7e308; n], &mut m)
            .is_err());
        assert!(robot
            .inverse_dynamics(&mut d, &qa, &fast, &qa, &mut v)
            .is_err());
        assert!(robot
            .inverse_dynamics(&mut d, &qa, &qa, &huge, &mut v)
            .is_err());
        assert!(robot
            .tool_acceleration_bias(&mut d, &qa, &fast, &mut p)
            .is_err());
        let mut x = vec![0.3; robot.n_state()];
        x[2 * n] = 1e155;
        assert!(robot.energy(&mut d, &x).is_err());
        // and the sizes are checked at the door
        assert!(robot.mass_matrix(&mut d, &qa[1..], &mut m).is_err());
        assert!(robot
            .inverse_dynamics(&mut d, &qa, &qa, &qa, &mut v[1..])
            .is_err());
    }
}
