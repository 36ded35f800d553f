//! The full (PSD-constrained) ALS on simulated LTI systems: it recovers non-diagonal
//! $Q_w$ and $R$, agrees with the diagonal ALS on a diagonal truth, returns positive
//! semi-definite matrices where unconstrained least squares does not (with a residual no
//! larger than other PSD candidates), and reports systems whose full covariances cannot
//! be told apart as not identifiable.
//!
//! Tolerance (as in `als_recovers_known_covariances.rs`): the sample autocovariances of
//! M innovations have errors of standard deviation $\approx \mathcal C_0/\sqrt M$ per
//! entry, so $\lVert\delta b\rVert \approx \sqrt{N p^2}\,\max|\mathcal C_0|/\sqrt M$ and,
//! for the unknown $\theta_i$ of $\theta = (\mathrm{vech}\,Q_w, \mathrm{vech}\,R)$,
//! $|\delta\theta_i| \le \lVert(\mathcal A^+)_{i,:}\rVert\,\lVert\delta b\rVert$
//! (Cauchy–Schwarz), $\mathcal A$ the full ALS matrix. The tests allow 3 times that bound.
//! When the truth is interior to the PSD cone the constraint is inactive near it, so the
//! constrained estimate obeys the same bound.

use crate::common::mistuned;
use nalgebra::{dmatrix, DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tuner::tuning::als::{
    als_diagonal, als_psd, sample_autocovariances, unvech, vech, AlsSettings, AlsSystem,
};
use tuner::Error;

/// A square root $F$ with $FF^\top = S$ for a PSD (possibly singular) `s`.
fn sqrt_psd(s: &DMatrix<f64>) -> DMatrix<f64> {
    let e = s.clone().symmetric_eigen();
    let d = e.eigenvalues.map(|l| l.max(0.0).sqrt());
    &e.eigenvectors * DMatrix::from_diagonal(&d)
}

/// `m` measurements (row-major) of $x^+ = Ax + Gw$, $y = Cx + v$, $w \sim N(0, Q_w)$,
/// $v \sim N(0, R)$.
fn simulate(
    a: &DMatrix<f64>, c: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
    m: usize, seed: u64,
) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let (fq, fr) = (sqrt_psd(q), sqrt_psd(r));
    let mut normal = |k: usize| {
        DVector::from_iterator(
            k,
            (0..k).map(|_| {
                let e: f64 = StandardNormal.sample(&mut rng);
                e
            }),
        )
    };
    let mut x = DVector::zeros(a.nrows());
    let mut y = Vec::with_capacity(m * c.nrows());
    for _ in 0..m {
        let yk = c * &x + &fr * normal(r.nrows());
        y.extend_from_slice(yk.as_slice());
        x = a * &x + g * (&fq * normal(q.nrows()));
    }
    y
}

fn theta_of(q: &DMatrix<f64>, r: &DMatrix<f64>) -> DVector<f64> {
    DVector::from_vec([vech(q), vech(r)].concat())
}

/// The per-unknown statistical tolerance of the module docs.
fn tolerances(sys: &AlsSystem, theta: &DVector<f64>, s: &AlsSettings, samples: usize) -> Vec<f64> {
    let p = sys.c().nrows();
    let am = sys.als_matrix_full(s.lags).unwrap();
    let pinv = am.clone().pseudo_inverse(1e-12).unwrap();
    let c0 = (&am * theta).rows(0, p * p).amax();
    let db = ((s.lags * p * p) as f64).sqrt() * c0 / (samples as f64).sqrt();
    (0..theta.len())
        .map(|i| 3.0 * pinv.row(i).norm() * db)
        .collect()
}

fn min_eig(s: &DMatrix<f64>) -> f64 {
    s.clone().symmetric_eigenvalues().min()
}

fn residual(
    sys: &AlsSystem, lags: usize, b: &DVector<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>,
) -> f64 {
    (sys.als_matrix_full(lags).unwrap() * theta_of(q, r) - b).norm()
}

fn two_by_two_system() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    (
        dmatrix![0.9, 0.2; 0.0, 0.7],
        dmatrix![1.0, 0.0; 0.5, 1.0],
        DMatrix::identity(2, 2),
    )
}

