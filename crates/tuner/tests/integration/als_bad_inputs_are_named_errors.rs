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

mod time_varying {
    use ekf::linear::{LinearMeasurement, LinearSystem};
    use ekf::Gaussian;
    use nalgebra::{dmatrix, DMatrix};
    use tuner::tuning::als::{als_time_varying, AlsTimeVaryingSettings};
    use tuner::Error;

    fn run(
        g: DMatrix<f64>, z: &[f64], prior: &Gaussian, qv0: &DMatrix<f64>,
        s: &AlsTimeVaryingSettings,
    ) -> Result<tuner::AlsTimeVaryingResult, Error> {
        let sys = LinearSystem::new(dmatrix![0.9, 0.2; 0.0, 0.7], DMatrix::zeros(2, 0), g).unwrap();
        let meas = LinearMeasurement::new(dmatrix![1.0, 0.0], DMatrix::zeros(1, 0)).unwrap();
        als_time_varying(&sys, &meas, &[], z, prior, qv0, &dmatrix![1.0], s)
    }

    fn log(m: usize) -> Vec<f64> {
        (0..m)
            .map(|k| ((k * 7919) % 1000) as f64 / 500.0 - 1.0)
            .collect()
    }

    fn prior() -> Gaussian {
        Gaussian::new(&[0.0, 0.0], DMatrix::identity(2, 2)).unwrap()
    }

    #[test]
    fn settings_out_of_range() {
        let z = log(500);
        let eye = DMatrix::identity(2, 2);
        for s in [
            AlsTimeVaryingSettings {
                lags: 0,
                ..Default::default()
            },
            AlsTimeVaryingSettings {
                guess: 0.0,
                ..Default::default()
            },
            AlsTimeVaryingSettings {
                guess: f64::NAN,
                ..Default::default()
            },
            AlsTimeVaryingSettings {
                trace_penalty: -1.0,
                ..Default::default()
            },
            AlsTimeVaryingSettings {
                rank_tol: 1.0,
                ..Default::default()
            },
        ] {
            assert!(
                matches!(
                    run(eye.clone(), &z, &prior(), &eye, &s),
                    Err(Error::InvalidSetting { .. })
                ),
                "{s:?}"
            );
        }
    }

    #[test]
    fn logs_and_covariances_that_do_not_fit() {
        let s = AlsTimeVaryingSettings::default();
        let eye = DMatrix::identity(2, 2);
        // too short for burn-in + lags
        assert!(matches!(
            run(eye.clone(), &log(215), &prior(), &eye, &s),
            Err(Error::LengthMismatch { .. })
        ));
        // a missing measurement
        let mut z = log(500);
        z[300] = f64::NAN;
        assert!(matches!(
            run(eye.clone(), &z, &prior(), &eye, &s),
            Err(Error::NonFinite { index: 300, .. })
        ));
        // a guess that is not diagonal, or not of the noise inputs' size
        let z = log(500);
        assert!(matches!(
            run(eye.clone(), &z, &prior(), &dmatrix![1.0, 0.1; 0.1, 1.0], &s),
            Err(Error::InvalidSetting { name: "Qv0", .. })
        ));
        assert!(matches!(
            run(eye.clone(), &z, &prior(), &dmatrix![1.0], &s),
            Err(Error::LengthMismatch { .. })
        ));
        // a prior of the wrong size
        let p1 = Gaussian::new(&[0.0], dmatrix![1.0]).unwrap();
        assert!(matches!(
            run(eye.clone(), &z, &p1, &eye, &s),
            Err(Error::LengthMismatch { .. })
        ));
        // inputs for a system that has none
        let sys = LinearSystem::new(dmatrix![0.5], DMatrix::zeros(1, 0), dmatrix![1.0]).unwrap();
        let meas = LinearMeasurement::new(dmatrix![1.0], DMatrix::zeros(1, 0)).unwrap();
        let p = Gaussian::new(&[0.0], dmatrix![1.0]).unwrap();
        assert!(matches!(
            als_time_varying(
                &sys,
                &meas,
                &[1.0; 500],
                &z,
                &p,
                &dmatrix![1.0],
                &dmatrix![1.0],
                &s
            ),
            Err(Error::LengthMismatch { .. })
        ));
    }

    #[test]
    fn indistinguishable_noise_inputs_are_not_identifiable() {
        // two noise inputs entering through the same column of G
        let g = dmatrix![1.0, 1.0; 0.0, 0.0];
        let s = AlsTimeVaryingSettings::default();
        match run(g, &log(3000), &prior(), &DMatrix::identity(2, 2), &s) {
            Err(Error::NotIdentifiable { rank, parameters }) => {
                assert_eq!((rank, parameters), (2, 3));
            }
            other => panic!("expected NotIdentifiable, got {other:?}"),
        }
    }
}
