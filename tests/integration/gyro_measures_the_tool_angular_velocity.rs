//! The gyro of MODEL6.md, $\omega_s = R_{gs}^\top\omega_t + b_g$: it reads the angular
//! velocity of the tool frame that differentiating the tool's rotation gives
//! ($[\omega_t]_\times = R_{wt}^\top\dot R_{wt}$), its rows of $H$ equal central finite
//! differences, and the flexibility file's `[gyro]` table builds it or says what is wrong.

use crate::common::*;
use flexrobot::{Error, Gyro, Robot};
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3};

fn data_dir() -> String {
    format!("{}/tests/data/", env!("CARGO_MANIFEST_DIR"))
}

fn kr210_flex() -> String {
    std::fs::read_to_string(format!("{}kr210_like.flex.toml", data_dir())).unwrap()
}

fn kr210_urdf() -> String {
    std::fs::read_to_string(format!("{}kr210_like.urdf", data_dir())).unwrap()
}

/// A gyro mounted askew (rotated about all three axes), biased, reading all three axes.
fn askew_gyro() -> Gyro {
    Gyro {
        rotation: *Rotation3::from_euler_angles(0.3, -0.2, 0.7).matrix(),
        bias: Vector3::new(2e-3, -1e-3, 1.5e-3),
        axes: vec![0, 1, 2],
        noise_std: 1e-3,
    }
}

/// The KR 210-like six-axis arm of `tests/data` with `gyro` and all three accelerometer
/// axes.
fn six_axis_with(gyro: Gyro) -> Robot {
    let robot = Robot::from_urdf_string(&kr210_urdf(), &kr210_flex()).unwrap();
    let mut sensors = robot.sensors().clone();
    sensors.accelerometer.axes = vec![0, 1, 2];
    sensors.gyro = Some(gyro);
    robot.with_sensors(sensors).unwrap()
}

fn skew(w: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -w.z, w.y, w.z, 0.0, -w.x, -w.y, w.x, 0.0)
}

#[test]
fn gyro_reads_the_angular_velocity_of_the_differentiated_tool_rotation() {
    let gyro = askew_gyro();
    let robot = six_axis_with(gyro.clone());
    let (n, na) = (robot.n_joints(), robot.sensors().n_accelerometer());
    assert_eq!(robot.n_measurement(), n + 3 + 3);
    let mut d = robot.new_data();
    let mut arm_data = robot.arm().new_data();
    let mut rng = rng(11);
    for _ in 0..20 {
        let (x, u) = random_state(&robot, &mut rng);
        let (q, qd) = (&x[..n], &x[2 * n..3 * n]);
        // R_wt along q + s q̇, differentiated at s = 0 by central differences
        let eps = 1e-6;
        let at = |s: f64, arm_data: &mut _| {
            let qs: Vec<f64> = q.iter().zip(qd).map(|(q, v)| q + s * v).collect();
            robot.arm().tool_pose(arm_data, &qs).0
        };
        let r_dot = (at(eps, &mut arm_data) - at(-eps, &mut arm_data)) / (2.0 * eps);
        let r = at(0.0, &mut arm_data);
        let omega_skew = r.transpose() * r_dot;
        let omega_t = Vector3::new(omega_skew[(2, 1)], omega_skew[(0, 2)], omega_skew[(1, 0)]);
        assert!(
            (omega_skew - skew(&omega_t)).amax() < 1e-7,
            "RᵀṘ is not skew: {omega_skew}"
        );
        let expected = gyro.rotation.transpose() * omega_t + gyro.bias;
        let mut z = vec![0.0; robot.n_measurement()];
        robot.measurement(&mut d, &x, &u, &mut z).unwrap();
        for k in 0..3 {
            let got = z[n + na + k];
            assert!(
                (got - expected[k]).abs() < 1e-7 * (1.0 + expected.amax()),
                "gyro axis {k}: {got} vs {} from the differentiated rotation",
                expected[k]
            );
        }
    }
}

