//! On a linear system simulated with $Q = \mathrm{blockdiag}(\lambda^*)\tilde Q$, tuning
//! λ1…λ4 by the state error (λ5 fixed by a zero-width bound) recovers λ*: the Kalman
//! filter with the true covariances is the minimum-mean-square-error estimator.

use ekf::linear::{LinearMeasurement, LinearSystem};
use ekf::Gaussian;
use nalgebra::{dmatrix, DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use tuner::optim::Bounds;
use tuner::tuning::lambda::{tune, EkfProblem, StateOutput, TuneSettings, TuningData};
use tuner::tuning::NoiseModel;

#[test]
fn lambda_star_is_recovered() {
    let a = dmatrix![
        0.95, 0.10, 0.00, 0.00;
        0.00, 0.90, 0.10, 0.00;
        0.00, 0.00, 0.85, 0.10;
        0.05, 0.00, 0.00, 0.80
    ];
    let c = dmatrix![1.0, 0.0, 0.0, 0.0; 0.0, 0.0, 1.0, 1.0];
    let q_tilde = DMatrix::identity(4, 4) * 0.01;
    let r_tilde = DMatrix::from_diagonal(&DVector::from_vec(vec![0.02, 0.05]));
    let lambda_star: [f64; 4] = [3.0, 0.3, 1.0, 5.0];
    let m = 20_000;
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
    let (mut x, mut u, mut z, mut xs) = (DVector::<f64>::zeros(4), vec![], vec![], vec![]);
    for _ in 0..m {
        xs.extend_from_slice(x.as_slice());
        z.push(x[0] + 0.02f64.sqrt() * n());
        z.push(x[2] + x[3] + 0.05f64.sqrt() * n());
        u.push(0.0);
        let w = DVector::from_iterator(4, (0..4).map(|i| (0.01 * lambda_star[i]).sqrt() * n()));
        x = &a * &x + w;
    }
    let sys = LinearSystem::new(a, DMatrix::zeros(4, 1), DMatrix::zeros(4, 0)).unwrap();
    let meas = LinearMeasurement::new(c, DMatrix::zeros(2, 1)).unwrap();
    let data = TuningData {
        u,
        z,
        y_true: xs,
        prior: Gaussian::new(&[0.0; 4], DMatrix::identity(4, 4) * 0.01).unwrap(),
    };
    let noise = NoiseModel::lambda(q_tilde, r_tilde, 1).unwrap();
    let p = EkfProblem::new(sys, meas, StateOutput(vec![0, 1, 2, 3]), vec![data], noise).unwrap();
    let b = Bounds::new(
        vec![-3.0, -3.0, -3.0, -3.0, 0.0],
        vec![3.0, 3.0, 3.0, 3.0, 0.0],
    )
    .unwrap();
    let mut s = TuneSettings::default();
    s.optimiser.n_samples = 16;
    s.optimiser.n_starts = 2;
    s.optimiser.max_evals = 400;
    let t = tune(&p, Some(&b), &s, None, None).unwrap();
    println!(
        "λ = {:?}, {:?}, {} evaluations",
        t.params, t.result.stop, t.result.evaluations
    );
    assert_eq!(t.params[4], 1.0);
    for i in 0..4 {
        // 20 000 samples determine log λ to well within ln 1.5 here (the objective's curvature
        // in log λ is ~M times that of one sample)
        assert!(
            (t.log_params[i] - lambda_star[i].ln()).abs() < 1.5f64.ln(),
            "λ{}: {} vs {}",
            i + 1,
            t.params[i],
            lambda_star[i]
        );
    }
    assert!(t.objective < t.initial_objective);
}
