//! A filter on a robot names what failed in the robot's terms — "q̇a of joint 1", "qm of
//! joint 2", "accelerometer axis z", "vm of joint 1", "bias of measurement row 2" — both
//! where the robot model itself fails (f(x, u) not finite) and where the filter does (an
//! estimate, an innovation, a covariance), and a covariance that is not positive
//! (semi-)definite is reported as what was found: a negative variance or a failed
//! Cholesky pivot with its value.
//!
//! The two-axis robot: x = (qa, qm, q̇a, q̇m), two of each, so entry 4 is q̇a of joint 1;
//! z = (qm of joints 1 and 2, accelerometer axes x and z).

use ekf::{Error, Estimator, Gaussian};
use flexrobot::estimation::{
    model_error, DefaultNoise, FilterKind, NoiseForm, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, Robot, Scheme};
use nalgebra::DMatrix;

const TS: f64 = 5e-4;

fn robot() -> Robot {
    Robot::two_axis_nominal()
}

/// The two-axis robot at rest at qa = (0.3, −0.2): its state, holding torque and
/// noise-free measurement.
fn equilibrium() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let robot = robot();
    let mut d = robot.new_data();
    let (mut x, mut u, mut z) = (vec![0.0; 8], vec![0.0; 2], vec![0.0; 4]);
    robot
        .static_equilibrium(&mut d, &[0.3, -0.2], &mut x, &mut u)
        .unwrap();
    robot.measurement(&mut d, &x, &u, &mut z).unwrap();
    (x, u, z)
}

fn filter(kind: FilterKind, bias: bool) -> RobotFilter {
    let robot = robot();
    let rk4 = Discretization::new(Scheme::Rk4, TS, 1).unwrap();
    RobotFilter::new(
        &robot,
        RobotFilterSettings {
            bias_walk: bias.then_some(flexrobot::estimation::BiasWalk::same(1e-10)),
            ..RobotFilterSettings::untuned(&robot, kind, rk4).unwrap()
        },
    )
    .unwrap()
}

const EKF: FilterKind = FilterKind::Ekf { joseph: true };

fn ukf() -> FilterKind {
    FilterKind::Ukf(ekf::UkfSettings::default())
}

/// The robot at rest at (0.3, −0.2) with its holding torque, P = 1e-8 I.
fn at_rest(f: &RobotFilter) -> (Gaussian, Vec<f64>) {
    let robot = robot();
    let (mut x, mut u) = (vec![0.0; 8], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut robot.new_data(), &[0.3, -0.2], &mut x, &mut u)
        .unwrap();
    x.resize(f.nx(), 0.0);
    let est = f
        .prior(&x, DMatrix::identity(f.nx(), f.nx()) * 1e-8)
        .unwrap();
    (est, u)
}

/// The measurement at `est`'s mean, without noise.
fn z_of(est: &Gaussian, u: &[f64]) -> Vec<f64> {
    let robot = robot();
    let mut z = vec![0.0; 4];
    robot
        .measurement(&mut robot.new_data(), &est.x.as_slice()[..8], u, &mut z)
        .unwrap();
    z
}

#[test]
fn the_robot_names_its_entries() {
    let r = robot();
    let names: Vec<String> = (0..9).map(|i| r.state_name(i)).collect();
    assert_eq!(
        names,
        [
            "qa of joint 1",
            "qa of joint 2",
            "qm of joint 1",
            "qm of joint 2",
            "q̇a of joint 1",
            "q̇a of joint 2",
            "q̇m of joint 1",
            "q̇m of joint 2",
            "x[8]",
        ]
    );
    let z: Vec<String> = (0..4).map(|i| r.measurement_name(i)).collect();
    assert_eq!(
        z,
        [
            "qm of joint 1",
            "qm of joint 2",
            "accelerometer axis x",
            "accelerometer axis z"
        ]
    );
    assert_eq!(r.disturbance_name(2), "vm of joint 1");
    assert_eq!(r.input_name(1), "u of joint 2");
}

#[test]
fn a_dynamics_that_is_not_finite_names_the_state_component() {
    for kind in [EKF, ukf()] {
        let f = filter(kind, false);
        let (mut est, u) = at_rest(&f);
        // a finite state whose gear deflection overflows the cubic spring: q̈a = ∞
        est.x[2] = 1e100;
        let e = f.predict(&mut est, &mut f.new_workspace(), &u).unwrap_err();
        match model_error(&e) {
            Some(flexrobot::Error::NonFinite {
                what: "f(x, u)",
                index: 4,
                name: Some(name),
                ..
            }) => assert_eq!(name, "q̇a of joint 1"),
            other => panic!("{kind:?}: {other:?} from {e}"),
        }
        assert!(
            e.to_string()
                .starts_with("model: f(x, u) is not finite: q̇a of joint 1 (entry 4) is "),
            "{e}"
        );
    }
}

