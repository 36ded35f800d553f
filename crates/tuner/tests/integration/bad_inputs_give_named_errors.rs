//! Bad inputs are refused with the variant that names the problem.

use ekf::linear::{LinearMeasurement, LinearSystem};
use ekf::Gaussian;
use nalgebra::{dmatrix, DMatrix};
use tuner::optim::multistart::{minimize, MultiStartSettings};
use tuner::optim::sqp::{minimize_local, SqpSettings};
use tuner::optim::Bounds;
use tuner::tuning::als::{als_diagonal, AlsSettings, AlsSystem};
use tuner::tuning::lambda::{EkfProblem, StateOutput, TuningData};
use tuner::tuning::NoiseModel;
use tuner::Error;

fn problem(
    data: Vec<TuningData>,
) -> tuner::Result<EkfProblem<LinearSystem, LinearMeasurement, StateOutput>> {
    let sys = LinearSystem::new(
        DMatrix::identity(4, 4) * 0.9,
        DMatrix::zeros(4, 1),
        DMatrix::zeros(4, 0),
    )
    .unwrap();
    let meas = LinearMeasurement::new(
        dmatrix![1.0, 0.0, 0.0, 0.0; 0.0, 0.0, 1.0, 0.0],
        DMatrix::zeros(2, 1),
    )
    .unwrap();
    let noise = NoiseModel::lambda(DMatrix::identity(4, 4), DMatrix::identity(2, 2), 1)?;
    EkfProblem::new(sys, meas, StateOutput(vec![0, 1]), data, noise)
}

fn data(m: usize) -> TuningData {
    TuningData {
        u: vec![0.0; m],
        z: vec![0.0; 2 * m],
        y_true: vec![0.0; 2 * m],
        prior: Gaussian::new(&[0.0; 4], DMatrix::identity(4, 4)).unwrap(),
    }
}

#[test]
fn empty_data() {
    assert!(matches!(problem(vec![]), Err(Error::EmptyData { .. })));
    assert!(matches!(
        problem(vec![data(0)]),
        Err(Error::EmptyData { .. })
    ));
}

#[test]
fn lengths_that_disagree() {
    let mut d = data(10);
    d.z.pop();
    match problem(vec![d]) {
        Err(Error::LengthMismatch { what, .. }) => assert!(what.contains('z'), "{what}"),
        other => panic!("{:?}", other.err()),
    }
    assert!(matches!(
        NoiseModel::lambda(DMatrix::identity(6, 6), DMatrix::identity(2, 2), 2),
        Err(Error::LengthMismatch { .. })
    ));
}

#[test]
fn nan_in_inputs() {
    let mut d = data(10);
    d.u[3] = f64::NAN;
    assert!(matches!(
        problem(vec![d]),
        Err(Error::NonFinite { index: 3, .. })
    ));
    let mut d = data(10);
    d.y_true[5] = f64::INFINITY;
    assert!(matches!(
        problem(vec![d]),
        Err(Error::NonFinite { index: 5, .. })
    ));
    // a NaN measurement means "not measured" and is fine
    let mut d = data(10);
    d.z[1] = f64::NAN;
    assert!(problem(vec![d]).is_ok());
    let f = |x: &[f64]| x[0] * x[0];
    let b = Bounds::uniform(1, -1.0, 1.0).unwrap();
    assert!(matches!(
        minimize_local(&f, &b, &[f64::NAN], &SqpSettings::default(), None, None),
        Err(Error::NonFinite { .. })
    ));
    let sys = AlsSystem::new(dmatrix![0.5], dmatrix![1.0], dmatrix![1.0], dmatrix![0.5]).unwrap();
    let mut y = vec![0.1; 500];
    y[7] = f64::NAN;
    assert!(matches!(
        als_diagonal(&sys, &y, &AlsSettings::default()),
        Err(Error::NonFinite { index: 7, .. })
    ));
}

#[test]
fn bounds_with_lo_above_hi() {
    match Bounds::new(vec![0.0, 2.0], vec![1.0, 1.0]) {
        Err(Error::InvalidBounds { index, lo, hi }) => assert_eq!((index, lo, hi), (1, 2.0, 1.0)),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        Bounds::new(vec![0.0], vec![f64::INFINITY]),
        Err(Error::InvalidBounds { .. })
    ));
    assert!(matches!(
        Bounds::new(vec![0.0], vec![1.0, 2.0]),
        Err(Error::LengthMismatch { .. })
    ));
}

#[test]
fn invalid_settings() {
    let f = |x: &[f64]| x[0] * x[0];
    let b = Bounds::uniform(1, -1.0, 1.0).unwrap();
    let s = MultiStartSettings {
        n_starts: 0,
        ..Default::default()
    };
    assert!(matches!(
        minimize(&f, &b, &[], &s, None, None),
        Err(Error::InvalidSetting {
            name: "n_starts",
            ..
        })
    ));
    let s = SqpSettings {
        fd_step: -1.0,
        ..Default::default()
    };
    assert!(matches!(
        minimize_local(&f, &b, &[0.5], &s, None, None),
        Err(Error::InvalidSetting {
            name: "fd_step",
            ..
        })
    ));
    // an unstable filter gain
    assert!(matches!(
        AlsSystem::new(dmatrix![1.5], dmatrix![1.0], dmatrix![1.0], dmatrix![0.0]),
        Err(Error::InvalidSetting { name: "L", .. })
    ));
}
