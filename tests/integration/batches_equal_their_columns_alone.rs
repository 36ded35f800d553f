//! A batch of columns (a UKF's sigma points) evaluates each column as it would be
//! alone, to the bit, although the columns that share the first column's arm
//! configuration reuse its kinematics (the closed-form two-axis arm: its sines and
//! cosines), mass matrix and factor, and those that share its q̇_a too its bias torque
//! and pass (at the first RK4 stage; the kinematics also at the second)
//! (`flexrobot::robot::dynamics::SharedConfiguration`): on the calling thread and on a
//! two-thread pool (which splits the six-axis robot's columns), for the RK4 step (with
//! and without noise columns; one and two sub-steps), the Euler step, and the
//! measurement.

use crate::common::{random_state, rng};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::DMatrix;
use rand::Rng;

/// Sigma-point-like columns of `x` with a random lower-triangular spread: the first
/// column is `x`, the columns of the last 3N rows leave q_a as it is, bit for bit, and
/// those of the last N rows q̇_a too (and the second RK4 stage's q_a). Then columns made
/// to fool a cache: q_a one ulp off the first column's, and one with −0 where the first
/// column has +0 (the caller puts a +0 into `x[1]`); the same for q̇_a.
fn sigma_columns(robot: &Robot, x: &[f64], seed: u64) -> DMatrix<f64> {
    let nx = robot.n_state();
    let mut r = rng(seed);
    let l = DMatrix::from_fn(nx, nx, |i, j| {
        if i >= j {
            r.random_range(-1e-3..1e-3)
        } else {
            0.0
        }
    });
    let mut cols = vec![x.to_vec()];
    for sign in [1.0, -1.0] {
        for j in 0..nx {
            cols.push((0..nx).map(|i| x[i] + sign * l[(i, j)]).collect());
        }
    }
    let mut ulp = x.to_vec();
    ulp[0] = f64::from_bits(ulp[0].to_bits() + 1);
    cols.push(ulp);
    let mut negative_zero = x.to_vec();
    negative_zero[1] = -0.0;
    cols.push(negative_zero);
    // the same q_a with q̇_a one ulp off, and with −0 where the first column has +0 (the
    // caller puts it into q̇_a's second entry): the kept bias torque must not serve them
    let n = robot.n_joints();
    let mut ulp_rate = x.to_vec();
    ulp_rate[2 * n] = f64::from_bits(ulp_rate[2 * n].to_bits() + 1);
    cols.push(ulp_rate);
    let mut negative_zero_rate = x.to_vec();
    negative_zero_rate[2 * n + 1] = -0.0;
    cols.push(negative_zero_rate);
    cols.push(x.to_vec());
    DMatrix::from_fn(nx, cols.len(), |i, j| cols[j][i])
}

/// RK4 at Ts = 0.5 ms in `substeps` sub-steps.
fn rk4(substeps: usize) -> Discretization {
    Discretization::new(Scheme::Rk4, 5e-4, substeps).unwrap()
}

fn check_batches(robot: &Robot, disc: Discretization, seed: u64, pool: Option<&rayon::ThreadPool>) {
    let (nx, nw, nz) = (
        robot.n_state(),
        robot.n_disturbance(),
        robot.n_measurement(),
    );
    let (mut x, u) = random_state(robot, &mut rng(seed));
    x[1] = 0.0;
    x[2 * robot.n_joints() + 1] = 0.0;
    let cols = sigma_columns(robot, &x, seed + 1);
    let m = cols.ncols();
    let model = DiscreteRobot::new(robot.clone(), disc).unwrap();
    // noise columns (x; w): the last 2N rows of w are the augmented UKF's own spread
    let mut r = rng(seed + 2);
    let xw = DMatrix::from_fn(nx + nw, m, |i, j| {
        if i < nx {
            cols[(i, j)]
        } else if j % 3 == 0 {
            r.random_range(-1.0..1.0)
        } else {
            0.0
        }
    });
    let (mut next, mut next_w, mut z) = (
        DMatrix::zeros(nx, m),
        DMatrix::zeros(nx, m),
        DMatrix::zeros(nz, m),
    );
    let mut batch = || {
        let (mut dd, mut rd) = (model.new_data(), robot.new_data());
        model.step_columns(&mut dd, &cols, &u, &mut next).unwrap();
        model
            .step_noise_columns(&mut dd, &xw, &u, &mut next_w)
            .unwrap();
        robot
            .measurement_columns(&mut rd, &cols, &u, &mut z)
            .unwrap();
    };
    match pool {
        Some(p) => p.install(batch),
        None => batch(),
    }
    let where_ = if pool.is_some() { "on a pool" } else { "alone" };
    for j in 0..m {
        // each column with a workspace of its own, which has seen nothing else
        let (mut dd, mut rd) = (model.new_data(), robot.new_data());
        let (mut y, mut y_w, mut zj) = (vec![0.0; nx], vec![0.0; nx], vec![0.0; nz]);
        let xj = cols.column(j).into_owned();
        model
            .step(&mut dd, xj.as_slice(), &u, None, &mut y)
            .unwrap();
        let wj = xw.view((nx, j), (nw, 1)).into_owned();
        model
            .step(&mut dd, xj.as_slice(), &u, Some(wj.as_slice()), &mut y_w)
            .unwrap();
        robot
            .measurement(&mut rd, xj.as_slice(), &u, &mut zj)
            .unwrap();
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits());
        assert!(
            same(next.column(j).as_slice(), &y),
            "F of column {j} ({where_})"
        );
        assert!(
            same(next_w.column(j).as_slice(), &y_w),
            "F(x, w) of column {j} ({where_})"
        );
        assert!(
            same(z.column(j).as_slice(), &zj),
            "h of column {j} ({where_})"
        );
    }
}

#[test]
fn six_axis_batches_equal_each_column_alone_to_the_bit() {
    let robot = Robot::six_axis();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for seed in [1, 2] {
        check_batches(&robot, rk4(1), seed, None);
        check_batches(&robot, rk4(1), seed, Some(&pool));
    }
    // sub-steps (only the first has the shared second stage) and Euler (no second stage)
    check_batches(&robot, rk4(2), 3, Some(&pool));
    let euler = Discretization::new(Scheme::Euler, 5e-4, 2).unwrap();
    check_batches(&robot, euler, 4, Some(&pool));
}

#[test]
fn two_axis_batches_equal_each_column_alone_to_the_bit() {
    // the closed form shares its sines and cosines, M_a and its inverse, and the bias
    // torque (the two-joint chain: its pass, M_a and its inverse), in the same slots as
    // the six-axis chain; at 8 states a batch stays on one thread (flexrobot::parallel
    // splits from 16), so the pool runs check that it does so and changes nothing
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for robot in [
        Robot::two_axis_nominal(),
        Robot::two_axis_from_urdf().unwrap(),
    ] {
        for seed in [3, 5] {
            check_batches(&robot, rk4(1), seed, None);
            check_batches(&robot, rk4(1), seed, Some(&pool));
        }
        check_batches(&robot, rk4(2), 7, Some(&pool));
        let euler = Discretization::new(Scheme::Euler, 5e-4, 2).unwrap();
        check_batches(&robot, euler, 8, None);
    }
}