#[test]
fn bad_estimates_measurements_and_inputs_name_the_robot_component() {
    for kind in [EKF, ukf()] {
        let f = filter(kind, false);
        let mut ws = f.new_workspace();
        let (est, u) = at_rest(&f);
        let z = z_of(&est, &u);

        let mut bad = est.clone();
        bad.x[5] = f64::NAN;
        let e = f.update(&mut bad, &mut ws, &z, &u).unwrap_err();
        assert_eq!(
            e.to_string(),
            "x̂ is not finite: q̇a of joint 2 (entry 5) is NaN"
        );

        let mut zi = z.clone();
        zi[3] = f64::INFINITY;
        let e = f.update(&mut est.clone(), &mut ws, &zi, &u).unwrap_err();
        assert_eq!(
            e.to_string(),
            "z is not finite: accelerometer axis z (entry 3) is inf"
        );

        let e = f
            .predict(&mut est.clone(), &mut ws, &[u[0], f64::NAN])
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "u is not finite: u of joint 2 (entry 1) is NaN"
        );
    }
}

#[test]
fn a_negative_variance_names_the_robot_state() {
    let f = filter(EKF, false);
    let (est, _) = at_rest(&f);
    let mut p0 = DMatrix::identity(8, 8) * 1e-4;
    p0[(4, 4)] = -1e-5;
    let e = f.prior(est.x.as_slice(), p0).unwrap_err();
    assert!(
        matches!(&e, Error::NotCovariance(c) if matches!(&**c,
            ekf::check::NotCovariance::NegativeVariance { what: "P0", index: 4, name, .. }
                if name == "q̇a of joint 1")),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "P0 is not positive semi-definite: the variance of q̇a of joint 1 (row 4) is -1e-5"
    );

    // one in the P a step is given, named there by the EKF and the UKF alike — not as
    // the innovation covariance or the predicted P it would spoil
    for kind in [EKF, ukf()] {
        let f = filter(kind, false);
        let (mut est, u) = at_rest(&f);
        let z = z_of(&est, &u);
        est.p[(5, 5)] = -1.0;
        let mut ws = f.new_workspace();
        for e in [
            f.update(&mut est.clone(), &mut ws, &z, &u).unwrap_err(),
            f.predict(&mut est.clone(), &mut ws, &u).unwrap_err(),
        ] {
            assert_eq!(
                e.to_string(),
                "P is not positive semi-definite: the variance of q̇a of joint 2 (row 5) is -1e0"
            );
        }
        // a rounding-sized one is left to the step's own checks: the EKF's products take
        // it, the UKF's factor of P does not (and names it)
        est.p[(5, 5)] = -1e-22;
        let r = f.predict(&mut est, &mut ws, &u);
        match kind {
            FilterKind::Ekf { .. } => assert!(r.is_ok(), "{r:?}"),
            _ => assert!(r
                .unwrap_err()
                .to_string()
                .ends_with("the Cholesky pivot of q̇a of joint 2 (row 5) is -1e-22")),
        }
    }

    // the torque noise's covariance names the disturbance
    let robot = robot();
    let mut noise = DefaultNoise::for_robot(&robot, TS).unwrap();
    noise.qv[(2, 2)] = -1.0;
    let e = RobotFilter::new(
        &robot,
        RobotFilterSettings {
            kind: EKF,
            discretization: Discretization::new(Scheme::Rk4, TS, 1).unwrap(),
            noise: NoiseForm::Torque(noise.qv),
            r: noise.r,
            bias_walk: None,
            estimate: None,
        },
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "Qv is not positive semi-definite: the variance of vm of joint 1 (row 2) is -1e0"
    );
}

#[test]
fn bias_states_are_named_after_their_measurement_row() {
    let f = filter(EKF, true);
    assert_eq!(f.n_bias(), 2);
    assert_eq!(f.state_name(9), "bias of measurement row 3");
    let (est, _) = at_rest(&f);
    let mut p0 = DMatrix::identity(10, 10) * 1e-4;
    p0[(8, 8)] = -1e-6;
    let e = f.prior(est.x.as_slice(), p0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P0 is not positive semi-definite: the variance of bias of measurement row 2 (row 8) is -1e-6"
    );
}

