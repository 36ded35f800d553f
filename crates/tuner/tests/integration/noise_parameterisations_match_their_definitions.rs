//! Each parameterisation builds the (Q, R) of its definition, and each, tuned on a short
//! sim1 data set with a small budget, lowers the objective below that of θ = 0.

use approx::assert_relative_eq;
use ekf::ProcessNoise;
use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::Scheme;
use nalgebra::{DMatrix, DVector};
use tuner::tuning::lambda::{tune, RobotProblem, TuneSettings, TuningData};
use tuner::tuning::{NoiseModel, Parameterisation};

#[test]
fn lambda_is_the_papers_blockdiag() {
    let n = 2;
    let qt = DMatrix::from_diagonal(&DVector::from_fn(8, |i, _| 1.0 + i as f64));
    let rt = DMatrix::from_diagonal(&DVector::from_vec(vec![1e-12, 2e-12, 2.5e-3, 3e-3]));
    let m = NoiseModel::lambda(qt.clone(), rt.clone(), n).unwrap();
    let lam = [2.0, 3.0, 5.0, 7.0, 11.0];
    let th: Vec<f64> = lam.iter().map(|l: &f64| l.ln()).collect();
    let (q, r) = m.noise(&th).unwrap();
    let ProcessNoise::Additive(q) = q else {
        panic!()
    };
    for i in 0..8 {
        assert_relative_eq!(q[(i, i)], lam[i / n] * qt[(i, i)], max_relative = 1e-12);
    }
    assert_relative_eq!(r[(0, 0)], 11.0 * rt[(0, 0)], max_relative = 1e-12);
    assert_relative_eq!(r[(1, 1)], 11.0 * rt[(1, 1)], max_relative = 1e-12);
    assert_eq!(r[(2, 2)], rt[(2, 2)]);
    assert_eq!(r[(3, 3)], rt[(3, 3)]);
    assert_eq!(m.names(), ["λ1", "λ2", "λ3", "λ4", "λ5"]);
}

#[test]
fn log_cholesky_is_a_full_psd_q_equal_to_diag_at_zero() {
    let qt = DMatrix::from_diagonal(&DVector::from_vec(vec![4.0, 9.0, 1.0]));
    let m = NoiseModel::log_cholesky(qt.clone(), DMatrix::identity(2, 2), 1).unwrap();
    assert_eq!(m.dim(), 7);
    let (q0, _) = m.noise(&[0.0; 7]).unwrap();
    assert_eq!(q0, ProcessNoise::Additive(qt));
    let (q, _) = m.noise(&[0.1, 0.5, -0.2, 0.3, 0.7, 0.0, 0.0]).unwrap();
    let ProcessNoise::Additive(q) = q else {
        panic!()
    };
    assert!(q[(1, 0)] != 0.0 && q[(2, 1)] != 0.0);
    assert!(q.symmetric_eigenvalues().min() > 0.0);
}

#[test]
fn torque_noise_scales_qv() {
    let m = NoiseModel::torque(DMatrix::identity(4, 4) * 4.0, DMatrix::identity(4, 4), 2).unwrap();
    let (q, r) = m
        .noise(&[0.0, 1.0f64.ln(), 2.0f64.ln(), 0.0, 3.0f64.ln()])
        .unwrap();
    let ProcessNoise::Input(qv) = q else {
        panic!("torque noise enters through B(x)")
    };
    assert_relative_eq!(qv[(2, 2)], 8.0, max_relative = 1e-12);
    assert_relative_eq!(r[(1, 1)], 3.0, max_relative = 1e-12);
    assert_eq!(m.names(), ["σ²_a1", "σ²_a2", "σ²_m1", "σ²_m2", "λ5"]);
}

