//! Every error of a filter step that concerns one entry says which entry, in the model's
//! names (here a linear model's neutral defaults `x[i]`, `z[i]`, `u[i]`, `w[i]`, and the
//! bias wrapper's "bias of measurement row r"), and a covariance that is not positive
//! (semi-)definite is reported as what was found: a negative variance, a failed
//! Cholesky pivot (its value, not the diagonal entry), or — only where an eigenvalue
//! was computed — the smallest eigenvalue.

use ekf::bias::{BiasMeasurement, BiasSystem};
use ekf::check::NotCovariance;
use ekf::linear::{LinearMeasurement, LinearSystem};
use ekf::run::{run, RunOptions};
use ekf::smoother::rts_smooth;
use ekf::{Ekf, EkfSettings, Error, Estimator, Gaussian, ProcessNoise, Ukf, UkfSettings};
use nalgebra::{dmatrix, DMatrix};

const TS: f64 = 0.01;

/// A constant-velocity target driven by an acceleration input and an acceleration
/// noise, both entries measured.
fn system() -> LinearSystem {
    LinearSystem::new(
        dmatrix![1.0, TS; 0.0, 1.0],
        dmatrix![0.0; TS],
        dmatrix![0.0; TS],
    )
    .unwrap()
}

fn both_measured() -> LinearMeasurement {
    LinearMeasurement::new(DMatrix::identity(2, 2), DMatrix::zeros(2, 1)).unwrap()
}

fn ekf() -> Ekf<LinearSystem, LinearMeasurement> {
    Ekf::new(
        system(),
        both_measured(),
        ProcessNoise::Input(dmatrix![1.0]),
        DMatrix::identity(2, 2) * 1e-6,
        EkfSettings::default(),
    )
    .unwrap()
}

fn ukf(noise: ProcessNoise) -> Ukf<LinearSystem, LinearMeasurement> {
    let r = DMatrix::identity(2, 2) * 1e-6;
    Ukf::new(system(), both_measured(), noise, r, UkfSettings::default()).unwrap()
}

fn prior() -> Gaussian {
    Gaussian::new(&[0.0, 1.0], DMatrix::identity(2, 2) * 1e-4).unwrap()
}

/// The message of the error that one prediction from `est` (u = 0, a fresh workspace)
/// ends in.
fn predict_error<E: Estimator>(f: &E, est: &mut Gaussian) -> String {
    f.predict(est, &mut f.new_workspace(), &[0.0])
        .unwrap_err()
        .to_string()
}

/// An indefinite covariance with a positive diagonal: its Cholesky pivot of row 1 is
/// 1 − 2² = −3, though the diagonal entry is 1.
fn indefinite() -> DMatrix<f64> {
    dmatrix![1.0, 2.0; 2.0, 1.0]
}

