//! An EKF or UKF on a robot, built from settings: the system is the discretised robot,
//! the measurement its encoders and IMU, optionally augmented with random-walk bias
//! states on every IMU row, accelerometer and gyro ([`ekf::bias`]); the output is the tool
//! position. One type for the four combinations, so that a caller (the Python binding, a
//! study) picks them at run time and still gets the allocation-free
//! [`Estimator`] steps.

use super::models::ToolPosition;
use crate::discretize::{DiscreteRobot, Discretization};
use crate::robot::Robot;
use ekf::bias::{BiasMeasurement, BiasOutput, BiasSystem};
use ekf::model::OutputModel;
use ekf::run::{run, RunOptions, RunOutput};
use ekf::{
    Ekf, EkfSettings, EkfWorkspace, Error, Estimator, Gaussian, ProcessNoise, Result, Ukf,
    UkfSettings, UkfWorkspace, UpdateInfo,
};
use nalgebra::DMatrix;

/// Which estimator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FilterKind {
    /// The EKF of (3.3)–(3.5), with the Joseph-form update if `joseph`.
    Ekf {
        /// Joseph-form covariance update.
        joseph: bool,
    },
    /// The UKF (augmented with the torque noise for [`NoiseForm::Torque`]).
    Ukf(UkfSettings),
}

/// The process noise of the robot's own states ($4N$ of them).
#[derive(Clone, Debug, PartialEq)]
pub enum NoiseForm {
    /// The paper's constant additive $Q$ of (3.3a), $4N × 4N$.
    Additive(DMatrix<f64>),
    /// The torque noise $Q_v$ of (4.1), $2N × 2N$: $Q_k = B(\hat x)Q_vB(\hat x)^\top$ (4.2)
    /// for the EKF, the augmented UKF for the UKF.
    Torque(DMatrix<f64>),
}

/// The random walks of the IMU bias states: variance per sample of each accelerometer
/// row's bias ((m/s²)²) and of each gyro row's ((rad/s)²). The two sensors drift at
/// rates of different units and sizes, so each has its own.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BiasWalk {
    /// $q_{b,a}$, (m/s²)² per sample.
    pub accelerometer: f64,
    /// $q_{b,g}$, (rad/s)² per sample.
    pub gyro: f64,
}

impl BiasWalk {
    /// The same variance $q_b$ for both sensors' rows.
    pub fn same(q_b: f64) -> Self {
        Self {
            accelerometer: q_b,
            gyro: q_b,
        }
    }
}

/// Everything a [`RobotFilter`] is built from.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotFilterSettings {
    /// EKF or UKF.
    pub kind: FilterKind,
    /// The filter's discretisation of the robot.
    pub discretization: Discretization,
    /// $Q$ or $Q_v$.
    pub noise: NoiseForm,
    /// $R$, $n_z × n_z$ (encoders first).
    pub r: DMatrix<f64>,
    /// `Some(walk)`: a random-walk bias state on every IMU row (accelerometer axes, then
    /// gyro axes), with the variances per sample of [`BiasWalk`]; `None`: no bias states.
    pub bias_walk: Option<BiasWalk>,
}

type BSys = BiasSystem<DiscreteRobot>;
type BMeas = BiasMeasurement<Robot>;

/// An EKF or UKF on a robot, with or without bias states.
#[derive(Clone, Debug)]
pub struct RobotFilter {
    inner: Inner,
    robot: Robot,
    n_bias: usize,
}

#[derive(Clone, Debug)]
#[allow(clippy::large_enum_variant)] // one per filter, made once
enum Inner {
    Ekf(Ekf<DiscreteRobot, Robot>),
    EkfBias(Ekf<BSys, BMeas>),
    Ukf(Ukf<DiscreteRobot, Robot>),
    UkfBias(Ukf<BSys, BMeas>),
}

/// The workspace of a [`RobotFilter`] (from [`Estimator::new_workspace`]).
pub struct RobotFilterWorkspace(InnerWorkspace);

