//! Real-time jitter: the distribution of the per-step time (measurement update + time
//! update) of each filter over many steps, and how much of its tail is the library's.
//!
//! Each filter steps through sim1 (two-axis) or six1 (six-axis) along its reference
//! path, cyclically: at the end of the log it is reset to the default prior of the first
//! sample (not timed) and goes round again, so any number of steps runs on real data.
//! For each filter it prints p50, p99, p99.9 and the maximum of the step time, the ratio
//! p99.9 / p50 (the goal: ≤ 3), and where the slow steps (> 3 × p50) are: in the first
//! 1000 steps (first touch of the workspaces, caches, page faults) or later, and in bursts.
//!
//! Two controls say how much of the tail is the machine's:
//! - **a null load**: a fixed 24 × 24 matrix product repeated for about the EKF-RK4 step's
//!   time, on constant data with no branches; its tail is what the machine (interrupts,
//!   other tenants, frequency changes) does to any code of that length;
//! - **denormals**: after every step of the two-axis EKF-RK4, the subnormal entries of
//!   x̂ and P are counted (outside the timing): with none, denormal arithmetic (a
//!   hundred-fold slower per operation on x86) is not what makes slow steps.
//!
//! ```text
//! cargo run --release --example jitter [-- --steps 1000000 --six-steps 100000]
//! ```

use common::{arg, filter};
use ekf::{Estimator, Gaussian};
use flexrobot::estimation::{PriorSettings, RobotFilter};
use flexrobot::sim::{
    simulate, simulate_reference, Reference, Scenario, SpatialTrajectory, Trajectory,
};
use flexrobot::Scheme;
use nalgebra::DMatrix;
use std::hint::black_box;
use std::time::Instant;

mod common;

/// One filter's step times (s) and what the run says about their tail.
struct Jitter {
    sorted: Vec<f64>,
    in_order: Vec<f64>,
}

impl Jitter {
    fn new(times: Vec<f64>) -> Self {
        let mut sorted = times.clone();
        sorted.sort_by(f64::total_cmp);
        Self {
            sorted,
            in_order: times,
        }
    }

    fn quantile(&self, q: f64) -> f64 {
        self.sorted[((self.sorted.len() - 1) as f64 * q).round() as usize]
    }

    fn print(&self, name: &str) {
        let p50 = self.quantile(0.5);
        let slow: Vec<usize> = (0..self.in_order.len())
            .filter(|&k| self.in_order[k] > 3.0 * p50)
            .collect();
        let early = slow.iter().filter(|&&k| k < 1000).count();
        // a burst: slow steps within 20 steps of each other
        let (mut bursts, mut longest, mut run) = (0, 0, 0);
        for (i, &k) in slow.iter().enumerate() {
            if i > 0 && k - slow[i - 1] <= 20 {
                run += 1;
            } else {
                bursts += 1;
                run = 1;
            }
            longest = longest.max(run);
        }
        println!(
            "{name:<34} {:>9} {:>9.2} {:>9.2} {:>9.2} {:>10.1} {:>7.2}   {:>6} ({} in the first 1000; {} bursts, longest {})",
            self.sorted.len(),
            1e6 * p50,
            1e6 * self.quantile(0.99),
            1e6 * self.quantile(0.999),
            1e6 * self.quantile(1.0),
            self.quantile(0.999) / p50,
            slow.len(),
            early,
            bursts,
            longest
        );
    }
}

/// `steps` timed steps of `f` through the log (u, z), cyclically.
fn run(
    f: &RobotFilter, u: &[f64], z: &[f64], steps: usize,
) -> Result<Jitter, Box<dyn std::error::Error>> {
    let (nu, nz) = (f.nu(), f.nz());
    let m = u.len() / nu;
    let prior = || f.default_prior(&PriorSettings::default(), z);
    let mut ws = f.new_workspace();
    let mut est: Gaussian = prior()?;
    let mut times = Vec::with_capacity(steps);
    for s in 0..steps {
        let k = s % m;
        if k == 0 && s > 0 {
            est = prior()?;
        }
        let (zk, uk) = (&z[k * nz..(k + 1) * nz], &u[k * nu..(k + 1) * nu]);
        let t0 = Instant::now();
        f.update(&mut est, &mut ws, zk, uk)?;
        f.predict(&mut est, &mut ws, uk)?;
        times.push(t0.elapsed().as_secs_f64());
    }
    Ok(Jitter::new(times))
}

