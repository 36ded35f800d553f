//! Closed-loop simulation of a true robot following a reference, with noisy sensors and
//! torque disturbances: the data sets of the paper's Sim1–Sim3 (MODEL.md "The simulated
//! truth", "Scenarios").
//!
//! Per sample $k$ ($t_k = kT_s$), in this order:
//! 1. measure $z_k = h_{\text{true}}(x_k, u) + e_k$, $e_k \sim N(0, \mathrm{diag}(\sigma_{\text{enc}}^2 I_N, \sigma_{\text{acc}}^2 I_{n_a}))$
//!    ([`Robot::measurement`] of the true robot: its mounting errors and bias included,
//!    $\ddot q_a$ from the undisturbed dynamics as in the filter's (3.6));
//! 2. the controller (nominal model) computes $u_k$ from the measured $q_m$;
//! 3. draw $w_k = (v_a, v_m) \sim N(0, \mathrm{diag}(\sigma_a^2 I_N, \sigma_m^2 I_N))$, held over the sample;
//! 4. $x_{k+1} = F_{\text{true}}(x_k, u_k, w_k)$: RK4 with `substeps` (default 10) steps of $T_s/10$.
//!
//! The random numbers come from one `ChaCha8Rng` seeded with `seed`, drawn in that fixed
//! order (all of them even where a σ is zero), so a seed gives bit-identical data.
//! The truth starts at its own static equilibrium at the reference's first pose.

use super::controller::{Controller, ControllerSettings};
use super::joint_path::{JointTrajectory, SpatialJointPath};
use super::spatial::SpatialTrajectory;
use super::trajectory::Trajectory;
use crate::arm::{Arm, TwoAxisArm};
use crate::discretize::{DiscreteRobot, Discretization, Scheme};
use crate::error::{Error, Result};
use crate::params::check_non_negative;
use crate::params::{Accelerometer, JointParams, Sensors};
use crate::robot::Robot;
use crate::urdf::{robot_from_urdf_str_with, LinkEdit, SIX_AXIS_FLEX, SIX_AXIS_URDF};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

/// A torque disturbance σ (Nm): one for every axis, or one per axis (MODEL6.md's robot
/// has larger disturbances on its main axes than on its wrist). In a dict or TOML, a
/// number or a list.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(untagged)]
pub enum AxisSigma {
    /// The same σ on every axis.
    All(f64),
    /// σ of axis 1, 2, … (one entry per joint).
    PerAxis(Vec<f64>),
}

impl AxisSigma {
    /// σ of axis `i` (from 0).
    ///
    /// # Panics
    /// If a per-axis σ has no entry `i`: check its length against the robot first
    /// ([`NoiseLevels::validate_for`], which every scenario and `DefaultNoise` run).
    pub fn at(&self, i: usize) -> f64 {
        match self {
            Self::All(s) => *s,
            Self::PerAxis(v) => v[i],
        }
    }

    fn values(&self) -> &[f64] {
        match self {
            Self::All(s) => std::slice::from_ref(s),
            Self::PerAxis(v) => v,
        }
    }

    /// Check it fits a robot of `n` joints.
    fn check_joints(&self, name: &'static str, n: usize) -> Result<()> {
        match self {
            Self::PerAxis(v) if v.len() != n => Err(Error::DimensionMismatch {
                what: name,
                expected: format!("{n} entries (one per joint) or one number"),
                got: format!("{} entries", v.len()),
            }),
            _ => Ok(()),
        }
    }
}

impl std::fmt::Display for AxisSigma {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::All(s) => write!(f, "{s}"),
            Self::PerAxis(v) => write!(f, "{v:?}"),
        }
    }
}

