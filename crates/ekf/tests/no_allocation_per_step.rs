//! After construction, the EKF's and UKF's predict and update allocate nothing, on the
//! two-axis robot with additive and torque (B(x)) noise, with bias states, and with
//! missing measurements; P stays symmetric positive definite over a long run.
#![allow(unsafe_code)] // a counting global allocator needs it; nothing else here is unsafe

use ekf::bias::{BiasMeasurement, BiasSystem};
use ekf::robot::{RobotMeasurement, RobotSystem};
use ekf::{Ekf, EkfSettings, Estimator, Gaussian, ProcessNoise, Ukf, UkfSettings};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::{DMatrix, DVector};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;
thread_local! {
    // per thread, so the test harness's own threads do not count
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

fn allocations() -> usize {
    ALLOCATIONS.with(|c| c.get())
}

// Delegates to the system allocator, only counting.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

/// Run `steps` update+predict cycles on a robot at rest (holding torque), with one
/// accelerometer row missing every third sample; count allocations; check P.
fn exercise<E: Estimator>(name: &str, est: &E, x0: &[f64], u: &[f64], z: &[f64], steps: usize) {
    let nx = est.nx();
    let mut g = Gaussian::new(x0, DMatrix::identity(nx, nx) * 1e-8).unwrap();
    let mut ws = est.new_workspace();
    let mut zk = z.to_vec();
    let before = allocations();
    for k in 0..steps {
        zk.copy_from_slice(z);
        if k % 3 == 0 {
            zk[2] = f64::NAN;
        }
        est.update(&mut g, &mut ws, &zk, u).unwrap();
        est.predict(&mut g, &mut ws, u).unwrap();
    }
    let n = allocations() - before;
    assert_eq!(n, 0, "{name}: {n} allocations in {steps} steps");
    assert_eq!(g.p, g.p.transpose(), "{name}: P not symmetric");
    let min = g.p.clone().symmetric_eigenvalues().min();
    assert!(
        min > 0.0,
        "{name}: P lost definiteness (λmin = {min:e}) after {steps} steps"
    );
}

#[test]
fn filters_allocate_nothing_per_step_and_keep_p_positive_definite() {
    let robot = Robot::two_axis_nominal();
    let mut d = robot.new_data();
    let (mut x0, mut u) = (vec![0.0; 8], vec![0.0; 2]);
    robot
        .static_equilibrium(&mut d, &[0.3, -0.2], &mut x0, &mut u)
        .unwrap();
    let mut z = vec![0.0; 4];
    robot.measurement(&mut d, &x0, &u, &mut z).unwrap();
    let r = diag(&[1e-12, 1e-12, 2.5e-3, 2.5e-3]);
    let qv = diag(&[4.0, 4.0, 25.0, 25.0]);
    let q = diag(&[1e-14, 1e-14, 1e-14, 1e-14, 1e-8, 1e-8, 1e-8, 1e-8]);
    let long = 1_000_000;
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let sys = RobotSystem(
            DiscreteRobot::new(
                robot.clone(),
                Discretization::new(scheme, 0.5e-3, 1).unwrap(),
            )
            .unwrap(),
        );
        let meas = RobotMeasurement(robot.clone());
        let e = Ekf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(qv.clone()),
            r.clone(),
            EkfSettings::default(),
        )
        .unwrap();
        exercise(&format!("EKF-{scheme:?} B(x)"), &e, &x0, &u, &z, 200);
        let e = Ekf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Additive(q.clone()),
            r.clone(),
            EkfSettings { joseph: false },
        )
        .unwrap();
        exercise(&format!("EKF-{scheme:?} additive"), &e, &x0, &u, &z, 200);
        let k = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Additive(q.clone()),
            r.clone(),
            UkfSettings::default(),
        )
        .unwrap();
        exercise(&format!("UKF-{scheme:?}"), &k, &x0, &u, &z, 200);
        let k = Ukf::new(
            sys.clone(),
            meas.clone(),
            ProcessNoise::Input(qv.clone()),
            r.clone(),
            UkfSettings::default(),
        )
        .unwrap();
        exercise(&format!("augmented UKF-{scheme:?}"), &k, &x0, &u, &z, 200);
        let bsys = BiasSystem::new(sys.clone(), 2);
        let bmeas = BiasMeasurement::new(meas.clone(), vec![2, 3]).unwrap();
        let qvb = diag(&[4.0, 4.0, 25.0, 25.0, 1e-10, 1e-10]);
        let e = Ekf::new(
            bsys,
            bmeas,
            ProcessNoise::Input(qvb),
            r.clone(),
            EkfSettings::default(),
        )
        .unwrap();
        let mut xb = x0.clone();
        xb.extend_from_slice(&[0.0, 0.0]);
        // the UKF over bias states goes through the traits' default batch methods
        let bsys = BiasSystem::new(sys.clone(), 2);
        let bmeas = BiasMeasurement::new(meas.clone(), vec![2, 3]).unwrap();
        let qb = diag(&[
            1e-14, 1e-14, 1e-14, 1e-14, 1e-8, 1e-8, 1e-8, 1e-8, 1e-10, 1e-10,
        ]);
        let k = Ukf::new(
            bsys,
            bmeas,
            ProcessNoise::Additive(qb),
            r.clone(),
            UkfSettings::default(),
        )
        .unwrap();
        let mut xb2 = x0.clone();
        xb2.extend_from_slice(&[0.0, 0.0]);
        exercise(
            &format!("UKF-{scheme:?} with bias states"),
            &k,
            &xb2,
            &u,
            &z,
            200,
        );
        exercise(
            &format!("EKF-{scheme:?} with bias states"),
            &e,
            &xb,
            &u,
            &z,
            200,
        );
    }
    // the long run of the claim: 10⁶ steps
    let sys = RobotSystem(
        DiscreteRobot::new(
            robot.clone(),
            Discretization::new(Scheme::Rk4, 0.5e-3, 1).unwrap(),
        )
        .unwrap(),
    );
    let e = Ekf::new(
        sys,
        RobotMeasurement(robot),
        ProcessNoise::Input(qv),
        r,
        EkfSettings::default(),
    )
    .unwrap();
    exercise("EKF-RK4 long run", &e, &x0, &u, &z, long);
}
