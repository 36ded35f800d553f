"""Noise-covariance tuning: the paper's optimisation done properly, and tuning without
ground truth.

- :func:`tune`: minimise the tool error over the covariances — the paper's
  Q̃λ = blockdiag(λ1 I, λ2 I, λ3 I, λ4 I) Q̃, R̃λ = blockdiag(λ5 I, I) R̃ ("lambda"), a free
  diagonal ("diagonal"), torque σ's through B(x) ("torque") or a log-Cholesky Q
  ("log_cholesky") — by a bounded quasi-Newton SQP in log λ (Clarabel QPs,
  finite-difference gradients in parallel) from seeded multi-starts; the local minima
  found are reported. Ctrl-C stops it and returns the best so far.
- :func:`als`: autocovariance least squares from the innovations of a deliberately
  mistuned filter — no ground truth needed.

See :func:`tune` and :func:`als` for examples.
"""

from __future__ import annotations

import dataclasses
import json
import math
import numbers
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from .data import DataSet, _common_ts
from .errors import DataError, NotIdentifiableError, ParameterError
from .estimation import Filter, default_noise, initial_state

__all__ = ["tune", "TuneResult", "als", "AlsResult", "robot_of"]


@dataclasses.dataclass(frozen=True)
class TuneResult:
    """The tuned covariances and how they were found, as :func:`tune` returns them.

    Attributes
    ----------
    params : list of float
        The tuned multipliers θ of the initial guess (λ1…λ5 for the paper's
        parameterisation; 1 everywhere is the guess itself).
    names : list of str
        Their names: "λ1"…"λ5"; "σ²_a1", …, "σ²_m1", …, "λ5" for torque noise;
        "q1", …, "r1", … for a free diagonal; "log L00", "L10", … for log-Cholesky.
    noise : {"additive", "torque"}
        Whether `Q` is the additive process covariance or the torque covariance Qv.
    Q : ndarray, shape (4 * n_joints, 4 * n_joints) or (2 * n_joints, 2 * n_joints)
        The tuned Q (rad², (rad/s)²) with additive noise, or Qv (Nm²) with torque noise.
    R : ndarray, shape (n_joints + n_acc, n_joints + n_acc)
        The tuned measurement covariance (rad², (m/s²)²).
    objective : float
        The objective (mm, see :func:`tune`) at `params`.
    initial_objective : float
        The objective at θ = 1, the initial guess.
    evaluations : int
        Objective evaluations (filter runs over all the data sets) used.
    reason : str
        Why the search stopped: "GradientTolerance", "StepTolerance",
        "FunctionTolerance", "MaxIterations", "MaxEvaluations", "Cancelled",
        "LineSearchFailed" or "NoFiniteValue".
    minima : list of dict
        The distinct local minima found, best first: ``params`` (list of float),
        ``objective``, ``hits`` (starts that ended there) and ``reason``.
    history : list of float
        The best objective so far: after the global sampling, then after each
        iteration of the local search that found the optimum.
    interrupted : bool
        Whether Ctrl-C stopped the search (the result is then the best so far).
    settings : dict
        kind, scheme, ts, noise, parameterisation, metric, budget and seed.
    robot : Robot, optional
        The filter's model the covariances were tuned for; :meth:`filter` uses it.
    """

    params: list[float]
    names: list[str]
    noise: str
    Q: NDArray[np.float64]
    R: NDArray[np.float64]
    objective: float
    initial_objective: float
    evaluations: int
    reason: str
    minima: list[dict[str, Any]]
    history: list[float]
    interrupted: bool
    settings: dict[str, Any]
    robot: Optional[_core.Robot] = None

    @property
    def lambdas(self) -> list[float]:
        """The tuned parameters, :attr:`params` (the λ of the paper's parameterisation)."""
        return self.params

    def filter(self, robot: Optional[_core.Robot] = None, **overrides: Any) -> Filter:
        """The filter with these covariances: the same kind, scheme, ts and noise form.

        Parameters
        ----------
        robot : Robot, optional
            The filter's model; the robot tuned for (:attr:`robot`) if None, else the
            nominal two-axis robot.
        **overrides
            Further :class:`Filter` keyword arguments (e.g. ``substeps``), or ones that
            replace kind, scheme or ts.

        Returns
        -------
        Filter

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=4).slice(0, 800)
        >>> r = flexrobot.tune(data, budget=40, seed=3)
        >>> f = r.filter()
        >>> bool(f.run(data).tool_error(data).mean() < flexrobot.Filter().run(data).tool_error(data).mean())
        True
        """
        kw = {k: v for k, v in self.settings.items() if k in ("kind", "scheme", "ts")}
        kw.update(overrides)
        cov = {"Q": self.Q} if self.noise == "additive" else {"Qv": self.Q}
        return Filter(robot if robot is not None else self.robot, noise=self.noise, R=self.R, **cov, **kw)