/// Standard deviations of everything random in a simulation (0 turns a source off).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseLevels {
    /// Encoder noise σ (rad, arm side).
    pub encoder: f64,
    /// Accelerometer noise σ per axis (m/s²).
    pub accelerometer: f64,
    /// Gyro noise σ per axis (rad/s); unused on a robot without a gyro.
    #[serde(default = "model6_gyro_sigma")]
    pub gyro: f64,
    /// Motor-side torque disturbance σ (Nm, arm side), added to $u$.
    pub motor_torque: AxisSigma,
    /// Arm-side torque disturbance σ (Nm), added to the arm equation.
    pub arm_torque: AxisSigma,
}

impl NoiseLevels {
    /// MODEL.md: 1e-6 rad, 0.05 m/s², 5 Nm, 2 Nm; and MODEL6.md's gyro, 1e-3 rad/s.
    pub const MODEL: NoiseLevels = NoiseLevels {
        encoder: 1e-6,
        accelerometer: 0.05,
        gyro: 1e-3,
        motor_torque: AxisSigma::All(5.0),
        arm_torque: AxisSigma::All(2.0),
    };
    /// No noise at all.
    pub const NONE: NoiseLevels = NoiseLevels {
        encoder: 0.0,
        accelerometer: 0.0,
        gyro: 0.0,
        motor_torque: AxisSigma::All(0.0),
        arm_torque: AxisSigma::All(0.0),
    };

    /// MODEL6.md's six-axis robot: the sensors' σ of [`NoiseLevels::MODEL`] and the
    /// torque disturbances arm side 5 Nm on axes 1–3 and 1 Nm on axes 4–6, motor side
    /// 10 Nm and 2 Nm.
    pub fn model6() -> Self {
        Self {
            motor_torque: AxisSigma::PerAxis(vec![10.0, 10.0, 10.0, 2.0, 2.0, 2.0]),
            arm_torque: AxisSigma::PerAxis(vec![5.0, 5.0, 5.0, 1.0, 1.0, 1.0]),
            ..Self::MODEL
        }
    }

    /// Check every σ is finite and ≥ 0.
    pub fn validate(&self) -> Result<()> {
        check_non_negative(&[
            ("encoder noise σ", self.encoder),
            ("accelerometer noise σ", self.accelerometer),
            ("gyro noise σ", self.gyro),
        ])?;
        for (name, sigma) in [
            ("motor torque disturbance σ", &self.motor_torque),
            ("arm torque disturbance σ", &self.arm_torque),
        ] {
            for &v in sigma.values() {
                check_non_negative(&[(name, v)])?;
            }
        }
        Ok(())
    }

    /// Check the levels are valid and their per-axis torque σ fit a robot of `n` joints.
    pub fn validate_for(&self, n: usize) -> Result<()> {
        self.validate()?;
        self.motor_torque
            .check_joints("motor torque disturbance σ", n)?;
        self.arm_torque.check_joints("arm torque disturbance σ", n)
    }

    /// The σ of disturbance entry `i` of $w = (v_a, v_m)$ on a robot of `n` joints.
    pub fn disturbance_sigma(&self, n: usize, i: usize) -> f64 {
        if i < n {
            self.arm_torque.at(i)
        } else {
            self.motor_torque.at(i - n)
        }
    }

    /// The σ of measurement row `i` of `robot` (encoders, then accelerometer axes, then
    /// gyro axes).
    pub fn measurement_sigma(&self, robot: &Robot, i: usize) -> f64 {
        let (n, na) = (robot.n_joints(), robot.sensors().n_accelerometer());
        if i < n {
            self.encoder
        } else if i < n + na {
            self.accelerometer
        } else {
            self.gyro
        }
    }
}

fn model6_gyro_sigma() -> f64 {
    NoiseLevels::MODEL.gyro
}

impl Default for NoiseLevels {
    fn default() -> Self {
        Self::MODEL
    }
}

