//! Time per sample (measurement update + time update) of the estimators on the
//! two-axis robot at Ts = 0.5 ms: EKF with Euler and RK4, additive and B(x) noise, UKF
//! and augmented UKF. Workspaces are made outside the timed loop.
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise, Ukf, UkfSettings};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;
use std::time::Duration;

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

fn cycle<E: Estimator>(c: &mut Criterion, name: &str, est: &E, x0: &[f64], u: &[f64], z: &[f64]) {
    let nx = est.nx();
    let mut g = Gaussian::new(x0, DMatrix::identity(nx, nx) * 1e-8).unwrap();
    let mut ws = est.new_workspace();
    c.bench_function(name, |b| {
        b.iter(|| {
            est.update(&mut g, &mut ws, black_box(z), black_box(u))
                .unwrap();
            est.predict(&mut g, &mut ws, black_box(u)).unwrap();
            // stay near the operating point so every iteration does the same work
            g.x.as_mut_slice().copy_from_slice(x0);
        })
    });
}

fn filters(c: &mut Criterion) {
    let robot = Robot::two_axis_nominal();
    let mut d = robot.new_data();
    let (mut x0, mut u) = (vec![0.0; 8], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut d, &[0.3, -0.2], &mut x0, &mut u)
        .unwrap();
    x0[4] = 0.5;
    x0[6] = 0.5;
    let mut z = vec![0.0; 4];
    robot.measurement(&mut d, &x0, &u, &mut z).unwrap();
    let r = diag(&[1e-12, 1e-12, 2.5e-3, 2.5e-3]);
    let qv = diag(&[4.0, 4.0, 25.0, 25.0]);
    let q = diag(&[1e-14, 1e-14, 1e-14, 1e-14, 1e-8, 1e-8, 1e-8, 1e-8]);
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let sys = DiscreteRobot::new(
            robot.clone(),
            Discretization::new(scheme, 0.5e-3, 1).unwrap(),
        )
        .unwrap();
        let meas = robot.clone();
        let name = format!("{scheme:?}").to_lowercase();
        for joseph in [false, true] {
            let e = Ekf::new(
                sys.clone(),
                meas.clone(),
                ProcessNoise::Additive(q.clone()),
                r.clone(),
                EkfSettings { joseph },
            )
            .unwrap();
            let form = if joseph { "joseph" } else { "standard" };
            cycle(c, &format!("ekf-{name}/additive/{form}"), &e, &x0, &u, &z);
        }
        let e = Ekf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(qv.clone()),
            r.clone(),
            EkfSettings::default(),
        )
        .unwrap();
        cycle(c, &format!("ekf-{name}/bx/joseph"), &e, &x0, &u, &z);
        let k = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Additive(q.clone()),
            r.clone(),
            UkfSettings::default(),
        )
        .unwrap();
        cycle(c, &format!("ukf-{name}/additive"), &k, &x0, &u, &z);
        let k = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(qv.clone()),
            r.clone(),
            UkfSettings::default(),
        )
        .unwrap();
        cycle(c, &format!("ukf-{name}/augmented"), &k, &x0, &u, &z);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(30);
    targets = filters
}
criterion_main!(benches);
