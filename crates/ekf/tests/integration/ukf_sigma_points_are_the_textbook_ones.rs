//! Sigma points and weights equal the scaled unscented transform's formulas
//! (Van der Merwe 2004, eq. 3.xx; filterpy's MerweScaledSigmaPoints).

use ekf::{sigma_points, SigmaWeights, UkfSettings};
use nalgebra::DMatrix;

#[test]
fn weights_and_points_match_the_formulas() {
    let n = 3;
    let x = [1.0, -2.0, 0.5];
    let p = DMatrix::from_row_slice(3, 3, &[2.0, 0.3, 0.1, 0.3, 1.0, -0.2, 0.1, -0.2, 0.5]);
    for (alpha, beta, kappa) in [
        (1.0, 2.0, 0.0),
        (0.5, 2.0, 1.0),
        (1e-3, 2.0, 0.0),
        (0.8, 0.0, 3.0 - 3.0),
    ] {
        let s = UkfSettings { alpha, beta, kappa };
        let w = SigmaWeights::new(n, &s).unwrap();
        let lambda = alpha * alpha * (n as f64 + kappa) - n as f64;
        let c = n as f64 + lambda;
        assert!((w.wm[0] - lambda / c).abs() < 1e-12 * (1.0 + (lambda / c).abs()));
        assert!(
            (w.wc[0] - (lambda / c + 1.0 - alpha * alpha + beta)).abs()
                < 1e-9 * (1.0 + w.wc[0].abs())
        );
        for i in 1..=2 * n {
            assert!((w.wm[i] - 0.5 / c).abs() < 1e-12 * (0.5 / c) && w.wm[i] == w.wc[i]);
        }
        assert!((w.wm.iter().sum::<f64>() - 1.0).abs() < 1e-9);
        let mut l = DMatrix::zeros(3, 3);
        let mut chi = DMatrix::zeros(3, 7);
        sigma_points(&x, &p, &w, &mut l, &mut chi).unwrap();
        let lower = p.clone().cholesky().unwrap().l();
        for i in 0..n {
            for r in 0..n {
                assert!((chi[(r, 1 + i)] - (x[r] + c.sqrt() * lower[(r, i)])).abs() < 1e-12);
                assert!((chi[(r, 1 + n + i)] - (x[r] - c.sqrt() * lower[(r, i)])).abs() < 1e-12);
            }
        }
        // the points reproduce the mean and covariance
        for r in 0..n {
            let m: f64 = (0..7).map(|k| w.wm[k] * chi[(r, k)]).sum();
            assert!((m - x[r]).abs() < 1e-9 * (1.0 + x[r].abs()) / alpha.powi(2).min(1.0));
        }
        let mut cov = DMatrix::zeros(3, 3);
        for k in 0..7 {
            let d = chi.column(k) - nalgebra::DVector::from_column_slice(&x);
            cov += w.wc[k] * &d * d.transpose();
        }
        assert!(
            (cov - &p).amax() < 1e-9 / alpha.powi(2).min(1.0),
            "covariance not reproduced for α = {alpha}"
        );
    }
}

#[test]
fn impossible_scaling_is_rejected() {
    assert!(SigmaWeights::new(
        3,
        &UkfSettings {
            alpha: 0.0,
            beta: 2.0,
            kappa: 0.0
        }
    )
    .is_err());
    assert!(SigmaWeights::new(
        3,
        &UkfSettings {
            alpha: 1.0,
            beta: 2.0,
            kappa: -3.0
        }
    )
    .is_err());
}
