//! Binding of the `tuner` crate: the paper's λ tuning (and richer forms) and ALS.

use crate::convert::{fmt_shape, log_of, mat, matrix_from, parse_scheme, rows_of, Arr, Int};
use crate::errors::*;
use crate::fields::{dict_items, dict_list, py_dict, required_item};
use crate::robot::PyRobot;
use ekf::ProcessNoise;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use std::sync::atomic::{AtomicBool, Ordering};
use tuner::{
    als_diagonal_from_innovations, tune, AlsSettings, AlsSystem, Metric, MultiStartSettings,
    NoiseModel, Parameterisation, RobotProblem, StopReason, TuneSettings, TuningData,
};

fn stop_name(s: &StopReason) -> String {
    format!("{s:?}")
}

/// The rows of an (M, cols) array with M > 0 (see `filters::rows_of`).
fn rows(name: &'static str, a: &Arr<'_>, cols: usize, nan_ok: bool) -> PyResult<Vec<f64>> {
    let (m, data) = rows_of(name, a, cols, nan_ok)?;
    if m == 0 {
        return Err(ShapeError(format!("{name} has no rows")));
    }
    Ok(data)
}

/// Tune the covariances of the EKF on `robot` over `datasets` (a list of dicts with u, z,
/// p_true; the prior of each is the default one, `flexrobot::estimation::PriorSettings`): the paper's λ1…λ5 (`parameterisation="lambda"`), a free diagonal
/// ("diagonal"), torque σ's ("torque") or a log-Cholesky Q ("log_cholesky"). Runs in
/// Rust (GIL released but for progress calls); Ctrl-C stops it and returns the best so
/// far. `q_tilde`, `r_tilde`: the initial guess at θ = 0 (Q̃v (2N, 2N) for "torque",
/// else Q̃ (4N, 4N); R̃ (nz, nz)), the robot's default noise where None. Returns a dict.
#[pyfunction]
#[pyo3(signature = (robot, datasets, scheme="euler", parameterisation="lambda", metric="norm2", ts=5e-4, budget=Int::new(600), n_samples=Int::new(24), n_starts=Int::new(3), seed=Int::new(0), progress=None, q_tilde=None, r_tilde=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tune_raw<'py>(
    py: Python<'py>, robot: &PyRobot, datasets: &Bound<'py, PyList>, scheme: &str,
    parameterisation: &str, metric: &str, ts: f64, budget: Int<usize>, n_samples: Int<usize>,
    n_starts: Int<usize>, seed: Int<u64>, progress: Option<Py<PyAny>>, q_tilde: Option<Arr<'py>>,
    r_tilde: Option<Arr<'py>>,
) -> PyResult<Bound<'py, PyDict>> {
    let opt = OptimiserArgs::new(budget, n_samples, n_starts, seed, "seed")?;
    let r = &robot.robot;
    let (nu, nz, nt) = (r.n_input(), r.n_measurement(), r.n_task());
    if datasets.is_empty() {
        return Err(DataError("no data sets to tune on"));
    }
    let mut data = Vec::new();
    for item in dict_items("datasets", datasets) {
        let (i, d) = item?;
        let get =
            |k: &str| -> PyResult<Arr<'py>> { required_item(&d, "data set", i, k)?.extract() };
        let u = rows("u", &get("u")?, nu, false)?;
        let z = rows("z", &get("z")?, nz, true)?;
        let p = rows("p_true", &get("p_true")?, nt, false)?;
        let m = u.len() / nu;
        if z.len() / nz != m || p.len() / nt != m {
            return Err(py_error(
                "DataError",
                format!("data set {i}: u, z and p_true have different numbers of rows"),
            ));
        }
        data.push(TuningData::from_log(r, u, z, p).map_err(tk)?);
    }
    let kind = parse_parameterisation(parameterisation)?;
    let noise = match (q_tilde, r_tilde) {
        (None, None) => NoiseModel::robot_default(r, ts, kind).map_err(tk)?,
        (q, rt) => {
            let d = flexrobot::estimation::DefaultNoise::for_robot(r, ts).map_err(robot_err)?;
            let (what, nq, default_q) = match kind {
                Parameterisation::TorqueNoise => ("Q̃v (the torque guess)", r.n_disturbance(), d.qv),
                _ => ("Q̃ (the process guess)", r.n_state(), d.q),
            };
            let q = match q {
                Some(a) => matrix_from(what, &a, nq, nq)?,
                None => default_q,
            };
            let rt = match rt {
                Some(a) => matrix_from("R̃ (the measurement guess)", &a, nz, nz)?,
                None => d.r,
            };
            NoiseModel::of_kind(kind, q, rt, r.n_joints()).map_err(tk)?
        }
    };
    let problem = RobotProblem::robot(r, parse_scheme(scheme)?, ts, data, noise).map_err(tk)?;
    tune_problem(py, problem, metric, &opt, progress)
}

