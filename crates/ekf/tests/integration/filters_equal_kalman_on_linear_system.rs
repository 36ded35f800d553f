//! On a linear Gaussian system the EKF, the UKF (plain and augmented) and an exact
//! Kalman filter written here, independently, with explicit inverses, agree to 1e-10;
//! the smoother agrees with an independent RTS; missing rows are left out.

use ekf::bound::posterior_crb;
use ekf::linear::{LinearMeasurement, LinearSystem};
use ekf::run::{run, RunOptions, NO_OUTPUT};
use ekf::smoother::rts_smooth;
use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise, Ukf, UkfSettings};
use nalgebra::{DMatrix, DVector};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

struct Problem {
    a: DMatrix<f64>,
    bu: DMatrix<f64>,
    g: DMatrix<f64>,
    c: DMatrix<f64>,
    qv: DMatrix<f64>,
    r: DMatrix<f64>,
    x0: DVector<f64>,
    p0: DMatrix<f64>,
    u: Vec<f64>,
    z: Vec<f64>,
    m: usize,
}

/// A damped oscillator pair (4 states, 1 input, 2 noise inputs, 3 outputs), simulated.
fn problem(seed: u64, m: usize) -> Problem {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let h = 0.01;
    let a = DMatrix::from_row_slice(
        4,
        4,
        &[
            1.0,
            h,
            0.0,
            0.0, //
            -0.4 * h,
            1.0 - 0.05 * h,
            0.1 * h,
            0.0, //
            0.0,
            0.0,
            1.0,
            h, //
            0.1 * h,
            0.0,
            -0.9 * h,
            1.0 - 0.02 * h,
        ],
    );
    let bu = DMatrix::from_column_slice(4, 1, &[0.0, h, 0.0, 0.5 * h]);
    let g = DMatrix::from_row_slice(4, 2, &[0.0, 0.0, h, 0.0, 0.0, 0.0, 0.2 * h, h]);
    let c = DMatrix::from_row_slice(
        3,
        4,
        &[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.3, 0.0, 0.0, 1.0],
    );
    let qv = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
    let r = DMatrix::from_row_slice(3, 3, &[0.01, 0.002, 0.0, 0.002, 0.02, 0.0, 0.0, 0.0, 0.05]);
    let x0 = DVector::from_vec(vec![0.5, 0.0, -0.3, 0.1]);
    let p0 = DMatrix::from_diagonal(&DVector::from_vec(vec![0.1, 0.2, 0.1, 0.3]));
    let (lq, lr) = (
        qv.clone().cholesky().unwrap().l(),
        r.clone().cholesky().unwrap().l(),
    );
    let mut x = x0.clone();
    let (mut u, mut z) = (Vec::new(), Vec::new());
    for k in 0..m {
        let uk = (k as f64 * 0.05).sin();
        let e = DVector::from_fn(3, |_, _| rng.random::<f64>() - 0.5) * 3.4641; // unit variance
        let zk = &c * &x + &lr * e;
        u.push(uk);
        z.extend_from_slice(zk.as_slice());
        let w = DVector::from_fn(2, |_, _| rng.random::<f64>() - 0.5) * 3.4641;
        x = &a * &x + &bu * uk + &g * (&lq * w);
    }
    Problem {
        a,
        bu,
        g,
        c,
        qv,
        r,
        x0,
        p0,
        u,
        z,
        m,
    }
}

/// Per sample: the filtered means and covariances $\hat x_{k|k}$, $P_{k|k}$, then the
/// predicted ones $\hat x_{k+1|k}$, $P_{k+1|k}$.
type Moments = (
    Vec<DVector<f64>>,
    Vec<DMatrix<f64>>,
    Vec<DVector<f64>>,
    Vec<DMatrix<f64>>,
);