#[allow(clippy::large_enum_variant)]
enum InnerWorkspace {
    Ekf(EkfWorkspace<DiscreteRobot, Robot>),
    EkfBias(EkfWorkspace<BSys, BMeas>),
    Ukf(UkfWorkspace<DiscreteRobot, Robot>),
    UkfBias(UkfWorkspace<BSys, BMeas>),
}

/// The tool position of a [`RobotFilter`]'s state (the bias states ignored).
#[derive(Clone, Debug)]
pub enum RobotOutput {
    /// On the robot's $4N$ states.
    Tool(ToolPosition),
    /// On $4N$ states followed by bias states.
    BiasTool(BiasOutput<ToolPosition>),
}

impl RobotFilter {
    /// Build the filter for `robot`. $Q$ (or $Q_v$) is extended by $q_b I$ over the bias
    /// states; every covariance is checked by the filter's constructor.
    ///
    /// ```
    /// use flexrobot::estimation::{
    ///     BiasWalk, DefaultNoise, FilterKind, NoiseForm, RobotFilter, RobotFilterSettings,
    /// };
    /// use flexrobot::{Discretization, Robot, Scheme};
    /// use ekf::Estimator;
    /// let robot = Robot::two_axis_nominal();
    /// let disc = Discretization::new(Scheme::Rk4, 5e-4, 1)?;
    /// let noise = DefaultNoise::for_robot(&robot, 5e-4)?;
    /// let f = RobotFilter::new(&robot, RobotFilterSettings {
    ///     kind: FilterKind::Ekf { joseph: true },
    ///     discretization: disc,
    ///     noise: NoiseForm::Torque(noise.qv),
    ///     r: noise.r,
    ///     bias_walk: Some(BiasWalk::same(1e-10)),
    /// })?;
    /// assert_eq!(f.nx(), 8 + 2); // two accelerometer axes get bias states
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(robot: &Robot, settings: RobotFilterSettings) -> Result<Self> {
        let RobotFilterSettings {
            kind,
            discretization,
            noise,
            r,
            bias_walk,
        } = settings;
        let (n, nz) = (robot.n_joints(), robot.n_measurement());
        if let Some(BiasWalk {
            accelerometer,
            gyro,
        }) = bias_walk
        {
            for (name, w) in [
                ("bias_walk (accelerometer)", accelerometer),
                ("bias_walk (gyro)", gyro),
            ] {
                if !(w.is_finite() && w >= 0.0) {
                    return Err(Error::InvalidSetting {
                        name,
                        reason: format!(
                            "the bias random walk's variance must be finite and >= 0, got {w}"
                        ),
                    });
                }
            }
        }
        let na = robot.sensors().n_accelerometer();
        let sys = DiscreteRobot::new(robot.clone(), discretization)?;
        let nb = if bias_walk.is_some() { nz - n } else { 0 };
        // Q (or Qv) over the robot's own states, extended by q_b I over the bias states;
        // its size is checked here, where the expected size is known
        let with_walk = |what: &'static str, m: DMatrix<f64>, k: usize| -> Result<DMatrix<f64>> {
            if m.shape() != (k, k) {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: format!("shape {k}×{k}"),
                    got: format!("shape {}×{}", m.nrows(), m.ncols()),
                });
            }
            Ok(match bias_walk {
                None => m,
                Some(walk) => {
                    // the bias rows follow the measurement's: accelerometer axes, then gyro
                    let mut a = DMatrix::zeros(k + nb, k + nb);
                    a.view_mut((0, 0), (k, k)).copy_from(&m);
                    for i in 0..nb {
                        a[(k + i, k + i)] = if i < na {
                            walk.accelerometer
                        } else {
                            walk.gyro
                        };
                    }
                    a
                }
            })
        };
        let pn = match noise {
            NoiseForm::Additive(q) => {
                ProcessNoise::Additive(with_walk("Q (additive, 4N × 4N)", q, robot.n_state())?)
            }
            NoiseForm::Torque(qv) => ProcessNoise::Input(with_walk(
                "Qv (torque noise, 2N × 2N)",
                qv,
                robot.n_disturbance(),
            )?),
        };
        let bias = || -> Result<(BSys, BMeas)> {
            Ok((
                BiasSystem::for_rows(sys.clone(), (n..nz).collect()),
                BiasMeasurement::new(robot.clone(), (n..nz).collect())?,
            ))
        };
        let inner = match (kind, bias_walk.is_some()) {
            (FilterKind::Ekf { joseph }, false) => Inner::Ekf(Ekf::new(
                sys.clone(),
                robot.clone(),
                pn,
                r,
                EkfSettings { joseph },
            )?),
            (FilterKind::Ekf { joseph }, true) => {
                let (s, m) = bias()?;
                Inner::EkfBias(Ekf::new(s, m, pn, r, EkfSettings { joseph })?)
            }
            (FilterKind::Ukf(u), false) => {
                Inner::Ukf(Ukf::new(sys.clone(), robot.clone(), pn, r, u)?)
            }
            (FilterKind::Ukf(u), true) => {
                let (s, m) = bias()?;
                Inner::UkfBias(Ukf::new(s, m, pn, r, u)?)
            }
        };
        Ok(Self {
            inner,
            robot: robot.clone(),
            n_bias: nb,
        })
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The number of bias states (after the robot's $4N$).
    pub fn n_bias(&self) -> usize {
        self.n_bias
    }

    /// Whether this is an EKF (which linearises: the smoother and the bound need one).
    pub fn is_ekf(&self) -> bool {
        matches!(self.inner, Inner::Ekf(_) | Inner::EkfBias(_))
    }

    /// The tool position as an output of this filter's state.
    pub fn output(&self) -> RobotOutput {
        let tool = ToolPosition(self.robot.clone());
        if self.n_bias == 0 {
            RobotOutput::Tool(tool)
        } else {
            RobotOutput::BiasTool(BiasOutput::new(tool, self.robot.n_state()))
        }
    }

    /// [`ekf::run::run`] of this filter, with the tool position as its output, over a
    /// log (`u` M × N, `z` M × $n_z$, `truth` M × $n_x$ or `None`). With `parallel`, a
    /// UKF without bias states on a robot of [`crate::parallel::MIN_STATES`] states or
    /// more (the six-axis robot) runs on a worker of rayon's global pool
    /// ([`crate::parallel::on_pool`]), where its sigma points go over two threads; every
    /// other filter, and any without `parallel`, runs on the calling thread. The results
    /// are the same either way, to the bit.
    pub fn run(
        &self, prior: &Gaussian, u: &[f64], z: &[f64], truth: Option<&[f64]>, opts: RunOptions,
        parallel: bool,
    ) -> Result<RunOutput> {
        let here = || run(self, Some(&self.output()), prior, u, z, truth, opts);
        let splits = matches!(self.inner, Inner::Ukf(_))
            && self.robot.n_state() >= crate::parallel::MIN_STATES;
        if parallel && splits {
            crate::parallel::on_pool(here)
        } else {
            here()
        }
    }
}