/// Tune on a named scenario simulated along the reference path with `seed` (its first
/// `samples` samples), with the problem built entirely in Rust
/// (`tuner::RobotProblem::scenario`, the Rust tests' path): the same problem as
/// `flexrobot.tune(flexrobot.simulate(name, seed).slice(0, samples))`. Returns the dict
/// of `tune_raw`.
#[pyfunction]
#[pyo3(signature = (name, seed, samples=None, scheme="euler", parameterisation="lambda", metric="norm2", budget=Int::new(600), n_samples=Int::new(24), n_starts=Int::new(3), opt_seed=Int::new(0), progress=None))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn tune_scenario<'py>(
    py: Python<'py>, name: &str, seed: Int<u64>, samples: Option<usize>, scheme: &str,
    parameterisation: &str, metric: &str, budget: Int<usize>, n_samples: Int<usize>,
    n_starts: Int<usize>, opt_seed: Int<u64>, progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    let seed = seed.get("seed")?;
    let opt = OptimiserArgs::new(budget, n_samples, n_starts, opt_seed, "opt_seed")?;
    let sc = flexrobot::sim::Scenario::by_name(name).map_err(robot_err)?;
    let kind = parse_parameterisation(parameterisation)?;
    let scheme = parse_scheme(scheme)?;
    let problem = py
        .detach(|| RobotProblem::scenario(&sc, seed, samples, scheme, kind))
        .map_err(tk)?;
    tune_problem(py, problem, metric, &opt, progress)
}

fn parse_parameterisation(name: &str) -> PyResult<Parameterisation> {
    Ok(match name {
        "lambda" => Parameterisation::Lambda,
        "diagonal" => Parameterisation::DiagonalQR,
        "torque" => Parameterisation::TorqueNoise,
        "log_cholesky" => Parameterisation::LogCholesky,
        o => {
            return Err(ParameterError(format!(
                "parameterisation {o:?}: expected lambda, diagonal, torque or log_cholesky"
            )))
        }
    })
}

/// The multi-start optimiser's arguments of `tune_raw`, `tune_scenario` and
/// `identify_raw`, checked as Python gives them.
pub(crate) struct OptimiserArgs {
    budget: usize,
    n_samples: usize,
    n_starts: usize,
    seed: u64,
}

impl OptimiserArgs {
    /// The arguments, each refused with its name if out of range (the seed's is
    /// `seed_name`), in the order of the signatures.
    pub(crate) fn new(
        budget: Int<usize>, n_samples: Int<usize>, n_starts: Int<usize>, seed: Int<u64>,
        seed_name: &str,
    ) -> PyResult<Self> {
        Ok(Self {
            budget: budget.get("budget")?,
            n_samples: n_samples.get("n_samples")?,
            n_starts: n_starts.get("n_starts")?,
            seed: seed.get(seed_name)?,
        })
    }

    /// Set in the optimiser's settings, as given: the optimiser's own validation refuses
    /// a budget not above `n_samples` and zero starts, naming both.
    pub(crate) fn apply(&self, optimiser: &mut MultiStartSettings) {
        optimiser.max_evals = self.budget;
        optimiser.n_samples = self.n_samples;
        optimiser.n_starts = self.n_starts;
        optimiser.seed = self.seed;
    }
}

