"""Noise-covariance tuning: the paper's optimisation done properly, and tuning without
ground truth.

- :func:`tune`: minimise the tool error over the covariances — the paper's
  Q̃λ = blockdiag(λ1 I, λ2 I, λ3 I, λ4 I) Q̃, R̃λ = blockdiag(λ5 I, I) R̃ ("lambda"), a free
  diagonal ("diagonal"), torque σ's through B(x) ("torque") or a log-Cholesky Q
  ("log_cholesky") — by a bounded quasi-Newton SQP in log λ (Clarabel QPs,
  finite-difference gradients in parallel) from seeded multi-starts; the local minima
  found are reported. Ctrl-C stops it and returns the best so far.
- :func:`als`: autocovariance least squares from the innovations of a suboptimal
  fixed-gain filter — no ground truth needed.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Optional, Sequence

import numpy as np

from . import _core
from .data import DataSet
from .estimation import Filter, default_noise, initial_state

__all__ = ["tune", "TuneResult", "als", "AlsResult"]


@dataclasses.dataclass(frozen=True)
class TuneResult:
    """The tuned covariances and how they were found."""

    params: list
    names: list
    noise: str
    Q: np.ndarray
    R: np.ndarray
    objective: float
    initial_objective: float
    evaluations: int
    reason: str
    minima: list
    history: list
    interrupted: bool
    settings: dict

    @property
    def lambdas(self) -> list:
        """The tuned parameters (λ for the paper's parameterisation)."""
        return self.params

    def filter(self, robot=None, **overrides) -> Filter:
        """The filter with these covariances (the same kind, scheme and noise form)."""
        kw = {k: v for k, v in self.settings.items() if k in ("kind", "scheme", "ts")}
        kw.update(overrides)
        cov = {"Q": self.Q} if self.noise == "additive" else {"Qv": self.Q}
        return Filter(robot, noise=self.noise, R=self.R, **cov, **kw)


def _p0(n_state: int) -> np.ndarray:
    n = n_state // 4
    return np.diag([1e-10] * (2 * n) + [1e-6] * (2 * n))


def tune(
    datasets: Sequence[DataSet] | DataSet,
    kind: str = "ekf",
    scheme: str = "euler",
    noise: str = "additive",
    parameterisation: Optional[str] = None,
    metric: str = "norm2",
    budget: int = 600,
    n_samples: int = 24,
    n_starts: int = 3,
    seed: int = 0,
    robot=None,
    progress: Optional[Callable[[dict], None]] = None,
) -> TuneResult:
    """Tune the EKF's covariances on one or several data sets with a true tool position.

    The objective is the 2-norm (or "mean", "max") of ‖p_true − p(q̂a)‖ in mm, summed
    over the data sets. `parameterisation` defaults to "lambda" for additive noise and
    "torque" for noise="torque". `progress` is called with a dict (evaluations, best,
    phase) as the search goes; the result is deterministic for a seed.
    """
    if kind != "ekf":
        raise ValueError(f"tuning runs the EKF (kind='ekf'), got {kind!r}")
    if isinstance(datasets, DataSet):
        datasets = [datasets]
    robot = robot if robot is not None else _core.Robot.nominal()
    if parameterisation is None:
        parameterisation = "torque" if noise == "torque" else "lambda"
    if (parameterisation == "torque") != (noise == "torque"):
        raise ValueError(f"parameterisation {parameterisation!r} does not fit noise={noise!r}")
    ts = datasets[0].ts if datasets else 5e-4
    raw = []
    for d in datasets:
        if d.p_true is None:
            raise ValueError("tuning by the tool error needs p_true in every data set (use als() without it)")
        raw.append(dict(u=d.u, z=d.z, p_true=d.p_true, x0=initial_state(robot, d.z[0]), p0=_p0(robot.n_state)))
    out = _core.tune_raw(robot, raw, scheme, parameterisation, metric, ts, budget, n_samples, n_starts, seed, progress)
    settings = dict(kind=kind, scheme=scheme, ts=ts, noise=out["noise"], parameterisation=parameterisation, metric=metric, budget=budget, seed=seed)
    return TuneResult(
        params=out["params"], names=out["names"], noise=out["noise"], Q=out["q"], R=out["r"],
        objective=out["objective"], initial_objective=out["initial_objective"], evaluations=out["evaluations"],
        reason=out["reason"], minima=out["minima"], history=out["history"], interrupted=out["interrupted"], settings=settings,
    )


@dataclasses.dataclass(frozen=True)
class AlsResult:
    """Torque and measurement covariances estimated from innovations alone."""

    Qv: np.ndarray
    R: np.ndarray
    residual: float
    singular_values: list
    samples: int
    settings: dict

    def filter(self, robot=None, **overrides) -> Filter:
        """The EKF with B(x) noise using these covariances."""
        kw = dict(kind="ekf", scheme=self.settings["scheme"], ts=self.settings["ts"], noise="torque")
        kw.update(overrides)
        return Filter(robot, Qv=self.Qv, R=self.R, **kw)


def als(
    data: DataSet,
    scheme: str = "rk4",
    robot=None,
    lags: int = 15,
    burn_in: int = 200,
    guess: float = 10.0,
    trace_penalty: float = 0.0,
    form: str = "time-varying",
) -> AlsResult:
    """Diagonal ALS for the robot, without ground truth (Odelson–Rajamani–Rawlings).

    form="time-varying" (default): the EKF with deliberately wrong covariances
    (MODEL.md's × `guess`) runs over the data, and the lagged products of its innovations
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

    Raises NotIdentifiableError when the ALS matrix is rank deficient."""
    robot = robot if robot is not None else _core.Robot.nominal()
    if form == "time-varying":
        return _als_time_varying(data, scheme, robot, lags, burn_in, guess, trace_penalty)
    if form != "stationary":
        raise ValueError(f"form {form!r}: expected 'time-varying' or 'stationary'")
    model = _core.DiscreteModel(robot, scheme, data.ts, 1)
    qv0, _, r0 = default_noise(robot, scheme, data.ts, 1)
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
    return AlsResult(Qv=res["q"], R=r, residual=res["residual"], singular_values=res["singular_values"], samples=res["samples"], settings=dict(scheme=scheme, ts=data.ts, lags=lags))


def _als_time_varying(data: DataSet, scheme: str, robot, lags: int, burn_in: int, guess: float, trace_penalty: float) -> AlsResult:
    # in Rust (tuner::als_time_varying_robot): the guess and the prior are the robot's defaults
    out = _core._als_time_varying(robot, scheme, data.ts, data.u, data.z, lags, burn_in, guess, trace_penalty)
    return AlsResult(
        Qv=out["qv"], R=out["r"], residual=out["residual"], singular_values=out["singular_values"],
        samples=out["samples"], settings=dict(scheme=scheme, ts=data.ts, lags=lags, form="time-varying"),
    )