/// The textbook Kalman filter with explicit inverses, filtered means and covariances.
fn exact_kalman(p: &Problem, z: &[f64]) -> Moments {
    let q = &p.g * &p.qv * p.g.transpose();
    let (mut x, mut pp) = (p.x0.clone(), p.p0.clone());
    let (mut xf, mut pf, mut xp, mut ppred) = (vec![], vec![], vec![], vec![]);
    for k in 0..p.m {
        let zk = DVector::from_column_slice(&z[3 * k..3 * k + 3]);
        let rows: Vec<usize> = (0..3).filter(|&i| !zk[i].is_nan()).collect();
        if !rows.is_empty() {
            let c = p.c.select_rows(&rows);
            let r = p.r.select_rows(&rows).select_columns(&rows);
            let zs = zk.select_rows(&rows);
            let s = &c * &pp * c.transpose() + r;
            let kgain = &pp * c.transpose() * s.try_inverse().unwrap();
            x = &x + &kgain * (zs - &c * &x);
            pp = (DMatrix::identity(4, 4) - &kgain * &c) * &pp;
            pp = 0.5 * (&pp + pp.transpose());
        }
        xf.push(x.clone());
        pf.push(pp.clone());
        x = &p.a * &x + &p.bu * p.u[k];
        pp = &p.a * &pp * p.a.transpose() + &q;
        xp.push(x.clone());
        ppred.push(pp.clone());
    }
    (xf, pf, xp, ppred)
}

fn check<E: Estimator>(name: &str, est: &E, p: &Problem, z: &[f64], tol: f64) {
    let prior = Gaussian::new(p.x0.as_slice(), p.p0.clone()).unwrap();
    let out = run::<E, ekf::linear::LinearOutput>(
        est,
        None,
        &prior,
        &p.u,
        z,
        None,
        RunOptions {
            store_covariance: true,
            ..Default::default()
        },
    )
    .unwrap();
    let (xf, pf, _, _) = exact_kalman(p, z);
    let pv = out.p.as_ref().unwrap();
    for k in 0..p.m {
        for i in 0..4 {
            let e = (out.x[4 * k + i] - xf[k][i]).abs();
            assert!(
                e < tol,
                "{name}: x[{k}][{i}] {} vs exact {} ({e:e})",
                out.x[4 * k + i],
                xf[k][i]
            );
            for j in 0..4 {
                let e = (pv[16 * k + 4 * j + i] - pf[k][(i, j)]).abs();
                assert!(e < tol, "{name}: P[{k}][{i},{j}] differs by {e:e}");
            }
        }
    }
}

#[test]
fn ekf_and_ukf_equal_the_exact_kalman_filter() {
    let p = problem(1, 300);
    let sys = LinearSystem::new(p.a.clone(), p.bu.clone(), p.g.clone()).unwrap();
    let meas = LinearMeasurement::new(p.c.clone(), DMatrix::zeros(3, 1)).unwrap();
    let q = &p.g * &p.qv * p.g.transpose();
    for joseph in [true, false] {
        let ekf = Ekf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(p.qv.clone()),
            p.r.clone(),
            EkfSettings { joseph },
        )
        .unwrap();
        check(
            &format!("EKF (Joseph {joseph}, B Qv Bᵀ)"),
            &ekf,
            &p,
            &p.z,
            1e-10,
        );
    }
    let ekf = Ekf::new(
        sys.clone(),
        meas.clone(),
        ProcessNoise::Additive(q.clone()),
        p.r.clone(),
        EkfSettings::default(),
    )
    .unwrap();
    check("EKF (additive Q)", &ekf, &p, &p.z, 1e-10);
    for settings in [
        UkfSettings::default(),
        UkfSettings {
            alpha: 0.5,
            beta: 2.0,
            kappa: 1.0,
        },
    ] {
        let ukf = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Additive(q.clone()),
            p.r.clone(),
            settings,
        )
        .unwrap();
        check("UKF", &ukf, &p, &p.z, 1e-10);
        let aug = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(p.qv.clone()),
            p.r.clone(),
            settings,
        )
        .unwrap();
        check("augmented UKF", &aug, &p, &p.z, 1e-10);
    }
}

