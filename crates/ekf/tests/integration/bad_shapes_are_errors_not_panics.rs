//! What a caller can get wrong in the public API — the size of a vector or matrix, an
//! estimate whose public fields were changed, another filter's workspace, a run
//! assembled by hand — is an error naming the argument, not a panic.
//!
//! The proptest at the end draws whole filters at random — models, covariances and
//! settings of any shapes and values (NaN, ±inf, 1e300, subnormals, non-symmetric and
//! indefinite matrices) — and steps them with measurements and inputs of any length:
//! every call returns `Ok` or `Err`, none panics.

use ekf::bias::{BiasMeasurement, BiasOutput, BiasSystem};
use ekf::linear::{LinearMeasurement, LinearOutput, LinearSystem};
use ekf::model::{
    LinearizedMeasurementModel, LinearizedSystemModel, MeasurementModel, OutputModel, SystemModel,
};
use ekf::run::{run, RunOptions};
use ekf::smoother::rts_smooth;
use ekf::{
    sigma_points, Ekf, EkfSettings, Error, Estimator, Gaussian, ProcessNoise, SigmaWeights, Ukf,
    UkfSettings,
};
use nalgebra::{dmatrix, DMatrix};

fn system() -> LinearSystem {
    LinearSystem::new(
        dmatrix![1.0, 0.01; 0.0, 1.0],
        dmatrix![0.0; 0.01],
        dmatrix![0.0; 0.01],
    )
    .unwrap()
}

fn measurement() -> LinearMeasurement {
    LinearMeasurement::new(dmatrix![1.0, 0.0], DMatrix::zeros(1, 1)).unwrap()
}

fn ekf_of(sys: LinearSystem) -> Ekf<LinearSystem, LinearMeasurement> {
    let n = sys.nx();
    let meas = LinearMeasurement::new(DMatrix::identity(1, n), DMatrix::zeros(1, 1)).unwrap();
    let q = ProcessNoise::Additive(DMatrix::identity(n, n) * 1e-6);
    Ekf::new(sys, meas, q, dmatrix![1e-4], EkfSettings::default()).unwrap()
}

/// `Err(DimensionMismatch)` naming `what`.
fn mismatch<T: std::fmt::Debug>(r: Result<T, Error>, what: &str) {
    match r {
        Err(Error::DimensionMismatch { what: w, .. }) if w == what => {}
        other => panic!("expected a dimension mismatch of {what}, got {other:?}"),
    }
}

#[test]
fn the_column_defaults_check_their_shapes() {
    let sys = system();
    let x = DMatrix::zeros(2, 5);
    mismatch(
        sys.transition_columns(&mut (), &x, &[0.0], &mut DMatrix::zeros(2, 4)),
        "x_next (one state per column)",
    );
    mismatch(
        sys.transition_columns(
            &mut (),
            &DMatrix::zeros(3, 5),
            &[0.0],
            &mut DMatrix::zeros(3, 5),
        ),
        "x (one state per column)",
    );
    let meas = measurement();
    mismatch(
        meas.measure_columns(&mut (), &x, &[0.0], &mut DMatrix::zeros(1, 4)),
        "z (one measurement per column)",
    );
    let mut y = DMatrix::zeros(2, 5);
    sys.transition_columns(&mut (), &x, &[0.0], &mut y).unwrap();
}

#[test]
fn sigma_points_check_their_shapes() {
    let w = SigmaWeights::new(2, &UkfSettings::default()).unwrap();
    let p = DMatrix::identity(2, 2);
    let mut l = DMatrix::zeros(2, 2);
    mismatch(
        sigma_points(&[0.0, 0.0], &p, &w, &mut l, &mut DMatrix::zeros(2, 4)),
        "chi (the sigma points)",
    );
    mismatch(
        sigma_points(&[0.0], &p, &w, &mut l, &mut DMatrix::zeros(2, 5)),
        "x (the sigma points' mean)",
    );
    mismatch(
        sigma_points(
            &[0.0, 0.0],
            &DMatrix::identity(3, 3),
            &w,
            &mut l,
            &mut DMatrix::zeros(2, 5),
        ),
        "P (the sigma points' covariance)",
    );
    mismatch(
        sigma_points(
            &[0.0, 0.0],
            &p,
            &w,
            &mut DMatrix::zeros(1, 1),
            &mut DMatrix::zeros(2, 5),
        ),
        "l (the Cholesky factor's storage)",
    );
}

