//! The filter set of the real-time claim, built once for both the test that it allocates
//! nothing per step (`tests/real_time_path_allocates_nothing.rs`) and the bench that
//! times it (`benches/filters.rs`): the two-axis robot at Ts = 0.5 ms near a static
//! equilibrium, its noise covariances, and the EKF and UKF on it. The scaling bench
//! (`benches/filters_scaling.rs`) builds the same set on larger robots.
#![allow(dead_code)] // each includer uses part of it

use ekf::{Ekf, EkfSettings, ProcessNoise, Ukf, UkfSettings};
use flexrobot::estimation::{
    BiasWalk, DefaultNoise, FilterKind, ParameterWalk, RobotFilter, RobotFilterSettings,
};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme};
use nalgebra::{DMatrix, DVector};

/// Sample time of the real-time loop, s.
pub const TS: f64 = 0.5e-3;

/// A [`RobotFilter`] of `kind` on `robot` at [`TS`]: RK4, the torque noise B(x) with the
/// robot's [`DefaultNoise`], with or without bias states and parameter states.
pub fn robot_filter(
    robot: &Robot, kind: FilterKind, bias: bool, estimate: Option<ParameterWalk>,
) -> RobotFilter {
    let rk4 = Discretization::new(Scheme::Rk4, TS, 1).unwrap();
    RobotFilter::new(
        robot,
        RobotFilterSettings {
            bias_walk: bias.then_some(BiasWalk::same(1e-10)),
            estimate,
            ..RobotFilterSettings::untuned(robot, kind, rk4).unwrap()
        },
    )
    .unwrap()
}

/// A diagonal matrix.
pub fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

/// Which process noise a filter assumes.
#[derive(Clone, Copy, Debug)]
pub enum Noise {
    /// (3.3a): a constant Q on the state.
    Additive,
    /// (4.2): torque noise Q_v through B(x).
    Input,
}

/// A robot at one operating point, with the covariances of the filters.
pub struct FilterSet {
    /// The robot (also the measurement model).
    pub robot: Robot,
    /// The state the filters start from, length 4N.
    pub x0: Vec<f64>,
    /// The holding torque at `x0`, length N.
    pub u: Vec<f64>,
    /// The noise-free measurement h(x0, u), length n_z.
    pub z: Vec<f64>,
    // additive process noise Q (4N × 4N), torque noise Q_v (2N × 2N), measurement noise R
    q: DMatrix<f64>,
    qv: DMatrix<f64>,
    r: DMatrix<f64>,
}

impl FilterSet {
    /// The nominal two-axis robot at the static equilibrium at qa = (0.3, −0.2) under its
    /// holding torque, with axis 1 (arm and motor side) turning at `speed` rad/s.
    pub fn new(speed: f64) -> Self {
        Self::moving(
            Robot::two_axis_nominal(),
            &[0.3, -0.2],
            &[speed],
            diag(&[1e-14, 1e-14, 1e-14, 1e-14, 1e-8, 1e-8, 1e-8, 1e-8]),
            diag(&[4.0, 4.0, 25.0, 25.0]),
            diag(&[1e-12, 1e-12, 2.5e-3, 2.5e-3]),
        )
    }

    /// `robot` with its [`DefaultNoise`] at `TS`, at the static equilibrium at `qa`
    /// under its holding torque, every axis (arm and motor side) turning at `speed` rad/s.
    pub fn with_default_noise(robot: Robot, qa: &[f64], speed: f64) -> Self {
        let DefaultNoise { qv, q, r } = DefaultNoise::for_robot(&robot, TS).unwrap();
        let speeds = vec![speed; robot.n_joints()];
        Self::moving(robot, qa, &speeds, q, qv, r)
    }

    /// `robot` at the static equilibrium at `qa` under its holding torque, axis i (arm and
    /// motor side) turning at `speeds[i]` rad/s, the axes beyond `speeds` at rest.
    fn moving(
        robot: Robot, qa: &[f64], speeds: &[f64], q: DMatrix<f64>, qv: DMatrix<f64>,
        r: DMatrix<f64>,
    ) -> Self {
        let n = robot.n_joints();
        let mut d = robot.new_data();
        let (mut x0, mut u) = (vec![0.0; 4 * n], vec![0.0; n]);
        robot
            .static_equilibrium(&mut d, qa, &mut x0, &mut u)
            .unwrap();
        for (i, &speed) in speeds.iter().enumerate() {
            x0[2 * n + i] = speed;
            x0[3 * n + i] = speed;
        }
        let mut z = vec![0.0; robot.n_measurement()];
        robot.measurement(&mut d, &x0, &u, &mut z).unwrap();
        Self {
            robot,
            x0,
            u,
            z,
            q,
            qv,
            r,
        }
    }

    /// The robot discretised by `scheme` at `TS`, one step per sample.
    pub fn system(&self, scheme: Scheme) -> DiscreteRobot {
        DiscreteRobot::new(
            self.robot.clone(),
            Discretization::new(scheme, TS, 1).unwrap(),
        )
        .unwrap()
    }

    /// The measurement noise R, n_z × n_z.
    pub fn r(&self) -> DMatrix<f64> {
        self.r.clone()
    }

    /// Q or Q_v as the filters take it.
    pub fn noise(&self, noise: Noise) -> ProcessNoise {
        match noise {
            Noise::Additive => ProcessNoise::Additive(self.q.clone()),
            Noise::Input => ProcessNoise::Input(self.qv.clone()),
        }
    }

    /// The EKF on the robot discretised by `scheme`.
    pub fn ekf(&self, scheme: Scheme, noise: Noise, s: EkfSettings) -> Ekf<DiscreteRobot, Robot> {
        let (sys, meas) = (self.system(scheme), self.robot.clone());
        Ekf::new(sys, meas, self.noise(noise), self.r(), s).unwrap()
    }

    /// The UKF (augmented with the noise inputs for `Noise::Input`) on the robot
    /// discretised by `scheme`.
    pub fn ukf(&self, scheme: Scheme, noise: Noise) -> Ukf<DiscreteRobot, Robot> {
        let (sys, meas) = (self.system(scheme), self.robot.clone());
        let s = UkfSettings::default();
        Ukf::new(sys, meas, self.noise(noise), self.r(), s).unwrap()
    }
}
