//! The embedded six-axis default (`robots/six_axis.*`) is the robot MODEL6.md asks for:
//! a KR 210 class arm whose spindle's TCP is 0.40 m out along the flange axis, which
//! reaches the path's centre (1.8 m ahead, 1.0 m up) with the tool pointing down, whose
//! elastic modes there lie in 7–15 Hz (lowest) and 25–60 Hz (highest) with 3–10 %
//! damping, whose static tool deflection is 0.5–3 mm, with k3/k1 ≈ 1.7e5 rad⁻² and the
//! full IMU (three accelerometer and three gyro axes).

use flexrobot::urdf::{chain_from_urdf_str, SIX_AXIS_URDF};
use flexrobot::Robot;
use nalgebra::Vector3;

/// The joint angles at the centre of MODEL6.md's rectangle, from
/// `scripts/design_six_axis.py` (damped least squares on the pose, elbow up); the test
/// checks the pose they give rather than trusting them.
const PATH_CENTRE_QA: [f64; 6] = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];

#[test]
fn the_six_axis_robot_measures_all_encoder_accelerometer_and_gyro_axes() {
    let robot = Robot::six_axis();
    assert_eq!(robot.n_joints(), 6);
    assert_eq!(robot.n_measurement(), 6 + 3 + 3);
    assert_eq!(robot.task_axes(), &[0, 1, 2]);
    let s = robot.sensors();
    assert_eq!(s.accelerometer.noise_std, 0.05);
    let gyro = s.gyro.as_ref().expect("the six-axis robot has a gyro");
    assert_eq!((gyro.axes.len(), gyro.noise_std), (3, 1e-3));
    assert_eq!(s.encoder_noise_std, 1e-6);
    for (i, j) in robot.joints().iter().enumerate() {
        let ratio = j.k3 / j.k1;
        assert!(
            (ratio / 1.7e5 - 1.0).abs() < 0.05,
            "axis {}: k3/k1 = {ratio:.3e}",
            i + 1
        );
    }
}

#[test]
fn the_spindle_tcp_is_040_m_out_along_the_flange_axis() {
    let flange = chain_from_urdf_str(SIX_AXIS_URDF, "tool0", 9.81).unwrap();
    let tcp = chain_from_urdf_str(SIX_AXIS_URDF, "tcp", 9.81).unwrap();
    // both end in the link of axis 6: the TCP is the flange frame moved along its z axis
    let along =
        flange.tool_rotation().transpose() * (tcp.tool_translation() - flange.tool_translation());
    assert!(
        (along - Vector3::new(0.0, 0.0, 0.40)).norm() < 1e-9,
        "TCP in flange axes: {along}"
    );
    assert!((tcp.tool_rotation() - flange.tool_rotation()).amax() < 1e-12);
    // the 60 kg spindle rides on the last link: it is at least 60 kg heavier than a wrist
    // flange alone would be
    let last = tcp.links().last().unwrap();
    assert!(
        last.mass > 60.0 && last.mass < 80.0,
        "last link mass {} kg",
        last.mass
    );
}

#[test]
fn the_path_centre_is_reached_with_the_tool_pointing_down() {
    let robot = Robot::six_axis();
    let mut d = robot.arm().new_data();
    let (r_wt, p) = robot.arm().tool_pose(&mut d, &PATH_CENTRE_QA);
    assert!(
        (p - Vector3::new(1.8, 0.0, 1.0)).norm() < 2e-4,
        "TCP at {p}"
    );
    let tool_z = r_wt.column(2);
    assert!(
        (tool_z - Vector3::new(0.0, 0.0, -1.0)).norm() < 2e-4,
        "tool z = {tool_z}"
    );
}

#[test]
fn the_elastic_modes_at_the_path_centre_lie_in_the_bands_of_model6() {
    let modes = Robot::six_axis().modes(&PATH_CENTRE_QA).unwrap();
    assert_eq!(modes.len(), 6, "one elastic pair per gear: {modes:?}");
    let (lowest, highest) = (modes[0].frequency_hz, modes[5].frequency_hz);
    assert!((7.0..=15.0).contains(&lowest), "lowest mode {lowest:.2} Hz");
    assert!(
        (25.0..=60.0).contains(&highest),
        "highest mode {highest:.2} Hz"
    );
    for m in &modes {
        assert!(
            (0.03..=0.10).contains(&m.damping_ratio),
            "{:.2} Hz damped {:.2} %",
            m.frequency_hz,
            100.0 * m.damping_ratio
        );
    }
}

#[test]
fn the_static_tool_deflection_at_the_path_centre_is_half_to_three_mm() {
    let robot = Robot::six_axis();
    let mut d = robot.new_data();
    let mut x = vec![0.0; 24];
    let mut u = vec![0.0; 6];
    robot
        .static_equilibrium(&mut d, &PATH_CENTRE_QA, &mut x, &mut u)
        .unwrap();
    let (mut p_arm, mut p_motor) = ([0.0; 3], [0.0; 3]);
    robot.tool_position(&mut d, &x[..6], &mut p_arm).unwrap();
    robot
        .tool_position(&mut d, &x[6..12], &mut p_motor)
        .unwrap();
    let deflection_mm = 1e3 * Vector3::from(p_arm).metric_distance(&Vector3::from(p_motor));
    assert!(
        (0.5..=3.0).contains(&deflection_mm),
        "static deflection {deflection_mm:.3} mm"
    );
    // the gravity the gears carry is that of a tonne-class arm with its spindle: the
    // shoulder (axis 2) holds several kNm
    assert!(u[1].abs() > 2e3, "axis-2 holding torque {} Nm", u[1]);
}