def robot_of(datasets: Union[Sequence[DataSet], DataSet]) -> _core.Robot:
    """The embedded robot whose sizes a data set has: what :func:`tune` and :func:`als` use by default.

    With N the columns of ``u`` (joints) and n_z those of ``z`` (measurement rows):
    N = 2, n_z = 4 is the nominal two-axis robot of MODEL.md (:meth:`Robot.nominal`);
    N = 6 the six-axis robot of MODEL6.md (:meth:`Robot.six_axis`) with its IMU
    (n_z = 12: encoders, accelerometer, gyro) or, for n_z = 9, without its gyro
    (``Robot.six_axis().with_gyro(None)``).

    Parameters
    ----------
    datasets : DataSet or sequence of DataSet
        Logs of one robot: every one with the same N and n_z.

    Returns
    -------
    Robot

    Raises
    ------
    DataError
        If there is no data set.
    ParameterError
        If the data sets disagree in N or n_z, or no embedded robot has these sizes
        (then give the robot explicitly).

    Examples
    --------
    >>> import flexrobot
    >>> from flexrobot.tuning import robot_of
    >>> robot_of(flexrobot.simulate("sim1", seed=1).slice(0, 10)).n_joints
    2
    """
    if isinstance(datasets, DataSet):
        datasets = [datasets]
    if not datasets:
        raise DataError("no data sets to take the robot's sizes from")
    sizes = {(d.u.shape[1], d.z.shape[1]) for d in datasets}
    if len(sizes) > 1:
        raise ParameterError(f"the data sets are of different robots: (joints, measurement rows) {sorted(sizes)}")
    n, nz = sizes.pop()
    if (n, nz) == (2, 4):
        return _core.Robot.nominal()
    if n == 6 and nz in (9, 12):
        six = _core.Robot.six_axis()
        return six if nz == six.n_measurement else six.with_gyro(None)
    raise ParameterError(
        f"no embedded robot has {n} joints and {nz} measurement rows (u has {n} columns, z {nz}): "
        "pass robot= (the two-axis robot has 2 and 4, the six-axis 6 and 12, or 9 without its gyro)"
    )


