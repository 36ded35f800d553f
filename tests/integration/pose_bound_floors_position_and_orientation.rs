//! The Cramér–Rao floor on the tool pose (`flexrobot::estimation::pose_crb`): its
//! position part is the `ekf` crate's bound on the tool position, bit for bit; its
//! orientation part is J_ω J⁻¹ J_ωᵀ of the bound's own recursion; and a gyro, which measures the tool's rotation rate
//! directly, lowers the orientation floor of the six-axis robot.

use ekf::{Estimator, Gaussian};
use flexrobot::estimation::{
    pose_crb, FilterKind, PriorSettings, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, Robot, Scheme};
use nalgebra::{DMatrix, DVector};

const TS: f64 = 0.5e-3;
/// The centre of MODEL6.md's path (elbow up), as the Python consistency test holds it.
const QA_CENTRE: [f64; 6] = [0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0];
const M: usize = 120;

/// EKF-RK4 B(x) with the robot's untuned noise.
fn settings(robot: &Robot) -> RobotFilterSettings {
    let rk4 = Discretization::new(Scheme::Rk4, TS, 1).unwrap();
    RobotFilterSettings::untuned(robot, FilterKind::Ekf { joseph: true }, rk4).unwrap()
}

fn ekf(robot: &Robot) -> RobotFilter {
    RobotFilter::new(robot, settings(robot)).unwrap()
}

/// The robot held at rest at the path's centre: M copies of its state and holding torque.
fn held(robot: &Robot) -> (Vec<f64>, Vec<f64>) {
    let (mut x, mut u) = (vec![0.0; 24], vec![0.0; 6]);
    robot
        .static_equilibrium(&mut robot.new_data(), &QA_CENTRE, &mut x, &mut u)
        .unwrap();
    (x.repeat(M), u.repeat(M))
}

fn p0(robot: &Robot) -> DMatrix<f64> {
    PriorSettings::default().covariance(robot, 0)
}

#[test]
fn position_part_is_the_tool_position_bound_and_orientation_is_j_omega_p_j_omega() {
    let robot = Robot::six_axis();
    let f = ekf(&robot);
    let (truth, u) = held(&robot);
    let b = pose_crb(&f, &p0(&robot), &truth, &u).unwrap();
    let reference =
        ekf::bound::posterior_crb(&f, Some(&f.output()), &p0(&robot), &truth, &u).unwrap();
    assert_eq!(b.len, M);
    assert_eq!(b.p_diag, reference.p_diag);
    assert_eq!(b.position_cov, reference.y_cov);
    assert_eq!(b.position_rms, reference.y_rms);
    // the bound's recursion by hand (the EKF's Riccati step at the true states), and its
    // J⁻¹ projected by the robot's own tool pose covariance J P Jᵀ
    let mut g = Gaussian {
        x: DVector::from_column_slice(&truth[..24]),
        p: p0(&robot),
    };
    let (mut ws, z) = (f.new_workspace(), vec![0.0; robot.n_measurement()]);
    let (mut d, mut cov) = (robot.new_data(), DMatrix::zeros(6, 6));
    for k in 0..M {
        let (xk, uk) = (&truth[24 * k..24 * (k + 1)], &u[6 * k..6 * (k + 1)]);
        g.x.as_mut_slice().copy_from_slice(xk);
        f.update(&mut g, &mut ws, &z, uk).unwrap();
        robot
            .tool_pose_covariance(&mut d, &xk[..6], &g.p, &mut cov)
            .unwrap();
        let o = &b.orientation_cov[9 * k..9 * (k + 1)];
        let tr = cov[(3, 3)] + cov[(4, 4)] + cov[(5, 5)];
        for c in 0..3 {
            for r in 0..3 {
                assert!(
                    (o[3 * c + r] - cov[(3 + r, 3 + c)]).abs() <= 1e-9 * tr,
                    "sample {k}: orientation bound ({r}, {c}) {} vs J_ω P J_ωᵀ {}",
                    o[3 * c + r],
                    cov[(3 + r, 3 + c)]
                );
            }
        }
        assert!((b.orientation_rms[k] - tr.sqrt()).abs() <= 1e-9 * tr.sqrt());
        g.x.as_mut_slice().copy_from_slice(xk);
        f.predict(&mut g, &mut ws, uk).unwrap();
    }
}

#[test]
fn a_gyro_lowers_the_orientation_floor() {
    let imu = Robot::six_axis();
    let mut sensors = imu.sensors().clone();
    sensors.gyro = None;
    let acc_only = imu.with_sensors(sensors).unwrap();
    let (truth, u) = held(&imu);
    let with = pose_crb(&ekf(&imu), &p0(&imu), &truth, &u).unwrap();
    let without = pose_crb(&ekf(&acc_only), &p0(&acc_only), &truth, &u).unwrap();
    let (a, b) = (with.orientation_rms[M - 1], without.orientation_rms[M - 1]);
    assert!(a.is_finite() && a > 0.0);
    // more measurements never raise a bound; the gyro's 1e-3 rad/s lowers it clearly
    assert!(
        a < 0.9 * b,
        "orientation floor {a:.3e} rad with the gyro, {b:.3e} without"
    );
    for k in 0..M {
        assert!(with.position_rms[k] <= without.position_rms[k] * (1.0 + 1e-9));
    }
}

#[test]
fn bias_states_are_refused_by_name() {
    let robot = Robot::six_axis();
    let f = RobotFilter::new(
        &robot,
        RobotFilterSettings {
            bias_walk: Some(flexrobot::estimation::BiasWalk::same(1e-10)),
            ..settings(&robot)
        },
    )
    .unwrap();
    let (truth, u) = held(&robot);
    let err = pose_crb(&f, &DMatrix::identity(30, 30), &truth, &u).unwrap_err();
    assert!(err.to_string().contains("bias states"), "{err}");
}
