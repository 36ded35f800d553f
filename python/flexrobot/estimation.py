"""Estimators on robot models: the EKF of the paper's (3.3)–(3.5), the UKF, the RTS
smoother, bias states, and the posterior Cramér–Rao bound.

>>> import flexrobot
>>> data = flexrobot.simulate("sim1", seed=1)
>>> ekf = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
>>> est = ekf.run(data)
>>> bool(est.tool_error(data).mean() < 1e-3)   # mean tool error below 1 mm
True
"""

from __future__ import annotations

import dataclasses
from typing import Optional, Sequence

import numpy as np

from . import _core
from .data import DataSet
from .errors import DataError, ParameterError

__all__ = ["Filter", "Estimate", "Smoothed", "CramerRaoBound", "default_noise", "initial_state"]

#: MODEL.md's torque disturbances: arm side σ = 2 Nm, motor side σ = 5 Nm
ARM_TORQUE_STD = 2.0
MOTOR_TORQUE_STD = 5.0


def default_noise(robot: "_core.Robot", scheme: str = "euler", ts: float = 5e-4, substeps: int = 1):
    """Untuned covariances from MODEL.md's noise levels: (Qv, Q, R).

    Qv = diag(σ_arm², σ_motor²) per joint (the torque noise of (4.1)); Q the diagonal of
    B(x) Qv B(x)ᵀ at rest at the reference path's first corner (the additive stand-in of
    (3.3a)); R = diag(σ_encoder², σ_accelerometer²).
    """
    n = robot.n_joints
    p = robot.params()
    qv = np.diag([ARM_TORQUE_STD**2] * n + [MOTOR_TORQUE_STD**2] * n)
    n_acc = robot.n_measurement - n
    r = np.diag([p["encoder_noise_std"] ** 2] * n + [p["accelerometer"]["noise_std"] ** 2] * n_acc)
    model = _core.DiscreteModel(robot, scheme, ts, substeps)
    qa = _core.inverse_kinematics_xz(robot, [1.20, 1.05]) if robot.n_task == 2 else np.zeros(n)
    x, u = robot.static_equilibrium(qa)
    q = np.diag(np.maximum(np.diag(model.process_noise(x, u, qv)), 1e-18))
    return qv, q, r


def initial_state(robot: "_core.Robot", z0: Sequence[float]):
    """A prior mean from the first measurement: the static equilibrium whose motor angles
    are the measured ones (a fixed point on qa = qm + δ(qa))."""
    n = robot.n_joints
    qm = np.asarray(z0, dtype=float)[:n]
    qa = qm.copy()
    for _ in range(8):
        x, _ = robot.static_equilibrium(qa)
        qa = qm + (x[:n] - x[n : 2 * n])
    x, _ = robot.static_equilibrium(qa)
    return x


@dataclasses.dataclass(frozen=True)
class Estimate:
    """What a filter run returns, one row per sample (x̂_{k|k})."""

    x: np.ndarray
    p_diag: np.ndarray
    tool: np.ndarray
    tool_cov: np.ndarray
    innovation: np.ndarray
    nis: np.ndarray
    n_active: np.ndarray
    log_likelihood: np.ndarray
    nees: Optional[np.ndarray] = None
    p: Optional[np.ndarray] = None

    def tool_error(self, data: DataSet) -> np.ndarray:
        """‖p_true − p(q̂a)‖ per sample (m): the paper's figure of merit."""
        if data.p_true is None:
            raise DataError("the data set has no true tool position")
        return np.linalg.norm(data.p_true - self.tool, axis=1)

    def bias(self, n_joints: int) -> Optional[np.ndarray]:
        """The estimated accelerometer bias per sample (the states after 4N), if any."""
        return self.x[:, 4 * n_joints :] if self.x.shape[1] > 4 * n_joints else None


@dataclasses.dataclass(frozen=True)
class Smoothed:
    """What the RTS smoother returns, one row per sample (x̂_{k|M})."""

    x: np.ndarray
    p_diag: np.ndarray
    tool: np.ndarray

    def tool_error(self, data: DataSet) -> np.ndarray:
        """‖p_true − p(q̂a)‖ per sample (m)."""
        if data.p_true is None:
            raise DataError("the data set has no true tool position")
        return np.linalg.norm(data.p_true - self.tool, axis=1)


@dataclasses.dataclass(frozen=True)
class CramerRaoBound:
    """The posterior Cramér–Rao bound per sample."""

    p_diag: np.ndarray
    tool_cov: np.ndarray
    tool_rms: np.ndarray


