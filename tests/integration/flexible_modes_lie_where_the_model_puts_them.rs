//! The linearised two-axis robot has its two flexible modes where MODEL.md puts them
//! (measured here: 14–18 Hz and 21–28 Hz along the reference path, 5–10 % damping;
//! MODEL.md says "near 18 Hz and 30 Hz with 5–8 % damping").

use flexrobot::sim::inverse_kinematics;
use flexrobot::Robot;

/// The reference path's joint angles at a corner: the library's inverse kinematics.
fn ik(x: f64, z: f64) -> Vec<f64> {
    inverse_kinematics(&Robot::two_axis_nominal(), [x, z], None).unwrap()
}

const CORNERS: [(f64, f64); 5] = [
    (1.20, 1.05),
    (1.45, 1.05),
    (1.45, 0.80),
    (1.35, 0.65),
    (1.20, 0.65),
];

#[test]
fn two_lightly_damped_flexible_modes_along_the_path() {
    let robot = Robot::two_axis_nominal();
    for (x, z) in CORNERS {
        let qa = ik(x, z);
        let modes = robot.modes(&qa).unwrap();
        assert_eq!(modes.len(), 2, "two oscillatory modes at {qa:?}: {modes:?}");
        let (low, high) = (modes[0], modes[1]);
        assert!(
            (13.0..20.0).contains(&low.frequency_hz),
            "first mode {low:?}"
        );
        assert!(
            (20.0..32.0).contains(&high.frequency_hz),
            "second mode {high:?}"
        );
        for m in [low, high] {
            assert!((0.04..0.12).contains(&m.damping_ratio), "damping of {m:?}");
        }
    }
}

#[test]
fn a_four_times_stiffer_gear_doubles_the_mode_frequencies() {
    // λ²M + λD + K = 0: with K → 4K and every damping-like term D → 2D, λ → 2λ, up to the
    // gravity stiffness ∂G/∂q (~1e3 Nm/rad against gear stiffness ~1e5), which stays.
    // Linear springs (k3 = 0), so the static deflection does not change the stiffness.
    let robot = Robot::two_axis_nominal();
    let scaled = |s: f64, d: f64| -> Vec<flexrobot::JointParams> {
        robot
            .joints()
            .iter()
            .map(|j| flexrobot::JointParams {
                k1: s * j.k1,
                k3: 0.0,
                damping: d * j.damping,
                viscous_friction: d * j.viscous_friction,
                coulomb_friction: d * j.coulomb_friction,
                ..*j
            })
            .collect()
    };
    let base = robot.with_joints(scaled(1.0, 1.0)).unwrap();
    let stiff = robot.with_joints(scaled(4.0, 2.0)).unwrap();
    let qa = ik(1.20, 1.05);
    let (a, b) = (base.modes(&qa).unwrap(), stiff.modes(&qa).unwrap());
    assert_eq!(a.len(), 2);
    for (m, s) in a.iter().zip(&b) {
        let ratio = s.frequency_hz / m.frequency_hz;
        assert!(
            (1.97..2.001).contains(&ratio),
            "frequency ratio {ratio} ({m:?} → {s:?})"
        );
        assert!((s.damping_ratio - m.damping_ratio).abs() < 0.01 * m.damping_ratio);
    }
}
