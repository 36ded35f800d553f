//! What the examples share: their command-line numbers and how they build a filter.

use ekf::UkfSettings;
use flexrobot::estimation::{
    BiasWalk, DefaultNoise, FilterKind, NoiseForm, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, Robot, Scheme};

/// The number after `name` on the command line, or `default`.
pub fn arg(name: &str, default: usize) -> usize {
    let args: Vec<String> = std::env::args().collect();
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A filter on `robot` with its default noise: EKF (Euler or RK4; additive or torque
/// noise; ± bias states) or UKF (additive or augmented torque noise).
pub fn filter(
    robot: &Robot, ts: f64, ukf: bool, scheme: Scheme, torque: bool, bias: bool,
) -> RobotFilter {
    let noise = DefaultNoise::for_robot(robot, ts).expect("the robot's default noise");
    RobotFilter::new(
        robot,
        RobotFilterSettings {
            kind: if ukf {
                FilterKind::Ukf(UkfSettings::default())
            } else {
                FilterKind::Ekf { joseph: true }
            },
            discretization: Discretization::new(scheme, ts, 1).expect("a discretisation"),
            noise: if torque {
                NoiseForm::Torque(noise.qv)
            } else {
                NoiseForm::Additive(noise.q)
            },
            r: noise.r,
            bias_walk: bias.then_some(BiasWalk::same(1e-10)),
            estimate: None,
        },
    )
    .expect("a filter")
}
