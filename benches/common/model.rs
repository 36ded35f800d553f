//! The continuous model evaluations an EKF makes per sample — f, f with its Jacobians,
//! h with H — timed in one criterion group, shared by the benches by `#[path]` (as
//! `cycle.rs` is). Workspaces are made outside the timed loop; nothing allocates inside.

use criterion::{measurement::WallTime, BenchmarkGroup};
use flexrobot::Robot;
use nalgebra::DMatrix;
use std::hint::black_box;

/// Add "f", "f+jacobians" and "h+H" of `robot` at `(x, u)` to the group `g`.
pub fn continuous_evaluations(
    g: &mut BenchmarkGroup<'_, WallTime>, robot: &Robot, x: &[f64], u: &[f64],
) {
    let (nx, nw, nz) = (
        robot.n_state(),
        robot.n_disturbance(),
        robot.n_measurement(),
    );
    let mut d = robot.new_data();
    let (mut xdot, mut z) = (vec![0.0; nx], vec![0.0; nz]);
    let (mut fx, mut fw, mut hx) = (
        DMatrix::zeros(nx, nx),
        DMatrix::zeros(nx, nw),
        DMatrix::zeros(nz, nx),
    );
    g.bench_function("f", |b| {
        b.iter(|| {
            robot
                .dynamics(&mut d, black_box(x), black_box(u), None, &mut xdot)
                .unwrap();
            black_box(&xdot);
        })
    });
    g.bench_function("f+jacobians", |b| {
        b.iter(|| {
            robot
                .dynamics_jacobians(
                    &mut d,
                    black_box(x),
                    black_box(u),
                    None,
                    &mut xdot,
                    &mut fx,
                    Some(&mut fw),
                )
                .unwrap();
            black_box((&xdot, &fx, &fw));
        })
    });
    g.bench_function("h+H", |b| {
        b.iter(|| {
            robot
                .measurement_jacobian(&mut d, black_box(x), black_box(u), &mut z, &mut hx)
                .unwrap();
            black_box((&z, &hx));
        })
    });
}
