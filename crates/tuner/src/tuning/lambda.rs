//! Tuning by minimising the estimation error (the paper's section 3.2): run the EKF with
//! $(Q, R)(\theta)$ over data sets with a known truth and minimise a norm of the output
//! error, e.g. the Cartesian tool error $\lVert p(q_{a,k}) - p(\hat q_{a,k|k})\rVert$.

use super::noise::NoiseModel;
use crate::error::{Error, Result};
use crate::optim::multistart::{minimize, MultiStartSettings, OptimResult};
use crate::optim::sqp::FiniteDifference;
use crate::optim::{Bounds, ProgressFn};
use ekf::check::{check_finite, check_len};
use ekf::filters::ekf::EkfWorkspace;
use ekf::{
    Ekf, EkfSettings, Estimator, Gaussian, LinearizedMeasurementModel, LinearizedSystemModel,
    OutputModel, ProcessNoise,
};
use flexrobot::estimation::{DefaultNoise, PriorSettings};
use flexrobot::sim::{simulate_reference, DataSet, Reference, Scenario};
use flexrobot::{DiscreteRobot, Discretization, Robot, Scheme, ToolPosition};
use nalgebra::DMatrix;
use std::sync::atomic::AtomicBool;
use std::sync::Mutex;

/// One data set for tuning: M samples of inputs, measurements and the true output.
#[derive(Clone, Debug, PartialEq)]
pub struct TuningData {
    /// Inputs, M × $n_u$ row-major.
    pub u: Vec<f64>,
    /// Measurements, M × $n_z$ (NaN = not measured).
    pub z: Vec<f64>,
    /// True output (e.g. tool position), M × $n_y$.
    pub y_true: Vec<f64>,
    /// The filter's prior at $k = 0$.
    pub prior: Gaussian,
}

impl TuningData {
    /// From a robot's log: $u$ ($M × N$), $z$ ($M × n_z$, NaN where not measured) and
    /// the true tool position `y_true` ($M × n_{task}$), all row-major, with the default
    /// prior of [`PriorSettings::prior`] (the same prior as an untuned filter's, and as
    /// the Python package's `tune`).
    pub fn from_log(robot: &Robot, u: Vec<f64>, z: Vec<f64>, y_true: Vec<f64>) -> Result<Self> {
        if z.is_empty() {
            return Err(Error::EmptyData { what: "log" });
        }
        let prior = PriorSettings::default().prior(robot, &z, 0)?;
        Ok(Self {
            u,
            z,
            y_true,
            prior,
        })
    }

    /// From a simulated [`DataSet`] of `robot` (the filter's nominal robot), by
    /// [`TuningData::from_log`].
    pub fn from_dataset(robot: &Robot, ds: &DataSet) -> Result<Self> {
        Self::from_log(
            robot,
            ds.u.data.clone(),
            ds.z.data.clone(),
            ds.p_true.data.clone(),
        )
    }

    /// The first `m` samples, given the sizes $n_u$, $n_z$, $n_y$.
    pub fn head(&self, m: usize, nu: usize, nz: usize, ny: usize) -> Self {
        Self {
            u: self.u[..(m * nu).min(self.u.len())].to_vec(),
            z: self.z[..(m * nz).min(self.z.len())].to_vec(),
            y_true: self.y_true[..(m * ny).min(self.y_true.len())].to_vec(),
            prior: self.prior.clone(),
        }
    }
}

/// Which norm of the per-sample errors $e_k = \lVert y_k - g(\hat x_{k|k})\rVert$ is minimised;
/// over several data sets the per-set values are summed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Metric {
    /// $\sqrt{\sum_k e_k^2}$, the paper's 2-norm.
    #[default]
    Norm2,
    /// $\frac1M\sum_k e_k$.
    Mean,
    /// $\max_k e_k$.
    Max,
}

/// The errors of one run (in the problem's `error_scale` units, e.g. mm).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorStats {
    /// $\sqrt{\sum_k e_k^2}$.
    pub norm2: f64,
    /// Mean $e_k$.
    pub mean: f64,
    /// Max $e_k$.
    pub max: f64,
    /// Samples M.
    pub samples: usize,
}

impl ErrorStats {
    fn value(&self, m: Metric) -> f64 {
        match m {
            Metric::Norm2 => self.norm2,
            Metric::Mean => self.mean,
            Metric::Max => self.max,
        }
    }
}

struct Scratch<S: LinearizedSystemModel, M: LinearizedMeasurementModel, O: OutputModel> {
    ws: EkfWorkspace<S, M>,
    od: O::Data,
    g: Gaussian,
    y: Vec<f64>,
}