#[test]
fn missing_measurements_are_left_out_of_the_update() {
    let p = problem(2, 200);
    let mut z = p.z.clone();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for v in z.iter_mut() {
        if rng.random::<f64>() < 0.3 {
            *v = f64::NAN;
        }
    }
    // whole samples missing too (multi-rate)
    for k in (0..p.m).step_by(7) {
        z[3 * k..3 * k + 3].fill(f64::NAN);
    }
    let sys = LinearSystem::new(p.a.clone(), p.bu.clone(), p.g.clone()).unwrap();
    let meas = LinearMeasurement::new(p.c.clone(), DMatrix::zeros(3, 1)).unwrap();
    let ekf = Ekf::new(
        sys.clone(),
        meas.clone(),
        ProcessNoise::Input(p.qv.clone()),
        p.r.clone(),
        EkfSettings::default(),
    )
    .unwrap();
    check("EKF with missing rows", &ekf, &p, &z, 1e-10);
    let q = &p.g * &p.qv * p.g.transpose();
    let ukf = Ukf::new(
        sys,
        meas,
        ProcessNoise::Additive(q),
        p.r.clone(),
        UkfSettings::default(),
    )
    .unwrap();
    check("UKF with missing rows", &ukf, &p, &z, 1e-10);
}

#[test]
fn smoother_equals_the_exact_rts_smoother() {
    let p = problem(4, 200);
    let sys = LinearSystem::new(p.a.clone(), p.bu.clone(), p.g.clone()).unwrap();
    let meas = LinearMeasurement::new(p.c.clone(), DMatrix::zeros(3, 1)).unwrap();
    let ekf = Ekf::new(
        sys,
        meas,
        ProcessNoise::Input(p.qv.clone()),
        p.r.clone(),
        EkfSettings::default(),
    )
    .unwrap();
    let prior = Gaussian::new(p.x0.as_slice(), p.p0.clone()).unwrap();
    let out = run::<_, ekf::linear::LinearOutput>(
        &ekf,
        None,
        &prior,
        &p.u,
        &p.z,
        None,
        RunOptions {
            store_for_smoother: true,
            ..Default::default()
        },
    )
    .unwrap();
    let sm = rts_smooth(&out).unwrap();
    // independent RTS with explicit inverses
    let (xf, pf, xp, pp) = exact_kalman(&p, &p.z);
    let (mut xs, mut ps) = (xf[p.m - 1].clone(), pf[p.m - 1].clone());
    for k in (0..p.m).rev() {
        if k < p.m - 1 {
            let g = &pf[k] * p.a.transpose() * pp[k].clone().try_inverse().unwrap();
            xs = &xf[k] + &g * (&xs - &xp[k]);
            ps = &pf[k] + &g * (&ps - &pp[k]) * g.transpose();
        }
        for i in 0..4 {
            assert!((sm.x[4 * k + i] - xs[i]).abs() < 1e-10, "x_s[{k}][{i}]");
            for j in 0..4 {
                assert!(
                    (sm.p[16 * k + 4 * j + i] - ps[(i, j)]).abs() < 1e-10,
                    "P_s[{k}]"
                );
            }
        }
    }
    // and smoothing helps: its covariance is below the filter's
    let tr = |v: &[f64], k: usize| (0..4).map(|i| v[16 * k + 5 * i]).sum::<f64>();
    let sp = out.smoother.as_ref().unwrap();
    assert!((0..p.m - 1).all(|k| tr(&sm.p, k) <= tr(&sp.p_filt, k) + 1e-15));
}

#[test]
fn a_system_without_inputs_runs_as_one_whose_inputs_are_zero() {
    // M comes from z (or, for the bound, the truth) when the model has no inputs
    let p = problem(3, 200);
    let filter = |bu: DMatrix<f64>| {
        let nu = bu.ncols();
        Ekf::new(
            LinearSystem::new(p.a.clone(), bu, p.g.clone()).unwrap(),
            LinearMeasurement::new(p.c.clone(), DMatrix::zeros(3, nu)).unwrap(),
            ProcessNoise::Input(p.qv.clone()),
            p.r.clone(),
            EkfSettings::default(),
        )
        .unwrap()
    };
    let (none, zero) = (filter(DMatrix::zeros(4, 0)), filter(p.bu.clone()));
    let prior = Gaussian::new(p.x0.as_slice(), p.p0.clone()).unwrap();
    let zeros = vec![0.0; p.m];
    let opts = RunOptions::default;
    let a = run(&none, NO_OUTPUT, &prior, &[], &p.z, None, opts()).unwrap();
    let b = run(&zero, NO_OUTPUT, &prior, &zeros, &p.z, None, opts()).unwrap();
    assert_eq!(a.len, p.m);
    assert_eq!((a.x.clone(), a.p_diag.clone()), (b.x, b.p_diag));
    // a state trajectory with no input is the truth the bound is taken along
    let truth: Vec<f64> = a.x.clone();
    let ba = posterior_crb(&none, NO_OUTPUT, &p.p0, &truth, &[]).unwrap();
    let bb = posterior_crb(&zero, NO_OUTPUT, &p.p0, &truth, &zeros).unwrap();
    assert_eq!((ba.len, &ba.p_diag), (p.m, &bb.p_diag));
    // inputs given to a model that has none are refused by name
    let e = run(&none, NO_OUTPUT, &prior, &zeros, &p.z, None, opts()).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "u has {} values, expected no values (the model has no inputs)",
            p.m
        )
    );
}

