//! At a static pose with the holding torque, f = 0, and the static deflection
//! δ = qa − qm solves k1 δ + k3 δ³ = −G(qa).

use crate::common::*;

#[test]
fn holding_torque_makes_the_pose_an_equilibrium() {
    at_random_rest_poses(20, 100, 1.5, |robot, d, qa, x, u| {
        let xdot = eval_f(robot, d, x, u, None);
        // scale: gravity torques are ~1e3 Nm over inertias of ~1e2 kg m²
        assert!(
            xdot.iter().all(|v| v.abs() < 1e-9),
            "f = {xdot:?} at {qa:?}"
        );
        let mut g = [0.0; 2];
        robot
            .arm()
            .gravity_torque(&mut robot.arm().new_data(), qa, &mut g);
        for (i, j) in robot.joints().iter().enumerate() {
            let delta = x[i] - x[2 + i];
            let residual = j.k1 * delta + j.k3 * delta.powi(3) + g[i];
            assert!(
                residual.abs() < 1e-9 * g[i].abs().max(1.0),
                "joint {i}: residual {residual}"
            );
            // the holding torque balances gravity
            assert!((u[i] - g[i]).abs() < 1e-12 * g[i].abs().max(1.0));
        }
    });
}

#[test]
fn a_pose_off_equilibrium_accelerates_as_gravity_says() {
    // no deflection, no torque: the arm falls with q̈a = −Ma⁻¹ G, the motors stay
    let (robot, mut d) = nominal();
    let qa = [0.4, -0.3];
    let x = [qa[0], qa[1], qa[0], qa[1], 0.0, 0.0, 0.0, 0.0];
    let xdot = eval_f(&robot, &mut d, &x, &[0.0, 0.0], None);
    let mut m = nalgebra::DMatrix::zeros(2, 2);
    let mut ad = robot.arm().new_data();
    robot.arm().mass_matrix(&mut ad, &qa, &mut m);
    let mut g = [0.0; 2];
    robot.arm().gravity_torque(&mut ad, &qa, &mut g);
    let qdd = -m
        .lu()
        .solve(&nalgebra::DVector::from_column_slice(&g))
        .unwrap();
    assert!((xdot[4] - qdd[0]).abs() < 1e-10 && (xdot[5] - qdd[1]).abs() < 1e-10);
    assert_eq!(&xdot[6..], &[0.0, 0.0]);
}