def tune(
    datasets: Union[Sequence[DataSet], DataSet],
    kind: str = "ekf",
    scheme: str = "euler",
    noise: str = "additive",
    parameterisation: Optional[str] = None,
    metric: str = "norm2",
    budget: int = 600,
    n_samples: int = 24,
    n_starts: int = 3,
    seed: int = 0,
    robot: Optional[_core.Robot] = None,
    progress: Optional[Callable[[dict[str, Any]], None]] = None,
    initial: Optional[tuple[Optional[ArrayLike], Optional[ArrayLike]]] = None,
) -> TuneResult:
    """Tune the EKF's covariances on data sets with a true tool position (the paper's 3.2).

    The objective is a norm of the per-sample tool error e_k = ‖p_true,k − p(q̂a,k)‖ in
    mm (over every tool coordinate the robot reports: x and z for the two-axis robot,
    x, y, z for the six-axis one), summed over the data sets, as a function of
    multipliers θ of an initial guess (Q̃, R̃) — by default the one the Rust core builds
    from the robot's noise levels (:func:`default_noise`), else `initial` (θ = 1). It is
    minimised over 1e-4 ≤ θ ≤ 1e4, in log θ, by a bounded quasi-Newton SQP (Clarabel
    QPs, finite-difference gradients in parallel) from the best well-separated of
    `n_samples` Latin-hypercube samples, `n_starts` times.
    Each run starts from the default prior (:meth:`Filter.prior`). The result is
    deterministic for a seed; Ctrl-C stops the search and returns the best so far.

    Parameters
    ----------
    datasets : DataSet or sequence of DataSet
        The logs, each with ``p_true`` and sampled at the same ts.
    kind : {"ekf"}, default "ekf"
        The filter tuned; only the EKF.
    scheme : {"euler", "rk4"}, default "euler"
        Its discretisation.
    noise : {"additive", "torque"}, default "additive"
        Its process noise form (see :class:`Filter`).
    parameterisation : {"lambda", "diagonal", "log_cholesky", "torque"}, optional
        What θ scales: "lambda", the paper's Q̃λ = blockdiag(λ1 I, λ2 I, λ3 I, λ4 I) Q̃
        over the blocks (qa, qm, q̇a, q̇m) of N states each, and R̃λ = blockdiag(λ5 I_N,
        I) R̃: λ5 on the encoder rows, while the IMU rows (accelerometer and gyro) keep
        R̃ and fix the scale (Q and R scaled together leave the gain unchanged);
        "diagonal", every diagonal entry of Q and R;
        "log_cholesky", a full Q; these three need additive noise. "torque", one
        variance multiplier per torque input and λ5, needs ``noise="torque"``. Default:
        "torque" with torque noise, else "lambda".
    metric : {"norm2", "mean", "max"}, default "norm2"
        √(Σ_k e_k²) (the paper's 2-norm), the mean or the max of e_k.
    budget : int, default 600
        Maximum objective evaluations; must exceed `n_samples`.
    n_samples : int, default 24
        Global samples before the local searches.
    n_starts : int, default 3
        Local searches, from the best well-separated samples.
    seed : int, default 0
        Seed of the global sampling.
    robot : Robot, optional
        The filter's model; if None, the embedded robot of the data sets' sizes
        (:func:`robot_of`: the two-axis robot, or the six-axis one with or without its
        gyro).
    progress : callable, optional
        Called as the search goes with a dict: ``evaluations`` (int), ``best`` (the
        best objective so far, mm) and ``phase`` (str: "global search", or "local run 0,
        iteration 3"). If it raises, the exception is
        printed and the search stops with the best so far.
    initial : (array_like or None, array_like or None), optional
        The initial guess (Q̃, R̃) at θ = 1: Q̃ of shape (4 * n_joints, 4 * n_joints)
        (rad², (rad/s)²) with additive noise, Q̃v of shape (2 * n_joints, 2 * n_joints)
        (Nm²) with torque noise; R̃ of shape (n_joints + n_acc, n_joints + n_acc). None
        (or a None entry) takes :func:`default_noise`'s. The search box 1e-4 ≤ θ ≤ 1e4
        is around it.

    Returns
    -------
    TuneResult
        The tuned covariances, the objective before and after, and the search's record.

    Raises
    ------
    ParameterError
        If `kind` is not "ekf", `noise` is neither "additive" nor "torque" (as
        :class:`Filter` refuses it), `parameterisation` does not fit `noise`, a setting
        is unknown or out of range, or no embedded robot fits the data (give `robot`).
    DataError
        If there is no data set, one has no ``p_true``, or they differ in sample time.
    ShapeError
        If a data set or an `initial` covariance does not fit the robot's sizes.

    Examples
    --------
    >>> import flexrobot
    >>> data = flexrobot.simulate("sim1", seed=4).slice(0, 800)
    >>> seen = []
    >>> r = flexrobot.tune(data, budget=40, seed=3, progress=seen.append)
    >>> r.names, r.noise, r.Q.shape, r.R.shape
    (['λ1', 'λ2', 'λ3', 'λ4', 'λ5'], 'additive', (8, 8), (4, 4))
    >>> bool(r.objective < r.initial_objective)
    True
    >>> sorted(seen[0])
    ['best', 'evaluations', 'phase']
    """
    if kind != "ekf":
        raise ParameterError(f"tuning runs the EKF (kind='ekf'), got {kind!r}")
    if isinstance(datasets, DataSet):
        datasets = [datasets]
    if not datasets:
        raise DataError("no data sets to tune on")
    if not isinstance(noise, str) or noise not in ("additive", "torque"):
        # the Filter's refusal (python/src/filters.rs) word for word: TuneResult.filter makes one
        shown = json.dumps(noise, ensure_ascii=False) if isinstance(noise, str) else repr(noise)
        raise ParameterError(f'noise {shown}: expected "additive" or "torque"')
    robot = robot if robot is not None else robot_of(datasets)
    if parameterisation is None:
        parameterisation = "torque" if noise == "torque" else "lambda"
    if (parameterisation == "torque") != (noise == "torque"):
        raise ParameterError(f"parameterisation {parameterisation!r} does not fit noise={noise!r}")
    ts = _common_ts(datasets)
    raw = []
    for d in datasets:
        if d.p_true is None:
            raise DataError("tuning by the tool error needs p_true in every data set (use als() without it)")
        raw.append(dict(u=d.u, z=d.z, p_true=d.p_true))
    q_tilde, r_tilde = initial if initial is not None else (None, None)
    out = _core.tune_raw(
        robot, raw, scheme, parameterisation, metric, ts, budget, n_samples, n_starts, seed, progress,
        q_tilde, r_tilde,
    )
    settings = dict(kind=kind, scheme=scheme, ts=ts, noise=out["noise"], parameterisation=parameterisation, metric=metric, budget=budget, seed=seed)
    return TuneResult(
        params=out["params"], names=out["names"], noise=out["noise"], Q=out["q"], R=out["r"],
        objective=out["objective"], initial_objective=out["initial_objective"], evaluations=out["evaluations"],
        reason=out["reason"], minima=out["minima"], history=out["history"], interrupted=out["interrupted"], settings=settings,
        robot=robot,
    )


