//! On the robot (sim1: the filter's model is the truth) the time-varying ALS, started
//! from 10× the default covariances, recovers the simulator's noise levels from the
//! innovations alone; the robot-level call is the generic one with the robot's default
//! guess ([`DefaultNoise::for_robot`]) and prior ([`PriorSettings`]).
//!
//! Tolerances (those of the Python package's test of `flexrobot.als`): $R$ is what the
//! innovations determine best, to 15 %; the motor-side torque variance to 60 %; the
//! arm-side torques of this path are weakly excited (the smallest singular values of
//! the scaled problem belong to them) and are only checked to be positive and finite.

use flexrobot::estimation::{DefaultNoise, PriorSettings};
use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::{DiscreteRobot, Discretization, Scheme};
use tuner::tuning::als::{als_time_varying, als_time_varying_robot, AlsTimeVaryingSettings};

#[test]
fn sim1_noise_is_recovered_from_the_innovations() {
    let sc = Scenario::sim1();
    let ds = simulate(&sc, &Trajectory::reference_path(sc.ts).unwrap(), 6).unwrap();
    let robot = &sc.nominal;
    let disc = Discretization::new(Scheme::Rk4, sc.ts, 1).unwrap();
    let settings = AlsTimeVaryingSettings::default();
    let t0 = std::time::Instant::now();
    let est = als_time_varying_robot(robot, disc, &ds.u.data, &ds.z.data, &settings).unwrap();
    let wall = t0.elapsed().as_secs_f64();

    // the same call spelled out with the defaults of flexrobot::estimation
    let noise = DefaultNoise::for_robot(robot, disc.ts).unwrap();
    let prior = PriorSettings::default()
        .prior(robot, &ds.z.data, 0)
        .unwrap();
    let sys = DiscreteRobot::new(robot.clone(), disc).unwrap();
    let generic = als_time_varying(
        &sys, robot, &ds.u.data, &ds.z.data, &prior, &noise.qv, &noise.r, &settings,
    )
    .unwrap();
    assert_eq!(generic, est);

    let (n, lv) = (robot.n_joints(), &sc.noise);
    let r_true: Vec<f64> = (0..robot.n_measurement())
        .map(|i| lv.measurement_sigma(robot, i).powi(2))
        .collect();
    let qv_true: Vec<f64> = (0..2 * n)
        .map(|i| lv.disturbance_sigma(n, i).powi(2))
        .collect();
    println!(
        "{} samples ({} products), {wall:.2} s",
        ds.len(),
        est.samples
    );
    for i in 0..robot.n_measurement() {
        let (got, want) = (est.r[(i, i)], r_true[i]);
        println!(
            "R{i}{i}: ALS {got:.4e}, true {want:.4e} ({:+.1} %)",
            100.0 * (got / want - 1.0)
        );
        assert!((got / want - 1.0).abs() <= 0.15);
    }
    for i in 0..2 * n {
        let (got, want) = (est.qv[(i, i)], qv_true[i]);
        println!(
            "Qv{i}{i}: ALS {got:.3}, true {want:.3} ({:+.1} %)",
            100.0 * (got / want - 1.0)
        );
        assert!(got.is_finite() && got >= 0.0);
        if i >= n {
            assert!((got / want - 1.0).abs() <= 0.6);
        }
    }
    println!("singular values {:?}", est.singular_values);
}
