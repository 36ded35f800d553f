//! How the time per sample (measurement update + time update) grows with the robot, in
//! one criterion run so that the ratios mean something on a shared machine:
//!
//! - `two-axis`: the nominal two-axis robot (closed-form model, 8 states), the filters
//!   of `benches/filters.rs`;
//! - `two-axis-urdf`: the same robot as a URDF chain evaluated by the RNEA;
//! - `six-axis`: the embedded six-axis default of MODEL6.md with its IMU (accelerometer
//!   and gyro; 24 states, 12 measurements), evaluated by the RNEA.
//!
//! Each gets the EKF-RK4 with B(x) torque noise (4.2) and the UKF-RK4 with additive Q
//! (the six-axis UKF also on a worker of a two-thread rayon pool, which splits its
//! sigma points);
//! the `model/` group times the six-axis model evaluations a filter step is made of.
//! Workspaces are made outside the timed loop.
//!
//! ```text
//! cargo bench --bench filters_scaling
//! ```
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use cycle::cycle;
use ekf::{EkfSettings, Estimator, Gaussian};
use filter_set::{FilterSet, Noise};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::{Duration, Instant};

#[path = "common/cycle.rs"]
mod cycle;
#[path = "../tests/common/filter_set.rs"]
mod filter_set;
#[path = "common/model.rs"]
mod model;

fn set_filters(c: &mut Criterion, name: &str, set: &FilterSet) {
    let (x0, u, z) = (&set.x0, &set.u, &set.z);
    let e = set.ekf(Scheme::Rk4, Noise::Input, EkfSettings::default());
    cycle(c, &format!("ekf-rk4-bx/{name}"), &e, x0, u, z);
    let k = set.ukf(Scheme::Rk4, Noise::Additive);
    cycle(c, &format!("ukf-rk4/{name}"), &k, x0, u, z);
}

/// A moving operating point of `robot` (every term of the dynamics exercised).
fn moving(robot: Robot, qa: &[f64]) -> FilterSet {
    FilterSet::with_default_noise(robot, qa, 0.3)
}

fn model_evaluations(c: &mut Criterion, set: &FilterSet) {
    let robot = &set.robot;
    let (nx, nw) = (robot.n_state(), robot.n_disturbance());
    let (x, u) = (&set.x0, &set.u);
    let mut g = c.benchmark_group("model/six-axis");
    model::continuous_evaluations(&mut g, robot, x, u);
    let (mut fx, mut fw) = (DMatrix::zeros(nx, nx), DMatrix::zeros(nx, nw));
    let model = DiscreteRobot::new(
        robot.clone(),
        Discretization::new(Scheme::Rk4, filter_set::TS, 1).unwrap(),
    )
    .unwrap();
    let mut dd = model.new_data();
    let mut x_next = vec![0.0; nx];
    g.bench_function("rk4-step+jacobians", |b| {
        b.iter(|| {
            model
                .step_jacobians(
                    &mut dd,
                    black_box(x),
                    black_box(u),
                    None,
                    &mut x_next,
                    &mut fx,
                    Some(&mut fw),
                )
                .unwrap();
            black_box((&x_next, &fx, &fw));
        })
    });
    g.finish();
}

fn scaling(c: &mut Criterion) {
    set_filters(c, "two-axis", &FilterSet::new(0.5));
    set_filters(
        c,
        "two-axis-urdf",
        &moving(Robot::two_axis_from_urdf().unwrap(), &[0.3, -0.2]),
    );
    let six = moving(
        Robot::six_axis(),
        &flexrobot::sim::SpatialJointPath::ELBOW_UP_GUESS,
    );
    set_filters(c, "six-axis", &six);
    // the same UKF with its loop on a worker of a two-thread pool, where its sigma points
    // split over both threads (flexrobot::parallel)
    let k = six.ukf(Scheme::Rk4, Noise::Additive);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let nx = six.robot.n_state();
    let mut g = Gaussian::new(&six.x0, DMatrix::identity(nx, nx) * 1e-8).unwrap();
    let mut ws = k.new_workspace();
    c.bench_function("ukf-rk4/six-axis-on-2-threads", |b| {
        // one entry into the pool per batch of iterations, timed inside it
        b.iter_custom(|iters| {
            pool.install(|| {
                let t = Instant::now();
                for _ in 0..iters {
                    k.update(&mut g, &mut ws, black_box(&six.z), black_box(&six.u))
                        .unwrap();
                    k.predict(&mut g, &mut ws, black_box(&six.u)).unwrap();
                    g.x.as_mut_slice().copy_from_slice(&six.x0);
                }
                t.elapsed()
            })
        })
    });
    model_evaluations(c, &six);
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(20);
    targets = scaling
}
criterion_main!(benches);