/// A simulation scenario: the nominal robot (the controller's, and the filter's), the
/// true robot (with its true sensors: mounting errors and bias), and the noise.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Name, e.g. "sim2".
    pub name: String,
    /// What the truth differs by, for the data set's description.
    pub differences: String,
    /// The nominal model.
    pub nominal: Robot,
    /// The true robot and sensors.
    pub truth: Robot,
    /// Noise levels drawn by the simulation (the `noise_std` fields of the truth's
    /// [`Sensors`] are not used).
    pub noise: NoiseLevels,
    /// The controller.
    pub controller: ControllerSettings,
    /// Sample time $T_s$ (s, default 0.5 ms).
    pub ts: f64,
    /// RK4 sub-steps of the truth per sample (default 10).
    pub substeps: usize,
    /// A change of the truth during the run (a parameter step: the friction of a
    /// warming gearbox, a payload picked up), or `None`.
    pub change: Option<TruthChange>,
}

/// The true robot from time `at` on: the simulation switches to `truth` at the first
/// sample with $t_k \ge$ `at`, from the state it has reached.
#[derive(Clone, Debug, PartialEq)]
pub struct TruthChange {
    /// When (s, from the start of the run).
    pub at: f64,
    /// The true robot from then on (the same size and sensors as the first).
    pub truth: Robot,
}

impl Scenario {
    /// A scenario from its parts, with MODEL.md's $T_s$ = 0.5 ms, 10 RK4 sub-steps and
    /// the default controller.
    pub fn new(
        name: impl Into<String>, differences: impl Into<String>, nominal: Robot, truth: Robot,
        noise: NoiseLevels,
    ) -> Result<Self> {
        let s = Self {
            name: name.into(),
            differences: differences.into(),
            nominal,
            truth,
            noise,
            controller: ControllerSettings::default(),
            ts: 5e-4,
            substeps: 10,
            change: None,
        };
        s.validate()?;
        Ok(s)
    }

    /// The same scenario whose truth becomes `truth` at time `at` (s) ([`TruthChange`]).
    pub fn with_change(mut self, at: f64, truth: Robot) -> Result<Self> {
        if !(at.is_finite() && at >= 0.0) {
            return Err(Error::InvalidSetting {
                name: "change time",
                reason: format!("must be finite and >= 0, got {at}"),
            });
        }
        self.change = Some(TruthChange { at, truth });
        self.validate()?;
        Ok(self)
    }

    /// Check the robots agree in size and the settings are valid.
    pub fn validate(&self) -> Result<()> {
        self.noise.validate_for(self.nominal.n_joints())?;
        self.controller.validate()?;
        Discretization::new(Scheme::Rk4, self.ts, self.substeps)?;
        Self::check_same_size(&self.nominal, &self.truth)?;
        if let Some(c) = &self.change {
            Self::check_same_size(&self.nominal, &c.truth)?;
        }
        Ok(())
    }

    fn check_same_size(a: &Robot, b: &Robot) -> Result<()> {
        if a.n_joints() != b.n_joints()
            || a.n_measurement() != b.n_measurement()
            || a.task_axes() != b.task_axes()
        {
            return Err(Error::DimensionMismatch {
                what: "true robot",
                expected: format!(
                    "{} joints, {} measurements, task axes {:?} (the nominal robot's)",
                    a.n_joints(),
                    a.n_measurement(),
                    a.task_axes()
                ),
                got: format!(
                    "{} joints, {} measurements, task axes {:?}",
                    b.n_joints(),
                    b.n_measurement(),
                    b.task_axes()
                ),
            });
        }
        Ok(())
    }

    /// The same scenario without any noise.
    pub fn noise_free(mut self) -> Self {
        self.noise = NoiseLevels::NONE;
        self
    }

    /// sim1: the truth is the nominal robot of MODEL.md.
    pub fn sim1() -> Self {
        let r = Robot::two_axis_nominal();
        Self::new("sim1", "nothing", r.clone(), r, NoiseLevels::MODEL)
            .expect("the nominal scenario is valid")
    }

    /// sim3: the nominal robot with the sensor calibration errors of
    /// [`Scenario::sim3_sensors`].
    pub fn sim3() -> Self {
        let nominal = Robot::two_axis_nominal();
        Self::sim3_of(nominal).expect("the nominal scenario is valid")
    }