#[test]
fn a_non_finite_estimate_names_its_entry() {
    let f = ekf();
    let mut ws = f.new_workspace();
    let mut est = prior();
    est.x[1] = f64::NAN;
    let e = f
        .update(&mut est, &mut ws, &[0.0, 1.0], &[0.0])
        .unwrap_err();
    assert!(
        matches!(&e, Error::NonFinite { what: "x̂", index: 1, name: Some(n), .. } if n == "x[1]"),
        "{e:?}"
    );
    assert_eq!(e.to_string(), "x̂ is not finite: x[1] (entry 1) is NaN");

    let mut est = prior();
    est.p[(1, 0)] = f64::INFINITY;
    let e = f.predict(&mut est, &mut ws, &[0.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P is not finite: the covariance of x[1] and x[0] (entry 1) is inf"
    );
}

#[test]
fn a_prediction_that_is_not_finite_names_the_state_entry() {
    // F maps a finite state to a non-finite one: velocity × ∞
    let sys = LinearSystem::new(
        dmatrix![1.0, f64::INFINITY; 0.0, 1.0],
        dmatrix![0.0; TS],
        dmatrix![0.0; TS],
    )
    .unwrap();
    let r = DMatrix::identity(2, 2) * 1e-6;
    let q = ProcessNoise::Additive(DMatrix::identity(2, 2) * 1e-8);
    let f = Ekf::new(sys, both_measured(), q, r, EkfSettings::default()).unwrap();
    assert_eq!(
        predict_error(&f, &mut prior()),
        "x̂ after the prediction is not finite: x[0] (entry 0) is inf"
    );
}

#[test]
fn bad_measurements_and_inputs_name_their_rows() {
    let f = ekf();
    let mut ws = f.new_workspace();
    let e = f
        .update(&mut prior(), &mut ws, &[0.0, f64::INFINITY], &[0.0])
        .unwrap_err();
    assert_eq!(e.to_string(), "z is not finite: z[1] (entry 1) is inf");
    let e = f
        .update(&mut prior(), &mut ws, &[0.0, 1.0], &[f64::NAN])
        .unwrap_err();
    assert_eq!(e.to_string(), "u is not finite: u[0] (entry 0) is NaN");
    let e = f.predict(&mut prior(), &mut ws, &[f64::NAN]).unwrap_err();
    assert_eq!(e.to_string(), "u is not finite: u[0] (entry 0) is NaN");
}

#[test]
fn an_innovation_that_is_not_finite_names_the_measurement_row() {
    // ẑ = C x̂ with an infinite gain on row 1
    let meas = LinearMeasurement::new(dmatrix![1.0, 0.0; 0.0, f64::INFINITY], DMatrix::zeros(2, 1))
        .unwrap();
    let r = DMatrix::identity(2, 2) * 1e-6;
    let noise = ProcessNoise::Input(dmatrix![1.0]);
    let f = Ekf::new(system(), meas, noise, r, EkfSettings::default()).unwrap();
    let e = f
        .update(&mut prior(), &mut f.new_workspace(), &[0.0, 1.0], &[0.0])
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "innovation y = z − ẑ is not finite: z[1] (entry 1) is -inf"
    );
}

#[test]
fn a_negative_variance_is_reported_as_one() {
    let p0 = dmatrix![1e-4, 0.0; 0.0, -1e-5];
    let e = Gaussian::new(&[0.0, 1.0], p0.clone()).unwrap_err();
    assert!(
        matches!(
            &e,
            Error::NotCovariance(c) if matches!(&**c,
                NotCovariance::NegativeVariance { what: "P0", index: 1, name, value, .. }
                    if name == "x[1]" && *value == -1e-5)
        ),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "P0 is not positive semi-definite: the variance of x[1] (row 1) is -1e-5"
    );
    // the estimator's prior: same check, sizes of the estimator
    let f = ekf();
    assert_eq!(
        f.prior(&[0.0, 1.0], p0).unwrap_err().to_string(),
        e.to_string()
    );
    let e = f
        .prior(&[0.0, 1.0, 2.0], DMatrix::identity(3, 3))
        .unwrap_err();
    assert_eq!(e.to_string(), "x0 has length 3, expected length 2");
    // a NaN variance is not finite, named as a variance
    let e = Gaussian::new(&[0.0, 1.0], dmatrix![f64::NAN, 0.0; 0.0, 1.0]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P0 is not finite: the variance of x[0] (entry 0) is NaN"
    );
    // a negative variance of a noise covariance names the noise input
    let e = Ekf::new(
        system(),
        both_measured(),
        ProcessNoise::Input(dmatrix![-2.0]),
        DMatrix::identity(2, 2),
        EkfSettings::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "Qv is not positive semi-definite: the variance of w[0] (row 0) is -2e0"
    );
    // a P given with one is named as given, before the step's products spoil it
    let mut est = prior();
    est.p[(1, 1)] = -0.5;
    assert_eq!(
        predict_error(&ekf(), &mut est),
        "P is not positive semi-definite: the variance of x[1] (row 1) is -5e-1"
    );
    // and a step that leaves one (from an indefinite P whose diagonal is positive: the
    // position's variance 1e-8 + 2 T_s (−1) < 0 after A P Aᵀ) says which step
    let mut est = prior();
    est.p = dmatrix![1e-8, -1.0; -1.0, 1e-8];
    let e = predict_error(&ekf(), &mut est);
    assert!(
        e.starts_with(
            "P after the prediction is not positive semi-definite: the variance of x[0] (row 0) is -"
        ),
        "{e}"
    );
    // and the update: measuring the position alone, P⁺₁₁ = P₁₁ − P₀₁²/S = 1 − 4/(1 + r)
    // of the indefinite P (with the Joseph form as without)
    let position = LinearMeasurement::new(dmatrix![1.0, 0.0], DMatrix::zeros(1, 1)).unwrap();
    for joseph in [true, false] {
        let f = Ekf::new(
            system(),
            position.clone(),
            ProcessNoise::Input(dmatrix![1.0]),
            dmatrix![1e-6],
            EkfSettings { joseph },
        )
        .unwrap();
        let mut est = prior();
        est.p = indefinite();
        let e = f
            .update(&mut est, &mut f.new_workspace(), &[0.0], &[0.0])
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with(
                "P after the update is not positive semi-definite: the variance of x[1] (row 1) is -2.99"
            ),
            "{e}"
        );
    }
}