/// The tuning problem: an EKF on `(S, M)`, an output `O`, data sets, a [`NoiseModel`]
/// and a [`Metric`]. Immutable apart from a pool of workspaces (one per thread in use),
/// so evaluations allocate only the filter's $Q$ and $R$.
pub struct EkfProblem<S: LinearizedSystemModel, M: LinearizedMeasurementModel, O: OutputModel> {
    sys: S,
    meas: M,
    output: O,
    data: Vec<TuningData>,
    noise: NoiseModel,
    /// The norm minimised [`Metric::Norm2`].
    pub metric: Metric,
    /// Errors are multiplied by this (1000 reports metres as mm) \[1\].
    pub error_scale: f64,
    /// A per-sample error above this (output units) counts as divergence: $+\infty$ [∞].
    pub divergence_threshold: f64,
    /// The EKF's settings [Joseph form].
    pub settings: EkfSettings,
    pool: Mutex<Vec<Scratch<S, M, O>>>,
}

impl<S, M, O> EkfProblem<S, M, O>
where
    S: LinearizedSystemModel<Data: Send> + Clone + Sync,
    M: LinearizedMeasurementModel<Data: Send> + Clone + Sync,
    O: OutputModel<Data: Send> + Sync,
{
    /// Check the data against the models: each set non-empty, $u$, $z$, $y$ of M rows,
    /// the priors of length $n_x$, $u$ and $y$ finite.
    pub fn new(
        sys: S, meas: M, output: O, data: Vec<TuningData>, noise: NoiseModel,
    ) -> Result<Self> {
        if data.is_empty() {
            return Err(Error::EmptyData { what: "data sets" });
        }
        let (nx, nu, nz, ny) = (sys.nx(), sys.nu(), meas.nz(), output.ny());
        for (i, d) in data.iter().enumerate() {
            if nu == 0 || d.u.is_empty() {
                return Err(Error::EmptyData {
                    what: "data set inputs u",
                });
            }
            let m = d.u.len() / nu;
            for (what, len, cols) in [
                ("u", d.u.len(), nu),
                ("z", d.z.len(), nz),
                ("y_true", d.y_true.len(), ny),
            ] {
                if len != m * cols {
                    return Err(Error::LengthMismatch {
                        what: format!("data set {i}: {what}"),
                        expected: format!("{m} samples × {cols} = {} values", m * cols),
                        got: format!("{len} values"),
                    });
                }
            }
            check_len(&format!("data set {i}: prior x0"), d.prior.x.as_slice(), nx)?;
            check_finite(&format!("data set {i}: u"), &d.u)?;
            check_finite(&format!("data set {i}: y_true"), &d.y_true)?;
            if let Some(k) = d.z.iter().position(|v| v.is_infinite()) {
                return Err(Error::NonFinite {
                    what: format!("data set {i}: z"),
                    index: k,
                    value: d.z[k],
                });
            }
        }
        let (q, r) = noise.noise(&vec![0.0; noise.dim()])?;
        // the models and the initial guess must make a valid filter
        Ekf::new(sys.clone(), meas.clone(), q, r, EkfSettings::default())?;
        Ok(Self {
            sys,
            meas,
            output,
            data,
            noise,
            metric: Metric::Norm2,
            error_scale: 1.0,
            divergence_threshold: f64::INFINITY,
            settings: EkfSettings::default(),
            pool: Mutex::new(Vec::new()),
        })
    }

    /// The noise model.
    pub fn noise_model(&self) -> &NoiseModel {
        &self.noise
    }

    /// The data sets.
    pub fn data(&self) -> &[TuningData] {
        &self.data
    }

    /// The EKF at $\theta$.
    pub fn filter(&self, theta: &[f64]) -> Result<Ekf<S, M>> {
        let (q, r) = self.noise.noise(theta)?;
        Ok(Ekf::new(
            self.sys.clone(),
            self.meas.clone(),
            q,
            r,
            self.settings,
        )?)
    }

    /// The errors per data set at $\theta$; a filter failure is an error
    /// ([`ekf::Error::Diverged`] with the sample).
    pub fn evaluate(&self, theta: &[f64]) -> Result<Vec<ErrorStats>> {
        let ekf = self.filter(theta)?;
        let mut sc = self
            .pool
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .pop()
            .unwrap_or_else(|| Scratch {
                ws: ekf.new_workspace(),
                od: self.output.new_data(),
                g: self.data[0].prior.clone(),
                y: vec![0.0; self.output.ny()],
            });
        let r = self
            .data
            .iter()
            .map(|d| self.run_one(&ekf, &mut sc, d))
            .collect();
        self.pool.lock().unwrap_or_else(|e| e.into_inner()).push(sc);
        r
    }

    /// The objective at $\theta$: the metric summed over the data sets, $+\infty$ if the
    /// filter fails or diverges.
    pub fn objective(&self, theta: &[f64]) -> f64 {
        match self.evaluate(theta) {
            Ok(st) => st.iter().map(|s| s.value(self.metric)).sum(),
            Err(_) => f64::INFINITY,
        }
    }

    fn run_one(
        &self, ekf: &Ekf<S, M>, sc: &mut Scratch<S, M, O>, d: &TuningData,
    ) -> Result<ErrorStats> {
        let (nu, nz, ny) = (self.sys.nu(), self.meas.nz(), self.output.ny());
        let m = d.u.len() / nu;
        sc.g.x.copy_from(&d.prior.x);
        sc.g.p.copy_from(&d.prior.p);
        let (mut s2, mut s1, mut mx) = (0.0, 0.0, 0.0f64);
        for k in 0..m {
            let uk = &d.u[k * nu..(k + 1) * nu];
            let step = |e: ekf::Error| {
                Error::Ekf(ekf::Error::Diverged {
                    step: k,
                    source: Box::new(e),
                })
            };
            ekf.update(&mut sc.g, &mut sc.ws, &d.z[k * nz..(k + 1) * nz], uk)
                .map_err(step)?;
            self.output
                .output(&mut sc.od, sc.g.x.as_slice(), &mut sc.y, None)
                .map_err(step)?;
            let yt = &d.y_true[k * ny..(k + 1) * ny];
            let e =
                sc.y.iter()
                    .zip(yt)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>()
                    .sqrt();
            if e.is_nan() || e > self.divergence_threshold {
                return Err(Error::OutputDiverged {
                    step: k,
                    error: e,
                    threshold: self.divergence_threshold,
                });
            }
            let e = e * self.error_scale;
            s2 += e * e;
            s1 += e;
            mx = mx.max(e);
            ekf.predict(&mut sc.g, &mut sc.ws, uk).map_err(step)?;
        }
        Ok(ErrorStats {
            norm2: s2.sqrt(),
            mean: s1 / m as f64,
            max: mx,
            samples: m,
        })
    }
}

