//! Cost of the model evaluations an EKF makes per sample, for the nominal two-axis robot:
//! the continuous $f$ with and without its Jacobians, the measurement $h$ with $H$, and
//! one discrete sample $F$ (with $\partial F/\partial x$, and with $B = \partial F/\partial w$)
//! for Euler × 1, 4 and RK4 × 1, 4 at $T_s$ = 0.25, 0.5, 1, 2 ms.
//!
//! Inputs are seeded (a state near the static equilibrium at the first path corner with
//! random joint velocities and deflection rates), models and workspaces are built
//! outside the timed loop, and nothing allocates inside it. $w$ = `None`, as in a filter's
//! time update. Short warm-up and measurement times keep the whole run near a minute:
//!
//! ```text
//! cargo bench --bench discretisation            # all
//! cargo bench --bench discretisation -- step/   # one group
//! ```
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_main, BenchmarkId, Criterion};
use flexrobot::study::reference_pose;
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;
use std::time::Duration;

#[path = "common/model.rs"]
mod model;

const TS: [f64; 4] = [0.25e-3, 0.5e-3, 1e-3, 2e-3];
const VARIANTS: [(Scheme, usize, &str); 4] = [
    (Scheme::Euler, 1, "Euler×1"),
    (Scheme::Euler, 4, "Euler×4"),
    (Scheme::Rk4, 1, "RK4×1"),
    (Scheme::Rk4, 4, "RK4×4"),
];

/// The static equilibrium at the reference pose, its holding torque, and seeded random
/// joint velocities (±0.5 rad/s) and deflection rates (±0.05 rad/s).
fn seeded_state(robot: &Robot) -> (Vec<f64>, Vec<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(2024);
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; robot.n_state()], vec![0.0; robot.n_input()]);
    robot
        .static_equilibrium(&mut d, &reference_pose(), &mut x, &mut u)
        .unwrap();
    let n = robot.n_joints();
    for i in 0..n {
        let v = rng.random_range(-0.5..0.5);
        let e = rng.random_range(-0.05..0.05);
        x[2 * n + i] = v + 0.5 * e;
        x[3 * n + i] = v - 0.5 * e;
    }
    (x, u)
}

fn continuous(c: &mut Criterion) {
    let robot = Robot::two_axis_nominal();
    let (x, u) = seeded_state(&robot);
    let mut g = c.benchmark_group("continuous");
    model::continuous_evaluations(&mut g, &robot, &x, &u);
    g.finish();
}

fn discrete(c: &mut Criterion) {
    let robot = Robot::two_axis_nominal();
    let (x, u) = seeded_state(&robot);
    let (nx, nw) = (robot.n_state(), robot.n_disturbance());
    let mut x_next = vec![0.0; nx];
    let mut fx = DMatrix::zeros(nx, nx);
    let mut fw = DMatrix::zeros(nx, nw);

    for (group, jac, with_fw) in [
        ("step", false, false),
        ("step_jacobians", true, false),
        ("step_jacobians_fw", true, true),
    ] {
        let mut g = c.benchmark_group(group);
        for (scheme, n, name) in VARIANTS {
            for ts in TS {
                let model =
                    DiscreteRobot::new(robot.clone(), Discretization::new(scheme, ts, n).unwrap())
                        .unwrap();
                let mut d = model.new_data();
                let id = BenchmarkId::new(name, format!("{}ms", ts * 1e3));
                g.bench_function(id, |b| {
                    b.iter(|| {
                        if jac {
                            model
                                .step_jacobians(
                                    &mut d,
                                    black_box(&x),
                                    black_box(&u),
                                    None,
                                    &mut x_next,
                                    &mut fx,
                                    if with_fw { Some(&mut fw) } else { None },
                                )
                                .unwrap();
                            black_box((&fx, &fw));
                        } else {
                            model
                                .step(&mut d, black_box(&x), black_box(&u), None, &mut x_next)
                                .unwrap();
                        }
                        black_box(&x_next);
                    })
                });
            }
        }
        g.finish();
    }
}

fn config() -> Criterion {
    Criterion::default()
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_millis(800))
        .sample_size(30)
}

mod group {
    // a private module: the macro's `pub fn benches` needs no docs here
    criterion::criterion_group! {
        name = benches;
        config = super::config();
        targets = super::continuous, super::discrete
    }
}
criterion_main!(group::benches);
