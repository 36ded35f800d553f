//! Over runs against their own model (`flexrobot::estimation::soak`), the filters'
//! covariances stay finite, symmetric and positive definite at every step, and their
//! NEES stays χ²(n_x) on average: the long-run mean within 10 % of n_x, no window of
//! 1000 steps outside [n_x/2, 2 n_x], the two halves of the run alike (no drift). This
//! test binary (opt-level 1) runs 2·10⁴ steps of each two-axis filter and 4000 of the
//! six-axis EKF (its UKF takes 7 ms a step here); the long ones — 10⁶ steps
//! in CI — run on the release build through Python (`python/tests/test_long_runs.py`),
//! and `cargo run --release --example long_run` runs 10⁷.

use crate::common::filter_set::robot_filter;
use ekf::UkfSettings;
use flexrobot::estimation::{soak, FilterKind, RobotFilter, SoakSettings};
use flexrobot::Robot;

fn filter(robot: &Robot, kind: FilterKind) -> RobotFilter {
    robot_filter(robot, kind, false, None)
}

fn check(name: &str, f: &RobotFilter, steps: usize, window: usize) {
    let r = soak(
        f,
        &SoakSettings {
            steps,
            window,
            seed: 7,
        },
    )
    .unwrap();
    println!("{name}: {r:?}");
    assert_eq!(r.failure, None, "{name}: the covariance stayed sound");
    assert_eq!(r.steps, steps);
    assert!(
        r.max_asymmetry <= 1e-9,
        "{name}: asymmetry {}",
        r.max_asymmetry
    );
    let n = r.dof as f64;
    assert!(
        (r.nees_mean / n - 1.0).abs() < 0.1,
        "{name}: mean NEES {} for {} states",
        r.nees_mean,
        r.dof
    );
    assert!(
        r.window_range.0 > 0.5 * n && r.window_range.1 < 2.0 * n,
        "{name}: windows {:?}",
        r.window_range
    );
    let (a, b) = r.nees_halves;
    assert!((a / b - 1.0).abs() < 0.1, "{name}: halves {a} and {b}");
}

#[test]
fn two_axis_filters_stay_sound_and_consistent() {
    let robot = Robot::two_axis_nominal();
    check(
        "two-axis EKF-RK4 B(x)",
        &filter(&robot, FilterKind::Ekf { joseph: true }),
        20_000,
        1000,
    );
    check(
        "two-axis UKF-RK4",
        &filter(&robot, FilterKind::Ukf(UkfSettings::default())),
        20_000,
        1000,
    );
}

#[test]
fn the_six_axis_ekf_stays_sound_and_consistent() {
    let six = Robot::six_axis();
    check(
        "six-axis EKF-RK4 B(x)",
        &filter(&six, FilterKind::Ekf { joseph: true }),
        4_000,
        250,
    );
}
