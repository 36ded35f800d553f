//! Long runs: each filter against its own model for `--steps` steps (10⁷ by default;
//! at 2 kHz about 83 minutes of robot time), through `flexrobot::estimation::soak`: the
//! covariance checked finite, symmetric and positive definite at every step, the NEES
//! against χ²(n_x), the step time at the start and at the end (a drift would show).
//!
//! ```text
//! cargo run --release --example long_run [-- --steps 10000000 --six-steps 1000000]
//! ```

use ekf::UkfSettings;
use flexrobot::estimation::{
    soak, DefaultNoise, FilterKind, NoiseForm, RobotFilter, RobotFilterSettings, SoakSettings,
};
use flexrobot::{Discretization, Robot, Scheme};

fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let steps = arg("--steps", 10_000_000);
    let six_steps = arg("--six-steps", steps);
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
        ("six-axis UKF-RK4", Robot::six_axis(), true, six_steps),
    ] {
        let noise = DefaultNoise::for_robot(&robot, 5e-4)?;
        let kind = if ukf {
            FilterKind::Ukf(UkfSettings::default())
        } else {
            FilterKind::Ekf { joseph: true }
        };
        let filter = RobotFilter::new(
            &robot,
            RobotFilterSettings {
                kind,
                discretization: Discretization::new(Scheme::Rk4, 5e-4, 1)?,
                noise: NoiseForm::Torque(noise.qv),
                r: noise.r,
                bias_walk: None,
                estimate: None,
            },
        )?;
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