@dataclasses.dataclass(frozen=True)
class AlsResult:
    """Torque and measurement covariances estimated from innovations alone (:func:`als`).

    Attributes
    ----------
    Qv : ndarray, shape (2 * n_joints, 2 * n_joints)
        Diagonal torque covariance (Nm²), arm side first.
    R : ndarray, shape (n_joints + n_acc, n_joints + n_acc)
        Diagonal measurement covariance: encoders (rad²), accelerometer ((m/s²)²).
    residual : float
        The least-squares residual at the solution (scaled units).
    singular_values : list of float
        Singular values of the (scaled) ALS matrix, largest first: how well the data
        determine each direction of (diag Qv, diag R).
    samples : int
        Innovation samples used (after the burn-in).
    settings : dict
        scheme, ts and lags (and form for the time-varying ALS).
    robot : Robot, optional
        The model the covariances were estimated with; :meth:`filter` uses it.
    """

    Qv: NDArray[np.float64]
    R: NDArray[np.float64]
    residual: float
    singular_values: list[float]
    samples: int
    settings: dict[str, Any]
    robot: Optional[_core.Robot] = None

    def filter(self, robot: Optional[_core.Robot] = None, **overrides: Any) -> Filter:
        """The EKF with B(x) torque noise and these covariances, on the ALS's scheme and ts.

        Parameters
        ----------
        robot : Robot, optional
            The filter's model; the ALS's (:attr:`robot`) if None, else the nominal
            two-axis robot.
        **overrides
            Further :class:`Filter` keyword arguments, or ones that replace the
            defaults (kind="ekf", noise="torque", the ALS's scheme and ts).

        Returns
        -------
        Filter
        """
        kw = dict(kind="ekf", scheme=self.settings["scheme"], ts=self.settings["ts"], noise="torque")
        kw.update(overrides)
        return Filter(robot if robot is not None else self.robot, Qv=self.Qv, R=self.R, **kw)


