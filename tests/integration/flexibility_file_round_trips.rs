//! A robot written back into its flexibility file (what an identification found) loads,
//! with the same URDF, as the same robot: joint parameters, accelerometer and gyro
//! mounting, offset and bias; and a robot without a file is refused by name.

use flexrobot::urdf::{
    robot_from_urdf_str, updated_flexibility_toml, SIX_AXIS_FLEX, SIX_AXIS_URDF,
};
use flexrobot::Robot;
use nalgebra::{Rotation3, Vector3};

#[test]
fn an_updated_robot_reloads_from_its_written_file() {
    let robot = robot_from_urdf_str(SIX_AXIS_URDF, SIX_AXIS_FLEX).unwrap();
    let joints = robot
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| flexrobot::JointParams {
            k1: j.k1 * (1.0 + 0.01 * i as f64),
            viscous_friction: j.viscous_friction * 1.2,
            coulomb_friction: j.coulomb_friction * 0.8,
            ..*j
        })
        .collect();
    let mut sensors = robot.sensors().clone();
    sensors.accelerometer.rotation =
        Rotation3::from_scaled_axis(Vector3::new(0.0, 0.0087, 0.002)).into_inner();
    sensors.accelerometer.offset = Vector3::new(0.01, -0.002, 0.005);
    sensors.accelerometer.bias = Vector3::new(0.08, -0.05, 0.03);
    if let Some(g) = sensors.gyro.as_mut() {
        g.bias = Vector3::new(2e-3, -1e-3, 1.5e-3);
    }
    let changed = robot
        .with_joints(joints)
        .unwrap()
        .with_sensors(sensors)
        .unwrap();
    let text = updated_flexibility_toml(SIX_AXIS_FLEX, &changed).unwrap();
    let again = robot_from_urdf_str(SIX_AXIS_URDF, &text).unwrap();
    assert_eq!(again.joints(), changed.joints());
    assert_eq!(again.sensors(), changed.sensors());
    assert_ne!(again.joints(), robot.joints());
}

#[test]
fn the_closed_form_robot_has_no_file_to_write() {
    let e = updated_flexibility_toml(SIX_AXIS_FLEX, &Robot::two_axis_nominal()).unwrap_err();
    assert!(e.to_string().contains("closed-form"), "{e}");
}
