//! The untuned covariances and the prior of a filter on a robot: MODEL.md's noise levels
//! turned into $(Q_v, \tilde Q, \tilde R)$, and a prior from the first measurement.
//!
//! Every published figure of an untuned filter, and the initial guess of every tuning
//! ($\lambda = 1$), starts from these, so they are defined here once; the Python
//! package's `default_noise`, `initial_state` and `Filter.prior` call them.

use crate::discretize::{DiscreteRobot, Discretization, Scheme};
use crate::error::{Error, Result};
use crate::robot::Robot;
use crate::sim::{
    inverse_kinematics, pose_inverse_kinematics, NoiseLevels, SpatialJointPath, SpatialTrajectory,
    Trajectory,
};
use ekf::Gaussian;
use nalgebra::{DMatrix, DVector};

/// The floor on $\tilde Q$'s diagonal. Forward Euler puts no torque noise on the
/// position rows ($B$'s position rows are zero), so without a floor the additive $\tilde Q$
/// would be singular there; $10^{-18}$ is far below any tuned value (the paper's
/// $\lambda_1 \tilde Q$ still spans 10⁸ in the tuner's bounds).
pub const Q_FLOOR: f64 = 1e-18;

impl NoiseLevels {
    /// The noise levels of a filter on `robot`: its own sensors' σ (the robot
    /// description's `encoder_noise_std`, accelerometer and gyro `noise_std`) and the
    /// torque disturbances of its class: MODEL6.md's per-axis levels
    /// ([`NoiseLevels::model6`]) for a six-axis robot, MODEL.md's ([`NoiseLevels::MODEL`]:
    /// 2 Nm arm side, 5 Nm motor side on every axis) otherwise.
    pub fn of_robot(robot: &Robot) -> Self {
        let s = robot.sensors();
        let class = if is_spatial_six_axis(robot) {
            Self::model6()
        } else {
            Self::MODEL
        };
        Self {
            encoder: s.encoder_noise_std,
            accelerometer: s.accelerometer.noise_std,
            gyro: s.gyro.as_ref().map_or(Self::MODEL.gyro, |g| g.noise_std),
            ..class
        }
    }
}

/// The untuned covariances of a filter on a robot.
///
/// - $Q_v = \mathrm{diag}(\sigma_{a,1}^2, \ldots, \sigma_{a,N}^2, \sigma_{m,1}^2, \ldots,
///   \sigma_{m,N}^2)$, the torque noise of (4.1) ($2N × 2N$), with the σ's per axis of
///   the robot's class (one pair for the two-axis robot of MODEL.md; 5, 5, 5, 1, 1, 1 Nm
///   on the arm side and 10, 10, 10, 2, 2, 2 Nm on the motor side for MODEL6.md's);
/// - $\tilde Q = \mathrm{diag}\big(\max(\mathrm{diag}(B Q_v B^\top), 10^{-18})\big)$ with
///   $B = \partial F/\partial w$ of one RK4 step of $T_s$ at rest at
///   [`DefaultNoise::linearisation_pose`] (holding torque): the additive stand-in of
///   (3.3a) ($4N × 4N$). It is the covariance of what the torque noise does to the state
///   over one sample, a property of the robot and its noise, so it is the same whatever
///   scheme the filter uses: RK4 approximates the exact flow to $O(T_s^5)$, where forward
///   Euler's $B$ would put no noise at all on the angles.
/// - $\tilde R = \mathrm{diag}(\sigma_{enc}^2 I_N, \sigma_{acc}^2 I_{n_a}, \sigma_{gyro}^2 I_{n_g})$
///   ($n_z × n_z$).
#[derive(Clone, Debug, PartialEq)]
pub struct DefaultNoise {
    /// $Q_v$, $2N × 2N$.
    pub qv: DMatrix<f64>,
    /// $\tilde Q$, $4N × 4N$.
    pub q: DMatrix<f64>,
    /// $\tilde R$, $n_z × n_z$.
    pub r: DMatrix<f64>,
}

