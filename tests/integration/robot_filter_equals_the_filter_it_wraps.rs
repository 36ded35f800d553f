//! `RobotFilter` (the EKF or UKF on a robot, chosen at run time, with or without bias
//! states) gives bit for bit what the filter it wraps gives when built by hand from the
//! `ekf` crate, extends the process noise over the bias states by the random walk, and
//! refuses covariances of the wrong size by name.

use ekf::bias::{BiasMeasurement, BiasSystem};
use ekf::{
    Ekf, EkfSettings, Estimator, Gaussian, LinearizedMeasurementModel, LinearizedSystemModel,
    ProcessNoise, Ukf, UkfSettings,
};
use flexrobot::estimation::{
    BiasWalk, DefaultNoise, FilterKind, NoiseForm, RobotFilter, RobotFilterSettings,
};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;

const TS: f64 = 0.5e-3;

fn at_rest(robot: &Robot) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let mut d = robot.new_data();
    let (mut x, mut u, mut z) = (vec![0.0; 8], vec![0.0; 2], vec![0.0; 4]);
    robot
        .static_equilibrium(&mut d, &[0.3, -0.2], &mut x, &mut u)
        .unwrap();
    x[4] = 0.2; // moving
    robot.measurement(&mut d, &x, &u, &mut z).unwrap();
    (x, u, z)
}

/// 50 update + predict cycles; the final mean and covariance.
fn steps<E: Estimator>(f: &E, x0: &[f64], u: &[f64], z: &[f64]) -> Gaussian {
    let n = f.nx();
    let mut x = x0.to_vec();
    x.resize(n, 0.0);
    let mut g = Gaussian::new(&x, DMatrix::identity(n, n) * 1e-8).unwrap();
    let mut ws = f.new_workspace();
    for _ in 0..50 {
        f.update(&mut g, &mut ws, z, u).unwrap();
        f.predict(&mut g, &mut ws, u).unwrap();
    }
    g
}

/// [`steps`] of the filter `kind` names, built by hand from the `ekf` crate with input
/// noise `qv`.
fn by_hand<S: LinearizedSystemModel, M: LinearizedMeasurementModel>(
    kind: FilterKind, sys: S, meas: M, qv: DMatrix<f64>, r: DMatrix<f64>,
    (x0, u, z): (&[f64], &[f64], &[f64]),
) -> Gaussian {
    let noise = ProcessNoise::Input(qv);
    match kind {
        FilterKind::Ekf { joseph } => steps(
            &Ekf::new(sys, meas, noise, r, EkfSettings { joseph }).unwrap(),
            x0,
            u,
            z,
        ),
        FilterKind::Ukf(settings) => {
            steps(&Ukf::new(sys, meas, noise, r, settings).unwrap(), x0, u, z)
        }
    }
}

#[test]
fn each_kind_equals_the_hand_built_filter() {
    let robot = Robot::two_axis_nominal();
    let (x0, u, z) = at_rest(&robot);
    let disc = Discretization::new(Scheme::Rk4, TS, 1).unwrap();
    let noise = DefaultNoise::for_robot(&robot, TS).unwrap();
    let sys = DiscreteRobot::new(robot.clone(), disc).unwrap();
    let walk = 1e-10;
    let settings = |kind, bias: bool| RobotFilterSettings {
        kind,
        discretization: disc,
        noise: NoiseForm::Torque(noise.qv.clone()),
        r: noise.r.clone(),
        bias_walk: bias.then_some(BiasWalk::same(walk)),
        estimate: None,
    };
    let mut qv_b = DMatrix::zeros(6, 6);
    qv_b.view_mut((0, 0), (4, 4)).copy_from(&noise.qv);
    qv_b[(4, 4)] = walk;
    qv_b[(5, 5)] = walk;
    let bias_models = || {
        (
            BiasSystem::new(sys.clone(), 2),
            BiasMeasurement::new(robot.clone(), vec![2, 3]).unwrap(),
        )
    };
    let ekf = FilterKind::Ekf { joseph: true };
    let ukf = FilterKind::Ukf(UkfSettings::default());
    for (i, (kind, bias)) in [(ekf, false), (ekf, true), (ukf, false), (ukf, true)]
        .into_iter()
        .enumerate()
    {
        let a = steps(
            &RobotFilter::new(&robot, settings(kind, bias)).unwrap(),
            &x0,
            &u,
            &z,
        );
        let b = if bias {
            let (s, m) = bias_models();
            by_hand(kind, s, m, qv_b.clone(), noise.r.clone(), (&x0, &u, &z))
        } else {
            let (s, m) = (sys.clone(), robot.clone());
            by_hand(kind, s, m, noise.qv.clone(), noise.r.clone(), (&x0, &u, &z))
        };
        assert_eq!(a.x, b.x, "case {i}: means differ");
        assert_eq!(a.p, b.p, "case {i}: covariances differ");
    }
    // the bias states' variance grows by exactly the walk per predict, as nothing
    // observes them apart from the accelerometer rows
    let f = RobotFilter::new(&robot, settings(ekf, true)).unwrap();
    assert_eq!((f.nx(), f.n_bias()), (10, 2));
    let mut g = Gaussian::new(
        &[x0.clone(), vec![0.0, 0.0]].concat(),
        DMatrix::identity(10, 10) * 1e-8,
    )
    .unwrap();
    let mut ws = f.new_workspace();
    let before = g.p[(8, 8)];
    f.predict(&mut g, &mut ws, &u).unwrap();
    assert!((g.p[(8, 8)] - (before + walk)).abs() <= 1e-12 * before);
}

