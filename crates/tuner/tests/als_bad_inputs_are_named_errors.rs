//! Inputs of the ALS that do not fit give named errors, not panics: every public
//! function of `tuning::als` with sizes or settings a user chose.

use nalgebra::{dmatrix, DMatrix};
use tuner::tuning::als::{
    als_diagonal_from_innovations, sample_autocovariances, unvech, vech, AlsSettings, AlsSystem,
};
use tuner::Error;

fn system() -> AlsSystem {
    AlsSystem::new(dmatrix![0.5], dmatrix![1.0], dmatrix![1.0], dmatrix![0.5]).unwrap()
}

#[test]
fn unvech_of_the_wrong_length() {
    assert!(matches!(
        unvech(&[1.0, 2.0], 2),
        Err(Error::LengthMismatch { .. })
    ));
    let s = dmatrix![1.0, 2.0; 2.0, 3.0];
    assert_eq!(unvech(&vech(&s), 2).unwrap(), s);
    assert_eq!(unvech(&[], 0).unwrap(), DMatrix::<f64>::zeros(0, 0));
}

#[test]
fn autocovariances_of_no_channels_or_ragged_rows() {
    assert!(matches!(
        sample_autocovariances(&[1.0, 2.0], 0, 3),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        sample_autocovariances(&[1.0, 2.0, 3.0], 2, 3),
        Err(Error::LengthMismatch { .. })
    ));
    // lags beyond the log are zero, not an out-of-bounds read
    assert_eq!(
        sample_autocovariances(&[1.0, 2.0], 1, 4).unwrap(),
        vec![2.5, 2.0, 0.0, 0.0]
    );
}

#[test]
fn burn_in_that_overflows_is_a_length_error() {
    let s = AlsSettings {
        burn_in: usize::MAX,
        ..Default::default()
    };
    assert!(matches!(
        als_diagonal_from_innovations(&system(), &[0.1; 50], &s),
        Err(Error::LengthMismatch { .. })
    ));
}

#[test]
fn a_system_is_checked_at_construction() {
    // the fields are private: a system with inconsistent shapes cannot be built
    assert!(matches!(
        AlsSystem::new(
            dmatrix![0.5],
            dmatrix![1.0, 0.0],
            dmatrix![1.0],
            dmatrix![0.5]
        ),
        Err(Error::LengthMismatch { .. })
    ));
    assert!(matches!(
        AlsSystem::new(
            dmatrix![0.5],
            DMatrix::zeros(0, 1),
            dmatrix![1.0],
            DMatrix::zeros(1, 0)
        ),
        Err(Error::LengthMismatch { .. })
    ));
    let s = system();
    assert_eq!((s.a()[(0, 0)], s.l()[(0, 0)]), (0.5, 0.5));
}