#[test]
fn linear_and_bias_models_check_their_arguments() {
    let sys = system();
    let mut x_next = [0.0; 2];
    mismatch(
        sys.transition(&mut (), &[0.0], &[0.0], None, &mut x_next),
        "x",
    );
    mismatch(
        sys.transition(&mut (), &[0.0; 2], &[0.0; 2], None, &mut x_next),
        "u",
    );
    mismatch(
        sys.transition(&mut (), &[0.0; 2], &[0.0], Some(&[]), &mut x_next),
        "w",
    );
    let meas = measurement();
    mismatch(meas.measure(&mut (), &[0.0; 2], &[0.0], &mut [0.0; 2]), "z");
    let out = LinearOutput::new(dmatrix![1.0, 0.0]);
    mismatch(out.output(&mut (), &[0.0; 3], &mut [0.0], None), "x");
    mismatch(
        out.output(
            &mut (),
            &[0.0; 2],
            &mut [0.0],
            Some(&mut DMatrix::zeros(1, 3)),
        ),
        "∂y/∂x",
    );

    let bsys = BiasSystem::for_rows(system(), vec![0]);
    let mut d = bsys.new_data();
    mismatch(
        bsys.transition(&mut d, &[0.0; 2], &[0.0], None, &mut [0.0; 3]),
        "x",
    );
    mismatch(
        bsys.transition(&mut d, &[0.0; 3], &[0.0], Some(&[0.0]), &mut [0.0; 3]),
        "w",
    );
    let bmeas = BiasMeasurement::new(measurement(), vec![0]).unwrap();
    let mut d = bmeas.new_data();
    mismatch(bmeas.measure(&mut d, &[0.0; 2], &[0.0], &mut [0.0]), "x");
    let bout = BiasOutput::new(LinearOutput::new(dmatrix![1.0, 0.0]), 2);
    let mut d = bout.new_data();
    mismatch(bout.output(&mut d, &[0.0], &mut [0.0], None), "x");
}

#[test]
fn an_estimate_of_the_wrong_size_is_an_error() {
    let f = ekf_of(system());
    let mut ws = f.new_workspace();
    let mut est = Gaussian::new(&[0.0, 1.0], DMatrix::identity(2, 2)).unwrap();
    est.p = DMatrix::identity(3, 3);
    mismatch(f.update(&mut est, &mut ws, &[0.0], &[0.0]), "P");
    mismatch(f.predict(&mut est, &mut ws, &[0.0]), "P");
    let u = ProcessNoise::Input(dmatrix![1.0]);
    let ukf = Ukf::new(
        system(),
        measurement(),
        u,
        dmatrix![1e-4],
        UkfSettings::default(),
    )
    .unwrap();
    mismatch(ukf.predict(&mut est, &mut ukf.new_workspace(), &[0.0]), "P");
    est.p = DMatrix::identity(2, 2);
    est.x = nalgebra::dvector![0.0];
    mismatch(
        ukf.update(&mut est, &mut ukf.new_workspace(), &[0.0], &[0.0]),
        "x̂",
    );
}

#[test]
fn another_filters_workspace_is_an_error() {
    let small = ekf_of(system());
    let big = ekf_of(
        LinearSystem::new(
            DMatrix::identity(3, 3),
            DMatrix::zeros(3, 1),
            DMatrix::zeros(3, 1),
        )
        .unwrap(),
    );
    let mut est = Gaussian::new(&[0.0, 1.0], DMatrix::identity(2, 2)).unwrap();
    let update = small
        .update(&mut est, &mut big.new_workspace(), &[0.0], &[0.0])
        .unwrap_err();
    let predict = small
        .predict(&mut est, &mut big.new_workspace(), &[0.0])
        .unwrap_err();
    for e in [update, predict] {
        assert!(
            matches!(
                e,
                Error::InvalidSetting {
                    name: "workspace",
                    ..
                }
            ),
            "{e:?}"
        );
    }
}