class Filter:
    """An EKF or UKF on a robot (the nominal two-axis robot by default). The defaults are
    the paper's filter: EKF, forward Euler, additive Q.

    kind: "ekf" or "ukf"; scheme: "euler" or "rk4" with `substeps` per sample `ts`;
    noise: "additive" (the paper's constant Q of (3.3a)) or "torque" (the paper's (4.2):
    Q_k = B(x̂) Qv B(x̂)ᵀ for the EKF, the augmented UKF for the UKF); Q is the additive
    (4N, 4N) covariance, Qv the (2N, 2N) torque covariance, R the (N + n_a)² measurement
    covariance — MODEL.md's untuned values by default (:func:`default_noise`).
    bias=True adds random-walk accelerometer bias states (variance `bias_walk` per
    sample). joseph: the Joseph-form covariance update (EKF). alpha, beta, kappa: the
    UKF's sigma-point scaling (defaults 1, 2, 0).
    """

    def __init__(
        self,
        robot: Optional["_core.Robot"] = None,
        kind: str = "ekf",
        scheme: str = "euler",
        ts: float = 5e-4,
        substeps: int = 1,
        noise: str = "additive",
        Q=None,
        Qv=None,
        R=None,
        joseph: bool = True,
        bias: bool = False,
        bias_walk: float = 1e-10,
        alpha: float = 1.0,
        beta: float = 2.0,
        kappa: float = 0.0,
    ) -> None:
        self.robot = robot if robot is not None else _core.Robot.nominal()
        if noise == "additive" and Qv is not None:
            raise ParameterError("Qv (torque covariance) is for noise='torque'; with noise='additive' give Q")
        if noise == "torque" and Q is not None:
            raise ParameterError("Q (additive covariance) is for noise='additive'; with noise='torque' give Qv")
        qv0, q0, r0 = default_noise(self.robot, scheme, ts, substeps)
        self.Qv = np.asarray(Qv if Qv is not None else qv0, dtype=float)
        self.Q = np.asarray(Q if Q is not None else q0, dtype=float)
        self.R = np.asarray(R if R is not None else r0, dtype=float)
        self.settings = dict(kind=kind, scheme=scheme, ts=ts, substeps=substeps, noise=noise, joseph=joseph, bias=bias)
        cov = self.Q if noise == "additive" else self.Qv
        self._f = _core.Filter(
            self.robot, kind, scheme, ts, substeps, noise, cov, self.R, joseph,
            bias_walk if bias else None, alpha, beta, kappa,
        )

    def __repr__(self) -> str:
        return f"flexrobot.Filter({', '.join(f'{k}={v!r}' for k, v in self.settings.items())})"

    @property
    def n_state(self) -> int:
        """State length: 4N, plus the accelerometer axes with bias states."""
        return self._f.n_state

    def prior(self, data: DataSet, x0=None, P0=None):
        """The default prior: at rest at the first measurement, small P0."""
        n = self.robot.n_joints
        if len(data) == 0:
            raise DataError("the data set is empty")
        if x0 is None:
            # the first sample with all encoders measured (NaN marks a missing one)
            rows = np.flatnonzero(np.all(np.isfinite(data.z[:, :n]), axis=1))
            if rows.size == 0:
                raise DataError("no sample has all motor encoders measured: give x0")
            x0 = initial_state(self.robot, data.z[rows[0]])
            if self._f.bias:
                x0 = np.concatenate([x0, np.zeros(self.n_state - 4 * n)])
        if P0 is None:
            d = [1e-10] * (2 * n) + [1e-6] * (2 * n) + [0.1**2] * (self.n_state - 4 * n)
            P0 = np.diag(d)
        return np.asarray(x0, dtype=float), np.asarray(P0, dtype=float)

    def _check_ts(self, data: DataSet) -> None:
        ts = self.settings["ts"]
        if abs(data.ts - ts) > 1e-9 * ts:
            raise ParameterError(f"the data set is sampled at {data.ts} s but the filter's model at ts = {ts} s")

    def run(self, data: DataSet, x0=None, P0=None, store_covariance: bool = False) -> Estimate:
        """Filter a whole data set in one call into Rust (GIL released)."""
        self._check_ts(data)
        x0, P0 = self.prior(data, x0, P0)
        truth = None
        if data.x_true is not None:
            truth = data.x_true
            if self.n_state > truth.shape[1]:  # bias states: the truth is not in the data
                truth = None
        out = self._f.run(data.u, data.z, x0, P0, truth, store_covariance)
        return Estimate(**out)

    def smooth(self, data: DataSet, x0=None, P0=None) -> Smoothed:
        """The extended RTS smoother (EKF): x, p_diag, tool per sample."""
        self._check_ts(data)
        x0, P0 = self.prior(data, x0, P0)
        out = self._f.smooth(data.u, data.z, x0, P0)
        return Smoothed(x=out["x"], p_diag=out["p_diag"], tool=out["tool"])

    def crb(self, data: DataSet, P0=None) -> CramerRaoBound:
        """The posterior Cramér–Rao bound along the data set's true states (EKF, no
        bias states): p_diag, tool_cov, tool_rms (m) per sample."""
        if data.x_true is None:
            raise DataError("the bound needs the true state (a simulated data set)")
        self._check_ts(data)
        _, P0 = self.prior(data, data.x_true[0], P0)
        out = self._f.crb(data.x_true, data.u, P0)
        return CramerRaoBound(p_diag=out["p_diag"], tool_cov=out["tool_cov"], tool_rms=out["tool_rms"])

    def reset(self, x0, P0) -> None:
        """Start online filtering (then call :meth:`step` once per sample)."""
        self._f.reset(x0, P0)

    def step(self, z, u):
        """One sample online: returns (x̂_{k|k}, NIS)."""
        return self._f.step(z, u)
