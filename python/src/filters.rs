//! `flexrobot._core.Filter`: an EKF or UKF on a robot (`flexrobot::estimation::RobotFilter`)
//! run over a log, smoothed, bounded or stepped online; and the untuned noise and prior.

use crate::convert::{
    log_of, mat, matrix_from, parse_scheme, per_sample_row_major, rows_array, rows_like_u, rows_of,
    stack_array, vector_of, Arr, Int, Mat,
};
use crate::errors::*;
use crate::fields::py_dict;
use crate::robot::PyRobot;
use ekf::run::{RunOptions, RunOutput};
use ekf::{DivergenceSettings, Estimator, Gaussian, UkfSettings};
use flexrobot::estimation::{
    BiasWalk, DefaultNoise, FilterKind, NoiseForm, OnlineFilter, OnlineSettings, ParameterWalk,
    PriorSettings, Recovery, RobotFilter, RobotFilterSettings,
};
use flexrobot::{Discretization, PhysicalParameter, Robot};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use std::sync::Mutex;

/// An estimator on a robot model (EKF or UKF, with or without bias states).
#[pyclass(module = "flexrobot._core", name = "Filter", frozen)]
pub struct PyFilter {
    filter: RobotFilter,
    robot: Robot,
    kind: &'static str,
    noise_kind: &'static str,
    online: Mutex<OnlineFilter>,
}

impl PyFilter {
    /// The prior N(x0, P0) of this filter's state, checked.
    fn prior(&self, x0: &Arr<'_>, p0: &Arr<'_>) -> PyResult<Gaussian> {
        let nx = self.filter.nx();
        self.filter
            .prior(
                &vector_of("x0", x0, nx, false)?,
                matrix_from("P0", p0, nx, nx)?,
            )
            .map_err(ek)
    }

    /// Only the EKF linearises: the smoother and the bound need it.
    fn require_ekf(&self, what: &str) -> PyResult<()> {
        if self.filter.is_ekf() {
            Ok(())
        } else {
            Err(ParameterError(format!(
                "{what} needs kind='ekf' (it uses the EKF's linearisation)"
            )))
        }
    }
}

fn run_output<'py>(py: Python<'py>, o: RunOutput) -> PyResult<Bound<'py, PyDict>> {
    let (nx, nz, ny) = (o.nx, o.nz, o.ny);
    let n_active: Vec<f64> = o.n_active.iter().map(|&v| v as f64).collect();
    let d = py_dict!(py, {
        "x" => rows_array(py, o.x, nx),
        "p_diag" => rows_array(py, o.p_diag, nx),
        "tool" => rows_array(py, o.y, ny),
        "tool_cov" => stack_array(py, o.y_cov, ny, ny),
        "innovation" => rows_array(py, o.innovation, nz),
        "nis" => PyArray1::from_vec(py, o.nis),
        "n_active" => PyArray1::from_vec(py, n_active),
        "log_likelihood" => PyArray1::from_vec(py, o.log_likelihood),
    })?;
    if let Some(p) = o.p {
        d.set_item("p", stack_array(py, per_sample_row_major(&p, nx), nx, nx))?;
    }
    if let Some(n) = o.nees {
        d.set_item("nees", PyArray1::from_vec(py, n))?;
    }
    Ok(d)
}