def als(
    data: DataSet,
    scheme: str = "rk4",
    robot: Optional[_core.Robot] = None,
    lags: int = 15,
    burn_in: int = 200,
    guess: float = 10.0,
    trace_penalty: float = 0.0,
    form: str = "time-varying",
) -> AlsResult:
    """Estimate Qv and R from the innovations alone, without ground truth (ALS).

    The ALS of Odelson, Rajamani and Rawlings, extended to the robot's nonlinear model.

    form="time-varying" (default): the EKF with deliberately wrong covariances
    (:func:`default_noise`'s × `guess`) runs over the data, and the lagged products of its innovations
    e_{k+j} e_kᵀ are fitted to their expectations along the trajectory, which are linear
    in θ = (diag Qv, diag R). With ε_k = x_k − x̂_{k|k-1} and Ā_k = A_k (I − L_k C_k):
    P_{k+1} = Ā_k P_k Ā_kᵀ + G_k Qv G_kᵀ + A_k L_k R L_kᵀ A_kᵀ,
    E[e_k e_kᵀ] = C_k P_k C_kᵀ + R and, for j ≥ 1,
    E[e_{k+j} e_kᵀ] = C_{k+j} Ā_{k+j-1}⋯Ā_{k+1} (Ā_k P_k C_kᵀ − A_k L_k R), where
    A_k, G_k = ∂F/∂x, ∂F/∂w at x̂_{k|k}, C_k = ∂h/∂x at x̂_{k|k-1} and L_k the EKF's gain:
    the time-varying ALS, linearised along the trajectory. The least squares over all
    k ≥ burn_in and lags j < `lags` is solved on θ ≥ 0 (Clarabel).

    form="stationary": linearise the discrete model at the static pose of the first
    sample (A, C = H, G = B(x) of the torques), take the steady-state gain L of the wrong
    guess, run the nonlinear fixed-gain filter x̂⁺ = x̂ + L e, x̂_{k+1|k} = F(x̂⁺, u) for
    its innovations e, and solve the stationary ALS.

    Parameters
    ----------
    data : DataSet
        The log: only ``u`` and ``z`` are used.
    scheme : {"euler", "rk4"}, default "rk4"
        The discretisation of the filter and the linearisations.
    robot : Robot, optional
        The model; the embedded robot of the log's sizes (:func:`robot_of`) if None.
    lags : int, default 15
        Lags j = 0 … lags − 1 of the innovation autocovariances fitted.
    burn_in : int, default 200
        Samples left out at the start, while the filter forgets its prior.
    guess : float, default 10.0
        How wrong the filter's covariances are: :func:`default_noise`'s × `guess`,
        in (0, 1e12].
    trace_penalty : float, default 0.0
        Weight of a penalty on tr(Qv), to favour small torque noise where the data
        cannot tell.
    form : {"time-varying", "stationary"}, default "time-varying"
        Linearise along the trajectory, or once at the first sample's static pose.

    Returns
    -------
    AlsResult
        Qv and R, the fit's residual and the ALS matrix's singular values.

    Raises
    ------
    ParameterError
        If `form` is unknown or `lags` < 1 (time-varying form).
    DataError
        If `data` is not one DataSet (a list of them, say), the log is empty, or not
        longer than ``burn_in + lags`` samples (time-varying form).
    NotIdentifiableError
        If the ALS matrix is rank deficient: the data do not determine every variance.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> data = flexrobot.simulate("sim1", seed=6)    # simulated, but the truth is not used
    >>> a = flexrobot.als(data)
    >>> np.sqrt(np.diag(a.R))[2:].round(2).tolist()  # accelerometer σ (m/s²), true 0.05
    [0.05, 0.05]
    >>> np.sqrt(np.diag(a.Qv))[2:].round().tolist()  # motor-side torque σ (Nm), true 5
    [4.0, 4.0]
    """
    if not isinstance(data, DataSet):
        what = (f"a {type(data).__name__} of {len(data)}" if isinstance(data, (list, tuple))
                else type(data).__name__)
        raise DataError(f"als takes one DataSet, got {what}: run it on each log (als(data[0]))")
    if len(data) == 0:
        raise DataError("the data set is empty")
    if not (isinstance(guess, numbers.Real) and math.isfinite(guess) and 0 < guess <= 1e12):
        # far beyond any covariance error; 1.8e308 overflowed the gain's Q into inf
        raise ParameterError(f"guess must be a number in (0, 1e12], got {guess!r}")
    robot = robot if robot is not None else robot_of(data)
    if form == "time-varying":
        return _als_time_varying(data, scheme, robot, lags, burn_in, guess, trace_penalty)
    if form != "stationary":
        raise ParameterError(f"form {form!r}: expected 'time-varying' or 'stationary'")
    model = _core.DiscreteModel(robot, scheme, data.ts, 1)
    qv0, _, r0 = default_noise(robot, data.ts)
    x = initial_state(robot, data.z[0])
    n = robot.n_joints
    x_eq, u_eq = robot.static_equilibrium(x[:n])
    _, a, g = model.step_jacobians(x_eq, u_eq)
    _, c = robot.measurement_jacobian(x_eq, u_eq)
    l = _core.steady_state_gain(a, c, g @ (guess * qv0) @ g.T + 1e-18 * np.eye(a.shape[0]), guess * r0)
    e = np.empty_like(data.z)
    # the nonlinear filter with the fixed gain, one sample at a time
    for k in range(len(data)):
        e[k] = data.z[k] - robot.measurement(x, data.u[k])
        x = model.step(x + l @ e[k], data.u[k])
    # scale rows so the encoder and accelerometer innovations are of one size
    s = np.sqrt(np.diag(r0))
    res = _core.als_raw(a, c / s[:, None], g, l * s[None, :], e / s[None, :], lags, burn_in, trace_penalty)
    r = np.diag(np.diag(res["r"]) * s**2)
    return AlsResult(Qv=res["q"], R=r, residual=res["residual"], singular_values=res["singular_values"], samples=res["samples"], settings=dict(scheme=scheme, ts=data.ts, lags=lags), robot=robot)


def _als_time_varying(
    data: DataSet, scheme: str, robot: _core.Robot, lags: int, burn_in: int, guess: float, trace_penalty: float
) -> AlsResult:
    # in Rust (tuner::als_time_varying_robot): the guess and the prior are the robot's defaults
    out = _core.als_time_varying_raw(robot, scheme, data.ts, data.u, data.z, lags, burn_in, guess, trace_penalty)
    return AlsResult(
        Qv=out["qv"], R=out["r"], residual=out["residual"], singular_values=out["singular_values"],
        samples=out["samples"], settings=dict(scheme=scheme, ts=data.ts, lags=lags, form="time-varying"), robot=robot,
    )
