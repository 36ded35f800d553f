//! The 2 kHz loop a controller runs: one measurement update and one time update per
//! sample, on the allocation-free low-level API, against a simulated robot.
//!
//! The truth is sim1 of MODEL.md simulated along the reference path (RK4 at Ts/10);
//! the filter is EKF-RK4 with the torque noise B(x) of (4.2), built with MODEL.md's
//! untuned noise and the default prior (`flexrobot::estimation`). It prints the time per
//! sample (median, p99, max) against the 500 µs budget and the tool error.
//!
//! ```text
//! cargo run --release --example online_loop
//! ```

use ekf::{Estimator, Gaussian};
use flexrobot::estimation::{FilterKind, PriorSettings, RobotFilter, RobotFilterSettings};
use flexrobot::sim::{simulate, Scenario, Trajectory};
use flexrobot::{Discretization, Scheme};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // the experiment: a log of the robot (here simulated) with u, z and the truth
    let sc = Scenario::sim1();
    let log = simulate(&sc, &Trajectory::reference_path(sc.ts)?, 1)?;
    let robot = sc.nominal.clone();
    let (nu, nz, nt) = (robot.n_input(), robot.n_measurement(), robot.n_task());

    // set-up: everything allocates here, once
    // EKF-RK4 with the robot's untuned noise entering as torques (B(x))
    let rk4 = Discretization::new(Scheme::Rk4, sc.ts, 1)?;
    let settings = RobotFilterSettings::untuned(&robot, FilterKind::Ekf { joseph: true }, rk4)?;
    let filter = RobotFilter::new(&robot, settings)?;
    let mut ws = filter.new_workspace();
    let mut est: Gaussian = PriorSettings::default().prior(&robot, &log.z.data[..nz], 0)?;
    let mut rd = robot.new_data();
    let mut p = vec![0.0; nt];
    let m = log.len();
    let (mut times, mut errors) = (Vec::with_capacity(m), Vec::with_capacity(m));

    // the loop: per sample, z_k and u_k arrive; update (3.4), read x̂_{k|k}, predict (3.5)
    for k in 0..m {
        let z = &log.z.data[k * nz..(k + 1) * nz];
        let u = &log.u.data[k * nu..(k + 1) * nu];
        let t0 = Instant::now();
        filter.update(&mut est, &mut ws, z, u)?;
        robot.tool_position(&mut rd, &est.x.as_slice()[..robot.n_joints()], &mut p)?;
        filter.predict(&mut est, &mut ws, u)?;
        times.push(t0.elapsed().as_secs_f64());
        let truth = &log.p_true.data[k * nt..(k + 1) * nt];
        errors.push(
            p.iter()
                .zip(truth)
                .map(|(a, b)| (a - b).powi(2))
                .sum::<f64>()
                .sqrt(),
        );
    }

    times.sort_by(f64::total_cmp);
    let q = |f: f64| 1e6 * times[((m - 1) as f64 * f).round() as usize];
    let mean_error = errors.iter().sum::<f64>() / m as f64;
    let max_error = errors.iter().copied().fold(0.0, f64::max);
    println!(
        "EKF-RK4, B(x) noise, two-axis robot, {m} samples at Ts = {} ms",
        1e3 * sc.ts
    );
    println!(
        "time per sample (update + tool position + predict): median {:.2} µs, p99 {:.2} µs, max {:.2} µs (budget {:.0} µs)",
        q(0.5),
        q(0.99),
        q(1.0),
        1e6 * sc.ts
    );
    println!(
        "tool error: mean {:.4} mm, max {:.4} mm",
        1e3 * mean_error,
        1e3 * max_error
    );
    Ok(())
}