#[test]
fn covariances_of_the_wrong_size_are_named() {
    let robot = Robot::two_axis_nominal();
    let noise = DefaultNoise::for_robot(&robot, TS).unwrap();
    for (noise_form, name) in [
        (NoiseForm::Torque(DMatrix::identity(4, 3)), "Qv"),
        (NoiseForm::Additive(DMatrix::identity(4, 4)), "Q"),
    ] {
        let e = RobotFilter::new(
            &robot,
            RobotFilterSettings {
                kind: FilterKind::Ekf { joseph: true },
                discretization: Discretization::new(Scheme::Euler, TS, 1).unwrap(),
                noise: noise_form,
                r: noise.r.clone(),
                bias_walk: Some(BiasWalk::same(1e-10)),
                estimate: None,
            },
        )
        .unwrap_err();
        assert!(matches!(e, ekf::Error::DimensionMismatch { .. }), "{e}");
        assert!(e.to_string().starts_with(name), "{e}");
    }
    let euler = Discretization::new(Scheme::Euler, TS, 1).unwrap();
    let e = RobotFilter::new(
        &robot,
        RobotFilterSettings {
            bias_walk: Some(BiasWalk {
                accelerometer: 1e-10,
                gyro: -1.0,
            }),
            ..RobotFilterSettings::untuned(&robot, FilterKind::Ekf { joseph: true }, euler).unwrap()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("bias_walk (gyro)"), "{e}");
}

#[test]
fn accelerometer_and_gyro_bias_states_walk_at_their_own_rates() {
    // the six-axis default with its IMU: 24 states, then 3 accelerometer and 3 gyro biases
    let robot = Robot::six_axis();
    let walk = BiasWalk {
        accelerometer: 1e-8,
        gyro: 1e-12,
    };
    let rk4 = Discretization::new(Scheme::Rk4, TS, 1).unwrap();
    let f = RobotFilter::new(
        &robot,
        RobotFilterSettings {
            bias_walk: Some(walk),
            ..RobotFilterSettings::untuned(&robot, FilterKind::Ekf { joseph: true }, rk4).unwrap()
        },
    )
    .unwrap();
    assert_eq!((f.nx(), f.n_bias()), (30, 6));
    let mut d = robot.new_data();
    let qa = flexrobot::sim::SpatialJointPath::ELBOW_UP_GUESS;
    let (mut x, mut u) = (vec![0.0; 24], vec![0.0; 6]);
    robot
        .static_equilibrium(&mut d, &qa, &mut x, &mut u)
        .unwrap();
    x.resize(30, 0.0);
    let mut g = Gaussian::new(&x, DMatrix::identity(30, 30) * 1e-6).unwrap();
    let mut ws = f.new_workspace();
    f.predict(&mut g, &mut ws, &u).unwrap();
    // nothing in the time update couples a bias to the rest: its variance grows by its walk
    for i in 24..30 {
        let expect = 1e-6
            + if i < 27 {
                walk.accelerometer
            } else {
                walk.gyro
            };
        assert!(
            (g.p[(i, i)] - expect).abs() <= 1e-15,
            "bias state {i}: {} vs {expect}",
            g.p[(i, i)]
        );
    }
}
