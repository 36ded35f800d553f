//! The analytic Jacobians ∂f/∂x, ∂f/∂w (and so ∂f/∂u) and ∂h/∂x equal central finite
//! differences at random states, inputs and disturbances: on the two-axis robot (closed
//! form) and on the six-axis default with its IMU (a URDF chain, whose derivatives are
//! the world-frame analytic ones of the RNEA and the specific force).

use crate::common::*;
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

/// Every joint quantity of the first and the last joint, as parameters.
fn joint_parameters(robot: &Robot) -> Vec<flexrobot::PhysicalParameter> {
    let n = robot.n_joints();
    let names: Vec<String> = ["k1", "k3", "d", "fv", "fc", "jm"]
        .iter()
        .flat_map(|q| [format!("{q}[0]"), format!("{q}[{}]", n - 1)])
        .collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    flexrobot::PhysicalParameter::parse_all(robot, &names).unwrap()
}

/// Central differences over a parameter by building the robot anew with it changed
/// (`PhysicalParameter::apply`, the validated constructors): a path independent of the
/// in-place setting and the stage recursion under test.
fn fd_over_parameters(
    robot: &Robot, params: &[flexrobot::PhysicalParameter], m: usize,
    mut g: impl FnMut(&Robot, &mut [f64]),
) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(m, params.len());
    let (mut fp, mut fm) = (vec![0.0; m], vec![0.0; m]);
    for (c, p) in params.iter().enumerate() {
        let v = p.value(robot).unwrap();
        // the parameters enter nearly linearly, and tiny steps drown in the rounding of
        // F and h (the accelerometer's terms cancel to ~1e-12 of their size)
        let h = 1e-3 * v.abs();
        g(&p.apply(robot, v + h).unwrap(), &mut fp);
        g(&p.apply(robot, v - h).unwrap(), &mut fm);
        for r in 0..m {
            j[(r, c)] = (fp[r] - fm[r]) / (2.0 * h);
        }
    }
    j
}

#[test]
fn parameter_jacobian_of_the_discrete_step_matches_central_differences() {
    use flexrobot::{DiscreteRobot, Discretization, Scheme};
    let mut states = 0;
    at_random_states(3, |robot, _, x, u, _| {
        states += 1;
        if states % 4 != 0 {
            return; // a quarter of the states: each check integrates many steps
        }
        let params = joint_parameters(robot);
        let (nx, nw, p) = (robot.n_state(), robot.n_disturbance(), params.len());
        for (scheme, substeps) in [(Scheme::Euler, 1), (Scheme::Rk4, 1), (Scheme::Rk4, 3)] {
            let disc = Discretization::new(scheme, 5e-4, substeps).unwrap();
            let model = DiscreteRobot::new(robot.clone(), disc).unwrap();
            let (mut d, mut pd) = (model.new_data(), model.new_parameter_data(p));
            let (mut x_next, mut fx, mut fw, mut fp) = (
                vec![0.0; nx],
                DMatrix::zeros(nx, nx),
                DMatrix::zeros(nx, nw),
                DMatrix::zeros(nx, p),
            );
            model
                .step_parameter_jacobians(
                    &mut d,
                    &mut pd,
                    &params,
                    x,
                    u,
                    None,
                    &mut x_next,
                    &mut fx,
                    Some(&mut fw),
                    &mut fp,
                )
                .unwrap();
            // the state Jacobians and the step are those without parameters
            let (mut x2, mut fx2, mut fw2) = (
                vec![0.0; nx],
                DMatrix::zeros(nx, nx),
                DMatrix::zeros(nx, nw),
            );
            model
                .step_jacobians(&mut d, x, u, None, &mut x2, &mut fx2, Some(&mut fw2))
                .unwrap();
            assert_eq!(
                (&x_next, &fx, &fw),
                (&x2, &fx2, &fw2),
                "{scheme:?}×{substeps}"
            );
            let fd = fd_over_parameters(robot, &params, nx, |r, out| {
                let m = DiscreteRobot::new(r.clone(), disc).unwrap();
                m.step(&mut m.new_data(), x, u, None, out).unwrap()
            });
            // 1e-5: the central difference's own error in the 1/J_m dependence is
            // (1e-3)² of it
            assert_columns_close(&format!("∂F/∂θ ({scheme:?}×{substeps})"), &fp, &fd, 1e-5);
        }
    });
}

#[test]
fn parameter_jacobian_of_the_measurement_matches_central_differences() {
    at_random_states(4, |robot, d, x, u, _| {
        let params = joint_parameters(robot);
        let (nx, nz) = (robot.n_state(), robot.n_measurement());
        let (mut z, mut hx, mut hp) = (
            vec![0.0; nz],
            DMatrix::zeros(nz, nx),
            DMatrix::zeros(nz, params.len()),
        );
        robot
            .measurement_parameter_jacobian(d, &params, x, u, &mut z, &mut hx, &mut hp)
            .unwrap();
        let fd = fd_over_parameters(robot, &params, nz, |r, out| {
            r.measurement(&mut r.new_data(), x, u, out).unwrap()
        });
        assert_columns_close("∂h/∂θ", &hp, &fd, 1e-6);
        // only the gear quantities move the accelerometer (through q̈a), and the encoders
        // never
        for (c, p) in params.iter().enumerate() {
            let moves = hp.column(c).amax() > 0.0;
            let gear = matches!(p.quantity.key(), "k1" | "k3" | "d");
            assert_eq!(moves, gear, "{p}: ∂h/∂θ column {}", hp.column(c));
        }
        assert!(hp.rows(0, robot.n_joints()).amax() == 0.0);
    });
}