    /// sim3 for any nominal robot: its sensors replaced by [`Scenario::sim3_sensors`].
    pub fn sim3_of(nominal: Robot) -> Result<Self> {
        let truth = nominal.with_sensors(Self::sim3_sensors(nominal.sensors()))?;
        Self::new("sim3", SIM3_TEXT, nominal, truth, NoiseLevels::MODEL)
    }

    /// sim2: sim3 plus the model errors of [`Scenario::sim2_model_errors`].
    pub fn sim2() -> Self {
        Self::sim2_of(Robot::two_axis_nominal()).expect("the nominal scenario is valid")
    }

    /// sim2 for any nominal robot.
    pub fn sim2_of(nominal: Robot) -> Result<Self> {
        let truth = Self::sim2_model_errors(&nominal)?
            .with_sensors(Self::sim3_sensors(nominal.sensors()))?;
        Self::new(
            "sim2",
            format!("{SIM3_TEXT}; {SIM2_TEXT}"),
            nominal,
            truth,
            NoiseLevels::MODEL,
        )
    }

    /// six1 (MODEL6.md): the truth is the six-axis robot itself, no sensor errors.
    pub fn six1() -> Self {
        let r = Robot::six_axis();
        Self::new("six1", "nothing", r.clone(), r, NoiseLevels::model6())
            .expect("the six-axis scenario is valid")
    }

    /// six2 (MODEL6.md, model errors): every joint's $k_1$, $k_3$ +10 %, $d$ −30 %,
    /// $f_v$ +20 %, $f_c$ −20 %, $J_m$ +5 %, and the spindle 10 % heavier with its centre
    /// of mass 10 mm further out along the flange axis.
    pub fn six2() -> Self {
        let nominal = Robot::six_axis();
        let heavier_tool = LinkEdit {
            link: "spindle",
            mass_factor: 1.10,
            com_shift: [0.0, 0.0, 0.010],
        };
        let truth = robot_from_urdf_str_with(SIX_AXIS_URDF, SIX_AXIS_FLEX, &heavier_tool)
            .and_then(|r| r.with_joints(joint_errors(r.joints())))
            .expect("the six-axis description takes the six2 errors");
        Self::new("six2", SIX2_TEXT, nominal, truth, NoiseLevels::model6())
            .expect("the six-axis scenario is valid")
    }

    /// six3 (MODEL6.md, calibration errors): the accelerometer and the gyro rotated 0.5°
    /// about the tool x axis, then 0.5° about the tool y axis ($R = R_y R_x$), the
    /// accelerometer 10, 5, −5 mm
    /// off the TCP, biases (0.08, −0.05, 0.03) m/s² and (2e-3, −1e-3, 1.5e-3) rad/s.
    pub fn six3() -> Self {
        let nominal = Robot::six_axis();
        let mut s = nominal.sensors().clone();
        let tilt = Accelerometer::rotation_about_y(0.5_f64.to_radians())
            * *nalgebra::Rotation3::from_axis_angle(&Vector3::x_axis(), 0.5_f64.to_radians())
                .matrix();
        s.accelerometer.rotation = tilt;
        s.accelerometer.offset = Vector3::new(0.010, 0.005, -0.005);
        s.accelerometer.bias = Vector3::new(0.08, -0.05, 0.03);
        if let Some(g) = &mut s.gyro {
            g.rotation = tilt;
            g.bias = Vector3::new(2e-3, -1e-3, 1.5e-3);
        }
        let truth = nominal.with_sensors(s).expect("valid sensors");
        Self::new("six3", SIX3_TEXT, nominal, truth, NoiseLevels::model6())
            .expect("the six-axis scenario is valid")
    }