/// Run `work` with the GIL released, giving it a progress callback that forwards each
/// [`tuner::Progress`] to `progress` (a dict of evaluations, best, phase) and a cancel
/// flag that Ctrl-C (or an exception in `progress`, which is printed) sets; returns its
/// result and whether Ctrl-C stopped it.
pub(crate) fn cancellable<T: Send>(
    py: Python<'_>, progress: Option<&Py<PyAny>>,
    work: impl FnOnce(&(dyn Fn(&tuner::Progress) + Sync), &AtomicBool) -> T + Send,
) -> (T, bool) {
    let cancel = AtomicBool::new(false);
    let interrupted = AtomicBool::new(false);
    let cb = |p: &tuner::Progress| {
        Python::attach(|py| {
            if py.check_signals().is_err() {
                interrupted.store(true, Ordering::SeqCst);
                cancel.store(true, Ordering::SeqCst);
                return;
            }
            if let Some(f) = progress {
                let d = py_dict!(py, {
                    "evaluations" => p.evaluations,
                    "best" => p.best,
                    "phase" => p.phase.to_string(),
                });
                if let Err(e) = d.and_then(|d| f.call1(py, (d,))) {
                    e.print(py);
                    cancel.store(true, Ordering::SeqCst);
                }
            }
        })
    };
    let out = py.detach(|| work(&cb, &cancel));
    (out, interrupted.load(Ordering::SeqCst))
}

/// Run the tuner on `problem` (GIL released but for progress calls; Ctrl-C stops it and
/// returns the best so far) and return its result as a dict.
fn tune_problem<'py>(
    py: Python<'py>, mut problem: RobotProblem, metric: &str, opt: &OptimiserArgs,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyDict>> {
    problem.metric = match metric {
        "norm2" => Metric::Norm2,
        "mean" => Metric::Mean,
        "max" => Metric::Max,
        o => {
            return Err(ParameterError(format!(
                "metric {o:?}: expected norm2, mean or max"
            )))
        }
    };
    let mut settings = TuneSettings::default();
    opt.apply(&mut settings.optimiser);
    let (result, interrupted) = cancellable(py, progress.as_ref(), |cb, cancel| {
        tune(&problem, None, &settings, Some(cb), Some(cancel))
    });
    let result = result.map_err(tk)?;
    let (qkind, q) = match &result.q {
        ProcessNoise::Additive(q) => ("additive", q),
        ProcessNoise::Input(q) => ("torque", q),
    };
    let minima = dict_list(py, &result.result.minima, |m| {
        py_dict!(py, {
            "params" => m.x.iter().map(|t| t.exp()).collect::<Vec<_>>(),
            "objective" => m.f,
            "hits" => m.hits,
            "reason" => stop_name(&m.stop),
        })
    })?;
    py_dict!(py, {
        "params" => result.params.clone(),
        "log_params" => result.log_params.clone(),
        "names" => result.names.clone(),
        "noise" => qkind,
        "q" => mat(py, q),
        "r" => mat(py, &result.r),
        "initial_objective" => result.initial_objective,
        "objective" => result.objective,
        "evaluations" => result.result.evaluations,
        "reason" => stop_name(&result.result.stop),
        "history" => result.result.history.clone(),
        "interrupted" => interrupted,
        "minima" => minima,
    })
}

/// What every ALS result has, as a dict: its process noise `$q` under `$name` (q or
/// qv), then r, residual, singular_values and samples, fields of these names in all
/// three result types.
macro_rules! als_dict {
    ($py:expr, $name:literal => $q:expr, $res:expr) => {
        py_dict!($py, {
            $name => mat($py, &$q),
            "r" => mat($py, &$res.r),
            "residual" => $res.residual,
            "singular_values" => $res.singular_values.clone(),
            "samples" => $res.samples,
        })
    };
}