#[test]
fn full_matrix_extends_the_diagonal_one() {
    let (a, c, g) = two_by_two_system();
    let sys = mistuned(&a, &c, &g);
    let (d, f) = (sys.als_matrix(5).unwrap(), sys.als_matrix_full(5).unwrap());
    assert_eq!(f.ncols(), 6);
    // vech order: q00 q10 q11 r00 r10 r11; the diagonal columns are the diagonal ALS's
    for (dc, fc) in [(0, 0), (1, 2), (2, 3), (3, 5)] {
        assert!((d.column(dc) - f.column(fc)).amax() <= 1e-12 * d.amax());
    }
    // and the model is linear: 𝒜 θ is the autocovariance of a non-diagonal pair
    let (q, r) = (
        dmatrix![0.5, 0.1; 0.1, 0.2],
        dmatrix![0.1, -0.05; -0.05, 0.3],
    );
    let b = &f * theta_of(&q, &r);
    let bq = &f * theta_of(&q, &DMatrix::zeros(2, 2));
    let br = &f * theta_of(&DMatrix::zeros(2, 2), &r);
    assert!((b - bq - br).amax() <= 1e-12);
}

#[test]
fn non_diagonal_q_and_r_are_recovered() {
    let (a, c, g) = two_by_two_system();
    let rho_q: f64 = 0.5;
    let q = dmatrix![0.5, rho_q * (0.5f64 * 0.2).sqrt(); rho_q * (0.5f64 * 0.2).sqrt(), 0.2];
    let rho_r: f64 = -0.4;
    let r = dmatrix![0.2, rho_r * (0.2f64 * 0.3).sqrt(); rho_r * (0.2f64 * 0.3).sqrt(), 0.3];
    let sys = mistuned(&a, &c, &g);
    let m = 200_000;
    let y = simulate(&a, &c, &g, &q, &r, m, 21);
    let s = AlsSettings::default();
    let est = als_psd(&sys, &y, &s).unwrap();
    println!(
        "iterations {}, converged {}, residual {:.3e}",
        est.iterations, est.converged, est.residual
    );
    assert!(est.converged);
    assert_eq!(est.samples, m - s.burn_in);
    let theta = theta_of(&q, &r);
    let got = theta_of(&est.q, &est.r);
    let tol = tolerances(&sys, &theta, &s, est.samples);
    let names = ["q00", "q10", "q11", "r00", "r10", "r11"];
    for i in 0..6 {
        println!(
            "{}: true {:.5}, ALS {:.5}, tol {:.5}",
            names[i], theta[i], got[i], tol[i]
        );
        assert!(
            (got[i] - theta[i]).abs() <= tol[i],
            "{}: {} vs {} (tol {})",
            names[i],
            got[i],
            theta[i],
            tol[i]
        );
        // the tolerance is meaningful: the off-diagonals are told apart from zero
        assert!(
            tol[i] < 0.5 * theta[i].abs(),
            "{}: tol {} too loose",
            names[i],
            tol[i]
        );
    }
    assert!(est.q == est.q.transpose() && est.r == est.r.transpose());
}

