//! An EKF or UKF on a robot, built from settings: the system is the discretised robot,
//! the measurement its encoders and IMU, optionally augmented with random-walk joint
//! parameters ([`super::joint`]) and with random-walk bias states on every IMU row,
//! accelerometer and gyro ([`ekf::bias`]); the output is the tool position. The state is
//! $(x, \theta, b)$: the robot's 4N, then the p parameters, then the biases. One type for
//! the eight combinations, so that a caller (the Python binding, a study) picks them at
//! run time and still gets the allocation-free [`Estimator`] steps.

use super::defaults::{DefaultNoise, PriorSettings};
use super::joint::{ParameterMeasurement, ParameterSystem};
use super::models::ToolPosition;
use crate::discretize::{DiscreteRobot, Discretization};
use crate::physical::PhysicalParameter;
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

/// Joint parameters estimated online as random-walk states ([`super::joint`]), with
/// their random walks and prior spreads. The states are the parameters' logarithms, so
/// both spreads are relative: 0.05 is 5 % of the value.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterWalk {
    /// The parameters (joint quantities), in the order of their states.
    pub params: Vec<PhysicalParameter>,
    /// Variance per sample of each $\ln\theta$'s random walk.
    pub walk: Vec<f64>,
    /// Prior standard deviation of each $\ln\theta$ around the robot's value.
    pub prior_std: Vec<f64>,
}