#[test]
fn the_eigenvalue_is_reported_only_where_one_was_computed() {
    let e = Gaussian::new(&[0.0, 1.0], indefinite()).unwrap_err();
    assert!(
        matches!(e, Error::NotPositiveDefinite { what: "P0", value, .. } if (value + 1.0).abs() < 1e-12),
        "{e:?}"
    );
    assert_eq!(
        e.to_string(),
        "P0 is not positive semi-definite (smallest eigenvalue -1e0)"
    );
}

#[test]
fn a_failed_cholesky_names_the_pivot_and_its_value() {
    // the innovation covariance S = P + R of a P given indefinite
    let f = ekf();
    let mut est = prior();
    est.p = indefinite();
    let e = f
        .update(&mut est, &mut f.new_workspace(), &[0.0, 1.0], &[0.0])
        .unwrap_err();
    match &e {
        Error::CholeskyFailed {
            what: "innovation covariance S",
            index: 1,
            name,
            value,
        } => {
            assert_eq!(name, "z[1]");
            // the pivot (1 − 4/1 with R's 1e-6), not the diagonal entry S₁₁ ≈ 1
            assert!((value + 3.0).abs() < 1e-5, "{value}");
        }
        e => panic!("{e:?}"),
    }
    assert!(e
        .to_string()
        .starts_with("innovation covariance S is not positive definite: the Cholesky pivot of z[1] (row 1) is -2.99"));

    // the UKF's sigma points of that P
    let f = ukf(ProcessNoise::Additive(DMatrix::identity(2, 2) * 1e-8));
    assert_eq!(
        predict_error(&f, &mut est),
        "P (for the sigma points) is not positive definite: the Cholesky pivot of x[1] (row 1) is -3e0"
    );
    // the augmented UKF's blockdiag(P, Qv)
    let f = ukf(ProcessNoise::Input(dmatrix![1.0]));
    assert_eq!(
        predict_error(&f, &mut est),
        "blockdiag(P, Qv) (for the sigma points) is not positive definite: the Cholesky pivot of x[1] (row 1) is -3e0"
    );
    // a public sigma_points call names the entries x[i] too
    let w = ekf::SigmaWeights::new(2, &UkfSettings::default()).unwrap();
    let (mut l, mut chi) = (DMatrix::zeros(2, 2), DMatrix::zeros(2, 5));
    let e = ekf::sigma_points(&[0.0, 0.0], &indefinite(), &w, &mut l, &mut chi).unwrap_err();
    assert!(matches!(e, Error::CholeskyFailed { index: 1, value, .. } if value == -3.0));
}