/// `e` is a failed Cholesky factorisation of `what` at `index`, named `name`, with a
/// pivot within 1e-6 (relative) of `pivot`.
fn cholesky_failed(e: &Error, what: &str, index: usize, name: &str, pivot: f64) {
    match e {
        Error::CholeskyFailed {
            what: w,
            index: i,
            name: n,
            value,
        } if *w == what && *i == index && n == name => {
            assert!(
                (value - pivot).abs() < 1e-6 * pivot.abs(),
                "{value} vs {pivot}"
            )
        }
        e => panic!("expected {what}'s Cholesky to fail at {name}: {e:?}"),
    }
    let message =
        format!("{what} is not positive definite: the Cholesky pivot of {name} (row {index}) is -");
    assert!(e.to_string().starts_with(&message), "{e}");
}

#[test]
fn a_failed_cholesky_names_the_pivot_in_robot_terms() {
    // P indefinite in the motor angles, though every variance is positive
    let (v, c) = (1e-8, 2e-8);
    let f = filter(EKF, false);
    let (mut est, u) = at_rest(&f);
    let z = z_of(&est, &u);
    est.p[(2, 3)] = c;
    est.p[(3, 2)] = c;
    // the encoders' block of S = H P Hᵀ + R: its pivot at qm of joint 2 (≈ −3e-8), not
    // its diagonal entry (≈ +1e-8)
    let r = DefaultNoise::for_robot(&robot(), TS).unwrap().r;
    let pivot = (v + r[(1, 1)]) - c * c / (v + r[(0, 0)]);
    let e = f
        .update(&mut est, &mut f.new_workspace(), &z, &u)
        .unwrap_err();
    cholesky_failed(&e, "innovation covariance S", 1, "qm of joint 2", pivot);

    // the UKF factorises P itself (with Qv below it for the prediction): the pivot at
    // qm of joint 2 of the state
    let f = filter(ukf(), false);
    let pivot = v - c * c / v;
    let e = f.predict(&mut est, &mut f.new_workspace(), &u).unwrap_err();
    let what = "blockdiag(P, Qv) (for the sigma points)";
    cholesky_failed(&e, what, 3, "qm of joint 2", pivot);
    let e = f
        .update(&mut est, &mut f.new_workspace(), &z, &u)
        .unwrap_err();
    cholesky_failed(&e, "P (for the sigma points)", 3, "qm of joint 2", pivot);
}

/// A prior no robot can be in is refused at the door, naming the state: an angle beyond
/// ±1000 rad, a rate beyond ±10⁴ rad/s, a bias beyond ±1000, or a standard deviation
/// beyond the same; the online filter refuses a step before its reset and a recovery
/// that cannot recover.
#[test]
fn unphysical_priors_and_online_misuse_are_named_errors() {
    use flexrobot::estimation::{OnlineFilter, OnlineSettings, Recovery};
    let f = filter(FilterKind::Ekf { joseph: true }, true);
    let (x, p) = (vec![0.0; f.nx()], DMatrix::identity(f.nx(), f.nx()) * 1e-6);
    let mut far = x.clone();
    far[4] = -2e4;
    let e = f.prior(&far, p.clone()).unwrap_err();
    assert!(matches!(e, Error::Unphysical { index: 4, .. }), "{e}");
    assert!(
        e.to_string()
            .contains("x0: q̇a of joint 1 (entry 4) is -2e4, beyond the physical limit ±1e4"),
        "{e}"
    );
    let mut wide = p.clone();
    wide[(9, 9)] = 1e7; // σ 3162 m/s² on the accelerometer's z bias
    let e = f.prior(&x, wide).unwrap_err();
    assert!(
        e.to_string()
            .contains("the standard deviation of P0: bias of"),
        "{e}"
    );
    assert!(f.prior(&x, p.clone()).is_ok());

    let mut online = OnlineFilter::new(f.clone(), OnlineSettings::default()).unwrap();
    let z = vec![0.0; f.nz()];
    let e = online.step(&z, &[0.0, 0.0]).unwrap_err();
    assert!(e.to_string().contains("reset"), "{e}");
    online.reset(&x, p).unwrap();
    assert!(
        online.step(&z[..3], &[0.0, 0.0]).is_err(),
        "a short z is an error"
    );
    let bad = OnlineSettings {
        recovery: Recovery::Inflate { factor: 1.0 },
        ..OnlineSettings::default()
    };
    assert!(matches!(
        OnlineFilter::new(f.clone(), bad),
        Err(Error::InvalidSetting { .. })
    ));
    // a re-initialisation prior is checked when the filter is made, not at its first use
    let nan_prior = OnlineSettings {
        recovery: Recovery::Reinitialize {
            prior: flexrobot::estimation::PriorSettings {
                angle_variance: f64::NAN,
                ..Default::default()
            },
        },
        ..OnlineSettings::default()
    };
    match OnlineFilter::new(f, nan_prior) {
        Err(Error::InvalidSetting { name, reason }) => {
            assert_eq!(
                (name, reason.as_str()),
                (
                    "recovery prior",
                    "angle_variance = NaN is not a variance > 0"
                )
            )
        }
        Err(e) => panic!("{e}"),
        Ok(_) => panic!("a NaN prior variance was taken"),
    }
}