#[test]
fn a_run_assembled_by_hand_is_checked_before_smoothing() {
    let f = ekf_of(system());
    let prior = Gaussian::new(&[0.0, 1.0], DMatrix::identity(2, 2)).unwrap();
    let opts = RunOptions {
        store_for_smoother: true,
        ..Default::default()
    };
    let none = None::<&LinearOutput>;
    let mut out = run(&f, none, &prior, &[0.0; 4], &[0.0; 4], None, opts).unwrap();
    rts_smooth(&out).unwrap();
    out.smoother.as_mut().unwrap().a.pop();
    mismatch(rts_smooth(&out), "a (M × nx²)");
    out.x.pop();
    mismatch(rts_smooth(&out), "run x (M × nx)");
}

#[test]
fn a_measurement_of_no_rows_updates_nothing() {
    // the UKF's weighted mean of zero-row sigma points panicked ("chunk size must be
    // non-zero"); with no rows to measure, an update leaves the estimate as it was
    let none = LinearMeasurement::new(DMatrix::zeros(0, 2), DMatrix::zeros(0, 1)).unwrap();
    let q = ProcessNoise::Additive(DMatrix::identity(2, 2) * 1e-6);
    let ukf = Ukf::new(
        system(),
        none,
        q,
        DMatrix::zeros(0, 0),
        UkfSettings::default(),
    )
    .unwrap();
    let mut est = Gaussian::new(&[0.5, 1.0], DMatrix::identity(2, 2)).unwrap();
    let info = ukf
        .update(&mut est, &mut ukf.new_workspace(), &[], &[0.0])
        .unwrap();
    assert_eq!(info.n_active, 0);
    assert_eq!(est.x.as_slice(), &[0.5, 1.0]);
    ukf.predict(&mut est, &mut ukf.new_workspace(), &[0.0])
        .unwrap();
}

#[test]
fn ukf_settings_whose_weights_overflow_are_refused() {
    // κ = f64::MAX is finite, but α²(n + κ) is not: the weights were NaN
    let s = UkfSettings {
        alpha: 2.0,
        beta: 2.0,
        kappa: f64::MAX,
    };
    match SigmaWeights::new(2, &s) {
        Err(Error::InvalidSetting { name, .. }) => assert_eq!(name, "UKF α, β, κ"),
        other => panic!("expected an invalid setting, got {other:?}"),
    }
}

#[test]
fn a_system_without_states_is_refused() {
    let empty = LinearSystem::new(
        DMatrix::zeros(0, 0),
        DMatrix::zeros(0, 1),
        DMatrix::zeros(0, 0),
    )
    .unwrap();
    let meas = LinearMeasurement::new(DMatrix::zeros(1, 0), DMatrix::zeros(1, 1)).unwrap();
    let q = ProcessNoise::Additive(DMatrix::zeros(0, 0));
    for r in [
        Ekf::new(
            empty.clone(),
            meas.clone(),
            q.clone(),
            dmatrix![1.0],
            EkfSettings::default(),
        )
        .map(|_| ()),
        Ukf::new(empty, meas, q, dmatrix![1.0], UkfSettings::default()).map(|_| ()),
    ] {
        assert!(
            matches!(
                r,
                Err(Error::InvalidSetting {
                    name: "system model",
                    ..
                })
            ),
            "{r:?}"
        );
    }
}

// -- random filters of any shape: Ok or Err, never a panic ------------------------------