/// The EKF of the paper on the robot: the system, the sensors and the tool position.
pub type RobotProblem = EkfProblem<DiscreteRobot, Robot, ToolPosition>;

impl RobotProblem {
    /// The problem of tuning on `scenario` simulated along its robot's reference path
    /// ([`Reference::default_for`]: MODEL.md's for the two-axis robot, MODEL6.md's 3-D
    /// path for the six-axis one) with `seed`, its first `samples` samples (all with
    /// `None`), the filter on the nominal robot with `scheme`, $\lambda = 1$ at
    /// [`NoiseModel::robot_default`] and the default prior: what the Python package's
    /// `tune(simulate(name, seed).slice(0, samples))` solves, built here from the same
    /// definitions.
    pub fn scenario(
        scenario: &Scenario, seed: u64, samples: Option<usize>, scheme: Scheme,
        kind: super::Parameterisation,
    ) -> Result<Self> {
        let sc = scenario;
        // the six-axis scenarios have no planar path: each robot's own reference
        let reference = Reference::default_for(&sc.nominal, sc.ts)?;
        let ds = simulate_reference(sc, &reference, seed)?;
        let r = &sc.nominal;
        let m = samples.unwrap_or(ds.len()).min(ds.len());
        let (nu, nz, ny) = (r.n_input(), r.n_measurement(), r.n_task());
        let data = TuningData::from_log(
            r,
            ds.u.data[..m * nu].to_vec(),
            ds.z.data[..m * nz].to_vec(),
            ds.p_true.data[..m * ny].to_vec(),
        )?;
        let noise = NoiseModel::robot_default(r, sc.ts, kind)?;
        Self::robot(r, scheme, sc.ts, vec![data], noise)
    }

    /// The nominal `robot` discretised with `scheme` at `ts` (one step per sample), the
    /// tool error in mm, the metric [`Metric::Norm2`], errors above 1 m counted as divergence.
    pub fn robot(
        robot: &Robot, scheme: Scheme, ts: f64, data: Vec<TuningData>, noise: NoiseModel,
    ) -> Result<Self> {
        let sys = DiscreteRobot::new(robot.clone(), Discretization::new(scheme, ts, 1)?)?;
        let mut p = Self::new(sys, robot.clone(), ToolPosition(robot.clone()), data, noise)?;
        p.error_scale = 1e3;
        p.divergence_threshold = 1.0;
        Ok(p)
    }
}