impl ParameterWalk {
    /// The same settings for every parameter: a random walk of `walk_per_sqrt_s` per
    /// √s (variance $\sigma_w^2T_s$ per sample of $\ln\theta$), a prior of `prior`.
    pub fn relative(
        params: Vec<PhysicalParameter>, walk_per_sqrt_s: f64, prior: f64, ts: f64,
    ) -> Self {
        // a negative or non-finite spread stays invalid (NaN) for RobotFilter::new to name
        let walk = if walk_per_sqrt_s >= 0.0 {
            walk_per_sqrt_s * walk_per_sqrt_s * ts
        } else {
            f64::NAN
        };
        Self {
            walk: vec![walk; params.len()],
            prior_std: vec![prior; params.len()],
            params,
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
    /// `Some(parameters)`: joint parameters as random-walk states (before any bias
    /// states); `None`: none.
    pub estimate: Option<ParameterWalk>,
}

impl RobotFilterSettings {
    /// A `kind` filter on `robot` with its untuned noise ([`DefaultNoise::for_robot`] at
    /// the discretisation's $T_s$) entering as torques ($Q_v$, the paper's B(x) form),
    /// no bias states and no parameter states; change any field after, e.g.
    /// `RobotFilterSettings { bias_walk: Some(walk), ..RobotFilterSettings::untuned(...)? }`.
    pub fn untuned(
        robot: &Robot, kind: FilterKind, discretization: Discretization,
    ) -> crate::Result<Self> {
        let noise = DefaultNoise::for_robot(robot, discretization.ts)?;
        Ok(Self {
            kind,
            discretization,
            noise: NoiseForm::Torque(noise.qv),
            r: noise.r,
            bias_walk: None,
            estimate: None,
        })
    }
}

type BSys = BiasSystem<DiscreteRobot>;
type BMeas = BiasMeasurement<Robot>;
type PSys = ParameterSystem;
type PMeas = ParameterMeasurement;
type PBSys = BiasSystem<ParameterSystem>;
type PBMeas = BiasMeasurement<ParameterMeasurement>;

/// An EKF or UKF on a robot, with or without parameter and bias states.
#[derive(Clone, Debug)]
pub struct RobotFilter {
    inner: Inner,
    robot: Robot,
    n_bias: usize,
    estimate: Option<ParameterWalk>,
    settings: RobotFilterSettings,
}

/// The filter forms, each once: the filter enum [`Inner`], its workspace enum
/// [`InnerWorkspace`] and the `dispatch!`/`dispatch_ws!` matches over them.
macro_rules! filter_forms {
    ($($variant:ident: $filter:ident / $workspace:ident <$sys:ty, $meas:ty>),+ $(,)?) => {
        #[derive(Clone, Debug)]
        #[allow(clippy::large_enum_variant)] // one per filter, made once
        enum Inner {
            $($variant($filter<$sys, $meas>),)+
        }

        #[allow(clippy::large_enum_variant)]
        enum InnerWorkspace {
            $($variant($workspace<$sys, $meas>),)+
        }

        macro_rules! dispatch {
            ($self_:expr, $f:ident => $body:expr) => {
                match &$self_.inner {
                    $(Inner::$variant($f) => $body,)+
                }
            };
        }

        /// `$body` with the filter and its own workspace; `$other` when the workspace was
        /// made by another filter.
        macro_rules! dispatch_ws {
            ($self_:expr, $ws:expr, $f:ident, $w:ident => $body:expr, $other:expr) => {
                match (&$self_.inner, $ws) {
                    $((Inner::$variant($f), InnerWorkspace::$variant($w)) => $body,)+
                    _ => $other,
                }
            };
        }

        impl Inner {
            fn new_workspace(&self) -> InnerWorkspace {
                match self {
                    $(Inner::$variant(f) => InnerWorkspace::$variant(f.new_workspace()),)+
                }
            }
        }
    };
}

filter_forms! {
    Ekf: Ekf / EkfWorkspace<DiscreteRobot, Robot>,
    EkfBias: Ekf / EkfWorkspace<BSys, BMeas>,
    Ukf: Ukf / UkfWorkspace<DiscreteRobot, Robot>,
    UkfBias: Ukf / UkfWorkspace<BSys, BMeas>,
    EkfPar: Ekf / EkfWorkspace<PSys, PMeas>,
    EkfParBias: Ekf / EkfWorkspace<PBSys, PBMeas>,
    UkfPar: Ukf / UkfWorkspace<PSys, PMeas>,
    UkfParBias: Ukf / UkfWorkspace<PBSys, PBMeas>,
}

/// The workspace of a [`RobotFilter`] (from [`Estimator::new_workspace`]).
pub struct RobotFilterWorkspace(InnerWorkspace);

/// The tool position of a [`RobotFilter`]'s state (the bias states ignored).
#[derive(Clone, Debug)]
pub enum RobotOutput {
    /// On the robot's $4N$ states.
    Tool(ToolPosition),
    /// On $4N$ states followed by parameter and/or bias states.
    BiasTool(BiasOutput<ToolPosition>),
}

impl RobotFilter {
    /// Build the filter for `robot`. $Q$ (or $Q_v$) is extended by the parameters' random
    /// walks and by $q_b I$ over the bias states; every covariance is checked by the
    /// filter's constructor.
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
    ///     estimate: None,
    /// })?;
    /// assert_eq!(f.nx(), 8 + 2); // two accelerometer axes get bias states
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(robot: &Robot, settings: RobotFilterSettings) -> Result<Self> {
        let given = settings.clone();
        let RobotFilterSettings {
            kind,
            discretization,
            noise,
            r,
            bias_walk,
            estimate,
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
        let np = estimate.as_ref().map_or(0, |e| e.params.len());
        // the variances added after the robot's own: the parameters' walks, then the biases'
        let mut extra = Vec::with_capacity(np + nb);
        if let Some(e) = &estimate {
            if e.walk.len() != np || e.prior_std.len() != np {
                return Err(Error::DimensionMismatch {
                    what: "parameter walk and prior",
                    expected: format!("{np} entries each (one per estimated parameter)"),
                    got: format!("{} and {}", e.walk.len(), e.prior_std.len()),
                });
            }
            for (p, (&w, &s)) in e.params.iter().zip(e.walk.iter().zip(&e.prior_std)) {
                if !(w.is_finite() && w >= 0.0 && s.is_finite() && s >= 0.0) {
                    return Err(Error::InvalidSetting {
                        name: "parameter walk",
                        reason: format!(
                            "{p}: the random walk's variance ({w}) and the prior's standard \
                             deviation ({s}) must be finite and >= 0"
                        ),
                    });
                }
            }
            extra.extend_from_slice(&e.walk);
        }
        if let Some(walk) = bias_walk {
            // the bias rows follow the measurement's: accelerometer axes, then gyro
            extra.extend((0..nb).map(|i| {
                if i < na {
                    walk.accelerometer
                } else {
                    walk.gyro
                }
            }));
        }
        // Q (or Qv) over the robot's own states, extended by the walks; its size is
        // checked here, where the expected size is known
        let with_walk = |what: &'static str, m: DMatrix<f64>, k: usize| -> Result<DMatrix<f64>> {
            if m.shape() != (k, k) {
                return Err(Error::DimensionMismatch {
                    what,
                    expected: format!("shape {k}×{k}"),
                    got: format!("shape {}×{}", m.nrows(), m.ncols()),
                });
            }
            if extra.is_empty() {
                return Ok(m);
            }
            let mut a = DMatrix::zeros(k + extra.len(), k + extra.len());
            a.view_mut((0, 0), (k, k)).copy_from(&m);
            for (i, &v) in extra.iter().enumerate() {
                a[(k + i, k + i)] = v;
            }
            Ok(a)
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
        let rows: Vec<usize> = (n..nz).collect();
        let bias = || -> Result<(BSys, BMeas)> {
            Ok((
                BiasSystem::for_rows(sys.clone(), rows.clone()),
                BiasMeasurement::new(robot.clone(), rows.clone())?,
            ))
        };
        let par = |params: &[PhysicalParameter]| -> Result<(PSys, PMeas)> {
            Ok((
                ParameterSystem::new(sys.clone(), params.to_vec())?,
                ParameterMeasurement::new(robot.clone(), params.to_vec())?,
            ))
        };
        let par_bias = |params: &[PhysicalParameter]| -> Result<(PBSys, PBMeas)> {
            let (s, m) = par(params)?;
            Ok((
                BiasSystem::for_rows(s, rows.clone()),
                BiasMeasurement::new(m, rows.clone())?,
            ))
        };
        let params = estimate.as_ref().map(|e| e.params.as_slice());
        let inner = match (kind, params, bias_walk.is_some()) {
            (FilterKind::Ekf { joseph }, None, false) => Inner::Ekf(Ekf::new(
                sys.clone(),
                robot.clone(),
                pn,
                r,
                EkfSettings { joseph },
            )?),
            (FilterKind::Ekf { joseph }, None, true) => {
                let (s, m) = bias()?;
                Inner::EkfBias(Ekf::new(s, m, pn, r, EkfSettings { joseph })?)
            }
            (FilterKind::Ekf { joseph }, Some(p), false) => {
                let (s, m) = par(p)?;
                Inner::EkfPar(Ekf::new(s, m, pn, r, EkfSettings { joseph })?)
            }
            (FilterKind::Ekf { joseph }, Some(p), true) => {
                let (s, m) = par_bias(p)?;
                Inner::EkfParBias(Ekf::new(s, m, pn, r, EkfSettings { joseph })?)
            }
            (FilterKind::Ukf(u), None, false) => {
                Inner::Ukf(Ukf::new(sys.clone(), robot.clone(), pn, r, u)?)
            }
            (FilterKind::Ukf(u), None, true) => {
                let (s, m) = bias()?;
                Inner::UkfBias(Ukf::new(s, m, pn, r, u)?)
            }
            (FilterKind::Ukf(u), Some(p), false) => {
                let (s, m) = par(p)?;
                Inner::UkfPar(Ukf::new(s, m, pn, r, u)?)
            }
            (FilterKind::Ukf(u), Some(p), true) => {
                let (s, m) = par_bias(p)?;
                Inner::UkfParBias(Ukf::new(s, m, pn, r, u)?)
            }
        };
        Ok(Self {
            inner,
            robot: robot.clone(),
            n_bias: nb,
            estimate,
            settings: given,
        })
    }

    /// The settings it was built from (the robot's own noise, before any walks).
    pub fn settings(&self) -> &RobotFilterSettings {
        &self.settings
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The number of bias states (after the robot's $4N$).
    pub fn n_bias(&self) -> usize {
        self.n_bias
    }

    /// The parameters estimated online (their logarithms the states after the robot's
    /// $4N$), if any.
    pub fn parameters(&self) -> &[PhysicalParameter] {
        self.estimate.as_ref().map_or(&[], |e| e.params.as_slice())
    }

    /// Whether this is an EKF (which linearises: the smoother and the bound need one).
    pub fn is_ekf(&self) -> bool {
        matches!(
            self.inner,
            Inner::Ekf(_) | Inner::EkfBias(_) | Inner::EkfPar(_) | Inner::EkfParBias(_)
        )
    }

    /// The default prior covariance of this filter's state: `prior`'s over the robot's
    /// $4N$ states ([`PriorSettings::covariance`]), the parameters' `prior_std`² (of
    /// $\ln\theta$), then the bias states'.
    pub fn default_prior_covariance(&self, prior: &PriorSettings) -> DMatrix<f64> {
        let (n, np) = (self.robot.n_state(), self.parameters().len());
        let robot_part = prior.covariance(&self.robot, self.n_bias);
        if np == 0 {
            return robot_part;
        }
        let nx = n + np + self.n_bias;
        let mut p = DMatrix::zeros(nx, nx);
        p.view_mut((0, 0), (n, n))
            .copy_from(&robot_part.view((0, 0), (n, n)));
        let b = self.n_bias;
        p.view_mut((n + np, n + np), (b, b))
            .copy_from(&robot_part.view((n, n), (b, b)));
        if let Some(e) = &self.estimate {
            for (i, s) in e.prior_std.iter().enumerate() {
                p[(n + i, n + i)] = s * s;
            }
        }
        p
    }

    /// The default prior from a log's measurements `z` (M × $n_z$): `prior`'s mean of
    /// the robot's state ([`PriorSettings::prior`]), the logarithms of the robot's
    /// parameter values, zero biases, with [`Self::default_prior_covariance`].
    pub fn default_prior(&self, prior: &PriorSettings, z: &[f64]) -> crate::Result<Gaussian> {
        let (n, np) = (self.robot.n_state(), self.parameters().len());
        let g = prior.prior(&self.robot, z, 0)?;
        let mut x0 = vec![0.0; n + np + self.n_bias];
        x0[..n].copy_from_slice(&g.x.as_slice()[..n]);
        for (i, p) in self.parameters().iter().enumerate() {
            x0[n + i] = p.value_of(&self.robot).ln();
        }
        Gaussian::new_named(&x0, self.default_prior_covariance(prior), |i| {
            self.state_name(i)
        })
        .map_err(|e| crate::Error::InvalidSetting {
            name: "prior",
            reason: e.to_string(),
        })
    }

    /// The tool position as an output of this filter's state.
    pub fn output(&self) -> RobotOutput {
        let tool = ToolPosition(self.robot.clone());
        if self.n_bias == 0 && self.parameters().is_empty() {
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

impl RobotFilter {
    /// The extended RTS smoother over a log (an EKF only; `u` M × N, `z` M × $n_z$): the
    /// forward run from `prior` kept for the backward pass of
    /// [`ekf::smoother::rts_smooth_named`], its errors naming the states, and the tool
    /// positions of the smoothed states (M × $n_{task}$, row-major).
    pub fn smooth(
        &self, prior: &Gaussian, u: &[f64], z: &[f64],
    ) -> Result<(ekf::smoother::Smoothed, Vec<f64>)> {
        if !self.is_ekf() {
            return Err(Error::InvalidSetting {
                name: "kind",
                reason: "the RTS smoother needs the EKF's linearisation (kind ekf)".into(),
            });
        }
        let opts = RunOptions {
            store_for_smoother: true,
            ..RunOptions::default()
        };
        let out = self.run(prior, u, z, None, opts, false)?;
        let s = ekf::smoother::rts_smooth_named(&out, |i| self.state_name(i))?;
        let tool = s.outputs(&self.output())?;
        Ok((s, tool))
    }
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
        RobotFilterWorkspace(self.inner.new_workspace())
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
    fn state_limit(&self, i: usize) -> f64 {
        dispatch!(self, f => f.state_limit(i))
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
