//! Time per sample (measurement update + time update) of the estimators on the
//! two-axis robot at Ts = 0.5 ms: EKF with Euler and RK4, additive and B(x) noise, UKF
//! and augmented UKF; and the joint state and parameter EKF/UKF (RK4, B(x)) estimating
//! both joints' viscous friction, or every joint quantity of both joints (12
//! parameters). Workspaces are made outside the timed loop.
#![allow(missing_docs)] // criterion_group! makes an undocumented pub fn

use criterion::{criterion_group, criterion_main, Criterion};
use cycle::cycle;
use ekf::{EkfSettings, Estimator};
use filter_set::{FilterSet, Noise};
use flexrobot::Scheme;
use std::time::Duration;

// the filters the real-time test checks for allocations are the ones timed here
#[path = "common/cycle.rs"]
mod cycle;
#[path = "../tests/common/filter_set.rs"]
mod filter_set;

/// [`cycle`] at the set's operating point.
fn on_set<E: Estimator>(c: &mut Criterion, name: &str, est: &E, set: &FilterSet) {
    cycle(c, name, est, &set.x0, &set.u, &set.z);
}

fn filters(c: &mut Criterion) {
    let set = FilterSet::new(0.5);
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let name = format!("{scheme:?}").to_lowercase();
        for joseph in [false, true] {
            let e = set.ekf(scheme, Noise::Additive, EkfSettings { joseph });
            let form = if joseph { "joseph" } else { "standard" };
            on_set(c, &format!("ekf-{name}/additive/{form}"), &e, &set);
        }
        let e = set.ekf(scheme, Noise::Input, EkfSettings::default());
        on_set(c, &format!("ekf-{name}/bx/joseph"), &e, &set);
        let k = set.ukf(scheme, Noise::Additive);
        on_set(c, &format!("ukf-{name}/additive"), &k, &set);
        let k = set.ukf(scheme, Noise::Input);
        on_set(c, &format!("ukf-{name}/augmented"), &k, &set);
    }
    joint_parameter_filters(c, &set);
}

/// The joint state and parameter filters of `Filter(estimate=…)`, against which the
/// plain EKF-RK4 B(x) above is the baseline.
fn joint_parameter_filters(c: &mut Criterion, set: &FilterSet) {
    use flexrobot::estimation::{FilterKind, ParameterWalk, RobotFilter, RobotFilterSettings};
    use flexrobot::{Discretization, PhysicalParameter};
    let robot = &set.robot;
    let rk4 = Discretization::new(Scheme::Rk4, 5e-4, 1).unwrap();
    for (label, names) in [("fv", "fv"), ("all12", "k1,k3,d,fv,fc,jm")] {
        let names: Vec<&str> = names.split(',').collect();
        let params = PhysicalParameter::parse_all(robot, &names).unwrap();
        for (kind, k) in [
            ("ekf", FilterKind::Ekf { joseph: true }),
            ("ukf", FilterKind::Ukf(ekf::UkfSettings::default())),
        ] {
            let f = RobotFilter::new(
                robot,
                RobotFilterSettings {
                    estimate: Some(ParameterWalk::relative(params.clone(), 0.05, 0.2, 5e-4)),
                    ..RobotFilterSettings::untuned(robot, k, rk4).unwrap()
                },
            )
            .unwrap();
            let mut x0 = set.x0.clone();
            x0.extend(params.iter().map(|p| p.value(robot).unwrap().ln()));
            cycle(
                c,
                &format!("{kind}-rk4/bx/estimate-{label}"),
                &f,
                &x0,
                &set.u,
                &set.z,
            );
        }
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2)).sample_size(30);
    targets = filters
}
criterion_main!(benches);
