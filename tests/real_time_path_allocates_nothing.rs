//! After the workspaces exist, nothing on the real-time path allocates: evaluating the
//! model and stepping the discrete model (closed-form and URDF robot, and the six-axis
//! robot with its IMU), and the EKF's and UKF's predict and update (additive and torque
//! (B(x)) noise, bias states on accelerometer and gyro rows, missing measurements); P
//! stays symmetric positive definite over a long run.

#![allow(unsafe_code)] // a counting global allocator needs it; nothing else here is unsafe
mod common;

use common::filter_set::{diag, robot_filter, FilterSet, Noise};
use ekf::bias::{BiasMeasurement, BiasSystem};
use ekf::ProcessNoise::{Additive, Input};
use ekf::{Ekf, EkfSettings, Estimator, Gaussian, Ukf, UkfSettings};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;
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

fn count<R>(f: impl FnOnce() -> R) -> (usize, R) {
    let before = allocations();
    let r = f();
    (allocations() - before, r)
}

#[test]
fn model_and_discrete_steps_allocate_nothing() {
    let robots = [
        (Robot::two_axis_nominal(), vec![0.3, -0.2]),
        (
            flexrobot::urdf::two_axis_from_urdf().unwrap(),
            vec![0.3, -0.2],
        ),
        (Robot::six_axis(), SIX_AXIS_QA.to_vec()),
    ];
    for (robot, qa) in robots {
        let na = robot.n_joints();
        let (nx, nw, nz) = (
            robot.n_state(),
            robot.n_disturbance(),
            robot.n_measurement(),
        );
        let mut d = robot.new_data();
        let (mut x, mut u) = (vec![0.0; nx], vec![0.0; robot.n_input()]);
        robot
            .static_equilibrium(&mut d, &qa, &mut x, &mut u)
            .unwrap();
        x[2 * na] = 0.5;
        let w = vec![1.0; nw];
        let (mut xdot, mut z) = (vec![0.0; nx], vec![0.0; nz]);
        let (mut fx, mut fw, mut hx) = (
            DMatrix::zeros(nx, nx),
            DMatrix::zeros(nx, nw),
            DMatrix::zeros(nz, nx),
        );
        let mut p = vec![0.0; robot.n_task()];
        let mut j6 = DMatrix::zeros(6, na);
        let (n, _) = count(|| {
            for _ in 0..100 {
                robot.dynamics(&mut d, &x, &u, Some(&w), &mut xdot).unwrap();
                robot
                    .dynamics_jacobians(&mut d, &x, &u, Some(&w), &mut xdot, &mut fx, Some(&mut fw))
                    .unwrap();
                robot.measurement(&mut d, &x, &u, &mut z).unwrap();
                robot
                    .measurement_jacobian(&mut d, &x, &u, &mut z, &mut hx)
                    .unwrap();
                robot.tool_position(&mut d, &x[..na], &mut p).unwrap();
                robot.tool_pose_jacobian(&mut d, &x[..na], &mut j6).unwrap();
            }
        });
        assert_eq!(
            n, 0,
            "continuous model allocated {n} times in 100 evaluations"
        );
        let qv = DMatrix::from_diagonal_element(nw, nw, 4.0);
        let mut q = DMatrix::zeros(nx, nx);
        for (scheme, sub) in [
            (Scheme::Euler, 1),
            (Scheme::Euler, 4),
            (Scheme::Rk4, 1),
            (Scheme::Rk4, 3),
        ] {
            let model = DiscreteRobot::new(
                robot.clone(),
                Discretization::new(scheme, 5e-4, sub).unwrap(),
            )
            .unwrap();
            let mut dd = model.new_data();
            let mut x_next = vec![0.0; nx];
            let (n, _) = count(|| {
                for _ in 0..100 {
                    model.step(&mut dd, &x, &u, Some(&w), &mut x_next).unwrap();
                    model
                        .step_jacobians(&mut dd, &x, &u, None, &mut x_next, &mut fx, Some(&mut fw))
                        .unwrap();
                    model.process_noise(&mut dd, &x, &u, &qv, &mut q).unwrap();
                }
            });
            assert_eq!(n, 0, "{scheme:?}×{sub} allocated {n} times in 100 steps");
            // the batch paths the UKF's sigma points take
            let cols = DMatrix::from_fn(nx, 2 * nx + 1, |i, _| x[i]);
            let mut next = DMatrix::zeros(nx, 2 * nx + 1);
            let mut zs = DMatrix::zeros(nz, 2 * nx + 1);
            let mut rd = robot.new_data();
            let (n, _) = count(|| {
                for _ in 0..20 {
                    model.step_columns(&mut dd, &cols, &u, &mut next).unwrap();
                    robot
                        .measurement_columns(&mut rd, &cols, &u, &mut zs)
                        .unwrap();
                }
            });
            assert_eq!(n, 0, "{scheme:?}×{sub} batch paths allocated {n} times");
        }
    }
}