    /// A scenario by name: "sim1", "sim2", "sim3" (MODEL.md) or "six1", "six2", "six3"
    /// (MODEL6.md).
    pub fn by_name(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "sim1" => Ok(Self::sim1()),
            "sim2" => Ok(Self::sim2()),
            "sim3" => Ok(Self::sim3()),
            "six1" => Ok(Self::six1()),
            "six2" => Ok(Self::six2()),
            "six3" => Ok(Self::six3()),
            other => Err(Error::InvalidSetting {
                name: "scenario",
                reason: format!(
                    "unknown scenario {other:?}; expected sim1, sim2, sim3, six1, six2 or six3"
                ),
            }),
        }
    }

    /// The true sensors of sim3 (MODEL.md): the accelerometer rotated +0.5° about y,
    /// 10 mm further along link 2 (tool x) and 5 mm along tool z, with bias
    /// (0.08, ·, −0.05) m/s² on the sensor's x and z; encoders unchanged.
    pub fn sim3_sensors(nominal: &Sensors) -> Sensors {
        Sensors {
            encoder_noise_std: nominal.encoder_noise_std,
            accelerometer: Accelerometer {
                rotation: Accelerometer::rotation_about_y(0.5_f64.to_radians()),
                offset: Vector3::new(0.010, 0.0, 0.005),
                bias: Vector3::new(0.08, 0.0, -0.05),
                axes: nominal.accelerometer.axes.clone(),
                noise_std: nominal.accelerometer.noise_std,
            },
            gyro: nominal.gyro.clone(),
        }
    }

    /// The model errors of sim2 applied to `robot`: every joint's $k_1$ and $k_3$ +10 %,
    /// $d$ −30 %, $f_v$ +20 %, $f_c$ −20 %, $J_m$ +5 %, and link 2 (the second link) 5 %
    /// heavier. "m2 +5 %" scales the link's inertia $I_2$ with its mass, its centre of
    /// mass kept, as [`crate::SerialChain::scale_link_mass`] does, so that the closed
    /// form and the URDF chain of the same robot get the same true robot (a heavier
    /// payload of the same shape).
    pub fn sim2_model_errors(robot: &Robot) -> Result<Robot> {
        let joints = joint_errors(robot.joints());
        let arm = match robot.arm() {
            Arm::TwoAxis(a) => {
                let mut p = *a.params();
                p.m2 *= 1.05;
                p.i2 *= 1.05;
                Arm::TwoAxis(TwoAxisArm::new(p)?)
            }
            Arm::Chain(c) => {
                if c.dof() < 2 {
                    return Err(Error::InvalidSetting {
                        name: "sim2 model errors",
                        reason: format!(
                            "need a second link to make heavier, the chain has {}",
                            c.dof()
                        ),
                    });
                }
                Arm::Chain(c.scale_link_mass(1, 1.05)?)
            }
        };
        robot.with_arm(arm)?.with_joints(joints)
    }
}

/// The joint errors sim2 and six2 share: $k_1$, $k_3$ +10 %, $d$ −30 %, $f_v$ +20 %,
/// $f_c$ −20 %, $J_m$ +5 %.
fn joint_errors(joints: &[JointParams]) -> Vec<JointParams> {
    joints
        .iter()
        .map(|j| JointParams {
            k1: j.k1 * 1.10,
            k3: j.k3 * 1.10,
            damping: j.damping * 0.70,
            viscous_friction: j.viscous_friction * 1.20,
            coulomb_friction: j.coulomb_friction * 0.80,
            motor_inertia: j.motor_inertia * 1.05,
            ..*j
        })
        .collect()
}

const SIX2_TEXT: &str = "k1, k3 +10 %, d -30 %, fv +20 %, fc -20 %, Jm +5 %, tool mass +10 % with its centre of mass 10 mm further out";
const SIX3_TEXT: &str = "accelerometer and gyro rotated 0.5° about tool x and 0.5° about tool y, accelerometer offset (10, 5, -5) mm, biases (0.08, -0.05, 0.03) m/s² and (2e-3, -1e-3, 1.5e-3) rad/s";
const SIM3_TEXT: &str = "accelerometer rotated 0.5° about y, offset (10, 0, 5) mm in the tool frame, bias (0.08, -0.05) m/s²";
const SIM2_TEXT: &str = "k1, k3 +10 %, d -30 %, fv +20 %, fc -20 %, m2 (and I2) +5 %, Jm +5 %";