impl DefaultNoise {
    /// The covariances for `robot` with `levels` at the sample time `ts` (s).
    ///
    /// ```
    /// use flexrobot::estimation::DefaultNoise;
    /// use flexrobot::Robot;
    /// let robot = Robot::two_axis_nominal();
    /// let n = DefaultNoise::for_robot(&robot, 5e-4)?;
    /// assert_eq!((n.qv.nrows(), n.q.nrows(), n.r.nrows()), (4, 8, 4));
    /// assert_eq!(n.qv[(0, 0)], 4.0); // (2 Nm)²
    /// # Ok::<(), flexrobot::Error>(())
    /// ```
    pub fn new(robot: &Robot, levels: &NoiseLevels, ts: f64) -> Result<Self> {
        let (n, nx, nz) = (robot.n_joints(), robot.n_state(), robot.n_measurement());
        let diag = |len: usize, f: &dyn Fn(usize) -> f64| {
            DMatrix::from_diagonal(&DVector::from_iterator(len, (0..len).map(f)))
        };
        levels.validate_for(n)?;
        let qv = diag(2 * n, &|i| levels.disturbance_sigma(n, i).powi(2));
        let r = diag(nz, &|i| levels.measurement_sigma(robot, i).powi(2));
        let qa = Self::linearisation_pose(robot)?;
        let (mut x, mut u) = (vec![0.0; nx], vec![0.0; n]);
        robot.static_equilibrium(&mut robot.new_data(), &qa, &mut x, &mut u)?;
        let model = DiscreteRobot::new(robot.clone(), Discretization::new(Scheme::Rk4, ts, 1)?)?;
        let mut bqb = DMatrix::zeros(nx, nx);
        model.process_noise(&mut model.new_data(), &x, &u, &qv, &mut bqb)?;
        let q = diag(nx, &|i| bqb[(i, i)].max(Q_FLOOR));
        Ok(Self { qv, q, r })
    }

    /// [`DefaultNoise::new`] with [`NoiseLevels::of_robot`].
    pub fn for_robot(robot: &Robot, ts: f64) -> Result<Self> {
        Self::new(robot, &NoiseLevels::of_robot(robot), ts)
    }