#[test]
fn parameter_jacobians_refuse_quantities_that_are_not_the_joints() {
    use flexrobot::{DiscreteRobot, Discretization, Scheme};
    let robot = Robot::two_axis_nominal();
    let model = DiscreteRobot::new(
        robot.clone(),
        Discretization::new(Scheme::Rk4, 5e-4, 1).unwrap(),
    )
    .unwrap();
    let params = flexrobot::PhysicalParameter::parse_all(&robot, &["mass[1]"]).unwrap();
    let mut d = model.new_data();
    let mut pd = model.new_parameter_data(1);
    let (x, u) = (vec![0.0; 8], vec![0.0; 2]);
    let e = model
        .step_parameter_jacobians(
            &mut d,
            &mut pd,
            &params,
            &x,
            &u,
            None,
            &mut [0.0; 8],
            &mut DMatrix::zeros(8, 8),
            None,
            &mut DMatrix::zeros(8, 1),
        )
        .unwrap_err();
    assert!(e.to_string().contains("mass[1]"), "{e}");
}

/// The joint state and parameter models (`estimation::joint`) on the augmented state
/// (x, ln θ): their A and H equal central differences of their own transition and
/// measurement, which set the workspace robot's parameters in place; the parameters
/// walk unchanged through the transition.
#[test]
fn joint_parameter_models_linearise_their_own_transition_and_measurement() {
    use ekf::model::{
        LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, SystemModel,
    };
    use flexrobot::estimation::{ParameterMeasurement, ParameterSystem};
    use flexrobot::{DiscreteRobot, Discretization, Scheme};
    let mut states = 0;
    at_random_states(5, |robot, _, x, u, _| {
        states += 1;
        if states % 4 != 0 {
            return;
        }
        let params = joint_parameters(robot);
        let disc = Discretization::new(Scheme::Rk4, 5e-4, 2).unwrap();
        let sys = ParameterSystem::new(
            DiscreteRobot::new(robot.clone(), disc).unwrap(),
            params.clone(),
        )
        .unwrap();
        let meas = ParameterMeasurement::new(robot.clone(), params.clone()).unwrap();
        let (n, na, nz) = (robot.n_state(), sys.nx(), robot.n_measurement());
        // ln θ off the robot's values, so the workspace copy has to follow the state
        let mut xa = x.to_vec();
        xa.extend(params.iter().map(|p| (1.1 * p.value(robot).unwrap()).ln()));
        let (mut d, mut md) = (sys.new_data(), meas.new_data());
        let (mut x_next, mut a, mut b) = (
            vec![0.0; na],
            DMatrix::zeros(na, na),
            DMatrix::zeros(na, sys.nw()),
        );
        sys.transition_jacobians(&mut d, &xa, u, &mut x_next, &mut a, Some(&mut b))
            .unwrap();
        assert_eq!(&x_next[n..], &xa[n..], "the parameters walk unchanged");
        let mut steps = state_steps(robot.n_joints());
        // ln θ steps of 1e-2: h and F are linear or nearly so in θ, and smaller steps
        // drown a small sensitivity (k3 at a small deflection) in the rounding of h;
        // the curvature of e^φ costs the central difference 1e-2²/6 of each column
        steps.extend(params.iter().map(|_| 1e-2));
        let fd = fd_jacobian(&xa, na, &steps, |xs, out| {
            sys.transition(&mut d, xs, u, None, out).unwrap()
        });
        let close = |what: &str, an: &DMatrix<f64>, fd: &DMatrix<f64>| {
            let (k, p) = (n, an.ncols() - n);
            let cols = |m: &DMatrix<f64>, c0, c| m.columns(c0, c).into_owned();
            assert_columns_close(what, &cols(an, 0, k), &cols(fd, 0, k), 1e-5);
            assert_columns_close(what, &cols(an, k, p), &cols(fd, k, p), 1e-4);
        };
        close("A of (x, ln θ)", &a, &fd);
        let (mut z, mut h) = (vec![0.0; nz], DMatrix::zeros(nz, na));
        meas.measure_jacobian(&mut md, &xa, u, &mut z, &mut h)
            .unwrap();
        let fd = fd_jacobian(&xa, nz, &steps, |xs, out| {
            meas.measure(&mut md, xs, u, out).unwrap()
        });
        close("H of (x, ln θ)", &h, &fd);
        // the robot the models were built from is untouched
        assert_eq!(
            params[0].value(sys.model().robot()).unwrap(),
            params[0].value(robot).unwrap()
        );
    });
}