#[test]
fn singular_covariances_of_a_run_name_their_pivot() {
    // nothing uncertain and no process noise: P stays 0
    let f = Ekf::new(
        system(),
        both_measured(),
        ProcessNoise::Additive(DMatrix::zeros(2, 2)),
        DMatrix::identity(2, 2),
        EkfSettings::default(),
    )
    .unwrap();
    let prior = Gaussian::new(&[0.0, 1.0], DMatrix::zeros(2, 2)).unwrap();
    let (u, z) = (vec![0.0; 3], vec![0.0, 1.0, 0.01, 1.0, 0.02, 1.0]);
    let truth = vec![0.0, 1.0, 0.01, 1.0, 0.02, 1.0];
    let none = None::<&ekf::linear::LinearOutput>;
    let e = run(
        &f,
        none,
        &prior,
        &u,
        &z,
        Some(&truth),
        RunOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "the filter diverged at sample 0: P (for the NEES) is not positive definite: the Cholesky pivot of x[0] (row 0) is 0e0"
    );
    let opts = RunOptions {
        store_for_smoother: true,
        ..Default::default()
    };
    let out = run(&f, none, &prior, &u, &z, None, opts).unwrap();
    let e = rts_smooth(&out).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P_{k+1|k} (smoother) is not positive definite: the Cholesky pivot of x[0] (row 0) is 0e0"
    );
    // with the model's names, as a robot filter gives them
    let e =
        ekf::smoother::rts_smooth_named(&out, |i| ["position", "velocity"][i].into()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P_{k+1|k} (smoother) is not positive definite: the Cholesky pivot of position (row 0) is 0e0"
    );
}

#[test]
fn bias_states_are_named_after_their_measurement_row() {
    let sys = BiasSystem::for_rows(system(), vec![1]);
    let meas = BiasMeasurement::new(both_measured(), vec![1]).unwrap();
    let qv = DMatrix::identity(2, 2);
    let f = Ekf::new(
        sys,
        meas,
        ProcessNoise::Input(qv),
        DMatrix::identity(2, 2),
        EkfSettings::default(),
    )
    .unwrap();
    assert_eq!(f.state_name(1), "x[1]");
    assert_eq!(f.state_name(2), "bias of measurement row 1");
    let p0 = DMatrix::from_diagonal(&nalgebra::dvector![1.0, 1.0, -1e-6]);
    let e = f.prior(&[0.0, 1.0, 0.0], p0).unwrap_err();
    assert_eq!(
        e.to_string(),
        "P0 is not positive semi-definite: the variance of bias of measurement row 1 (row 2) is -1e-6"
    );
    let e = Ekf::new(
        BiasSystem::for_rows(system(), vec![1]),
        BiasMeasurement::new(both_measured(), vec![1]).unwrap(),
        ProcessNoise::Input(dmatrix![1.0, 0.0; 0.0, -1.0]),
        DMatrix::identity(2, 2),
        EkfSettings::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "Qv is not positive semi-definite: the variance of random walk of the bias of measurement row 1 (row 1) is -1e0"
    );
    // without the rows, the bias states are numbered
    let sys = BiasSystem::new(system(), 1);
    let meas = BiasMeasurement::new(both_measured(), vec![1]).unwrap();
    let f = Ekf::new(
        sys,
        meas,
        ProcessNoise::Additive(DMatrix::identity(3, 3)),
        DMatrix::identity(2, 2),
        EkfSettings::default(),
    )
    .unwrap();
    assert_eq!(f.state_name(2), "bias state 0");
}

/// The monitor's divergence: a position sensor that starts to drift at sample 200
/// (1 m, then 1 m more per sample, against a velocity sensor that stays true) makes
/// every innovation from there inconsistent, so the monitor with its defaults (NIS per
/// row above 10⁴ for 100 samples) reports the divergence at sample 299, naming its cause.
mod divergence {
    use super::*;
    use ekf::monitor::{DivergenceMonitor, DivergenceSettings};

    const FAULT: usize = 200;

    /// The true constant-velocity motion from the prior's mean, both entries measured
    /// with 1e-3 noise of a fixed pattern; with `fault`, position drifts from [`FAULT`].
    fn log(fault: bool) -> (Vec<f64>, Vec<f64>) {
        let m = 400;
        let (mut u, mut z) = (vec![0.0; m], Vec::with_capacity(2 * m));
        for k in 0..m {
            let t = k as f64 * TS;
            let wobble = 1e-3 * ((k * 7 % 13) as f64 / 6.0 - 1.0);
            let drift = if fault && k >= FAULT {
                1.0 + (k - FAULT) as f64
            } else {
                0.0
            };
            z.extend([t + wobble + drift, 1.0 - wobble]);
            u[k] = 0.0;
        }
        (u, z)
    }