macro_rules! dispatch {
    ($self:expr, $f:ident => $body:expr) => {
        match &$self.inner {
            Inner::Ekf($f) => $body,
            Inner::EkfBias($f) => $body,
            Inner::Ukf($f) => $body,
            Inner::UkfBias($f) => $body,
        }
    };
}

/// `$body` with the filter and its own workspace; `$other` when the workspace was made
/// by another filter.
macro_rules! dispatch_ws {
    ($self:expr, $ws:expr, $f:ident, $w:ident => $body:expr, $other:expr) => {
        match (&$self.inner, $ws) {
            (Inner::Ekf($f), InnerWorkspace::Ekf($w)) => $body,
            (Inner::EkfBias($f), InnerWorkspace::EkfBias($w)) => $body,
            (Inner::Ukf($f), InnerWorkspace::Ukf($w)) => $body,
            (Inner::UkfBias($f), InnerWorkspace::UkfBias($w)) => $body,
            _ => $other,
        }
    };
}

fn wrong_workspace() -> Error {
    Error::InvalidSetting {
        name: "workspace",
        reason: "the workspace was made by another filter (use this filter's new_workspace)".into(),
    }
}

/// What a mismatched workspace reports as its innovation covariance: nothing.
fn empty() -> &'static DMatrix<f64> {
    static EMPTY: std::sync::OnceLock<DMatrix<f64>> = std::sync::OnceLock::new();
    EMPTY.get_or_init(|| DMatrix::zeros(0, 0))
}

