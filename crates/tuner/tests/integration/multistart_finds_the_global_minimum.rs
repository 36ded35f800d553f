//! The multi-start finds the deepest of several Gaussian wells, reports the others, is
//! deterministic for a seed and honours the cancel flag.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use tuner::optim::multistart::{minimize, MultiStartSettings};
use tuner::optim::{Bounds, Progress, StopReason};

const WELLS: [([f64; 2], f64); 4] = [
    ([-2.0, -2.0], 1.0),
    ([2.0, -2.0], 1.2),
    ([-2.0, 2.0], 0.8),
    ([2.5, 2.5], 1.5), // the global one
];

fn wells(x: &[f64]) -> f64 {
    -WELLS
        .iter()
        .map(|(c, a)| {
            a * (-((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2)) / (2.0 * 0.6 * 0.6)).exp()
        })
        .sum::<f64>()
}

fn settings() -> MultiStartSettings {
    MultiStartSettings {
        n_samples: 40,
        n_starts: 6,
        seed: 7,
        ..Default::default()
    }
}

#[test]
fn finds_the_deepest_well_and_reports_the_others() {
    let b = Bounds::uniform(2, -4.0, 4.0).unwrap();
    let r = minimize(&wells, &b, &[], &settings(), None, None).unwrap();
    assert!(
        (r.x[0] - 2.5).abs() < 1e-3 && (r.x[1] - 2.5).abs() < 1e-3,
        "{:?}",
        r.x
    );
    assert!((r.f + 1.5).abs() < 1e-3);
    assert!(r.minima.len() >= 3, "{:?}", r.minima);
    assert!(r.minima.windows(2).all(|w| w[0].f <= w[1].f));
    // every reported minimum is near one of the wells
    for m in &r.minima {
        assert!(
            WELLS
                .iter()
                .any(|(c, _)| (m.x[0] - c[0]).hypot(m.x[1] - c[1]) < 0.05),
            "{m:?}"
        );
    }
}

#[test]
fn same_seed_same_result_and_progress_is_reported() {
    let b = Bounds::uniform(2, -4.0, 4.0).unwrap();
    let calls = AtomicUsize::new(0);
    let p = |_: &Progress| {
        calls.fetch_add(1, Ordering::Relaxed);
    };
    let a = minimize(&wells, &b, &[], &settings(), Some(&p), None).unwrap();
    let c = minimize(&wells, &b, &[], &settings(), None, None).unwrap();
    assert_eq!(a, c);
    assert!(calls.load(Ordering::Relaxed) > 1);
}

#[test]
fn cancel_returns_with_reason_cancelled() {
    let b = Bounds::uniform(2, -4.0, 4.0).unwrap();
    let flag = AtomicBool::new(false);
    let n = AtomicUsize::new(0);
    let f = |x: &[f64]| {
        if n.fetch_add(1, Ordering::Relaxed) == 60 {
            flag.store(true, Ordering::Relaxed);
        }
        wells(x)
    };
    let r = minimize(&f, &b, &[], &settings(), None, Some(&flag)).unwrap();
    assert_eq!(r.stop, StopReason::Cancelled);
    assert!(r.f.is_finite());
}
