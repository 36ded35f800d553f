//! The robot's helpers around the filters — physical parameters built by hand, the tool
//! output model, the measurement and the tool pose — answer input they cannot use with an
//! error that says what was wrong: never a panic, a NaN passed on as a result, or the
//! value of another joint.

use flexrobot::ekf::model::OutputModel;
use flexrobot::{Error, PhysicalParameter, Quantity, Robot, ToolPosition};
use nalgebra::DMatrix;

/// Every quantity at the first index the robot has not, and at 99.
fn out_of_range(robot: &Robot) -> Vec<PhysicalParameter> {
    Quantity::ALL
        .into_iter()
        .flat_map(|quantity| {
            let first = PhysicalParameter::count(robot, quantity);
            [first, 99].map(|index| PhysicalParameter { quantity, index })
        })
        .collect()
}

#[test]
fn a_parameter_the_robot_has_not_is_an_error_in_value_and_apply() {
    let six = Robot::six_axis();
    for p in out_of_range(&six) {
        for e in [p.value(&six).unwrap_err(), p.apply(&six, 1.0).unwrap_err()] {
            match e {
                Error::InvalidSetting { reason, .. } => assert!(
                    reason.starts_with(&format!(
                        "{p}: index {} out of range, the robot has ",
                        p.index
                    )),
                    "{reason}"
                ),
                other => panic!("{p}: {other}"),
            }
        }
    }
    // joint 6's stiffness is not what k1[99] reads (it did)
    let last = PhysicalParameter {
        quantity: Quantity::K1,
        index: 5,
    };
    assert_eq!(last.value(&six).unwrap(), six.joints()[5].k1);
    // a robot without a gyro has no gyro parameters
    let planar = Robot::two_axis_nominal();
    let gyro = PhysicalParameter {
        quantity: Quantity::GyroBias,
        index: 0,
    };
    assert!(gyro.value(&planar).is_err() && gyro.apply(&planar, 0.0).is_err());
}

#[test]
fn the_tool_output_checks_its_state_and_jacobian() {
    let out = ToolPosition(Robot::six_axis());
    let mut d = out.new_data();
    let mut y = [0.0; 3];
    match out.output(&mut d, &[0.0; 3], &mut y, None) {
        Err(flexrobot::ekf::Error::DimensionMismatch { what: "x", got, .. }) => {
            assert_eq!(got, "length 3")
        }
        other => panic!("{other:?}"),
    }
    let mut small = DMatrix::zeros(1, 1);
    match out.output(&mut d, &[0.0; 24], &mut y, Some(&mut small)) {
        Err(flexrobot::ekf::Error::DimensionMismatch { what, expected, .. }) => {
            assert_eq!((what, expected.as_str()), ("∂p/∂x", "shape 3×24"))
        }
        other => panic!("{other:?}"),
    }
    // the right sizes: p(q_a) and ∂p/∂x = [J 0]
    let mut jac = DMatrix::from_element(3, 24, 7.0);
    out.output(&mut d, &[0.1; 24], &mut y, Some(&mut jac))
        .unwrap();
    let six = Robot::six_axis();
    let mut j = DMatrix::zeros(3, 6);
    six.tool_jacobian(&mut six.new_data(), &[0.1; 6], &mut j)
        .unwrap();
    assert_eq!(jac.columns(0, 6), j);
    assert!(jac.columns(6, 18).iter().all(|&v| v == 0.0));
}

#[test]
fn a_nan_state_is_named_not_passed_on() {
    let six = Robot::six_axis();
    let mut d = six.new_data();
    let mut x = vec![0.1; 24];
    x[13] = f64::NAN;
    let (u, mut z) = (vec![0.0; 6], vec![0.0; 12]);
    let e = six.measurement(&mut d, &x, &u, &mut z).unwrap_err();
    assert_eq!(
        e.to_string(),
        "x is not finite: q̇a of joint 2 (entry 13) is NaN"
    );
    let mut hx = DMatrix::zeros(12, 24);
    let e = six
        .measurement_jacobian(&mut d, &x, &u, &mut z, &mut hx)
        .unwrap_err();
    assert!(
        matches!(
            e,
            Error::NonFinite {
                what: "x",
                index: 13,
                ..
            }
        ),
        "{e}"
    );
    let mut qa = vec![0.1; 6];
    qa[2] = f64::INFINITY;
    let e = six.tool_position(&mut d, &qa, &mut [0.0; 3]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "qa is not finite: qa of joint 3 (entry 2) is inf"
    );
    assert!(six.tool_pose(&mut d, &qa).is_err());
    assert!(six.pose_error(&mut d, &qa, &[0.1; 6]).is_err());
}