    /// Where $\tilde Q$ is linearised: for a robot working in a task plane (two task
    /// axes, as MODEL.md's), the joint angles at the reference path's first corner
    /// ([`Trajectory::REFERENCE_WAYPOINTS`]); for a six-axis robot in space, the pose at
    /// the start of MODEL6.md's path ([`SpatialTrajectory::model6_path`], elbow up) if it
    /// reaches it; for any other robot $q_a = 0$.
    pub fn linearisation_pose(robot: &Robot) -> Result<Vec<f64>> {
        if robot.n_task() == 2 {
            return inverse_kinematics(robot, Trajectory::REFERENCE_WAYPOINTS[0], None);
        }
        if is_spatial_six_axis(robot) {
            // the start pose alone: building the whole path for it cost ~3 ms per filter
            let (p, r) = (
                SpatialTrajectory::model6_start(),
                SpatialTrajectory::model6_orientation(),
            );
            let guess = SpatialJointPath::ELBOW_UP_GUESS;
            match pose_inverse_kinematics(robot, p, &r, Some(&guess)) {
                Ok(q) => return Ok(q),
                // a six-axis robot that does not reach MODEL6.md's path (another size)
                Err(Error::Unreachable { .. } | Error::Singular { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        Ok(vec![0.0; robot.n_joints()])
    }
}

/// Whether `robot` is of MODEL6.md's class: six joints reporting the tool position in
/// space (task axes x, y, z). Its default torque noise is [`NoiseLevels::model6`] and its
/// noise is linearised on MODEL6.md's path.
pub fn is_spatial_six_axis(robot: &Robot) -> bool {
    robot.n_joints() == 6 && robot.task_axes() == [0, 1, 2]
}

/// The rule for the default prior $(\hat x_0, P_0)$ (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PriorSettings {
    /// Variance of the arm and motor angles, rad² [1e-10]: the encoders pin $q_m$ to
    /// µrad and the static deflection $q_a - q_m$ is computed, not guessed.
    pub angle_variance: f64,
    /// Variance of the arm and motor rates, (rad/s)² [1e-6]: the log starts at rest.
    pub rate_variance: f64,
    /// Variance of each bias state, (m/s²)² [0.01]: a sensor bias of up to ~0.1 m/s².
    pub bias_variance: f64,
    /// Variance of each gyro bias state, (rad/s)² [1e-4]: a gyro bias of up to
    /// ~0.01 rad/s (MODEL6.md's six3 has 2e-3).
    pub gyro_bias_variance: f64,
    /// Fixed-point iterations of [`initial_state`] (default 8).
    pub iterations: usize,
}

impl Default for PriorSettings {
    fn default() -> Self {
        Self {
            angle_variance: 1e-10,
            rate_variance: 1e-6,
            bias_variance: 0.1_f64.powi(2),
            gyro_bias_variance: 0.01_f64.powi(2),
            iterations: 8,
        }
    }
}

impl PriorSettings {
    /// The prior of a filter with `n_bias` bias states on `robot`, from a log's
    /// measurements `z` ($M × n_z$, row-major, NaN where not measured): the mean is
    /// [`initial_state`] at the first sample whose motor encoders are all measured
    /// (zero bias), $P_0 = \mathrm{diag}(\sigma_q^2 I_{2N}, \sigma_{\dot q}^2 I_{2N},
    /// \sigma_b^2 I_{n_a}, \sigma_{b,g}^2 I_{n_g})$ with `bias_variance` on the
    /// accelerometer's bias states and `gyro_bias_variance` on the gyro's. An empty log, or one where no sample has all encoders, is
    /// [`Error::MissingData`].
    pub fn prior(&self, robot: &Robot, z: &[f64], n_bias: usize) -> Result<Gaussian> {
        let (n, nz) = (robot.n_joints(), robot.n_measurement());
        if !z.len().is_multiple_of(nz) {
            return Err(Error::DimensionMismatch {
                what: "z (M × nz)",
                expected: format!("a multiple of nz = {nz} values"),
                got: format!("{} values", z.len()),
            });
        }
        if z.is_empty() {
            return Err(Error::MissingData {
                what: "the log has no samples".into(),
            });
        }
        let row = z
            .chunks_exact(nz)
            .find(|row| row[..n].iter().all(|v| v.is_finite()))
            .ok_or_else(|| Error::MissingData {
                what: "no sample has all motor encoders measured: give the prior".into(),
            })?;
        let mut x0 = initial_state_with(robot, row, self.iterations)?;
        x0.resize(4 * n + n_bias, 0.0);
        let name = |i: usize| match i.checked_sub(4 * n) {
            None => robot.state_name(i),
            Some(k) => format!("bias state {k}"),
        };
        Gaussian::new_named(&x0, self.covariance(robot, n_bias), name).map_err(|e| {
            Error::InvalidSetting {
                name: "prior",
                reason: e.to_string(),
            }
        })
    }

    /// $P_0 = \mathrm{diag}(\sigma_q^2 I_{2N}, \sigma_{\dot q}^2 I_{2N}, \sigma_b^2 I_{n_a},
    /// \sigma_{b,g}^2 I_{n_b - n_a})$, $(4N + n_b) × (4N + n_b)$: `bias_variance` on the
    /// accelerometer's bias states, `gyro_bias_variance` on the gyro's after them.
    pub fn covariance(&self, robot: &Robot, n_bias: usize) -> DMatrix<f64> {
        let (n, na) = (robot.n_joints(), robot.sensors().n_accelerometer());
        DMatrix::from_diagonal(&DVector::from_iterator(
            4 * n + n_bias,
            (0..4 * n + n_bias).map(|i| match i / (2 * n) {
                0 => self.angle_variance,
                1 => self.rate_variance,
                // bias states follow the IMU rows: accelerometer axes, then gyro axes
                _ if i - 4 * n < na => self.bias_variance,
                _ => self.gyro_bias_variance,
            }),
        ))
    }
}

/// A prior mean from one measurement $z_0$ (length $n_z$, motor angles first): the static
/// equilibrium whose motor angles are the measured ones. With $\delta(q_a)$ the static
/// gear deflection that holds the arm at $q_a$, it solves $q_a = q_m + \delta(q_a)$ by
/// fixed-point iteration from $q_a = q_m$ (8 iterations; the deflection is a few mrad,
/// so the map contracts by orders of magnitude per step). Returns $x_0$ of length $4N$
/// at rest.
pub fn initial_state(robot: &Robot, z0: &[f64]) -> Result<Vec<f64>> {
    initial_state_with(robot, z0, PriorSettings::default().iterations)
}

fn initial_state_with(robot: &Robot, z0: &[f64], iterations: usize) -> Result<Vec<f64>> {
    let n = robot.n_joints();
    if z0.len() < n {
        return Err(Error::DimensionMismatch {
            what: "z0",
            expected: format!("at least the {n} motor angles"),
            got: format!("length {}", z0.len()),
        });
    }
    let qm = &z0[..n];
    ekf::check::check_finite_named("z0 (motor angles)", qm, |i| robot.measurement_name(i))?;
    let mut d = robot.new_data();
    let (mut x, mut u) = (vec![0.0; 4 * n], vec![0.0; n]);
    let mut qa = qm.to_vec();
    for _ in 0..iterations {
        robot.static_equilibrium(&mut d, &qa, &mut x, &mut u)?;
        for i in 0..n {
            qa[i] = qm[i] + (x[i] - x[n + i]);
        }
    }
    robot.static_equilibrium(&mut d, &qa, &mut x, &mut u)?;
    Ok(x)
}