#[test]
fn diagonal_truth_agrees_with_diagonal_als() {
    let (a, c, g) = two_by_two_system();
    let (q, r) = (dmatrix![0.5, 0.0; 0.0, 0.3], dmatrix![0.2, 0.0; 0.0, 0.3]);
    let sys = mistuned(&a, &c, &g);
    let m = 200_000;
    let y = simulate(&a, &c, &g, &q, &r, m, 5);
    let s = AlsSettings::default();
    let full = als_psd(&sys, &y, &s).unwrap();
    let diag = als_diagonal(&sys, &y, &s).unwrap();
    assert!(full.converged);
    let theta = theta_of(&q, &r);
    let tol_full = tolerances(&sys, &theta, &s, full.samples);
    // the diagonal estimator's own tolerance (its 𝒜 has only the diagonal columns)
    let ad = sys.als_matrix(s.lags).unwrap();
    let pinv_d = ad.clone().pseudo_inverse(1e-12).unwrap();
    let td = DVector::from_column_slice(&[0.5, 0.3, 0.2, 0.3]);
    let c0 = (&ad * &td).rows(0, 4).amax();
    let db = ((s.lags * 4) as f64).sqrt() * c0 / (full.samples as f64).sqrt();
    let tol_diag: Vec<f64> = (0..4).map(|i| 3.0 * pinv_d.row(i).norm() * db).collect();
    // diagonal entries: |full − diag| ≤ |full − truth| + |truth − diag|
    let pairs = [
        (full.q[(0, 0)], diag.q[(0, 0)], tol_full[0] + tol_diag[0]),
        (full.q[(1, 1)], diag.q[(1, 1)], tol_full[2] + tol_diag[1]),
        (full.r[(0, 0)], diag.r[(0, 0)], tol_full[3] + tol_diag[2]),
        (full.r[(1, 1)], diag.r[(1, 1)], tol_full[5] + tol_diag[3]),
    ];
    for (i, (f, d, t)) in pairs.iter().enumerate() {
        println!("diagonal entry {i}: PSD {f:.5}, diagonal ALS {d:.5}, tol {t:.5}");
        assert!((f - d).abs() <= *t, "entry {i}: {f} vs {d} (tol {t})");
        // meaningful: the sum of the two estimators' bounds is below the value itself
        assert!(*t < d.abs(), "entry {i}: tol {t} too loose");
    }
    // off-diagonals: zero within the statistical tolerance
    for (v, t) in [(full.q[(1, 0)], tol_full[1]), (full.r[(1, 0)], tol_full[4])] {
        println!("off-diagonal {v:.5}, tol {t:.5}");
        assert!(v.abs() <= t, "off-diagonal {v} (tol {t})");
    }
    // with the extra freedom the full fit is at least as good
    assert!(full.residual <= diag.residual * (1.0 + 1e-9));
}