#[test]
fn lambda_and_torque_noise_are_n_generic_on_the_six_axis_imu() {
    // N = 6 with the IMU: 6 encoder rows, then 3 accelerometer and 3 gyro rows
    let n = 6;
    let qt = DMatrix::from_diagonal(&DVector::from_fn(24, |i, _| 1.0 + i as f64));
    let rd: Vec<f64> = [vec![1e-12; 6], vec![2.5e-3; 3], vec![1e-6; 3]].concat();
    let rt = DMatrix::from_diagonal(&DVector::from_vec(rd));
    let lam = [2.0, 3.0, 5.0, 7.0, 11.0];
    let th: Vec<f64> = lam.iter().map(|l: &f64| l.ln()).collect();
    let m = NoiseModel::of_kind(Parameterisation::Lambda, qt.clone(), rt.clone(), n).unwrap();
    let (q, r) = m.noise(&th).unwrap();
    let ProcessNoise::Additive(q) = q else {
        panic!("λ scales an additive Q")
    };
    for i in 0..24 {
        // blocks (qa, qm, q̇a, q̇m) of six states each
        assert_relative_eq!(q[(i, i)], lam[i / 6] * qt[(i, i)], max_relative = 1e-12);
    }
    for i in 0..12 {
        // λ5 on the encoders; the accelerometer and gyro rows keep R̃ and fix the scale
        let expected = if i < 6 { 11.0 * rt[(i, i)] } else { rt[(i, i)] };
        assert_relative_eq!(r[(i, i)], expected, max_relative = 1e-12);
    }
    let qv = DMatrix::from_diagonal(&DVector::from_fn(12, |i, _| 1.0 + i as f64));
    let t = NoiseModel::of_kind(Parameterisation::TorqueNoise, qv, rt.clone(), n).unwrap();
    assert_eq!(t.dim(), 13);
    let names: Vec<String> = (1..=6)
        .map(|i| format!("σ²_a{i}"))
        .chain((1..=6).map(|i| format!("σ²_m{i}")))
        .chain(["λ5".to_string()])
        .collect();
    assert_eq!(t.names(), names);
    let mut th = vec![0.0; 13];
    th[8] = 4.0f64.ln(); // σ²_m3
    th[12] = 0.5f64.ln();
    let (q, r) = t.noise(&th).unwrap();
    let ProcessNoise::Input(q) = q else {
        panic!("torque noise enters through B(x)")
    };
    assert_relative_eq!(q[(8, 8)], 4.0 * 9.0, max_relative = 1e-12);
    assert_eq!(q[(7, 7)], 8.0);
    assert_relative_eq!(r[(5, 5)], 0.5e-12, max_relative = 1e-12);
    assert_eq!(r[(6, 6)], 2.5e-3);
    assert_eq!(r[(11, 11)], 1e-6);
    // a two-axis Q̃ for six joints is refused, naming what was expected
    let err = NoiseModel::of_kind(Parameterisation::Lambda, DMatrix::identity(8, 8), rt, n)
        .unwrap_err()
        .to_string();
    assert!(err.contains("24 × 24") && err.contains("N = 6"), "{err}");
}

#[test]
fn the_six_axis_default_guess_has_the_robots_sizes() {
    let robot = flexrobot::Robot::six_axis();
    for (kind, dim) in [
        (Parameterisation::Lambda, 5),
        (Parameterisation::TorqueNoise, 13),
        (Parameterisation::DiagonalQR, 24 + 12),
    ] {
        let m = NoiseModel::robot_default(&robot, 5e-4, kind.clone()).unwrap();
        assert_eq!(m.dim(), dim, "{kind:?}");
        assert_eq!(m.r_tilde().nrows(), 12);
    }
}

#[test]
fn every_parameterisation_improves_on_its_initial_guess() {
    let sc = Scenario::sim1();
    let ds = simulate(&sc, &Trajectory::reference_path(sc.ts).unwrap(), 3).unwrap();
    let data = TuningData::from_dataset(&sc.nominal, &ds)
        .unwrap()
        .head(1000, 2, 4, 2);
    for kind in [
        Parameterisation::DiagonalQR,
        Parameterisation::TorqueNoise,
        Parameterisation::LogCholesky,
    ] {
        let noise = NoiseModel::robot_default(&sc.nominal, sc.ts, kind.clone()).unwrap();
        let p = RobotProblem::robot(&sc.nominal, Scheme::Euler, sc.ts, vec![data.clone()], noise)
            .unwrap();
        let mut s = TuneSettings::default();
        s.optimiser.n_samples = 8;
        s.optimiser.n_starts = 1;
        s.optimiser.max_evals = 250;
        let t = tune(&p, None, &s, None, None).unwrap();
        println!(
            "{kind:?}: {} -> {} ({} evaluations, {:?})",
            t.initial_objective, t.objective, t.result.evaluations, t.result.stop
        );
        assert!(t.objective < 0.9 * t.initial_objective, "{kind:?}");
        assert_eq!(t.params.len(), t.names.len());
    }
}
