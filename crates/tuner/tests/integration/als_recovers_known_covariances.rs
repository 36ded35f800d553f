//! ALS on a simulated LTI system with known diagonal $Q_w$ and $R$ recovers them; a
//! system whose noise inputs cannot be told apart is reported as not identifiable.
//!
//! Tolerance: the sample autocovariances of M innovations have errors of standard
//! deviation $\approx \mathcal C_0/\sqrt M$ per entry, so $\lVert\delta b\rVert \approx
//! \sqrt{N p^2}\,\mathcal C_0/\sqrt M$ and $|\delta\theta_i| \le \lVert(\mathcal A^+)_{i,:}\rVert
//! \lVert\delta b\rVert$ (Cauchy–Schwarz). The test allows 3 times that bound.

use crate::common::{mistuned, simulate_diagonal};
use nalgebra::{dmatrix, DMatrix};
use tuner::tuning::als::{als_diagonal, AlsSettings};
use tuner::Error;

#[test]
fn diagonal_q_and_r_are_recovered() {
    let a = dmatrix![0.9, 0.2; 0.0, 0.7];
    let c = dmatrix![1.0, 0.0; 0.5, 1.0];
    let g = DMatrix::identity(2, 2);
    let (q, r) = ([0.5, 0.2], [0.1, 0.3]);
    let sys = mistuned(&a, &c, &g);
    let m = 200_000;
    let y = simulate_diagonal(&a, &c, &g, &q, &r, m, 11);
    let s = AlsSettings::default();
    let est = als_diagonal(&sys, &y, &s).unwrap();
    // tolerance from the sample size (module docs)
    let am = sys.als_matrix(s.lags).unwrap();
    let pinv = am.clone().pseudo_inverse(1e-12).unwrap();
    let theta = nalgebra::DVector::from_column_slice(&[q[0], q[1], r[0], r[1]]);
    let b = &am * &theta;
    let c0 = b.rows(0, 4).amax();
    let p = 2.0;
    let db = (s.lags as f64 * p * p).sqrt() * c0 / ((m - s.burn_in) as f64).sqrt();
    let got = [est.q[(0, 0)], est.q[(1, 1)], est.r[(0, 0)], est.r[(1, 1)]];
    for i in 0..4 {
        let tol = 3.0 * pinv.row(i).norm() * db;
        println!("θ{i}: true {}, ALS {:.5}, tol {:.5}", theta[i], got[i], tol);
        assert!(
            (got[i] - theta[i]).abs() <= tol,
            "θ{i}: {} vs {} (tol {tol})",
            got[i],
            theta[i]
        );
        // and the tolerance is meaningful (well below the value)
        assert!(tol < 0.5 * theta[i]);
    }
}

#[test]
fn trace_penalty_shrinks_q() {
    let a = dmatrix![0.9, 0.2; 0.0, 0.7];
    let c = dmatrix![1.0, 0.0];
    let g = DMatrix::identity(2, 2);
    let sys = mistuned(&a, &c, &g);
    let y = simulate_diagonal(&a, &c, &g, &[0.5, 0.2], &[0.1], 50_000, 3);
    let free = als_diagonal(&sys, &y, &AlsSettings::default()).unwrap();
    let penalised = AlsSettings {
        trace_penalty: 1.0,
        ..Default::default()
    };
    let pen = als_diagonal(&sys, &y, &penalised).unwrap();
    assert!(pen.q.trace() < free.q.trace());
}

#[test]
fn indistinguishable_noise_inputs_are_not_identifiable() {
    let a = dmatrix![0.9, 0.2; 0.0, 0.7];
    let c = dmatrix![1.0, 0.0];
    // two noise inputs entering through the same column
    let g = dmatrix![1.0, 1.0; 0.0, 0.0];
    let sys = mistuned(&a, &c, &g);
    let y = simulate_diagonal(&a, &c, &g, &[0.5, 0.2], &[0.1], 5_000, 1);
    match als_diagonal(&sys, &y, &AlsSettings::default()) {
        Err(Error::NotIdentifiable { rank, parameters }) => {
            assert_eq!(parameters, 3);
            assert_eq!(rank, 2);
        }
        other => panic!("expected NotIdentifiable, got {other:?}"),
    }
}
