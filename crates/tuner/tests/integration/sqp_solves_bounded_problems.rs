//! The SQP finds known optima of bounded problems: inside the box and on its boundary.

use tuner::optim::sqp::{minimize_local, FiniteDifference, SqpSettings};
use tuner::optim::{Bounds, StopReason};

fn rosenbrock(x: &[f64]) -> f64 {
    (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
}

#[test]
fn shifted_quadratic_with_one_coordinate_on_the_bound() {
    // optimum (3, -0.5, 0.2) unconstrained; the box cuts x0 at 1
    let f = |x: &[f64]| {
        (x[0] - 3.0).powi(2)
            + 2.0 * (x[1] + 0.5).powi(2)
            + 0.5 * (x[2] - 0.2).powi(2)
            + 0.3 * (x[1] + 0.5) * (x[2] - 0.2)
    };
    let b = Bounds::uniform(3, -1.0, 1.0).unwrap();
    let r = minimize_local(
        &f,
        &b,
        &[-0.9, 0.9, 0.9],
        &SqpSettings::default(),
        None,
        None,
    )
    .unwrap();
    assert!(r.stop.converged(), "{:?}", r.stop);
    assert!((r.x[0] - 1.0).abs() < 1e-8, "{:?}", r.x);
    assert!(
        (r.x[1] + 0.5).abs() < 1e-4 && (r.x[2] - 0.2).abs() < 1e-4,
        "{:?}",
        r.x
    );
    assert!(r.iterations < 30);
}

#[test]
fn rosenbrock_inside_the_box() {
    let b = Bounds::uniform(2, -2.0, 2.0).unwrap();
    let s = SqpSettings {
        max_iter: 300,
        max_evals: 5000,
        grad_tol: 1e-8,
        ..Default::default()
    };
    let r = minimize_local(&rosenbrock, &b, &[-1.2, 1.0], &s, None, None).unwrap();
    assert!(
        (r.x[0] - 1.0).abs() < 1e-3 && (r.x[1] - 1.0).abs() < 2e-3,
        "{:?} {:?}",
        r.x,
        r.stop
    );
    assert!(r.f < 1e-6);
    // the history never increases (Armijo)
    assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
}

#[test]
fn rosenbrock_cut_by_the_box_has_its_optimum_on_the_bound() {
    // x0 <= 0.5: min at (0.5, 0.25), f = 0.25
    let b = Bounds::new(vec![-2.0, -2.0], vec![0.5, 2.0]).unwrap();
    let s = SqpSettings {
        max_iter: 300,
        max_evals: 5000,
        fd: FiniteDifference::Forward,
        fd_step: 1e-7,
        ..Default::default()
    };
    let r = minimize_local(&rosenbrock, &b, &[-1.2, 1.0], &s, None, None).unwrap();
    assert_eq!(r.x[0], 0.5);
    assert!((r.x[1] - 0.25).abs() < 1e-4, "{:?}", r.x);
    assert!((r.f - 0.25).abs() < 1e-7);
}

#[test]
fn fixed_coordinates_stay_fixed_and_budget_is_reported() {
    let b = Bounds::new(vec![-2.0, 0.3], vec![2.0, 0.3]).unwrap();
    let s = SqpSettings {
        max_evals: 12,
        ..Default::default()
    };
    let r = minimize_local(&rosenbrock, &b, &[-1.2, 0.3], &s, None, None).unwrap();
    assert_eq!(r.x[1], 0.3);
    assert_eq!(r.stop, StopReason::MaxEvaluations);
    assert!(r.evaluations <= 12);
}

#[test]
fn a_diverging_region_is_infinite_not_an_error() {
    // +inf for x0 > 0.7: a "diverging filter"
    let f = |x: &[f64]| {
        if x[0] > 0.7 {
            f64::INFINITY
        } else {
            (x[0] - 1.0).powi(2) + x[1] * x[1]
        }
    };
    let b = Bounds::uniform(2, -1.0, 1.0).unwrap();
    let r = minimize_local(&f, &b, &[-0.5, 0.5], &SqpSettings::default(), None, None).unwrap();
    assert!(r.f.is_finite());
    assert!(r.x[0] <= 0.7 && r.x[0] > 0.6, "{:?}", r.x);
}