impl Estimator for RobotFilter {
    type Workspace = RobotFilterWorkspace;
    fn nx(&self) -> usize {
        dispatch!(self, f => f.nx())
    }
    fn nu(&self) -> usize {
        dispatch!(self, f => f.nu())
    }
    fn nz(&self) -> usize {
        dispatch!(self, f => f.nz())
    }
    fn new_workspace(&self) -> RobotFilterWorkspace {
        RobotFilterWorkspace(match &self.inner {
            Inner::Ekf(f) => InnerWorkspace::Ekf(f.new_workspace()),
            Inner::EkfBias(f) => InnerWorkspace::EkfBias(f.new_workspace()),
            Inner::Ukf(f) => InnerWorkspace::Ukf(f.new_workspace()),
            Inner::UkfBias(f) => InnerWorkspace::UkfBias(f.new_workspace()),
        })
    }
    fn update(
        &self, est: &mut Gaussian, ws: &mut RobotFilterWorkspace, z: &[f64], u: &[f64],
    ) -> Result<UpdateInfo> {
        dispatch_ws!(self, &mut ws.0, f, w => f.update(est, w, z, u), Err(wrong_workspace()))
    }
    fn predict(&self, est: &mut Gaussian, ws: &mut RobotFilterWorkspace, u: &[f64]) -> Result<()> {
        dispatch_ws!(self, &mut ws.0, f, w => f.predict(est, w, u), Err(wrong_workspace()))
    }
    fn innovation<'a>(&self, ws: &'a RobotFilterWorkspace) -> &'a [f64] {
        dispatch_ws!(self, &ws.0, f, w => f.innovation(w), &[])
    }
    fn innovation_covariance<'a>(&self, ws: &'a RobotFilterWorkspace) -> &'a DMatrix<f64> {
        dispatch_ws!(self, &ws.0, f, w => f.innovation_covariance(w), empty())
    }
    fn transition_jacobian<'a>(&self, ws: &'a RobotFilterWorkspace) -> Option<&'a DMatrix<f64>> {
        dispatch_ws!(self, &ws.0, f, w => f.transition_jacobian(w), None)
    }
    fn state_name(&self, i: usize) -> String {
        dispatch!(self, f => f.state_name(i))
    }
    fn measurement_name(&self, i: usize) -> String {
        dispatch!(self, f => f.measurement_name(i))
    }
}

/// The workspace of a [`RobotOutput`].
#[derive(Clone, Debug)]
pub enum RobotOutputData {
    /// Of [`RobotOutput::Tool`].
    Tool(<ToolPosition as OutputModel>::Data),
    /// Of [`RobotOutput::BiasTool`].
    BiasTool(<BiasOutput<ToolPosition> as OutputModel>::Data),
}

impl OutputModel for RobotOutput {
    type Data = RobotOutputData;
    fn new_data(&self) -> RobotOutputData {
        match self {
            Self::Tool(t) => RobotOutputData::Tool(t.new_data()),
            Self::BiasTool(b) => RobotOutputData::BiasTool(b.new_data()),
        }
    }
    fn ny(&self) -> usize {
        match self {
            Self::Tool(t) => t.ny(),
            Self::BiasTool(b) => b.ny(),
        }
    }
    fn output(
        &self, d: &mut RobotOutputData, x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> Result<()> {
        match (self, d) {
            (Self::Tool(t), RobotOutputData::Tool(d)) => t.output(d, x, y, jac),
            (Self::BiasTool(b), RobotOutputData::BiasTool(d)) => b.output(d, x, y, jac),
            _ => Err(wrong_workspace()),
        }
    }
}