#[test]
fn gyro_rows_of_h_match_central_differences() {
    let robot = six_axis_with(askew_gyro());
    let (nx, nz) = (robot.n_state(), robot.n_measurement());
    let mut d = robot.new_data();
    let mut rng = rng(12);
    for _ in 0..10 {
        let (x, u) = random_state(&robot, &mut rng);
        let mut z = vec![0.0; nz];
        let mut hx = DMatrix::zeros(nz, nx);
        robot
            .measurement_jacobian(&mut d, &x, &u, &mut z, &mut hx)
            .unwrap();
        let mut z2 = vec![0.0; nz];
        robot.measurement(&mut d, &x, &u, &mut z2).unwrap();
        assert_eq!(z, z2, "h from measurement_jacobian and measurement differ");
        let mut d2 = robot.new_data();
        let fd = fd_jacobian(&x, nz, &state_steps(robot.n_joints()), |x, out| {
            robot.measurement(&mut d2, x, &u, out).unwrap()
        });
        assert_columns_close("∂h/∂x", &hx, &fd, 1e-6);
    }
}

#[test]
fn a_planar_gyro_reads_the_sum_of_the_joint_rates_about_y() {
    let nominal = Robot::two_axis_nominal();
    let mut sensors = nominal.sensors().clone();
    sensors.gyro = Some(Gyro {
        axes: vec![1],
        ..Gyro::nominal()
    });
    let robot = nominal.with_sensors(sensors).unwrap();
    assert_eq!(robot.n_measurement(), 5);
    assert_eq!(robot.measurement_name(4), "gyro axis y");
    let mut d = robot.new_data();
    let (x, u) = random_state(&robot, &mut rng(13));
    let mut z = vec![0.0; 5];
    robot.measurement(&mut d, &x, &u, &mut z).unwrap();
    assert!(
        (z[4] - (x[4] + x[5])).abs() < 1e-12,
        "{} vs q̇1 + q̇2 = {}",
        z[4],
        x[4] + x[5]
    );
}

#[test]
fn the_gyro_table_builds_the_gyro_in_the_flexibility_file() {
    let flex = kr210_flex()
        + "\n[gyro]\nrotation = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\n\
           bias = [1e-3, 0.0, 0.0]\naxes = [\"x\", \"z\"]\nnoise_std = 2e-3\n";
    let robot = Robot::from_urdf_string(&kr210_urdf(), &flex).unwrap();
    let g = robot.sensors().gyro.as_ref().expect("a gyro");
    assert_eq!(g.axes, vec![0, 2]);
    assert_eq!(g.rotation.column(0).into_owned(), Vector3::<f64>::y());
    assert_eq!((g.bias.x, g.noise_std), (1e-3, 2e-3));
    let n = robot.n_joints();
    assert_eq!(robot.n_measurement(), n + 2 + 2);
    assert_eq!(robot.measurement_name(n + 2), "gyro axis x");
    assert_eq!(robot.measurement_name(n + 3), "gyro axis z");
    // without the table there is no gyro
    let plain = Robot::from_urdf_string(&kr210_urdf(), &kr210_flex()).unwrap();
    assert!(plain.sensors().gyro.is_none());
}

#[test]
fn a_bad_gyro_table_is_a_named_error() {
    let cases = [
        ("offset = [0.0, 0.0, 0.1]\naxes = [\"x\"]\nnoise_std = 1e-3\n", "no offset"),
        ("rpy = [0.0, 0.0, 0.0]\nrotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\naxes = [\"x\"]\nnoise_std = 1e-3\n", "not both"),
        ("axes = [\"w\"]\nnoise_std = 1e-3\n", "gyro.axes"),
        ("axes = [\"x\", \"x\"]\nnoise_std = 1e-3\n", "repeated"),
        ("axes = [\"x\"]\nnoise_std = -1.0\n", "gyro noise_std"),
        ("rotation = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\naxes = [\"x\"]\nnoise_std = 1e-3\n", "gyro rotation ‖RᵀR − I‖ = 3:"),
        ("rotation = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]\naxes = [\"x\"]\nnoise_std = 1e-3\n", "gyro rotation det R = -1:"),
        ("axes = [\"x\"]\nnoise_std = 1e-3\nscale = 2.0\n", "scale"),
    ];
    for (table, expected) in cases {
        let flex = format!("{}\n[gyro]\n{table}", kr210_flex());
        let err = Robot::from_urdf_string(&kr210_urdf(), &flex)
            .map(|_| ())
            .expect_err(table);
        let msg = err.to_string();
        assert!(
            msg.contains(expected),
            "for\n{table}the error\n  {msg}\ndoes not say '{expected}'"
        );
        assert!(!matches!(err, Error::DimensionMismatch { .. }), "{msg}");
    }
}