/// The problem's system and measurement models.
fn models(p: &Problem) -> (LinearSystem, LinearMeasurement) {
    (
        LinearSystem::new(p.a.clone(), p.bu.clone(), p.g.clone()).unwrap(),
        LinearMeasurement::new(p.c.clone(), DMatrix::zeros(3, 1)).unwrap(),
    )
}

#[test]
fn filters_on_borrowed_models_equal_filters_on_owned_ones() {
    // one model lent to an EKF and a UKF at once gives each the results of its own copy
    let p = problem(4, 100);
    let (sys, meas) = models(&p);
    let noise = || ProcessNoise::Input(p.qv.clone());
    let prior = Gaussian::new(p.x0.as_slice(), p.p0.clone()).unwrap();
    fn states<E: Estimator>(f: &E, prior: &Gaussian, p: &Problem) -> Vec<f64> {
        run(f, NO_OUTPUT, prior, &p.u, &p.z, None, RunOptions::default())
            .unwrap()
            .x
    }
    let settings = EkfSettings::default();
    let owned = Ekf::new(sys.clone(), meas.clone(), noise(), p.r.clone(), settings).unwrap();
    let lent = Ekf::new(&sys, &meas, noise(), p.r.clone(), settings).unwrap();
    assert_eq!(states(&owned, &prior, &p), states(&lent, &prior, &p));
    let settings = UkfSettings::default();
    let owned = Ukf::new(sys.clone(), meas.clone(), noise(), p.r.clone(), settings).unwrap();
    let lent = Ukf::new(&sys, &meas, noise(), p.r.clone(), settings).unwrap();
    assert_eq!(states(&owned, &prior, &p), states(&lent, &prior, &p));
}

#[test]
fn a_cloned_workspace_steps_as_the_original_and_shows_its_sizes() {
    let p = problem(5, 40);
    let (sys, meas) = models(&p);
    let noise = || ProcessNoise::Input(p.qv.clone());
    let ekf = Ekf::new(&sys, &meas, noise(), p.r.clone(), EkfSettings::default()).unwrap();
    let ukf = Ukf::new(&sys, &meas, noise(), p.r.clone(), UkfSettings::default()).unwrap();
    fn steps<E: Estimator>(
        f: &E, ws: &mut E::Workspace, g: &mut Gaussian, p: &Problem, k: std::ops::Range<usize>,
    ) {
        for k in k {
            f.update(g, ws, &p.z[3 * k..3 * k + 3], &p.u[k..k + 1])
                .unwrap();
            f.predict(g, ws, &p.u[k..k + 1]).unwrap();
        }
    }
    fn check<E: Estimator>(f: &E, p: &Problem)
    where
        E::Workspace: Clone,
    {
        let mut g = Gaussian::new(p.x0.as_slice(), p.p0.clone()).unwrap();
        let mut ws = f.new_workspace();
        steps(f, &mut ws, &mut g, p, 0..20);
        let (mut g2, mut ws2) = (g.clone(), ws.clone());
        // the clone holds the last update's innovation and its covariance (a fresh
        // workspace holds zeros)
        assert!(f.innovation(&ws).iter().any(|&v| v != 0.0));
        assert_eq!(f.innovation(&ws2), f.innovation(&ws));
        assert_eq!(f.innovation_covariance(&ws2), f.innovation_covariance(&ws));
        steps(f, &mut ws, &mut g, p, 20..40);
        steps(f, &mut ws2, &mut g2, p, 20..40);
        assert_eq!((g.x, g.p), (g2.x, g2.p));
    }
    check(&ekf, &p);
    check(&ukf, &p);
    let shown = format!("{:?}", ekf.new_workspace());
    assert!(
        shown.starts_with("EkfWorkspace { nx: 4, nw: 2, nz: 3"),
        "{shown}"
    );
    let shown = format!("{:?}", ukf.new_workspace());
    assert!(
        shown.starts_with("UkfWorkspace { nx: 4, sigma_points: 9, nz: 3"),
        "{shown}"
    );
}