/// Run `steps` update+predict cycles on a robot at rest (holding torque), with one
/// accelerometer row missing every third sample; count allocations; check P; return the
/// estimate.
fn exercise<E: Estimator>(
    name: &str, est: &E, x0: &[f64], set: &FilterSet, steps: usize,
) -> Gaussian {
    let (u, z) = (&set.u, &set.z);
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
    // on the correlation matrix D^{-1/2} P D^{-1/2}: positive definite exactly when P is,
    // and free of the states' units (a stiffness's variance is 1e20 times an angle's,
    // which would drown an eigenvalue of P itself in rounding)
    let scale = g.p.diagonal().map(|v| 1.0 / v.sqrt());
    let c = DMatrix::from_fn(nx, nx, |i, j| g.p[(i, j)] * scale[i] * scale[j]);
    let min = c.symmetric_eigenvalues().min();
    assert!(
        min > 0.0,
        "{name}: P lost definiteness (λmin of its correlation matrix = {min:e}) after {steps} steps"
    );
    g
}

/// A pose of the six-axis robot on MODEL6.md's path (its rectangle's centre).
const SIX_AXIS_QA: [f64; 6] = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];

#[test]
fn six_axis_filters_with_the_imu_allocate_nothing_per_step() {
    let set = FilterSet::with_default_noise(Robot::six_axis(), &SIX_AXIS_QA, 0.2);
    let x0 = &set.x0;
    let e = set.ekf(Scheme::Rk4, Noise::Input, EkfSettings::default());
    exercise("six-axis EKF-RK4 B(x)", &e, x0, &set, 100);
    let e = set.ekf(
        Scheme::Euler,
        Noise::Additive,
        EkfSettings { joseph: false },
    );
    exercise("six-axis EKF-Euler additive", &e, x0, &set, 100);
    let k = set.ukf(Scheme::Rk4, Noise::Additive);
    exercise("six-axis UKF-RK4", &k, x0, &set, 30);
    // bias states on all six IMU rows (three accelerometer, three gyro)
    let nz = set.robot.n_measurement();
    let bsys = BiasSystem::new(set.system(Scheme::Rk4), 6);
    let bmeas = BiasMeasurement::new(set.robot.clone(), (6..nz).collect()).unwrap();
    let mut xb = x0.clone();
    xb.extend_from_slice(&[0.0; 6]);
    let mut qv = vec![25.0; 6];
    qv.extend([100.0; 6]);
    qv.extend([1e-10; 6]);
    let e = Ekf::new(
        bsys,
        bmeas,
        Input(diag(&qv)),
        set.r(),
        EkfSettings::default(),
    )
    .unwrap();
    exercise("six-axis EKF-RK4 with IMU bias states", &e, &xb, &set, 100);
}