/// A row-major matrix of samples: `rows` × `cols`.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Number of rows (samples M).
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Row-major data, length `rows * cols`.
    pub data: Vec<f64>,
}

impl Series {
    fn zeros(rows: usize, cols: usize) -> Self {
        Self {
            rows,
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// Row `k`, as a slice is indexed: it panics if `k` is not below [`Self::shape`]'s rows
    /// (use [`Self::get_row`] for an `Option`).
    pub fn row(&self, k: usize) -> &[f64] {
        assert!(k < self.rows, "row {k} of a series of {} rows", self.rows);
        &self.data[k * self.cols..(k + 1) * self.cols]
    }

    /// Row `k`, or `None` past the last.
    pub fn get_row(&self, k: usize) -> Option<&[f64]> {
        (k < self.rows).then(|| self.row(k))
    }

    fn row_mut(&mut self, k: usize) -> &mut [f64] {
        &mut self.data[k * self.cols..(k + 1) * self.cols]
    }

    /// Entry (k, c); it panics if `k` or `c` is out of [`Self::shape`], as indexing does.
    pub fn at(&self, k: usize, c: usize) -> f64 {
        assert!(
            c < self.cols,
            "column {c} of a series of {} columns",
            self.cols
        );
        self.data[k * self.cols + c]
    }

    /// Shape (rows, cols).
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.cols)
    }
}

/// A simulated data set: M samples of a robot with N joints, $n_a$ accelerometer axes
/// and $n_{task}$ task components.
#[derive(Clone, Debug, PartialEq)]
pub struct DataSet {
    /// Sample time (s).
    pub ts: f64,
    /// Sample times $t_k = kT_s$ (length M).
    pub t: Vec<f64>,
    /// Applied input without the disturbances (M × N): what the filter is given.
    pub u: Series,
    /// Measurements $z = (q_m, a_s)$ with noise (M × (N + n_a)).
    pub z: Series,
    /// True state $x = (q_a, q_m, \dot q_a, \dot q_m)$ at $t_k$ (M × 4N).
    pub x_true: Series,
    /// True tool position $p(q_a)$ (M × n_task).
    pub p_true: Series,
    /// True accelerometer (then gyro) signal without noise, bias and mounting included,
    /// (M × (n_a + n_g)).
    pub a_true: Series,
    /// Reference tool position (M × n_task).
    pub p_ref: Series,
    /// The torque disturbances $w = (v_a, v_m)$ drawn for each sample (M × 2N).
    pub w: Series,
    /// What was simulated: scenario, differences, noise, seed, trajectory, controller.
    pub description: String,
}

impl DataSet {
    /// Number of samples M.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// What a simulation follows: the joint-space reference of a task-space path (the
/// controller's $q$, $\dot q$, $\ddot q$, from the nominal robot's inverse kinematics),
/// its sample times and the reference tool positions.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Sample time $T_s$ (s).
    pub ts: f64,
    /// Sample times (length M).
    pub t: Vec<f64>,
    /// The joint-space reference (M × N each).
    pub joint: JointTrajectory,
    /// Reference tool position in the robot's task components (M × n_task).
    pub p_ref: Series,
    /// What the path is, for the data set's description.
    pub description: String,
}

impl Reference {
    /// The reference of a planar [`Trajectory`] (task axes x, z) for `robot`
    /// ([`JointTrajectory::new`]).
    pub fn planar(robot: &Robot, trajectory: &Trajectory) -> Result<Self> {
        let joint = JointTrajectory::new(robot, trajectory)?;
        let m = trajectory.len();
        Ok(Self {
            ts: trajectory.ts,
            t: trajectory.t.clone(),
            joint,
            p_ref: Series {
                rows: m,
                cols: 2,
                data: trajectory.position.clone(),
            },
            description: trajectory.description.clone(),
        })
    }
}