impl NoiseModel {
    /// The initial guess for the robot, $\lambda = 1$: $(\tilde Q, \tilde R)$ of
    /// [`DefaultNoise::for_robot`] at the sample time `ts` (with $\tilde Q_v = Q_v$ for
    /// `TorqueNoise`), so that the tuner starts where an untuned filter is.
    pub fn robot_default(robot: &Robot, ts: f64, kind: super::Parameterisation) -> Result<Self> {
        let DefaultNoise { qv, q, r } = DefaultNoise::for_robot(robot, ts)?;
        let q_tilde = match kind {
            super::Parameterisation::TorqueNoise => qv,
            _ => q,
        };
        Self::of_kind(kind, q_tilde, r, robot.n_joints())
    }
}

/// Settings of [`tune`] (defaults in brackets).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TuneSettings {
    /// Bounds on every $\log$ parameter: $[-b, b]$ [ln 1e4 ≈ 9.21].
    pub log_bound: f64,
    /// The optimiser [24 samples, 3 starts, 600 evaluations, central differences with
    /// $h = 10^{-3}$ in $\log\lambda$, `grad_tol` 1e-4, `f_tol` 1e-7].
    pub optimiser: MultiStartSettings,
}

impl Default for TuneSettings {
    fn default() -> Self {
        let mut o = MultiStartSettings {
            n_samples: 24,
            n_starts: 3,
            max_evals: 600,
            ..Default::default()
        };
        o.local.fd = FiniteDifference::Central;
        o.local.fd_step = 1e-3;
        o.local.grad_tol = 1e-4;
        o.local.f_tol = 1e-7;
        o.local.max_iter = 50;
        Self {
            log_bound: 1e4f64.ln(),
            optimiser: o,
        }
    }
}

/// The tuned covariances and how they were found.
#[derive(Clone, Debug)]
pub struct Tuning {
    /// $\theta = \log$ parameters.
    pub log_params: Vec<f64>,
    /// The parameters ($\lambda$ or multipliers), $e^\theta$.
    pub params: Vec<f64>,
    /// Their names ([`NoiseModel::names`]).
    pub names: Vec<String>,
    /// $Q$ (or $Q_v$) at the optimum.
    pub q: ProcessNoise,
    /// $R$ at the optimum.
    pub r: DMatrix<f64>,
    /// The objective at $\theta = 0$ (the initial guess).
    pub initial_objective: f64,
    /// The objective at the optimum.
    pub objective: f64,
    /// Everything the optimiser found (local minima, history, evaluations, stop reason).
    pub result: OptimResult,
}

/// Minimise the problem's objective over $\theta \in [-b, b]^d$ by the multi-start SQP
/// (with $\theta = 0$ among the starting samples). `bounds` overrides the box.
pub fn tune<S, M, O>(
    problem: &EkfProblem<S, M, O>, bounds: Option<&Bounds>, settings: &TuneSettings,
    progress: Option<ProgressFn<'_>>, cancel: Option<&AtomicBool>,
) -> Result<Tuning>
where
    S: LinearizedSystemModel<Data: Send> + Clone + Sync,
    M: LinearizedMeasurementModel<Data: Send> + Clone + Sync,
    O: OutputModel<Data: Send> + Sync,
{
    let d = problem.noise.dim();
    let owned;
    let bounds = match bounds {
        Some(b) => {
            check_len("bounds.lo", &b.lo, d)?;
            b
        }
        None => {
            owned = Bounds::uniform(d, -settings.log_bound, settings.log_bound)?;
            &owned
        }
    };
    let f = |t: &[f64]| problem.objective(t);
    let mut zero = vec![0.0; d];
    bounds.project(&mut zero);
    let initial_objective = problem.objective(&zero);
    let result = minimize(&f, bounds, &[zero], &settings.optimiser, progress, cancel)?;
    let (q, r) = problem.noise.noise(&result.x)?;
    Ok(Tuning {
        params: result.x.iter().map(|t| t.exp()).collect(),
        log_params: result.x.clone(),
        names: problem.noise.names(),
        q,
        r,
        initial_objective,
        objective: result.f,
        result,
    })
}

/// Selected state components as the output, $y = (x_{i_1}, x_{i_2}, \ldots)$: for
/// tuning by the state error when the whole (or part of the) true state is known.
#[derive(Clone, Debug, PartialEq)]
pub struct StateOutput(pub Vec<usize>);

impl OutputModel for StateOutput {
    type Data = ();
    fn new_data(&self) {}
    fn ny(&self) -> usize {
        self.0.len()
    }
    fn output(
        &self, _: &mut (), x: &[f64], y: &mut [f64], jac: Option<&mut DMatrix<f64>>,
    ) -> ekf::Result<()> {
        for (o, &i) in y.iter_mut().zip(&self.0) {
            *o = x[i];
        }
        if let Some(j) = jac {
            j.fill(0.0);
            for (r, &i) in self.0.iter().enumerate() {
                j[(r, i)] = 1.0;
            }
        }
        Ok(())
    }
}