/// Bad input to an online step is the caller's error, not a divergence: a non-finite
/// torque or an infinite measurement is refused and the estimate kept (the next good
/// step goes on); a divergence that a re-initialisation cannot recover from (no encoder
/// measured at that sample) drops the estimate and says so, with the sample.
#[test]
fn online_bad_input_keeps_the_estimate_and_an_unrecoverable_divergence_says_why() {
    use ekf::DivergenceSettings;
    use flexrobot::estimation::{OnlineFilter, OnlineSettings, Recovery};
    let f = filter(FilterKind::Ekf { joseph: true }, false);
    let (x, u, z) = equilibrium();
    let p0 = DMatrix::identity(8, 8) * 1e-8;
    let settings = OnlineSettings {
        divergence: Some(DivergenceSettings {
            nis_per_row: 10.0,
            samples: 1,
        }),
        recovery: Recovery::reinitialize(),
    };
    let mut online = OnlineFilter::new(f, settings).unwrap();
    online.reset(&x, p0).unwrap();
    online.step(&z, &u).unwrap();
    let e = online.step(&z, &[f64::NAN, 0.0]).unwrap_err();
    assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    let e = online
        .step(&[z[0], z[1], f64::INFINITY, z[3]], &u)
        .unwrap_err();
    assert!(e.to_string().contains("accelerometer axis x"), "{e}");
    let (_, info) = online.step(&z, &u).unwrap();
    assert_eq!(info.sample, 1, "the refused steps did not count");
    // a wildly wrong accelerometer with the encoders missing: inconsistent, and nothing
    // to re-initialise from
    let e = online
        .step(&[f64::NAN, f64::NAN, 1e3, 1e3], &u)
        .unwrap_err();
    assert!(matches!(e, Error::Diverged { step: 2, .. }), "{e}");
    assert!(
        e.to_string()
            .contains("re-initialising from this sample failed"),
        "{e}"
    );
    assert!(online.estimate().is_none());
}

/// A batch of online steps gives exactly the numbers of the same steps one by one, and
/// a batch with one bad row is refused, naming the row, before any of it is stepped.
#[test]
fn an_online_batch_equals_its_steps_and_bad_rows_change_nothing() {
    use flexrobot::estimation::{OnlineFilter, OnlineSettings};
    let f = filter(FilterKind::Ekf { joseph: true }, false);
    let (x, u, z0) = equilibrium();
    // 40 samples: the equilibrium's measurement with small deterministic disturbances
    // and a missing accelerometer row every seventh sample
    let n = 40;
    let mut z = Vec::with_capacity(4 * n);
    for k in 0..n {
        for (i, v) in z0.iter().enumerate() {
            let wobble = 1e-4 * ((k * 7 + i * 3) as f64).sin();
            z.push(if k % 7 == 3 && i == 2 {
                f64::NAN
            } else {
                v + wobble
            });
        }
    }
    let us = u.repeat(n);
    let p0 = DMatrix::identity(8, 8) * 1e-8;
    let mut one = OnlineFilter::new(f.clone(), OnlineSettings::default()).unwrap();
    let mut batch = OnlineFilter::new(f, OnlineSettings::default()).unwrap();
    one.reset(&x, p0.clone()).unwrap();
    batch.reset(&x, p0).unwrap();
    let (mut xs, mut nis) = (vec![0.0; 8 * n], vec![0.0; n]);
    batch.step_batch(&z, &us, &mut xs, &mut nis).unwrap();
    for k in 0..n {
        let (xk, info) = one.step(&z[4 * k..4 * k + 4], &u).unwrap();
        assert_eq!(xk, &xs[8 * k..8 * k + 8], "x̂ of sample {k}");
        assert_eq!(info.nis.to_bits(), nis[k].to_bits(), "NIS of sample {k}");
    }

    // a NaN torque in row 5 or an infinite encoder in row 9: refused whole, by row
    let mut bad_u = us.clone();
    bad_u[2 * 5 + 1] = f64::NAN;
    let e = batch.step_batch(&z, &bad_u, &mut xs, &mut nis).unwrap_err();
    assert!(e.to_string().contains("row 5, input 1"), "{e}");
    let mut bad_z = z.clone();
    bad_z[4 * 9] = f64::INFINITY;
    let e = batch
        .step_batch(&bad_z, &us, &mut xs, &mut nis)
        .unwrap_err();
    assert!(e.to_string().contains("row 9, qm of joint 1"), "{e}");
    let e = batch
        .step_batch(&z[..8], &us, &mut xs, &mut nis)
        .unwrap_err();
    assert!(e.to_string().contains("z (n × nz"), "{e}");
    // nothing was stepped: both filters go on from the same estimate at the same sample
    let (xa, ia) = one.step(&z0, &u).unwrap();
    let xa = xa.to_vec();
    let (xb, ib) = batch.step(&z0, &u).unwrap();
    assert_eq!((xa.as_slice(), ia.sample), (xb, ib.sample));
}