impl Reference {
    /// The reference of a 3-D [`SpatialTrajectory`] with constant tool orientation for a
    /// six-axis `robot` (task axes x, y, z): [`SpatialJointPath::new`] from its default
    /// elbow-up guess, which refuses unreachable and singular paths by name.
    pub fn spatial(robot: &Robot, trajectory: &SpatialTrajectory) -> Result<Self> {
        let path = SpatialJointPath::new(robot, trajectory, None)?;
        let m = trajectory.len();
        Ok(Self {
            ts: trajectory.ts,
            t: trajectory.t.clone(),
            joint: path.joints,
            p_ref: Series {
                rows: m,
                cols: 3,
                data: trajectory.position.clone(),
            },
            description: format!(
                "{}; smallest Jacobian singular value {:.3} at sample {}",
                trajectory.description, path.sigma_min, path.sigma_min_sample
            ),
        })
    }

    /// The reference path of a scenario's robot: MODEL6.md's 3-D path for a six-axis
    /// robot with task axes x, y, z, MODEL.md's reference path otherwise, sampled at `ts`.
    pub fn default_for(robot: &Robot, ts: f64) -> Result<Self> {
        if crate::estimation::is_spatial_six_axis(robot) {
            Self::spatial(robot, &SpatialTrajectory::model6_path(ts)?)
        } else {
            Self::planar(robot, &Trajectory::reference_path(ts)?)
        }
    }
}

/// Simulate `scenario` following `trajectory` (sampled at the scenario's $T_s$) with the
/// random numbers of `seed` (see the module docs for the order of events):
/// [`simulate_reference`] on [`Reference::planar`].
///
/// Errors, all before the first sample is integrated: a point of the trajectory the
/// nominal robot cannot follow ([`Error::Unreachable`], [`Error::Singular`]), controller
/// gains under which the sampled loop is unstable ([`Error::UnstableController`], see
/// [`super::controller`]), mismatched sample times, invalid settings.
pub fn simulate(scenario: &Scenario, trajectory: &Trajectory, seed: u64) -> Result<DataSet> {
    check_sample_time(scenario, trajectory.ts)?;
    simulate_reference(
        scenario,
        &Reference::planar(&scenario.nominal, trajectory)?,
        seed,
    )
}

fn check_sample_time(scenario: &Scenario, ts: f64) -> Result<()> {
    if (ts - scenario.ts).abs() > 1e-12 * scenario.ts {
        return Err(Error::InvalidSetting {
            name: "trajectory ts",
            reason: format!(
                "the trajectory is sampled at {} s, the scenario at {} s",
                ts, scenario.ts
            ),
        });
    }
    Ok(())
}

