//! How the time per sample (measurement update + time update) grows with the robot:
//! the EKF-RK4 with B(x) noise and the UKF-RK4 (additive Q) on the two-axis robot as a
//! URDF chain (8 states) and on a six-axis KR 210-like chain (24 states,
//! `tests/data/kr210_like.*`), both evaluated by the RNEA. Workspaces are made outside
//! the timed loop.
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use cycle::cycle;
use ekf::{Ekf, EkfSettings, ProcessNoise, Ukf, UkfSettings};
use flexrobot::estimation::DefaultNoise;
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use std::time::Duration;

#[path = "common/cycle.rs"]
mod cycle;

fn robot_filters(c: &mut Criterion, name: &str, robot: Robot) {
    let n = robot.n_joints();
    let mut d = robot.new_data();
    let (mut x0, mut u) = (vec![0.0; 4 * n], vec![0.0; n]);
    let qa: Vec<f64> = (0..n).map(|i| 0.2 - 0.1 * i as f64).collect();
    robot
        .static_equilibrium(&mut d, &qa, &mut x0, &mut u)
        .unwrap();
    for i in 0..n {
        x0[2 * n + i] = 0.3; // moving, so every term of the dynamics is exercised
        x0[3 * n + i] = 0.3;
    }
    let mut z = vec![0.0; robot.n_measurement()];
    robot.measurement(&mut d, &x0, &u, &mut z).unwrap();
    let ts = 0.5e-3;
    let noise = DefaultNoise::for_robot(&robot, ts).unwrap();
    let sys = DiscreteRobot::new(
        robot.clone(),
        Discretization::new(Scheme::Rk4, ts, 1).unwrap(),
    )
    .unwrap();
    let e = Ekf::new(
        sys.clone(),
        robot.clone(),
        ProcessNoise::Input(noise.qv.clone()),
        noise.r.clone(),
        EkfSettings::default(),
    )
    .unwrap();
    cycle(c, &format!("ekf-rk4-bx/{name}"), &e, &x0, &u, &z);
    let k = Ukf::new(
        sys,
        robot.clone(),
        ProcessNoise::Additive(noise.q.clone()),
        noise.r.clone(),
        UkfSettings::default(),
    )
    .unwrap();
    cycle(c, &format!("ukf-rk4/{name}"), &k, &x0, &u, &z);
}

fn scaling(c: &mut Criterion) {
    robot_filters(c, "two-axis-urdf", Robot::two_axis_from_urdf().unwrap());
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");
    let six = Robot::from_urdf(
        format!("{dir}/kr210_like.urdf"),
        format!("{dir}/kr210_like.flex.toml"),
    )
    .unwrap();
    robot_filters(c, "six-axis-urdf", six);
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(20);
    targets = scaling
}
criterion_main!(benches);
