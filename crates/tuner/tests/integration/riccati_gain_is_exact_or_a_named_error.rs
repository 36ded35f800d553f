//! The steady-state Kalman filter by doubling ([`solve_dare`]) equals the closed forms
//! where they exist — the scalar DARE and the α–β filter of a constant-velocity target
//! (Kalata 1984) — and where no stable steady state exists it says so with a named
//! error instead of returning a gain.
//!
//! Tolerances: the doubling converges quadratically and is then at round-off, so the
//! closed forms must agree to ~1e-12 relative (a few hundred ulps for the square roots
//! and the ill-conditioned near-unit-circle case).

use nalgebra::{dmatrix, DMatrix};
use tuner::tuning::als::{solve_dare, steady_state_gain, RICCATI_TOL};
use tuner::Error;

/// The positive root of $c^2P^2 + (r(1 - a^2) - qc^2)P - qr = 0$: the scalar DARE
/// $P = a^2P - a^2c^2P^2/(c^2P + r) + q$ multiplied out.
fn scalar_p(a: f64, c: f64, q: f64, r: f64) -> f64 {
    let b = r * (1.0 - a * a) - q * c * c;
    (-b + (b * b + 4.0 * c * c * q * r).sqrt()) / (2.0 * c * c)
}

#[test]
fn scalar_dare_matches_its_closed_form() {
    for &(a, c, q, r) in &[
        (0.5, 1.0, 1.0, 1.0),
        (0.9, 0.5, 0.3, 2.0),
        (2.0, 1.0, 1.0, 1.0), // unstable but detectable: P = 2 + √5
        (-1.3, 2.0, 1e-3, 10.0),
        (0.9999, 1.0, 1e-8, 1.0), // slow closed loop: many Riccati steps, few doublings
        (1.0, 1.0, 1.0, 1.0),     // random walk: P = golden ratio
    ] {
        let s = solve_dare(&dmatrix![a], &dmatrix![c], &dmatrix![q], &dmatrix![r]).unwrap();
        let p = scalar_p(a, c, q, r);
        let l = p * c / (c * c * p + r);
        let (ep, el) = (
            (s.p[(0, 0)] - p).abs() / p,
            (s.l[(0, 0)] - l).abs() / l.abs(),
        );
        println!(
            "a {a}, c {c}, q {q}, r {r}: P {:.15e} (closed form {p:.15e}, rel. err {ep:.1e}), \
             L rel. err {el:.1e}, DARE residual {:.1e}, ρ(A−ALC) {:.6}, {} doublings",
            s.p[(0, 0)],
            s.residual,
            s.spectral_radius,
            s.iterations
        );
        assert!(ep < 1e-12 && el < 1e-12, "P {ep:e}, L {el:e}");
        assert!(s.residual < 1e-13, "residual {}", s.residual);
        assert!(s.spectral_radius < 1.0);
    }
    let golden = (1.0 + 5f64.sqrt()) / 2.0;
    let s = solve_dare(
        &dmatrix![1.0],
        &dmatrix![1.0],
        &dmatrix![1.0],
        &dmatrix![1.0],
    )
    .unwrap();
    assert!((s.p[(0, 0)] - golden).abs() < 1e-14);
}

/// The constant-velocity target with piecewise-constant white acceleration,
/// $A = [1, T; 0, 1]$, $G = [T^2/2; T]$, position measured: the steady-state gain is
/// the α–β filter's $(\alpha, \beta/T)$ with the tracking index
/// $\lambda = \sigma_w T^2/\sigma_v$ (Kalata 1984):
/// $\alpha = -\tfrac18(\lambda^2 + 8\lambda - (\lambda + 4)\sqrt{\lambda^2 + 8\lambda})$,
/// $\beta = \tfrac14(\lambda^2 + 4\lambda - \lambda\sqrt{\lambda^2 + 8\lambda})$.
#[test]
fn constant_velocity_gain_is_the_alpha_beta_filter() {
    let (t, sv) = (0.1, 0.5);
    for &lam in &[1e-3, 0.1, 1.0, 10.0, 300.0] {
        let sw = lam * sv / (t * t);
        let a = dmatrix![1.0, t; 0.0, 1.0];
        let c = dmatrix![1.0, 0.0];
        let g = dmatrix![t * t / 2.0; t];
        let q = &g * g.transpose() * (sw * sw);
        let s = solve_dare(&a, &c, &q, &dmatrix![sv * sv]).unwrap();
        let root = (lam * lam + 8.0 * lam).sqrt();
        let alpha = -(lam * lam + 8.0 * lam - (lam + 4.0) * root) / 8.0;
        let beta = (lam * lam + 4.0 * lam - lam * root) / 4.0;
        let (ea, eb) = (
            (s.l[(0, 0)] - alpha).abs() / alpha,
            (s.l[(1, 0)] - beta / t).abs() / (beta / t),
        );
        println!(
            "λ {lam}: α {:.12} (Kalata {alpha:.12}, rel. err {ea:.1e}), β/T {:.12} \
             (Kalata {:.12}, rel. err {eb:.1e}); residual {:.1e}, {} doublings",
            s.l[(0, 0)],
            s.l[(1, 0)],
            beta / t,
            s.residual,
            s.iterations
        );
        assert!(ea < 1e-10 && eb < 1e-10, "α {ea:e}, β {eb:e}");
        assert!(s.residual < 1e-12);
        // the gain is what the old interface returns
        assert_eq!(
            steady_state_gain(&a, &c, &q, &dmatrix![sv * sv]).unwrap(),
            s.l
        );
    }
}