/// The subnormal entries of x̂ and P after each of `steps` steps of `f` (not timed).
fn count_subnormal(
    f: &RobotFilter, u: &[f64], z: &[f64], steps: usize,
) -> Result<usize, Box<dyn std::error::Error>> {
    let (nu, nz) = (f.nu(), f.nz());
    let m = u.len() / nu;
    let mut ws = f.new_workspace();
    let mut est = f.default_prior(&PriorSettings::default(), z)?;
    let mut count = 0;
    for s in 0..steps {
        let k = s % m;
        if k == 0 && s > 0 {
            est = f.default_prior(&PriorSettings::default(), z)?;
        }
        let (zk, uk) = (&z[k * nz..(k + 1) * nz], &u[k * nu..(k + 1) * nu]);
        f.update(&mut est, &mut ws, zk, uk)?;
        f.predict(&mut est, &mut ws, uk)?;
        count += est
            .x
            .iter()
            .chain(est.p.iter())
            .filter(|v| v.is_subnormal())
            .count();
    }
    Ok(count)
}

/// The null load: a 24 × 24 product repeated `reps` times per "step".
fn null_load(steps: usize, reps: usize) -> Jitter {
    let a = DMatrix::from_fn(24, 24, |i, j| ((i * 7 + j * 3) % 11) as f64 / 11.0);
    let b = a.transpose();
    let mut c = DMatrix::zeros(24, 24);
    let mut times = Vec::with_capacity(steps);
    for _ in 0..steps {
        let t0 = Instant::now();
        for _ in 0..reps {
            ekf::linalg::gemm(&mut c, 1.0, black_box(&a), black_box(&b), 0.0);
        }
        black_box(&c);
        times.push(t0.elapsed().as_secs_f64());
    }
    Jitter::new(times)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps = arg("--steps", 1_000_000);
    let six_steps = arg("--six-steps", 100_000);
    let sc = Scenario::sim1();
    let log = simulate(&sc, &Trajectory::reference_path(sc.ts)?, 1)?;
    let six = Scenario::six1();
    let log6 = simulate_reference(
        &six,
        &Reference::spatial(&six.nominal, &SpatialTrajectory::model6_path(six.ts)?)?,
        1,
    )?;
    let (r2, r6, ts) = (&sc.nominal, &six.nominal, sc.ts);
    println!("step time (update + predict), µs; slow = > 3 × p50");
    println!(
        "{:<34} {:>9} {:>9} {:>9} {:>9} {:>10} {:>7}   {:>6}",
        "filter", "steps", "p50", "p99", "p99.9", "max", "p99.9/p50", "slow"
    );
    let two: [(&str, bool, Scheme, bool, bool); 4] = [
        (
            "two-axis EKF-Euler, additive",
            false,
            Scheme::Euler,
            false,
            false,
        ),
        ("two-axis EKF-RK4, B(x)", false, Scheme::Rk4, true, false),
        (
            "two-axis EKF-RK4, B(x) + bias",
            false,
            Scheme::Rk4,
            true,
            true,
        ),
        (
            "two-axis UKF-RK4, additive",
            true,
            Scheme::Rk4,
            false,
            false,
        ),
    ];
    let mut ekf_p50 = 0.0;
    for (name, ukf, scheme, torque, bias) in two {
        let f = filter(r2, ts, ukf, scheme, torque, bias);
        let j = run(&f, &log.u.data, &log.z.data, steps)?;
        if name == "two-axis EKF-RK4, B(x)" {
            ekf_p50 = j.quantile(0.5);
        }
        j.print(name);
    }
    for (name, ukf, n) in [
        ("six-axis EKF-RK4, B(x)", false, six_steps),
        ("six-axis UKF-RK4, additive", true, six_steps / 10),
    ] {
        let f = filter(r6, ts, ukf, Scheme::Rk4, !ukf, false);
        run(&f, &log6.u.data, &log6.z.data, n.max(1))?.print(name);
    }
    // the controls
    let t0 = Instant::now();
    null_load(1000, 1);
    let per = t0.elapsed().as_secs_f64() / 1000.0;
    let reps = ((ekf_p50 / per).round() as usize).max(1);
    null_load(steps, reps).print(&format!("null load (24×24 gemm × {reps})"));
    let f = filter(r2, ts, false, Scheme::Rk4, true, false);
    let subnormal = count_subnormal(&f, &log.u.data, &log.z.data, steps.min(200_000))?;
    println!(
        "subnormal entries of x̂ and P over {} two-axis EKF-RK4 steps: {subnormal}",
        steps.min(200_000)
    );
    Ok(())
}