/// On a worker of a two-thread rayon pool the six-axis UKFs split their sigma points
/// over both threads (`flexrobot::parallel`): the stepping thread still allocates
/// nothing (the other thread runs the same per-column code, allocation-free above, and
/// takes columns from the batch without allocating), and every estimate equals the
/// one-thread run's to the bit.
#[test]
fn six_axis_ukf_on_a_pool_allocates_nothing_and_equals_one_thread() {
    let set = FilterSet::with_default_noise(Robot::six_axis(), &SIX_AXIS_QA, 0.2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for noise in [Noise::Additive, Noise::Input] {
        let k = set.ukf(Scheme::Rk4, noise);
        let name = format!("six-axis UKF-RK4 {noise:?}");
        let alone = exercise(&name, &k, &set.x0, &set, 12);
        let split = pool.install(|| exercise(&format!("{name} on a pool"), &k, &set.x0, &set, 12));
        assert_eq!(split.x, alone.x, "{name}: x differs on two threads");
        assert_eq!(split.p, alone.p, "{name}: P differs on two threads");
    }
}

#[test]
fn filters_allocate_nothing_per_step_and_keep_p_positive_definite() {
    let set = FilterSet::new(0.0);
    let x0 = &set.x0;
    for scheme in [Scheme::Euler, Scheme::Rk4] {
        let e = set.ekf(scheme, Noise::Input, EkfSettings::default());
        exercise(&format!("EKF-{scheme:?} B(x)"), &e, x0, &set, 200);
        let e = set.ekf(scheme, Noise::Additive, EkfSettings { joseph: false });
        exercise(&format!("EKF-{scheme:?} additive"), &e, x0, &set, 200);
        let k = set.ukf(scheme, Noise::Additive);
        exercise(&format!("UKF-{scheme:?}"), &k, x0, &set, 200);
        let k = set.ukf(scheme, Noise::Input);
        exercise(&format!("augmented UKF-{scheme:?}"), &k, x0, &set, 200);

        // two bias states on the accelerometer rows; the UKF over them goes through the
        // traits' default batch methods
        let bsys = BiasSystem::new(set.system(scheme), 2);
        let bmeas = BiasMeasurement::new(set.robot.clone(), vec![2, 3]).unwrap();
        let mut xb = x0.clone();
        xb.extend_from_slice(&[0.0, 0.0]);
        let qb = diag(&[
            1e-14, 1e-14, 1e-14, 1e-14, 1e-8, 1e-8, 1e-8, 1e-8, 1e-10, 1e-10,
        ]);
        let s = UkfSettings::default();
        let k = Ukf::new(bsys.clone(), bmeas.clone(), Additive(qb), set.r(), s).unwrap();
        exercise(
            &format!("UKF-{scheme:?} with bias states"),
            &k,
            &xb,
            &set,
            200,
        );
        let qvb = diag(&[4.0, 4.0, 25.0, 25.0, 1e-10, 1e-10]);
        let s = EkfSettings::default();
        let e = Ekf::new(bsys, bmeas, Input(qvb), set.r(), s).unwrap();
        exercise(
            &format!("EKF-{scheme:?} with bias states"),
            &e,
            &xb,
            &set,
            200,
        );
    }
    // the long run of the claim: 10⁶ steps
    let e = set.ekf(Scheme::Rk4, Noise::Input, EkfSettings::default());
    exercise("EKF-RK4 long run", &e, x0, &set, 1_000_000);
}

/// The joint state and parameter filters (`Filter(estimate=…)`): the workspace's robot
/// copy follows the parameter states in place, so an EKF and a UKF estimating the
/// friction and a stiffness (with and without IMU bias states), and the six-axis EKF
/// estimating every joint's friction, allocate nothing per step.
#[test]
fn joint_parameter_filters_allocate_nothing_per_step() {
    use flexrobot::estimation::{FilterKind, ParameterWalk};
    use flexrobot::PhysicalParameter;
    let cases = [
        (
            FilterSet::new(0.0),
            "fv,k1[1]",
            FilterKind::Ekf { joseph: true },
            false,
            200,
        ),
        (
            FilterSet::new(0.0),
            "fv,k1[1]",
            FilterKind::Ekf { joseph: true },
            true,
            200,
        ),
        (
            FilterSet::new(0.0),
            "fv,d[0]",
            FilterKind::Ukf(UkfSettings::default()),
            false,
            100,
        ),
        (
            FilterSet::new(0.0),
            "fc",
            FilterKind::Ukf(UkfSettings::default()),
            true,
            100,
        ),
        (
            FilterSet::with_default_noise(Robot::six_axis(), &SIX_AXIS_QA, 0.2),
            "fv",
            FilterKind::Ekf { joseph: true },
            false,
            50,
        ),
    ];
    for (set, names, kind, bias, steps) in cases {
        let robot = &set.robot;
        let names: Vec<&str> = names.split(',').collect();
        let params = PhysicalParameter::parse_all(robot, &names).unwrap();
        let walk = ParameterWalk::relative(params.clone(), 0.05, 0.2, 5e-4);
        let f = robot_filter(robot, kind, bias, Some(walk));
        let mut x0 = set.x0.clone();
        x0.extend(params.iter().map(|p| p.value(robot).unwrap().ln()));
        x0.resize(f.nx(), 0.0);
        exercise(
            &format!("{kind:?} estimating {names:?} (bias states: {bias})"),
            &f,
            &x0,
            &set,
            steps,
        );
    }
}

/// The online filter of a real-time loop (`OnlineFilter::step`: update, divergence
/// monitor, predict) allocates nothing per step either, two-axis and six-axis, nor
/// `OnlineFilter::step_batch` over a block of samples.
#[test]
fn the_online_filter_allocates_nothing_per_step() {
    use flexrobot::estimation::{FilterKind, OnlineFilter, OnlineSettings};
    for set in [
        FilterSet::new(0.3),
        FilterSet::with_default_noise(Robot::six_axis(), &SIX_AXIS_QA, 0.2),
    ] {
        for kind in [
            FilterKind::Ekf { joseph: true },
            FilterKind::Ukf(Default::default()),
        ] {
            let f = robot_filter(&set.robot, kind, true, None);
            let nx = f.nx();
            let mut online = OnlineFilter::new(f, OnlineSettings::default()).unwrap();
            let mut x0 = set.x0.clone();
            x0.resize(nx, 0.0);
            online.reset(&x0, DMatrix::identity(nx, nx) * 1e-8).unwrap();
            online.step(&set.z, &set.u).unwrap(); // first touch
            let before = allocations();
            for _ in 0..50 {
                online.step(&set.z, &set.u).unwrap();
            }
            let n = allocations() - before;
            assert_eq!(
                n,
                0,
                "{kind:?} on {} joints: {n} allocations in 50 steps",
                set.robot.n_joints()
            );
            // and a block of samples at once, into the caller's buffers
            let (z, u) = (set.z.repeat(20), set.u.repeat(20));
            let (mut x, mut nis) = (vec![0.0; 20 * nx], vec![0.0; 20]);
            let before = allocations();
            online.step_batch(&z, &u, &mut x, &mut nis).unwrap();
            let n = allocations() - before;
            assert_eq!(n, 0, "{kind:?}: {n} allocations in a batch of 20 steps");
        }
    }
}