/// ALS (Odelson–Rajamani–Rawlings) from the innovations `e` (M, p) of a stationary filter
/// with gain `l` on the LTI model (a, c, g): diagonal Q_w, R (a nonnegative QP), or with
/// `psd=True` full symmetric Q_w ⪰ 0, R ⪰ 0 (accelerated projected gradient). Returns q_w,
/// r, residual, singular values of the ALS matrix, samples (and iterations, converged).
#[pyfunction]
#[pyo3(signature = (a, c, g, l, e, lags=Int::new(15), burn_in=Int::new(100), trace_penalty=0.0, psd=false))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn als_raw<'py>(
    py: Python<'py>, a: Arr<'py>, c: Arr<'py>, g: Arr<'py>, l: Arr<'py>, e: Arr<'py>,
    lags: Int<usize>, burn_in: Int<usize>, trace_penalty: f64, psd: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let lags = lags.get("lags")?;
    let burn_in = burn_in.get("burn_in")?;
    let dims = |x: &Arr<'_>, name| -> PyResult<Vec<usize>> { Ok(x.view(name)?.shape().to_vec()) };
    let (da, dc, dg, dl) = (
        dims(&a, "A")?,
        dims(&c, "C")?,
        dims(&g, "G")?,
        dims(&l, "L")?,
    );
    if da.len() != 2 || dc.len() != 2 || dg.len() != 2 || dl.len() != 2 {
        return Err(ShapeError("a, c, g, l must be matrices"));
    }
    let n = da[0];
    let p = dc[0];
    let sys = AlsSystem::new(
        matrix_from("A", &a, n, n)?,
        matrix_from("C", &c, p, n)?,
        matrix_from("G", &g, n, dg[1])?,
        matrix_from("L", &l, n, p)?,
    )
    .map_err(tk)?;
    let ev = rows("innovations", &e, p, false)?;
    let settings = AlsSettings {
        lags,
        burn_in,
        trace_penalty,
        ..Default::default()
    };
    if psd {
        let res = py
            .detach(|| tuner::als_psd_from_innovations(&sys, &ev, &settings))
            .map_err(tk)?;
        let out = als_dict!(py, "q" => res.q, res)?;
        out.set_item("iterations", res.iterations)?;
        out.set_item("converged", res.converged)?;
        return Ok(out);
    }
    let res = py
        .detach(|| als_diagonal_from_innovations(&sys, &ev, &settings))
        .map_err(tk)?;
    als_dict!(py, "q" => res.q, res)
}

/// The time-varying ALS on `robot` from u (M, N) and z (M, nz) sampled at `ts`: the
/// EKF with `guess` × the robot's default covariances and its default prior, linearised
/// along the log (`tuner::als_time_varying_robot`). Returns qv, r, residual,
/// singular_values, samples (`flexrobot.als(form="time-varying")` calls it).
#[pyfunction]
#[pyo3(name = "als_time_varying_raw", signature = (robot, scheme, ts, u, z, lags=Int::new(15), burn_in=Int::new(200), guess=10.0, trace_penalty=0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn als_time_varying<'py>(
    py: Python<'py>, robot: &PyRobot, scheme: &str, ts: f64, u: Arr<'py>, z: Arr<'py>,
    lags: Int<usize>, burn_in: Int<usize>, guess: f64, trace_penalty: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let lags = lags.get("lags")?;
    let burn_in = burn_in.get("burn_in")?;
    let r = &robot.robot;
    let (_, u, z) = log_of(r, &u, &z)?;
    let disc = flexrobot::Discretization::new(parse_scheme(scheme)?, ts, 1).map_err(robot_err)?;
    let settings = tuner::AlsTimeVaryingSettings {
        lags,
        burn_in,
        guess,
        trace_penalty,
        ..Default::default()
    };
    let res = py
        .detach(|| tuner::als_time_varying_robot(r, disc, &u, &z, &settings))
        .map_err(tk)?;
    als_dict!(py, "qv" => res.qv, res)
}

/// The steady-state Kalman gain L = P Cᵀ (C P Cᵀ + R)⁻¹ of the prediction Riccati equation.
#[pyfunction]
pub(crate) fn steady_state_gain<'py>(
    py: Python<'py>, a: Arr<'py>, c: Arr<'py>, q: Arr<'py>, r: Arr<'py>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let (da, dc) = (a.view("A")?.shape().to_vec(), c.view("C")?.shape().to_vec());
    if da.len() != 2 || dc.len() != 2 {
        return Err(ShapeError(format!(
            "A has shape {} and C {}: both must be matrices",
            fmt_shape(&da),
            fmt_shape(&dc)
        )));
    }
    let (n, p) = (da[0], dc[0]);
    let l = tuner::tuning::als::steady_state_gain(
        &matrix_from("A", &a, n, n)?,
        &matrix_from("C", &c, p, n)?,
        &matrix_from("Q", &q, n, n)?,
        &matrix_from("R", &r, p, p)?,
    )
    .map_err(tk)?;
    Ok(mat(py, &l))
}

/// min ½ xᵀ P x + qᵀ x subject to lo ≤ x ≤ hi (Clarabel): the convex core of the ALS fits.
#[pyfunction]
pub(crate) fn box_qp(p: Arr<'_>, q: Vec<f64>, lo: Vec<f64>, hi: Vec<f64>) -> PyResult<Vec<f64>> {
    let n = q.len();
    let p = matrix_from("P", &p, n, n)?;
    tuner::qp::solve_box_qp(&p, &q, &lo, &hi).map_err(tk)
}
