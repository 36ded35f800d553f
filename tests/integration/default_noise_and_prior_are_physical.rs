//! The untuned noise and the prior every published result starts from
//! (`flexrobot::estimation`): Q̃ is the one-sample covariance of the torque noise's
//! effect on the state, so it agrees with a finely sub-stepped RK4 (the exact flow) and
//! is not Euler's (which puts nothing on the angles); R̃ and Qv are the stated σ²; the
//! prior mean at a measured rest pose is that pose, found from the first sample whose
//! encoders are all measured.

use flexrobot::estimation::{DefaultNoise, PriorSettings};
use flexrobot::sim::{inverse_kinematics, NoiseLevels, Trajectory};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;

const TS: f64 = 0.5e-3;

fn bqb(
    robot: &Robot, scheme: Scheme, substeps: usize, qa: &[f64], qv: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (mut x, mut u) = (vec![0.0; 8], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut robot.new_data(), qa, &mut x, &mut u)
        .unwrap();
    let m = DiscreteRobot::new(
        robot.clone(),
        Discretization::new(scheme, TS, substeps).unwrap(),
    )
    .unwrap();
    let mut q = DMatrix::zeros(8, 8);
    m.process_noise(&mut m.new_data(), &x, &u, qv, &mut q)
        .unwrap();
    q
}

#[test]
fn q_tilde_is_the_torque_noise_over_one_sample_of_the_exact_flow() {
    let robot = Robot::two_axis_nominal();
    let n = DefaultNoise::for_robot(&robot, TS).unwrap();
    let l = NoiseLevels::MODEL;
    // two joints: each level twice, as a variance
    let twice = |a: f64, b: f64| [a.powi(2), a.powi(2), b.powi(2), b.powi(2)];
    assert_eq!(
        n.qv.diagonal().as_slice(),
        &twice(l.arm_torque.at(0), l.motor_torque.at(0))
    );
    assert_eq!(
        n.r.diagonal().as_slice(),
        &twice(l.encoder, l.accelerometer)
    );
    // off-diagonals are dropped: Q̃ is diagonal
    assert_eq!(n.q, DMatrix::from_diagonal(&n.q.diagonal()));
    // at the reference path's first corner, against RK4 with 16 sub-steps (the exact flow
    // to ~1e-9 here): every entry within 1e-4 relative
    let qa = inverse_kinematics(&robot, Trajectory::REFERENCE_WAYPOINTS[0], None).unwrap();
    let fine = bqb(&robot, Scheme::Rk4, 16, &qa, &n.qv);
    for i in 0..8 {
        let (a, b) = (n.q[(i, i)], fine[(i, i)]);
        assert!(
            (a - b).abs() <= 1e-4 * b,
            "Q̃[{i}] = {a:e}, exact flow {b:e}"
        );
    }
    // the angles do get noise within a sample (∝ Ts⁴, ~6e-18 rad² on the arm side, so
    // not the floor); Euler's B would give none
    let euler = bqb(&robot, Scheme::Euler, 1, &qa, &n.qv);
    for i in 0..4 {
        assert_eq!(euler[(i, i)], 0.0);
        assert!(
            n.q[(i, i)] > flexrobot::estimation::Q_FLOOR,
            "Q̃[{i}] = {:e}",
            n.q[(i, i)]
        );
    }
}

#[test]
fn the_prior_mean_is_the_measured_rest_pose() {
    let robot = Robot::two_axis_nominal();
    let (mut x, mut u, mut z) = (vec![0.0; 8], vec![0.0; 2], vec![0.0; 4]);
    let mut d = robot.new_data();
    robot
        .static_equilibrium(&mut d, &[0.4, -0.3], &mut x, &mut u)
        .unwrap();
    robot.measurement(&mut d, &x, &u, &mut z).unwrap();
    // the first sample misses an encoder: the prior comes from the second
    let mut log = vec![f64::NAN, 0.1, 0.0, 0.0];
    log.extend_from_slice(&z);
    let g = PriorSettings::default().prior(&robot, &log, 2).unwrap();
    for i in 0..8 {
        assert!(
            (g.x[i] - x[i]).abs() < 1e-12,
            "x0[{i}] = {} vs {}",
            g.x[i],
            x[i]
        );
    }
    assert_eq!(&g.x.as_slice()[8..], &[0.0, 0.0]);
    let s = PriorSettings::default();
    let expected: Vec<f64> = [[s.angle_variance; 4], [s.rate_variance; 4]]
        .concat()
        .into_iter()
        .chain([s.bias_variance; 2])
        .collect();
    assert_eq!(g.p.diagonal().as_slice(), expected.as_slice());
    // and the gear deflection was found, not assumed zero: qa ≠ qm at rest under gravity
    assert!((g.x[0] - g.x[2]).abs() > 1e-5);
    // nothing to start from is a named error
    let e = PriorSettings::default()
        .prior(&robot, &[f64::NAN, 0.0, 0.0, 0.0], 0)
        .unwrap_err();
    assert!(matches!(e, flexrobot::Error::MissingData { .. }), "{e}");
}

#[test]
fn six_axis_noise_is_model6s_linearised_at_the_start_of_its_path() {
    let robot = Robot::six_axis();
    let q = DefaultNoise::linearisation_pose(&robot).unwrap();
    let path = flexrobot::sim::SpatialTrajectory::model6_path(TS).unwrap();
    let (r, p) = robot.tool_pose(&mut robot.new_data(), &q).unwrap();
    assert!(
        (p - path.p(0)).norm() < 1e-9,
        "linearised at {p}, the path starts at {}",
        path.p(0)
    );
    assert!((r - path.orientation).amax() < 1e-9);
    let n = DefaultNoise::for_robot(&robot, TS).unwrap();
    // MODEL6.md: arm σ 5 Nm on axes 1–3 and 1 Nm on 4–6, motor σ 10 and 2 Nm
    let qv = [
        25.0, 25.0, 25.0, 1.0, 1.0, 1.0, 100.0, 100.0, 100.0, 4.0, 4.0, 4.0,
    ];
    assert_eq!(n.qv.diagonal().as_slice(), &qv);
    // encoders (1e-6 rad)², accelerometer (0.05 m/s²)², gyro (1e-3 rad/s)²
    let r_diag = n.r.diagonal();
    assert!(r_diag.as_slice()[..6].iter().all(|&v| v == 1e-12));
    assert!(r_diag.as_slice()[6..9]
        .iter()
        .all(|&v| (v - 2.5e-3).abs() < 1e-18));
    assert!(r_diag.as_slice()[9..]
        .iter()
        .all(|&v| (v - 1e-6).abs() < 1e-21));
}

#[test]
fn a_sample_time_that_overflows_the_noise_is_an_error() {
    // ts = 4e16 s: B Qv Bᵀ of one RK4 step was infinite and returned as the default Q
    for robot in [Robot::two_axis_nominal(), Robot::six_axis()] {
        let e = DefaultNoise::for_robot(&robot, 3.8e16).unwrap_err();
        assert!(e.to_string().contains("Q = B Qv Bᵀ"), "{e}");
    }
}
