//! Long runs: each filter against its own model for `--steps` steps (10⁷ by default;
//! at 2 kHz about 83 minutes of robot time), through `flexrobot::estimation::soak`: the
//! covariance checked finite, symmetric and positive definite at every step, the NEES
//! against χ²(n_x), the step time at the start and at the end (a drift would show).
//!
//! ```text
//! cargo run --release --example long_run [-- --steps 10000000 --six-steps 1000000]
//!     [--six-ukf-steps 100000]
//! ```
//!
//! `--six-steps` (default `--steps`) is the six-axis EKF's length, `--six-ukf-steps`
//! (default `--six-steps`) the six-axis UKF's, some eight times slower per step.

use common::{arg, filter};
use flexrobot::estimation::{soak, SoakSettings};
use flexrobot::{Robot, Scheme};

mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps = arg("--steps", 10_000_000);
    let six_steps = arg("--six-steps", steps);
    let six_ukf_steps = arg("--six-ukf-steps", six_steps);
    println!("filter                        steps      sound  NEES mean ± se (n)   halves           windows           step µs first → last");
    for (name, robot, ukf, n) in [
        (
            "two-axis EKF-RK4 B(x)",
            Robot::two_axis_nominal(),
            false,
            steps,
        ),
        ("two-axis UKF-RK4", Robot::two_axis_nominal(), true, steps),
        ("six-axis EKF-RK4 B(x)", Robot::six_axis(), false, six_steps),
        ("six-axis UKF-RK4", Robot::six_axis(), true, six_ukf_steps),
    ] {
        let filter = filter(&robot, 5e-4, ukf, Scheme::Rk4, true, false);
        let r = soak(
            &filter,
            &SoakSettings {
                steps: n,
                window: 1000,
                seed: 1,
            },
        )?;
        let sound = match &r.failure {
            None => "yes".to_string(),
            Some((k, why)) => format!("NO at {k}: {why}"),
        };
        println!(
            "{name:<28} {:>9} {sound:>6}  {:>7.3} ± {:.3} ({:>2})  {:>6.3} {:>6.3}  [{:>6.2}, {:>6.2}]  {:>8.2} → {:.2}",
            r.steps,
            r.nees_mean,
            r.nees_std_error,
            r.dof,
            r.nees_halves.0,
            r.nees_halves.1,
            r.window_range.0,
            r.window_range.1,
            1e6 * r.step_time.0,
            1e6 * r.step_time.1
        );
    }
    Ok(())
}
