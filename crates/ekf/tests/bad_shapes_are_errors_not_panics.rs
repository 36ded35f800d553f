//! What a caller can get wrong in the public API — the size of a vector or matrix, an
//! estimate whose public fields were changed, another filter's workspace, a run
//! assembled by hand — is an error naming the argument, not a panic.

use ekf::bias::{BiasMeasurement, BiasOutput, BiasSystem};
use ekf::linear::{LinearMeasurement, LinearOutput, LinearSystem};
use ekf::model::{MeasurementModel, OutputModel, SystemModel};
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