/// Simulate `scenario` following the joint-space `reference` (any number of joints and
/// task components) with the random numbers of `seed`: the engine behind [`simulate`].
/// Errors as there, and [`Error::DimensionMismatch`] for a reference of another robot.
pub fn simulate_reference(
    scenario: &Scenario, reference: &Reference, seed: u64,
) -> Result<DataSet> {
    scenario.validate()?;
    check_sample_time(scenario, reference.ts)?;
    let (n, nt, m) = (
        scenario.nominal.n_joints(),
        scenario.nominal.n_task(),
        reference.t.len(),
    );
    let joint = &reference.joint;
    let lengths_fit = [&joint.q, &joint.qd, &joint.qdd]
        .iter()
        .all(|v| v.len() == m * n);
    if joint.n_joints != n || !lengths_fit || reference.p_ref.shape() != (m, nt) {
        return Err(Error::DimensionMismatch {
            what: "simulation reference",
            expected: format!("{m} samples of {n} joints and {nt} task components"),
            got: format!(
                "{} joints, {} joint values, p_ref {:?}",
                joint.n_joints,
                joint.q.len(),
                reference.p_ref.shape()
            ),
        });
    }
    let nominal = &scenario.nominal;
    let mut truth = &scenario.truth;
    let mut ctrl = Controller::new(nominal, joint, scenario.ts, &scenario.controller)?;
    let disc = Discretization::new(Scheme::Rk4, scenario.ts, scenario.substeps)?;
    let mut model = DiscreteRobot::new(truth.clone(), disc)?;
    let mut dd = model.new_data();
    let mut rd = truth.new_data();

    let nz = truth.n_measurement();
    let noise = &scenario.noise;

    let mut x = vec![0.0; 4 * n];
    let mut x_next = vec![0.0; 4 * n];
    let mut u = vec![0.0; n];
    truth.static_equilibrium(&mut rd, &joint.q[..n], &mut x, &mut u)?;

    let mut out = DataSet {
        ts: scenario.ts,
        t: reference.t.clone(),
        u: Series::zeros(m, n),
        z: Series::zeros(m, nz),
        x_true: Series::zeros(m, 4 * n),
        p_true: Series::zeros(m, nt),
        a_true: Series::zeros(m, nz - n),
        p_ref: reference.p_ref.clone(),
        w: Series::zeros(m, 2 * n),
        description: String::new(),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut h = vec![0.0; nz];
    let mut w = vec![0.0; 2 * n];
    let mut change = scenario.change.as_ref();
    for k in 0..m {
        // 0. the truth changes: a new model from the state reached (its own workspaces,
        // as an arm's caches may hold what the change alters)
        if let Some(c) = change.filter(|c| reference.t[k] >= c.at) {
            truth = &c.truth;
            model = DiscreteRobot::new(truth.clone(), disc)?;
            dd = model.new_data();
            rd = truth.new_data();
            change = None;
        }
        // 1. measure
        truth.measurement(&mut rd, &x, &u, &mut h)?;
        out.a_true.row_mut(k).copy_from_slice(&h[n..]);
        let z = out.z.row_mut(k);
        for i in 0..nz {
            let e: f64 = rng.sample(StandardNormal);
            z[i] = h[i] + noise.measurement_sigma(truth, i) * e;
        }
        // 2. control from the measured motor angles
        ctrl.update(k, &out.z.row(k)[..n], &mut u)?;
        // 3. the torque disturbances of this sample
        for (i, wi) in w.iter_mut().enumerate() {
            let e: f64 = rng.sample(StandardNormal);
            *wi = noise.disturbance_sigma(n, i) * e;
        }
        out.u.row_mut(k).copy_from_slice(&u);
        out.w.row_mut(k).copy_from_slice(&w);
        out.x_true.row_mut(k).copy_from_slice(&x);
        truth.tool_position(&mut rd, &x[..n], out.p_true.row_mut(k))?;
        // 4. the truth over the sample
        model.step(&mut dd, &x, &u, Some(&w), &mut x_next)?;
        std::mem::swap(&mut x, &mut x_next);
    }
    out.description = format!(
        "scenario {}: true robot differs by {}{}; noise σ encoder {} rad, accelerometer {} m/s²{}, \
         motor torque {} Nm, arm torque {} Nm; seed {seed}; truth RK4 with {} sub-steps per Ts = {} s; \
         controller Kp {:?} Nm/rad, Kd {:?} Nm s/rad; trajectory: {}; {} samples",
        scenario.name,
        scenario.differences,
        scenario
            .change
            .as_ref()
            .map_or(String::new(), |c| format!(", and changes at t = {} s", c.at)),
        noise.encoder,
        noise.accelerometer,
        if truth.sensors().n_gyro() > 0 {
            format!(", gyro {} rad/s", noise.gyro)
        } else {
            String::new()
        },
        noise.motor_torque,
        noise.arm_torque,
        scenario.substeps,
        scenario.ts,
        ctrl.kp(),
        ctrl.kd(),
        reference.description,
        m
    );
    Ok(out)
}