/// The problem's models with names, a limit and batch evaluations of their own, each
/// counted: what a filter on `&Named` must reach through the lent model.
#[derive(Debug)]
struct Named {
    sys: LinearSystem,
    meas: LinearMeasurement,
    batches: std::cell::Cell<usize>,
}

impl ekf::SystemModel for Named {
    type Data = ();
    fn new_data(&self) {}
    fn nx(&self) -> usize {
        4
    }
    fn nu(&self) -> usize {
        1
    }
    fn nw(&self) -> usize {
        2
    }
    fn state_name(&self, i: usize) -> String {
        ["θ1", "ω1", "θ2", "ω2"][i].into()
    }
    fn state_limit(&self, _: usize) -> f64 {
        10.0
    }
    fn input_name(&self, _: usize) -> String {
        "torque".into()
    }
    fn noise_name(&self, i: usize) -> String {
        format!("disturbance {i}")
    }
    fn transition(
        &self, d: &mut (), x: &[f64], u: &[f64], w: Option<&[f64]>, x_next: &mut [f64],
    ) -> ekf::Result<()> {
        self.sys.transition(d, x, u, w, x_next)
    }
    fn transition_noise_columns(
        &self, d: &mut (), xw: &DMatrix<f64>, u: &[f64], x_next: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        self.batches.set(self.batches.get() + 1);
        self.sys.transition_noise_columns(d, xw, u, x_next)
    }
}

impl ekf::MeasurementModel for Named {
    type Data = ();
    fn new_data(&self) {}
    fn nx(&self) -> usize {
        4
    }
    fn nz(&self) -> usize {
        3
    }
    fn measurement_name(&self, i: usize) -> String {
        format!("sensor {i}")
    }
    fn measure(&self, d: &mut (), x: &[f64], u: &[f64], z: &mut [f64]) -> ekf::Result<()> {
        self.meas.measure(d, x, u, z)
    }
    fn measure_columns(
        &self, d: &mut (), x: &DMatrix<f64>, u: &[f64], z: &mut DMatrix<f64>,
    ) -> ekf::Result<()> {
        self.batches.set(self.batches.get() + 1);
        self.meas.measure_columns(d, x, u, z)
    }
}

#[test]
fn a_lent_model_answers_with_its_own_names_limits_and_batches() {
    let p = problem(6, 10);
    let (sys, meas) = models(&p);
    let model = Named {
        sys,
        meas,
        batches: Default::default(),
    };
    // one struct as both models, lent twice: the methods it overrides are the ones used
    let ukf = Ukf::new(
        &model,
        &model,
        ProcessNoise::Input(p.qv.clone()),
        p.r.clone(),
        UkfSettings::default(),
    )
    .unwrap();
    let e = ukf.prior(&[0.0, 20.0, 0.0, 0.0], p.p0.clone()).unwrap_err();
    assert!(
        e.to_string()
            .contains("ω1 (entry 1) is 2e1, beyond the physical limit ±1e1"),
        "{e}"
    );
    let mut g = ukf.prior(p.x0.as_slice(), p.p0.clone()).unwrap();
    let mut ws = ukf.new_workspace();
    let e = ukf
        .update(&mut g, &mut ws, &[0.0, f64::INFINITY, 0.0], &[0.0])
        .unwrap_err();
    assert!(e.to_string().contains("sensor 1"), "{e}");
    let e = ukf.predict(&mut g, &mut ws, &[f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("torque"), "{e}");
    ukf.update(&mut g, &mut ws, &p.z[..3], &p.u[..1]).unwrap();
    ukf.predict(&mut g, &mut ws, &p.u[..1]).unwrap();
    assert!(
        model.batches.get() >= 2,
        "the model's batch evaluations were not called"
    );
    let e = Ukf::new(
        &model,
        &model,
        ProcessNoise::Input(-DMatrix::identity(2, 2)),
        p.r.clone(),
        UkfSettings::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("disturbance 0"), "{e}");
}