#[test]
fn a_coupled_system_satisfies_its_riccati_equation() {
    // the system of the ALS tests, Q = R = I: no closed form, so the equation itself
    let a = dmatrix![0.9, 0.2; 0.0, 0.7];
    let c = dmatrix![1.0, 0.0; 0.5, 1.0];
    let (q, r) = (DMatrix::identity(2, 2), DMatrix::identity(2, 2));
    let s = solve_dare(&a, &c, &q, &r).unwrap();
    let sm = &c * &s.p * c.transpose() + &r;
    let k = &a * &s.p * c.transpose() * sm.clone().try_inverse().unwrap();
    let ric = &a * &s.p * a.transpose() - &k * &sm * k.transpose() + &q;
    let res = (&ric - &s.p).norm() / s.p.norm();
    println!(
        "P = {:?}, residual {res:.1e} (reported {:.1e}), {} doublings",
        s.p.as_slice(),
        s.residual,
        s.iterations
    );
    assert!(res < 1e-14 && s.residual <= RICCATI_TOL);
    assert!(s.p.clone().symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn an_unstable_mode_that_c_does_not_see_is_a_named_error() {
    // x₁ grows by 2 per step and nothing measures it: P₁₁ → ∞, no gain is stable
    let a = dmatrix![2.0, 0.0; 0.0, 0.5];
    let c = dmatrix![0.0, 1.0];
    match solve_dare(&a, &c, &DMatrix::identity(2, 2), &dmatrix![1.0]) {
        Err(Error::NoStabilisingSolution { reason, .. }) => println!("{reason}"),
        other => panic!("expected NoStabilisingSolution, got {other:?}"),
    }
    assert!(matches!(
        steady_state_gain(&a, &c, &DMatrix::identity(2, 2), &dmatrix![1.0]),
        Err(Error::NoStabilisingSolution { .. })
    ));
}

#[test]
fn a_mode_that_the_noise_does_not_excite_is_a_named_error() {
    // Q = 0: the filter recursion from P = 0 stays at P = 0 and L = 0, which leaves the
    // marginal (a = 1) or unstable (a = 2) mode of A as it is
    for a in [1.0, 2.0] {
        match solve_dare(&dmatrix![a], &dmatrix![1.0], &dmatrix![0.0], &dmatrix![1.0]) {
            Err(Error::NoStabilisingSolution { reason, .. }) => println!("a = {a}: {reason}"),
            other => panic!("a = {a}: expected NoStabilisingSolution, got {other:?}"),
        }
    }
}

#[test]
fn an_unobserved_random_walk_does_not_converge() {
    // P₁₁ grows linearly (doubles per doubling step) and never overflows in 64 steps
    let a = dmatrix![1.0, 0.0; 0.0, 0.5];
    let c = dmatrix![0.0, 1.0];
    match solve_dare(&a, &c, &DMatrix::identity(2, 2), &dmatrix![1.0]) {
        Err(Error::NotConverged {
            iterations,
            residual,
            ..
        }) => {
            println!("{iterations} doublings, relative change {residual}");
            assert!(residual > 0.1);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
}

#[test]
fn bad_inputs_are_named_errors() {
    let (a, c, q) = (dmatrix![0.5], dmatrix![1.0], dmatrix![1.0]);
    assert!(matches!(
        solve_dare(&a, &c, &q, &dmatrix![0.0]),
        Err(Error::InvalidSetting { name: "R", .. })
    ));
    // a negative variance is the ekf crate's covariance error, held whole
    let e = solve_dare(&a, &c, &dmatrix![-1.0], &dmatrix![1.0]).unwrap_err();
    assert!(
        matches!(
            &e,
            Error::NotCovariance(c)
                if matches!(**c, ekf::check::NotCovariance::NegativeVariance { what: "Q", .. })
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "Q is not positive semi-definite: the variance of row 0 (row 0) is -1e0"
    );
    assert!(matches!(
        solve_dare(&a, &dmatrix![1.0, 0.0], &q, &dmatrix![1.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        solve_dare(&a, &c, &DMatrix::identity(2, 2), &dmatrix![1.0]),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        solve_dare(&dmatrix![f64::NAN], &c, &q, &dmatrix![1.0]),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        solve_dare(&DMatrix::zeros(0, 0), &c, &q, &dmatrix![1.0]),
        Err(Error::EmptyData { .. })
    ));
}
