//! Time per sample (measurement update + time update) of the estimators on the
//! two-axis robot at Ts = 0.5 ms: EKF with Euler and RK4, additive and B(x) noise, UKF
//! and augmented UKF. Workspaces are made outside the timed loop.
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use ekf::{EkfSettings, Estimator, Gaussian};
use filter_set::{FilterSet, Noise};
use flexrobot::Scheme;
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::Duration;

// the filters the real-time test checks for allocations are the ones timed here
#[path = "../tests/common/filter_set.rs"]
mod filter_set;

fn cycle<E: Estimator>(c: &mut Criterion, name: &str, est: &E, set: &FilterSet) {
    let (x0, u, z) = (&set.x0, &set.u, &set.z);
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
    let set = FilterSet::new(0.5);
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let name = format!("{scheme:?}").to_lowercase();
        for joseph in [false, true] {
            let e = set.ekf(scheme, Noise::Additive, EkfSettings { joseph });
            let form = if joseph { "joseph" } else { "standard" };
            cycle(c, &format!("ekf-{name}/additive/{form}"), &e, &set);
        }
        let e = set.ekf(scheme, Noise::Input, EkfSettings::default());
        cycle(c, &format!("ekf-{name}/bx/joseph"), &e, &set);
        let k = set.ukf(scheme, Noise::Additive);
        cycle(c, &format!("ukf-{name}/additive"), &k, &set);
        let k = set.ukf(scheme, Noise::Input);
        cycle(c, &format!("ukf-{name}/augmented"), &k, &set);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(30);
    targets = filters
}
criterion_main!(benches);