#[pymethods]
impl PyFilter {
    /// See `flexrobot.Filter` (python/flexrobot/estimation.py) for the friendly signature.
    #[new]
    #[pyo3(signature = (robot, kind, scheme, ts, substeps, noise, q, r, joseph=true, bias_walk=None, gyro_bias_walk=None, alpha=1.0, beta=2.0, kappa=0.0, estimate=None, parameter_walk=0.05, parameter_prior=0.2, divergence_nis=Some(1e4), divergence_samples=Int::new(100), on_divergence="raise", inflation=100.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot, kind: &str, scheme: &str, ts: f64, substeps: Int<usize>, noise: &str,
        q: Arr<'_>, r: Arr<'_>, joseph: bool, bias_walk: Option<f64>, gyro_bias_walk: Option<f64>,
        alpha: f64, beta: f64, kappa: f64, estimate: Option<Vec<String>>, parameter_walk: f64,
        parameter_prior: f64, divergence_nis: Option<f64>, divergence_samples: Int<usize>,
        on_divergence: &str, inflation: f64,
    ) -> PyResult<Self> {
        let substeps = substeps.get("substeps")?;
        let divergence_samples = divergence_samples.get("divergence_samples")?;
        let rb = robot.robot.clone();
        let discretization =
            Discretization::new(parse_scheme(scheme)?, ts, substeps).map_err(robot_err)?;
        let (nx, nw, nz) = (rb.n_state(), rb.n_disturbance(), rb.n_measurement());
        let (noise_kind, noise) = match noise {
            "additive" => (
                "additive",
                NoiseForm::Additive(matrix_from("Q", &q, nx, nx)?),
            ),
            "torque" => ("torque", NoiseForm::Torque(matrix_from("Qv", &q, nw, nw)?)),
            other => {
                return Err(ParameterError(format!(
                    "noise {other:?}: expected \"additive\" or \"torque\""
                )))
            }
        };
        let (kind, filter_kind) = match kind {
            "ekf" => ("ekf", FilterKind::Ekf { joseph }),
            "ukf" => ("ukf", FilterKind::Ukf(UkfSettings { alpha, beta, kappa })),
            other => {
                return Err(ParameterError(format!(
                    "kind {other:?}: expected \"ekf\" or \"ukf\""
                )))
            }
        };
        let estimate = match estimate {
            None => None,
            Some(names) => {
                let names: Vec<&str> = names.iter().map(String::as_str).collect();
                let params = PhysicalParameter::parse_all(&rb, &names).map_err(robot_err)?;
                Some(ParameterWalk::relative(
                    params,
                    parameter_walk,
                    parameter_prior,
                    ts,
                ))
            }
        };
        let settings = RobotFilterSettings {
            kind: filter_kind,
            discretization,
            noise,
            r: matrix_from("R", &r, nz, nz)?,
            // the gyro rows walk at the accelerometer's rate unless told otherwise
            bias_walk: bias_walk.map(|a| BiasWalk {
                accelerometer: a,
                gyro: gyro_bias_walk.unwrap_or(a),
            }),
            estimate,
        };
        let divergence = divergence_nis.map(|nis_per_row| DivergenceSettings {
            nis_per_row,
            samples: divergence_samples,
        });
        let recovery = match on_divergence {
            "raise" => Recovery::Fail,
            "inflate" => Recovery::Inflate { factor: inflation },
            "reinitialize" => Recovery::reinitialize(),
            other => {
                return Err(ParameterError(format!(
                    "on_divergence {other:?}: expected \"raise\", \"inflate\" or \"reinitialize\""
                )))
            }
        };
        let filter = RobotFilter::new(&rb, settings).map_err(ek)?;
        let online = OnlineFilter::new(
            filter.clone(),
            OnlineSettings {
                divergence,
                recovery,
            },
        )
        .map_err(ek)?;
        Ok(Self {
            filter,
            robot: rb,
            kind,
            noise_kind,
            online: Mutex::new(online),
        })
    }

    /// "ekf" or "ukf".
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }
    /// "additive" or "torque".
    #[getter]
    fn noise(&self) -> &'static str {
        self.noise_kind
    }
    /// Whether the state carries IMU (accelerometer and gyro) bias states.
    #[getter]
    fn bias(&self) -> bool {
        self.filter.n_bias() > 0
    }
    /// The parameters estimated online, by name ("fv[0]", …), in the order of their
    /// states (after the robot's 4N).
    #[getter]
    fn parameters(&self) -> Vec<String> {
        self.filter
            .parameters()
            .iter()
            .map(|p| p.to_string())
            .collect()
    }
    /// The default prior (x0, P0) of this filter's state from a log's z (M, nz)
    /// (`RobotFilter::default_prior`): the robot at rest at the first fully measured
    /// sample, the parameters at the robot's values, zero biases.
    fn default_prior<'py>(
        &self, py: Python<'py>, z: Arr<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Mat<'py>)> {
        let (_, z) = rows_of("z", &z, self.robot.n_measurement(), true)?;
        let g = self
            .filter
            .default_prior(&PriorSettings::default(), &z)
            .map_err(robot_err)?;
        Ok((
            PyArray1::from_vec(py, g.x.as_slice().to_vec()),
            mat(py, &g.p),
        ))
    }
    /// The default prior covariance P0 of this filter's state.
    fn default_prior_covariance<'py>(&self, py: Python<'py>) -> Mat<'py> {
        mat(
            py,
            &self
                .filter
                .default_prior_covariance(&PriorSettings::default()),
        )
    }
    /// The prior (x0 (n,), P0 (n, n)) checked as `run` and `reset` check it: finite, P0
    /// symmetric positive semi-definite, both within the state's physical limits.
    fn checked_prior<'py>(
        &self, py: Python<'py>, x0: Arr<'py>, p0: Arr<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Mat<'py>)> {
        let g = self.prior(&x0, &p0)?;
        Ok((PyArray1::from_slice(py, g.x.as_slice()), mat(py, &g.p)))
    }
    /// Length of the filter's state (4N, plus the parameter and bias states).
    #[getter]
    fn n_state(&self) -> usize {
        self.filter.nx()
    }

    /// Filter a whole log in one call (GIL released): u (M, N), z (M, N + n_a + n_g) with NaN
    /// for samples not measured, prior x0 (n,), P0 (n, n); truth (M, n) gives the NEES.
    /// Returns a dict: x (M, n) = x̂_{k|k}, p_diag, p (if store_covariance), tool (M,
    /// n_task) = p(q̂a), tool_cov (M, n_task, n_task) = J P Jᵀ, innovation, nis, n_active,
    /// log_likelihood, nees.
    #[pyo3(signature = (u, z, x0, p0, truth=None, store_covariance=false, parallel=true, divergence_nis=None, divergence_samples=Int::new(100)))]
    #[allow(clippy::too_many_arguments)]
    fn run<'py>(
        &self, py: Python<'py>, u: Arr<'py>, z: Arr<'py>, x0: Arr<'py>, p0: Arr<'py>,
        truth: Option<Arr<'py>>, store_covariance: bool, parallel: bool,
        divergence_nis: Option<f64>, divergence_samples: Int<usize>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let divergence_samples = divergence_samples.get("divergence_samples")?;
        let nx = self.n_state();
        let (m, u, z) = log_of(&self.robot, &u, &z)?;
        let truth = truth
            .map(|t| rows_like_u("truth", &t, nx, false, m))
            .transpose()?;
        let prior = self.prior(&x0, &p0)?;
        let opts = RunOptions {
            store_covariance,
            store_for_smoother: false,
            divergence: divergence_nis.map(|nis_per_row| DivergenceSettings {
                nis_per_row,
                samples: divergence_samples,
            }),
        };
        let out = py
            .detach(|| {
                self.filter
                    .run(&prior, &u, &z, truth.as_deref(), opts, parallel)
            })
            .map_err(ek)?;
        run_output(py, out)
    }

    /// The extended RTS smoother over a log (EKF only): returns x (M, n), p_diag, tool.
    fn smooth<'py>(
        &self, py: Python<'py>, u: Arr<'py>, z: Arr<'py>, x0: Arr<'py>, p0: Arr<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.require_ekf("the RTS smoother")?;
        let nx = self.n_state();
        let (_, u, z) = log_of(&self.robot, &u, &z)?;
        let prior = self.prior(&x0, &p0)?;
        let (xs, ps, tool) = py
            .detach(|| -> ekf::Result<_> {
                let (s, tool) = self.filter.smooth(&prior, &u, &z)?;
                let p_diag = s.p_diag();
                Ok((s.x, p_diag, tool))
            })
            .map_err(ek)?;
        py_dict!(py, {
            "x" => rows_array(py, xs, nx),
            "p_diag" => rows_array(py, ps, nx),
            "tool" => rows_array(py, tool, self.robot.n_task()),
        })
    }

    /// The posterior Cramér–Rao bound along the true states x_true (M, n) with inputs u
    /// (M, N) and prior covariance P0, using this filter's noise models (EKF only,
    /// `flexrobot::estimation::pose_crb`). Returns p_diag (M, n), tool_cov (M, n_task,
    /// n_task), tool_rms (M,) in m, orientation_cov (M, 3, 3) in rad², orientation_rms (M,) in rad.
    fn crb<'py>(
        &self, py: Python<'py>, x_true: Arr<'py>, u: Arr<'py>, p0: Arr<'py>,
    ) -> PyResult<Bound<'py, PyDict>> {
        self.require_ekf("the Cramér–Rao bound")?;
        let nx = self.n_state();
        let (m, u) = rows_of("u", &u, self.robot.n_input(), false)?;
        let t = rows_like_u("x_true", &x_true, nx, false, m)?;
        let p0 = matrix_from("P0", &p0, nx, nx)?;
        let b = py
            .detach(|| flexrobot::estimation::pose_crb(&self.filter, &p0, &t, &u))
            .map_err(ek)?;
        let nt = self.robot.n_task();
        py_dict!(py, {
            "p_diag" => rows_array(py, b.p_diag, nx),
            "tool_cov" => stack_array(py, b.position_cov, nt, nt),
            "tool_rms" => PyArray1::from_vec(py, b.position_rms),
            "orientation_cov" => stack_array(py, b.orientation_cov, 3, 3),
            "orientation_rms" => PyArray1::from_vec(py, b.orientation_rms),
        })
    }

    /// A long run against the filter's own model (`flexrobot::estimation::soak`, GIL
    /// released): returns steps, failure (None or (step, reason)), nees_mean,
    /// nees_std_error, nees_halves, dof, window_range, max_asymmetry, step_time.
    #[pyo3(signature = (steps, window=Int::new(1000), seed=Int::new(1)))]
    fn soak<'py>(
        &self, py: Python<'py>, steps: Int<usize>, window: Int<usize>, seed: Int<u64>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let steps = steps.get("steps")?;
        let window = window.get("window")?;
        let seed = seed.get("seed")?;
        let settings = flexrobot::estimation::SoakSettings {
            steps,
            window,
            seed,
        };
        let r = py
            .detach(|| flexrobot::estimation::soak(&self.filter, &settings))
            .map_err(robot_err)?;
        py_dict!(py, {
            "steps" => r.steps,
            "failure" => r.failure,
            "nees_mean" => r.nees_mean,
            "nees_std_error" => r.nees_std_error,
            "nees_halves" => r.nees_halves,
            "dof" => r.dof,
            "window_range" => r.window_range,
            "max_asymmetry" => r.max_asymmetry,
            "step_time" => r.step_time,
        })
    }

    /// Start online filtering from the prior (x0, P0), checked (finite, symmetric PSD,
    /// within the state's physical limits); clears the record of recoveries.
    fn reset(&self, x0: Arr<'_>, p0: Arr<'_>) -> PyResult<()> {
        let nx = self.filter.nx();
        let (x0, p0) = (
            vector_of("x0", &x0, nx, false)?,
            matrix_from("P0", &p0, nx, nx)?,
        );
        let mut online = self.online.lock().expect("not poisoned");
        online.reset(&x0, p0).map_err(ek)
    }

    /// One sample online (`flexrobot::estimation::OnlineFilter::step`): the update with
    /// z (N + n_a + n_g,) and u (N,), the divergence check (and its recovery), then the time
    /// update; returns (x̂_{k|k}, nis). Call `reset` first.
    fn step<'py>(
        &self, py: Python<'py>, z: Arr<'py>, u: Arr<'py>,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, f64)> {
        let zv = vector_of("z", &z, self.robot.n_measurement(), true)?;
        let uv = vector_of("u", &u, self.robot.n_input(), false)?;
        let mut online = self.online.lock().expect("not poisoned");
        let (x, info) = online.step(&zv, &uv).map_err(ek)?;
        Ok((PyArray1::from_slice(py, x), info.nis))
    }

    /// `step` over a block of samples in one call (`OnlineFilter::step_batch`, the GIL
    /// released): z (n, N + n_a + n_g) and u (n, N), checked whole before the first step;
    /// returns (x̂_{k|k} (n, n_state), nis (n,)).
    fn step_batch<'py>(
        &self, py: Python<'py>, z: Arr<'py>, u: Arr<'py>,
    ) -> PyResult<(Mat<'py>, Bound<'py, PyArray1<f64>>)> {
        let (m, u, z) = log_of(&self.robot, &u, &z)?;
        let nx = self.n_state();
        let (mut x, mut nis) = (vec![0.0; m * nx], vec![0.0; m]);
        let mut guard = self.online.lock().expect("not poisoned");
        let online = &mut *guard;
        py.detach(|| online.step_batch(&z, &u, &mut x, &mut nis))
            .map_err(ek)?;
        Ok((rows_array(py, x, nx), PyArray1::from_vec(py, nis)))
    }

    /// The samples (since the last reset) at which `step` recovered from a divergence.
    #[getter]
    fn recoveries(&self) -> Vec<usize> {
        self.online
            .lock()
            .expect("not poisoned")
            .recoveries()
            .to_vec()
    }

    fn __repr__(&self) -> String {
        format!(
            "Filter(kind={:?}, noise={:?}, bias={}, parameters={:?}, n_state={})",
            self.kind,
            self.noise_kind,
            self.filter.n_bias() > 0,
            self.parameters(),
            self.n_state()
        )
    }
}