    #[test]
    fn a_drifting_sensor_is_a_divergence_at_the_sample_that_completes_the_run() {
        let (u, z) = log(true);
        let f = ekf();
        let none: Option<&ekf::linear::LinearOutput> = None;
        let monitored = RunOptions {
            divergence: Some(DivergenceSettings::default()),
            ..RunOptions::default()
        };
        let err = run(&f, none, &prior(), &u, &z, None, monitored).unwrap_err();
        match &err {
            Error::Diverged { step, source } => {
                assert_eq!(*step, FAULT + 99);
                match source.as_ref() {
                    Error::Inconsistent {
                        samples,
                        threshold,
                        peak,
                        ..
                    } => {
                        assert_eq!(*samples, 100);
                        assert_eq!(*threshold, 1e4);
                        assert!(*peak > 1e4);
                    }
                    other => panic!("expected an inconsistency, got {other}"),
                }
            }
            other => panic!("expected a divergence, got {other}"),
        }
        assert!(
            err.to_string().contains("sample 299") && err.to_string().contains("100 samples"),
            "{err}"
        );
        // without the monitor (the default) the same run goes on: the EKF stays finite
        let out = run(&f, none, &prior(), &u, &z, None, RunOptions::default()).unwrap();
        assert!(out.nis[FAULT..].iter().all(|&v| v / 2.0 > 1e4));
    }

    #[test]
    fn a_consistent_run_is_no_divergence_and_a_looser_monitor_waits_longer() {
        let (u, z) = log(false);
        let none: Option<&ekf::linear::LinearOutput> = None;
        let monitored = RunOptions {
            divergence: Some(DivergenceSettings::default()),
            ..RunOptions::default()
        };
        let out = run(&ekf(), none, &prior(), &u, &z, None, monitored).unwrap();
        assert!(out.nis.iter().all(|&v| v / 2.0 < 1e4));
        let (u, z) = log(true);
        let opts = RunOptions {
            divergence: Some(DivergenceSettings {
                nis_per_row: 1e4,
                samples: 150,
            }),
            ..RunOptions::default()
        };
        match run(&ekf(), none, &prior(), &u, &z, None, opts).unwrap_err() {
            Error::Diverged { step, .. } => assert_eq!(step, FAULT + 149),
            other => panic!("expected a divergence, got {other}"),
        }
    }

    #[test]
    fn a_monitor_counts_only_consecutive_inconsistent_samples() {
        let mut m = DivergenceMonitor::new(DivergenceSettings {
            nis_per_row: 10.0,
            samples: 3,
        })
        .unwrap();
        let info = |nis: f64, n_active: usize| ekf::UpdateInfo {
            nis,
            n_active,
            log_likelihood: 0.0,
        };
        for nis in [50.0, 50.0, 1.0, 50.0, 50.0] {
            m.observe(&info(nis, 2)).unwrap(); // 25 per row twice, broken by a 0.5
        }
        m.observe(&info(1e3, 0)).unwrap(); // nothing measured: no evidence, the run stands
        assert_eq!(m.run_length(), 2);
        assert!(matches!(
            m.observe(&info(50.0, 2)),
            Err(Error::Inconsistent { samples: 3, .. })
        ));
        assert_eq!(m.run_length(), 0);
        for bad in [
            DivergenceSettings {
                nis_per_row: 1.0,
                samples: 3,
            },
            DivergenceSettings {
                nis_per_row: f64::NAN,
                samples: 3,
            },
            DivergenceSettings {
                nis_per_row: 10.0,
                samples: 0,
            },
        ] {
            assert!(
                matches!(
                    DivergenceMonitor::new(bad),
                    Err(Error::InvalidSetting { .. })
                ),
                "{bad:?}"
            );
        }
    }
}