mod random {
    use super::*;
    use ekf::bias::{BiasMeasurement, BiasSystem};
    use ekf::consistency::average_chi2_interval;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngSeed};

    /// A number: mostly ordinary, often absurd.
    fn value() -> impl Strategy<Value = f64> {
        prop_oneof![
            6 => -2.0..2.0f64,
            2 => prop::sample::select(vec![
                0.0, -0.0, 1.0, 1e-300, 5e-324, f64::MIN_POSITIVE, 1e300, -1e300, f64::MAX,
                f64::NAN, f64::INFINITY, f64::NEG_INFINITY,
            ]),
            1 => any::<f64>(),
        ]
    }

    fn vector(len: usize) -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(value(), len)
    }

    fn matrix(rows: usize, cols: usize) -> impl Strategy<Value = DMatrix<f64>> {
        vector(rows * cols).prop_map(move |v| DMatrix::from_vec(rows, cols, v))
    }

    /// A size: usually `n`, sometimes one off (or zero).
    fn size(n: usize) -> impl Strategy<Value = usize> {
        prop_oneof![6 => Just(n), 1 => Just(n + 1), 1 => Just(n.saturating_sub(1)), 1 => Just(0)]
    }

    /// An n × n covariance-like matrix: a diagonal, a dense PSD one, or anything.
    fn covariance(n: usize) -> impl Strategy<Value = DMatrix<f64>> {
        prop_oneof![
            prop::collection::vec(1e-9..10.0f64, n).prop_map(|d| DMatrix::from_diagonal(&d.into())),
            matrix(n, n).prop_map(|a| &a * a.transpose()),
            matrix(n, n),
        ]
    }

    /// Every piece of a filter, each of its own (perhaps wrong) size.
    #[derive(Debug)]
    struct Parts {
        a: DMatrix<f64>,
        bu: DMatrix<f64>,
        g: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
        q: DMatrix<f64>,
        input_noise: bool,
        r: DMatrix<f64>,
        joseph: bool,
        ukf: UkfSettings,
        bias_rows: Option<Vec<usize>>,
        x0: Vec<f64>,
        p0: DMatrix<f64>,
        steps: Vec<(Vec<f64>, Vec<f64>)>,
    }

    fn parts() -> impl Strategy<Value = Parts> {
        (0..4usize, 0..3usize, 0..3usize, 0..4usize)
            .prop_flat_map(|(nx, nu, nw, nz)| {
                let shapes = (size(nx), size(nx), size(nu), size(nw), size(nz), size(nz));
                (Just((nx, nu, nw, nz)), shapes)
            })
            .prop_flat_map(|((nx, nu, nw, nz), (ra, rc, cu, cw, rz, rr))| {
                let models = (
                    matrix(ra, nx),
                    matrix(ra, cu),
                    matrix(ra, cw),
                    matrix(rz, rc),
                    matrix(rz, cu),
                );
                let noise = (
                    any::<bool>(),
                    prop_oneof![covariance(nx), covariance(nw)],
                    covariance(rr),
                );
                let settings = (
                    any::<bool>(),
                    (value(), value(), value()),
                    prop::option::of(prop::collection::vec(0..5usize, 0..3)),
                );
                let prior = (size(nx).prop_flat_map(vector), covariance(nx));
                let steps = prop::collection::vec(
                    (
                        size(nz).prop_flat_map(vector),
                        size(nu).prop_flat_map(vector),
                    ),
                    0..6,
                );
                (models, noise, settings, prior, steps)
            })
            .prop_map(
                |(
                    (a, bu, g, c, d),
                    (input_noise, q, r),
                    (joseph, (alpha, beta, kappa), bias_rows),
                    (x0, p0),
                    steps,
                )| Parts {
                    a,
                    bu,
                    g,
                    c,
                    d,
                    q,
                    input_noise,
                    r,
                    joseph,
                    ukf: UkfSettings { alpha, beta, kappa },
                    bias_rows,
                    x0,
                    p0,
                    steps,
                },
            )
    }

    /// Step `f` through `p.steps` from the prior, then run it and smooth the run: any
    /// result is fine, a panic is not.
    fn exercise<E: Estimator>(f: &E, p: &Parts) {
        let mut ws = f.new_workspace();
        let Ok(mut est) = f.prior(&p.x0, p.p0.clone()) else {
            let _ = Gaussian::new(&p.x0, p.p0.clone());
            return;
        };
        for (z, u) in &p.steps {
            let _ = f.update(&mut est, &mut ws, z, u);
            let _ = f.predict(&mut est, &mut ws, u);
            let _ = f.innovation(&ws);
        }
        let (u, z): (Vec<f64>, Vec<f64>) = (
            p.steps.iter().flat_map(|s| s.1.clone()).collect(),
            p.steps.iter().flat_map(|s| s.0.clone()).collect(),
        );
        let opts = RunOptions {
            store_covariance: true,
            store_for_smoother: true,
            ..Default::default()
        };
        if let Ok(prior) = f.prior(&p.x0, p.p0.clone()) {
            if let Ok(out) = run(f, None::<&LinearOutput>, &prior, &u, &z, None, opts) {
                let _ = rts_smooth(&out);
            }
        }
    }

    fn filters_of(p: &Parts) {
        let Ok(sys) = LinearSystem::new(p.a.clone(), p.bu.clone(), p.g.clone()) else {
            return;
        };
        let Ok(meas) = LinearMeasurement::new(p.c.clone(), p.d.clone()) else {
            return;
        };
        let noise = if p.input_noise {
            ProcessNoise::Input(p.q.clone())
        } else {
            ProcessNoise::Additive(p.q.clone())
        };
        match &p.bias_rows {
            None => both_filters(sys, meas, noise, p),
            Some(rows) => {
                let Ok(bmeas) = BiasMeasurement::new(meas, rows.clone()) else {
                    return;
                };
                both_filters(BiasSystem::for_rows(sys, rows.clone()), bmeas, noise, p);
            }
        }
    }

    /// The EKF and the UKF on `sys` and `meas`, each exercised if it could be built.
    fn both_filters<S, M>(sys: S, meas: M, noise: ProcessNoise, p: &Parts)
    where
        S: LinearizedSystemModel + Clone,
        M: LinearizedMeasurementModel + Clone,
    {
        let ekf_settings = EkfSettings { joseph: p.joseph };
        if let Ok(f) = Ekf::new(
            sys.clone(),
            meas.clone(),
            noise.clone(),
            p.r.clone(),
            ekf_settings,
        ) {
            exercise(&f, p);
        }
        if let Ok(f) = Ukf::new(sys, meas, noise, p.r.clone(), p.ukf) {
            exercise(&f, p);
        }
    }

    proptest! {
        #![proptest_config(Config { cases: 256, rng_seed: RngSeed::Fixed(13), ..Config::default() })]

        #[test]
        fn random_filters_return_errors_not_panics(p in parts()) {
            filters_of(&p);
        }

        #[test]
        fn chi2_intervals_are_finite_or_errors(dof in value(), samples in prop_oneof![0..10usize, Just(usize::MAX), 1usize..1usize << 40], prob in value()) {
            if let Ok((lo, hi)) = average_chi2_interval(dof, samples, prob) {
                prop_assert!(lo.is_finite() && hi.is_finite() && lo <= hi, "({lo}, {hi})");
            }
        }
    }

    #[test]
    fn chi2_intervals_of_huge_tiny_or_infinite_dof_return_or_are_refused() {
        // the incomplete gamma function's inversion never returned at 1e300 and
        // panicked at 1e18; an infinite dof is no distribution
        let (lo, hi) = average_chi2_interval(1e300, 1, 0.95).unwrap();
        assert!(
            lo <= 1e300 && 1e300 <= hi && (hi - lo) / 1e300 < 1e-140,
            "({lo}, {hi})"
        );
        let (lo, hi) = average_chi2_interval(8.0, 1 << 60, 0.95).unwrap();
        assert!(
            (lo - 8.0).abs() < 1e-6 && (hi - 8.0).abs() < 1e-6,
            "({lo}, {hi})"
        );
        assert!(average_chi2_interval(f64::INFINITY, 1, 0.95).is_err());
        // a subnormal dof panicked inside the incomplete gamma function
        assert!(average_chi2_interval(5e-324, 2, 0.5).is_err());
        // a probability within 1e-16 of 1 has no finite upper end
        assert!(average_chi2_interval(8.0, 1, 1.0 - 1e-16).is_err());
    }
}