/// MODEL.md's untuned covariances for `robot` at the sample time `ts`
/// (`flexrobot::estimation::DefaultNoise`): (Qv (2N, 2N), Q (4N, 4N), R (nz, nz)).
#[pyfunction]
#[pyo3(signature = (robot, ts=5e-4))]
pub(crate) fn default_noise<'py>(
    py: Python<'py>, robot: &PyRobot, ts: f64,
) -> PyResult<(Mat<'py>, Mat<'py>, Mat<'py>)> {
    let n = DefaultNoise::for_robot(&robot.robot, ts).map_err(robot_err)?;
    Ok((mat(py, &n.qv), mat(py, &n.q), mat(py, &n.r)))
}

/// The prior mean from one measurement z0 (nz,) (`flexrobot::estimation::initial_state`).
#[pyfunction]
pub(crate) fn initial_state<'py>(
    py: Python<'py>, robot: &PyRobot, z0: Arr<'py>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    // the motor angles must be finite (checked in Rust); the accelerometer is not used,
    // but it may not be ±inf, as in every other measurement
    let z0 = vector_of("z0", &z0, robot.robot.n_measurement(), true)?;
    let x = flexrobot::estimation::initial_state(&robot.robot, &z0).map_err(robot_err)?;
    Ok(PyArray1::from_vec(py, x))
}

/// The two-sided `prob` interval of the average of `samples` independent χ²(`dof`)
/// variables: the acceptance region of an average NEES or NIS (Bar-Shalom §5.4).
#[pyfunction]
#[pyo3(signature = (dof, samples, prob=0.95))]
pub(crate) fn chi2_interval(dof: f64, samples: Int<usize>, prob: f64) -> PyResult<(f64, f64)> {
    let samples = samples.get("samples")?;
    ekf::consistency::average_chi2_interval(dof, samples, prob).map_err(ek)
}