/// The robot's online filter (EKF and UKF, with and without bias states, every recovery
/// policy) on junk: any z and u of any length, NaN, infinities and absurd magnitudes,
/// one sample or a block, from a prior near equilibrium. Each call is Ok with a finite
/// estimate or a named error, never a panic, and a refused call leaves the filter able to
/// go on (or, after a divergence it could not recover from, asking for a reset).
mod online_junk {
    use super::*;
    use ekf::DivergenceSettings;
    use flexrobot::estimation::{OnlineFilter, OnlineSettings, Recovery};
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => -2.0..2.0f64,
            2 => prop::sample::select(vec![
                0.0, 1e-300, 5e-324, 1e300, -1e300, f64::MAX, f64::NAN, f64::INFINITY,
                f64::NEG_INFINITY,
            ]),
            1 => any::<f64>(),
        ]
    }

    /// A length: mostly right, sometimes not.
    fn length(right: usize) -> impl Strategy<Value = usize> {
        prop_oneof![6 => Just(right), 1 => 0..3 * right + 2]
    }

    fn recovery() -> impl Strategy<Value = Recovery> {
        prop_oneof![
            Just(Recovery::Fail),
            Just(Recovery::Inflate { factor: 10.0 }),
            Just(Recovery::reinitialize()),
        ]
    }

    fn steps() -> impl Strategy<Value = Vec<(Vec<f64>, Vec<f64>, usize)>> {
        let one = (length(4), length(2), 0..5usize).prop_flat_map(|(nz, nu, rows)| {
            let rows = rows.max(1);
            (
                prop::collection::vec(value(), nz * rows),
                prop::collection::vec(value(), nu * rows),
                Just(rows),
            )
        });
        prop::collection::vec(one, 1..12)
    }

    proptest! {
        #![proptest_config(Config {
            cases: 96,
            rng_seed: RngSeed::Fixed(13),
            failure_persistence: None,
            ..Config::default()
        })]
        #[test]
        fn online_steps_on_junk_are_ok_or_named_errors(
            ukf in any::<bool>(), bias in any::<bool>(), recovery in recovery(),
            calls in steps(),
        ) {
            let kind = if ukf { FilterKind::Ukf(Default::default()) } else { FilterKind::Ekf { joseph: true } };
            let f = filter(kind, bias);
            let nx = f.nx();
            let settings = OnlineSettings {
                divergence: Some(DivergenceSettings { nis_per_row: 1e4, samples: 3 }),
                recovery,
            };
            let mut online = OnlineFilter::new(f, settings).unwrap();
            let (mut x, _, _) = equilibrium();
            x.resize(nx, 0.0);
            online.reset(&x, DMatrix::identity(nx, nx) * 1e-8).unwrap();
            for (z, u, rows) in calls {
                let outcome = if rows == 1 {
                    online.step(&z, &u).map(|(x, _)| x.to_vec())
                } else {
                    let (mut xs, mut nis) = (vec![0.0; rows * nx], vec![0.0; rows]);
                    online.step_batch(&z, &u, &mut xs, &mut nis).map(|()| xs)
                };
                match outcome {
                    Ok(xs) => prop_assert!(xs.iter().all(|v| v.is_finite()), "a non-finite estimate {xs:?}"),
                    Err(e) => {
                        prop_assert!(!e.to_string().is_empty());
                        if online.estimate().is_none() {
                            // dropped after a divergence: the next step says to reset
                            let e = online.step(&[0.0; 4], &[0.0; 2]).unwrap_err();
                            prop_assert!(e.to_string().contains("reset"), "{e}");
                            online.reset(&x, DMatrix::identity(nx, nx) * 1e-8).unwrap();
                        }
                    }
                }
            }
        }
    }
}