#[test]
fn result_is_psd_where_least_squares_is_not() {
    let (a, c, g) = two_by_two_system();
    // w₁ = w₂: Q_w has a zero-variance direction (1, −1)
    let q = dmatrix![0.4, 0.4; 0.4, 0.4];
    let r = dmatrix![0.1, 0.0; 0.0, 0.3];
    let sys = mistuned(&a, &c, &g);
    let s = AlsSettings::default();
    let am = sys.als_matrix_full(s.lags).unwrap();
    let svd = am.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let mut found = None;
    for seed in 0..20 {
        let y = simulate(&a, &c, &g, &q, &r, 4_000, seed);
        let e = sys.innovations(&y).unwrap();
        let b = DVector::from_vec(sample_autocovariances(&e[s.burn_in * 2..], 2, s.lags).unwrap());
        let ls = svd.solve(&b, 1e-13 * smax).unwrap();
        let (q_ls, r_ls) = (
            unvech(&ls.as_slice()[..3], 2).unwrap(),
            unvech(&ls.as_slice()[3..], 2).unwrap(),
        );
        if min_eig(&q_ls) < -1e-3 * q.amax() {
            found = Some((y, b, q_ls, r_ls));
            break;
        }
    }
    let (y, b, q_ls, r_ls) = found.expect("some seed gives an indefinite least-squares Q_w");
    println!(
        "unconstrained Q_w eigenvalues {:?}",
        q_ls.clone().symmetric_eigenvalues()
    );
    let est = als_psd(&sys, &y, &s).unwrap();
    assert!(est.converged, "{} iterations", est.iterations);
    let scale = est.q.amax().max(est.r.amax());
    let (eq, er) = (min_eig(&est.q), min_eig(&est.r));
    println!(
        "PSD Q_w eigenvalues {:?}, R min eigenvalue {er:.3e}, {} iterations",
        est.q.clone().symmetric_eigenvalues(),
        est.iterations
    );
    assert!(eq >= -1e-12 * scale && er >= -1e-12 * scale);
    // the reported residual is the residual of the reported matrices
    let res = residual(&sys, s.lags, &b, &est.q, &est.r);
    assert!((res - est.residual).abs() <= 1e-12 * b.norm());
    // no PSD candidate does better: the clipped least squares, the truth, the diagonal
    // ALS, and PSD perturbations of the result itself
    let clip = |m: &DMatrix<f64>| {
        let e = m.clone().symmetric_eigen();
        let d = e.eigenvalues.map(|l| l.max(0.0));
        &e.eigenvectors * DMatrix::from_diagonal(&d) * e.eigenvectors.transpose()
    };
    let diag = als_diagonal(&sys, &y, &s).unwrap();
    let slack = 1.0 + 1e-9;
    let res_ls = residual(&sys, s.lags, &b, &q_ls, &r_ls);
    let res_clip = residual(&sys, s.lags, &b, &clip(&q_ls), &clip(&r_ls));
    println!(
        "residuals: LS {res_ls:.8e}, PSD {res:.8e}, clipped LS {res_clip:.8e}, diagonal {:.8e}",
        diag.residual
    );
    assert!(res_ls <= res * slack); // the unconstrained minimum is a lower bound
    assert!(
        res_clip > res * (1.0 + 1e-6),
        "clipping alone is optimal: a weak test"
    );
    assert!(res <= residual(&sys, s.lags, &b, &q, &r) * slack);
    assert!(res <= diag.residual * slack);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    for _ in 0..200 {
        let h = rng.random_range(1e-6..1e-2) * scale;
        let mut pert = |m: &DMatrix<f64>| {
            let d = DMatrix::from_fn(2, 2, |_, _| rng.random_range(-h..h));
            clip(&(m + &d + d.transpose()))
        };
        let (qc, rc) = (pert(&est.q), pert(&est.r));
        assert!(res <= residual(&sys, s.lags, &b, &qc, &rc) * slack);
    }
    // an iteration cap that is too small is reported, and the iterate is still PSD
    let capped = als_psd(
        &sys,
        &y,
        &AlsSettings {
            psd_max_iter: 1,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(!capped.converged);
    assert_eq!(capped.iterations, 1);
    assert!(min_eig(&capped.q) >= -1e-12 * scale);
}

#[test]
fn indistinguishable_full_covariances_are_not_identifiable() {
    let a = dmatrix![0.9, 0.2; 0.0, 0.7];
    let c = dmatrix![1.0, 0.0];
    let log = |g: &DMatrix<f64>, seed| {
        let (q, r) = (dmatrix![0.5, 0.0; 0.0, 0.2], dmatrix![0.1]);
        simulate(&a, &c, g, &q, &r, 5_000, seed)
    };
    // two noise inputs through the same column: only q00 + 2 q10 + q11 is seen
    let g = dmatrix![1.0, 1.0; 0.0, 0.0];
    let sys = mistuned(&a, &c, &g);
    let y = log(&g, 1);
    match als_psd(&sys, &y, &AlsSettings::default()) {
        Err(Error::NotIdentifiable { rank, parameters }) => {
            assert_eq!(parameters, 4);
            assert_eq!(rank, 2);
        }
        other => panic!("expected NotIdentifiable, got {other:?}"),
    }
    // one output, G = I: the diagonal (3 unknowns) is identifiable, the full (4) is not —
    // a scalar spectrum of a second-order system has only 3 free coefficients
    let g = DMatrix::identity(2, 2);
    let sys = mistuned(&a, &c, &g);
    let y = log(&g, 2);
    assert!(als_diagonal(&sys, &y, &AlsSettings::default()).is_ok());
    match als_psd(&sys, &y, &AlsSettings::default()) {
        Err(Error::NotIdentifiable { rank, parameters }) => {
            assert_eq!(parameters, 4);
            assert_eq!(rank, 3);
        }
        other => panic!("expected NotIdentifiable, got {other:?}"),
    }
}

#[test]
fn bad_psd_settings_are_named() {
    let (a, c, g) = two_by_two_system();
    let sys = mistuned(&a, &c, &g);
    let y = simulate(
        &a,
        &c,
        &g,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(2, 2),
        500,
        1,
    );
    for (s, name) in [
        (
            AlsSettings {
                psd_tol: 0.0,
                ..Default::default()
            },
            "psd_tol",
        ),
        (
            AlsSettings {
                psd_max_iter: 0,
                ..Default::default()
            },
            "psd_max_iter",
        ),
    ] {
        match als_psd(&sys, &y, &s) {
            Err(Error::InvalidSetting { name: n, .. }) => assert_eq!(n, name),
            other => panic!("expected InvalidSetting {name}, got {other:?}"),
        }
    }
}
