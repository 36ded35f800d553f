"""Estimators on robot models: the EKF of the paper's (3.3)–(3.5), the UKF, the RTS
smoother, bias states, and the posterior Cramér–Rao bound.

Sizes: ``n_samples`` samples of a data set, ``n_joints`` joints, ``n_acc`` IMU rows of
the measurement (the accelerometer's axes, then the gyro's where the robot has one, as
the six-axis robot does), ``n_task`` tool coordinates; the state is
x = (qa, qm, qa_dot, qm_dot) (rad, rad/s) of length ``4 * n_joints``, followed by
``n_acc`` bias states (m/s² for accelerometer rows, rad/s for gyro rows) when the filter
has them (``n_state`` in general).

Examples
--------
>>> import flexrobot
>>> data = flexrobot.simulate("sim1", seed=1)
>>> ekf = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
>>> est = ekf.run(data)
>>> est.x.shape                                  # (n_samples, 4 * n_joints)
(4462, 8)
>>> bool(est.tool_error(data).mean() < 1e-3)     # mean tool error below 1 mm
True
"""

from __future__ import annotations

import collections.abc
import math
from typing import Any, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import _core
from ._estimates import CramerRaoBound, Estimate, Smoothed
from .data import _TS_RTOL, DataSet, _names
from .errors import DataError, ParameterError, ShapeError

__all__ = ["Filter", "Estimate", "Smoothed", "CramerRaoBound", "default_noise", "initial_state"]

def default_noise(
    robot: _core.Robot, ts: float = 5e-4
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Untuned covariances from the scenarios' noise levels: ``(Qv, Q, R)``.

    Defined once, in Rust (``flexrobot::estimation::DefaultNoise``), and used by the
    untuned filters, as the tuner's starting point (λ = 1) and by ALS alike.
    ``Qv = diag(σ_arm², …, σ_motor², …)`` is the torque noise w = (va, vm) of (4.1), with
    σ_arm = 2 Nm and σ_motor = 5 Nm. ``Q`` is the diagonal of B Qv Bᵀ, B = ∂F/∂w of one
    RK4 step of `ts` at rest at the reference path's first corner, (1.20, 1.05) m (q = 0
    for a robot without a task plane) — the additive stand-in of (3.3a), floored at
    1e-18; it is the one-sample covariance of the torque noise's effect, the same
    whatever scheme the filter uses. ``R = diag(σ_encoder², …, σ_accelerometer², …)``
    with the robot's own sensor noise levels.

    Parameters
    ----------
    robot : Robot
        The robot model whose sizes and sensor noise levels are used.
    ts : float, default 5e-4
        Sample time (s).

    Returns
    -------
    Qv : ndarray, shape (2 * n_joints, 2 * n_joints)
        Torque covariance (Nm²), arm side first.
    Q : ndarray, shape (4 * n_joints, 4 * n_joints)
        Diagonal additive process covariance per sample (rad², (rad/s)²).
    R : ndarray, shape (n_joints + n_acc, n_joints + n_acc)
        Measurement covariance: encoders (rad²), then the IMU rows ((m/s²)², then (rad/s)² for a gyro).

    Raises
    ------
    ParameterError
        If `ts` is invalid.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> Qv, Q, R = flexrobot.default_noise(flexrobot.Robot.nominal())
    >>> Qv.shape, Q.shape, R.shape
    ((4, 4), (8, 8), (4, 4))
    >>> np.sqrt(np.diag(Qv)).tolist()
    [2.0, 2.0, 5.0, 5.0]
    >>> np.sqrt(np.diag(R)).round(6).tolist()
    [1e-06, 1e-06, 0.05, 0.05]
    """
    return _core.default_noise(robot, ts)


def initial_state(robot: _core.Robot, z0: ArrayLike) -> NDArray[np.float64]:
    """A prior mean from one measurement: the robot at rest with the measured motor angles.

    The arm angles solve the fixed point qa = qm + δ(qa), where δ(qa) = qa − qm is the
    spring deflection that holds gravity at rest (k1 δ + k3 δ³ = −G(qa)); eight
    iterations from qa = qm. Velocities are zero. Only the encoder part of `z0` is used:
    at rest the torque that holds the arm is G(qa), which the model knows, so the applied
    torque is not needed.

    Parameters
    ----------
    robot : Robot
        The robot model.
    z0 : array_like, shape (n_joints + n_acc,)
        One measurement z = (qm, a_s); its first ``n_joints`` entries, the motor angles
        (rad), must be finite.

    Returns
    -------
    x0 : ndarray, shape (4 * n_joints,)
        The state (qa, qm, 0, 0) at rest.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> robot = flexrobot.Robot.nominal()
    >>> x, u = robot.static_equilibrium([0.3, -0.2])
    >>> x0 = flexrobot.initial_state(robot, robot.measurement(x, u))
    >>> bool(np.allclose(x0, x, rtol=0, atol=1e-12))
    True
    """
    return _core.initial_state(robot, z0)


def _divergence_pair(divergence: object, name: str = "divergence") -> Optional[tuple[float, int]]:
    """`divergence` as (NIS threshold, samples), or None; a ParameterError naming it otherwise.

    Any pair will do: a tuple, a list, an array of two (whose samples are then a float).
    """
    if divergence is None:
        return None
    if isinstance(divergence, np.ndarray):
        pair = divergence.ndim == 1
    else:
        pair = isinstance(divergence, collections.abc.Sequence) and not isinstance(divergence, (str, bytes))
    if not pair or len(divergence) != 2:  # type: ignore[arg-type]
        raise ParameterError(f"{name} is None or a pair (NIS threshold, samples), got {divergence!r}")
    threshold, samples = divergence  # type: ignore[misc]
    try:
        threshold = float(threshold)
    except (TypeError, ValueError):
        raise ParameterError(f"{name}'s NIS threshold is a number, got {threshold!r}") from None
    return threshold, _count(samples, f"{name}'s samples")


def _count(v: object, name: str) -> int:
    """`v` as a whole number: an int, a NumPy integer or an integral float (100.0); a
    ParameterError naming it otherwise."""
    if isinstance(v, (float, np.floating)) and math.isfinite(v) and float(v).is_integer():
        return int(v)
    if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
        raise ParameterError(f"{name} is a whole number, got {v!r}")
    return int(v)


class Filter:
    """An EKF or UKF on a robot model, for whole logs and for online use.

    The defaults are the paper's filter: EKF, forward Euler, constant additive Q, on the
    nominal two-axis robot at Ts = 0.5 ms, with the untuned covariances of
    :func:`default_noise`. Each sample k runs the measurement update with z_k, then the
    time update with u_k through the discrete model, x̂_{k+1|k} = F(x̂_{k|k}, u_k) (for
    the EKF with P_{k+1|k} = A_k P_{k|k} A_kᵀ + Q_k, A_k = ∂F/∂x).

    Parameters
    ----------
    robot : Robot, optional
        The filter's model; the nominal two-axis robot (:meth:`Robot.nominal`) if None.
    kind : {"ekf", "ukf"}, default "ekf"
        Extended (linearised) or unscented Kalman filter.
    scheme : {"euler", "rk4"}, default "euler"
        Discretisation of the continuous model (3.2).
    ts : float, default 5e-4
        Sample time (s); a data set must be sampled at the same ts.
    substeps : int, default 1
        Integration steps of `scheme` per sample.
    noise : {"additive", "torque"}, default "additive"
        "additive": the constant process covariance `Q` of (3.3a). "torque": torque
        disturbances w = (va, vm) with covariance `Qv` entering through the dynamics,
        Q_k = B(x̂) Qv B(x̂)ᵀ as in (4.2) for the EKF, the augmented-state UKF for the UKF.
    Q : array_like, shape (4 * n_joints, 4 * n_joints), optional
        Additive process covariance per sample (rad², (rad/s)²); only with
        ``noise="additive"``. Default: :func:`default_noise`'s Q.
    Qv : array_like, shape (2 * n_joints, 2 * n_joints), optional
        Torque covariance (Nm²), arm side first; only with ``noise="torque"``.
        Default: :func:`default_noise`'s Qv.
    R : array_like, shape (n_joints + n_acc, n_joints + n_acc), optional
        Measurement covariance: encoders (rad²), then the IMU rows ((m/s²)², then (rad/s)² for a gyro).
        Default: :func:`default_noise`'s R.
    joseph : bool, default True
        Use the Joseph form of the EKF's covariance update (numerically symmetric).
    bias : bool, default False
        Add one random-walk bias state per IMU row: accelerometer axes (m/s²), then gyro
        axes (rad/s).
    bias_walk : float, default 1e-10
        Variance ((m/s²)²) of the accelerometer biases' random walk per sample; used with
        ``bias=True``.
    gyro_bias_walk : float, optional
        Variance ((rad/s)²) of the gyro biases' random walk per sample; `bias_walk` if
        None. Used with ``bias=True`` on a robot with a gyro.
    alpha, beta, kappa : float, default 1.0, 2.0, 0.0
        The UKF's sigma-point spread, prior-distribution and secondary scaling.
    estimate : str or sequence of str, optional
        Joint parameters to estimate online, as random-walk states after the robot's
        4N (the joint state and parameter EKF/UKF): ``"fv"`` (every joint's) or
        ``"fv[0]"`` (one joint's) of k1, k3, d, fv, fc, jm; one name, or a list, tuple
        or array of them. The filter's model follows the estimate, with exact
        derivatives through the integration, so slowly drifting parameters (friction
        as the gearbox warms, a stiffness) are tracked. Read them
        with :meth:`parameter_estimates`. The states are the parameters' logarithms
        ln θ, so they stay positive and their spreads are relative.
    parameter_walk : float, default 0.05
        The random walk of each estimated parameter: the standard deviation of ln θ per
        √s (0.05: about 5 % of the value in one second). Larger tracks faster and
        noisier.
    parameter_prior : float, default 0.2
        The prior standard deviation of each ln θ (about 20 % of the robot's value).
    divergence : pair (float, int) or None, default (1e4, 100)
        The monitor of :meth:`step`: this many consecutive samples with a NIS per
        measured row above the threshold are a divergence (a consistent filter's is
        about 1; sim2's model errors reach a few hundred). None: only a failed step.
        Any pair will do (a tuple, list or array), its samples a whole number (100 or
        100.0).
    on_divergence : {"raise", "inflate", "reinitialize"}, default "raise"
        What :meth:`step` does on a divergence (a detected run, or a failed step): raise
        :class:`DivergenceError` naming the sample (then :meth:`reset`); multiply P by
        `inflation`; or re-initialise from that sample's measurement (the default
        prior's rule, rates ± 1 rad/s). Recoveries are listed in :attr:`recoveries`.
    inflation : float, default 100
        The factor on P of ``on_divergence="inflate"`` (> 1).

    Attributes
    ----------
    robot : Robot
        The filter's model.
    Q : ndarray, shape (4 * n_joints, 4 * n_joints)
        The additive process covariance (the default one with ``noise="torque"``).
    Qv : ndarray, shape (2 * n_joints, 2 * n_joints)
        The torque covariance (the default one with ``noise="additive"``).
    R : ndarray, shape (n_joints + n_acc, n_joints + n_acc)
        The measurement covariance.
    settings : dict
        kind, scheme, ts, substeps, noise, joseph and bias, as given (and the estimated
        parameters when there are any).

    Raises
    ------
    ParameterError
        If a setting is unknown or out of range, `Qv` is given with additive noise or
        `Q` with torque noise, a covariance is not symmetric positive (semi-)definite,
        or an estimated parameter is unknown or not a joint quantity.
    ShapeError
        If a covariance has the wrong shape.

    Examples
    --------
    >>> import flexrobot
    >>> f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    >>> f
    flexrobot.Filter(kind='ekf', scheme='rk4', ts=0.0005, substeps=1, noise='torque', joseph=True, bias=False)
    >>> f.n_state, flexrobot.Filter(bias=True).n_state
    (8, 10)
    """

    def __init__(
        self,
        robot: Optional[_core.Robot] = None,
        kind: str = "ekf",
        scheme: str = "euler",
        ts: float = 5e-4,
        substeps: int = 1,
        noise: str = "additive",
        Q: Optional[ArrayLike] = None,
        Qv: Optional[ArrayLike] = None,
        R: Optional[ArrayLike] = None,
        joseph: bool = True,
        bias: bool = False,
        bias_walk: float = 1e-10,
        gyro_bias_walk: Optional[float] = None,
        alpha: float = 1.0,
        beta: float = 2.0,
        kappa: float = 0.0,
        estimate: Optional[Union[str, Sequence[str]]] = None,
        parameter_walk: float = 0.05,
        parameter_prior: float = 0.2,
        divergence: Optional[Sequence[float]] = (1e4, 100),
        on_divergence: str = "raise",
        inflation: float = 100.0,
    ) -> None:
        self.robot = robot if robot is not None else _core.Robot.nominal()
        if noise == "additive" and Qv is not None:
            raise ParameterError("Qv (torque covariance) is for noise='torque'; with noise='additive' give Q")
        if noise == "torque" and Q is not None:
            raise ParameterError("Q (additive covariance) is for noise='additive'; with noise='torque' give Qv")
        qv0, q0, r0 = default_noise(self.robot, ts)
        Qv = Qv if Qv is not None else qv0
        Q = Q if Q is not None else q0
        R = R if R is not None else r0
        self.settings = dict(kind=kind, scheme=scheme, ts=ts, substeps=substeps, noise=noise, joseph=joseph, bias=bias)
        estimate = None if estimate is None else _names(estimate, "estimate", "['fv[0]']")
        divergence = _divergence_pair(divergence)
        try:
            inflation = float(inflation)
        except (TypeError, ValueError):
            raise ParameterError(f"inflation is a number (> 1), got {inflation!r}") from None
        # the core checks the covariances (shape, real and finite values, a covariance)
        # before they are kept as arrays here
        self._f = _core.Filter(
            self.robot, kind, scheme, ts, substeps, noise, Q if noise == "additive" else Qv, R, joseph,
            bias_walk if bias else None, gyro_bias_walk if bias else None, alpha, beta, kappa,
            estimate, parameter_walk, parameter_prior,
            None if divergence is None else divergence[0],
            100 if divergence is None else divergence[1], str(on_divergence), inflation,
        )
        self.Qv, self.Q, self.R = (np.asarray(a, dtype=float) for a in (Qv, Q, R))
        if estimate is not None:
            self.settings["estimate"] = self._f.parameters

    def __repr__(self) -> str:
        return f"flexrobot.Filter({', '.join(f'{k}={v!r}' for k, v in self.settings.items())})"

    @property
    def n_state(self) -> int:
        """State length: ``4 * n_joints``, plus the estimated parameters, plus ``n_acc`` with bias states."""
        return self._f.n_state

    @property
    def parameters(self) -> list[str]:
        """The parameters estimated online ("fv[0]", …), in the order of their states."""
        return self._f.parameters

    def parameter_estimates(self, est: Estimate) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """Each estimated parameter's track through a run: its estimate and standard deviation per sample.

        Parameters
        ----------
        est : Estimate
            A run of this filter.

        Returns
        -------
        dict
            Name ("fv[0]") → (value, std), each of shape (n_samples,), in the
            parameter's unit (Nm s/rad for fv): θ̂ = exp of its state, and θ̂ times the
            state's standard deviation.

        Raises
        ------
        ShapeError
            If `est` is not a run of a filter with this state length.

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> f = flexrobot.Filter(scheme="rk4", noise="torque", estimate=["fv[0]"])
        >>> fv, sd = f.parameter_estimates(f.run(data))["fv[0]"]
        >>> fv.shape, bool(abs(fv[-1] / 150.0 - 1) < 0.1)   # sim1's true fv of joint 1
        ((4462,), True)
        """
        if est.x.shape[1] != self.n_state:
            raise ShapeError(f"the estimate has {est.x.shape[1]} states but this filter {self.n_state}")
        n = 4 * self.robot.n_joints
        # the states are ln θ: θ̂ = exp(φ̂), and σ_θ ≈ θ̂ σ_φ to first order
        return {
            name: (np.exp(est.x[:, n + i]), np.exp(est.x[:, n + i]) * np.sqrt(np.maximum(est.p_diag[:, n + i], 0.0)))
            for i, name in enumerate(self.parameters)
        }

    def prior(
        self, data: DataSet, x0: Optional[ArrayLike] = None, P0: Optional[ArrayLike] = None
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The prior (x̂_{0|−1}, P_{0|−1}) a run starts from, filling in what is not given.

        By default the robot is at rest at the first sample whose motor encoders are all
        measured (:func:`initial_state`), any estimated parameters at the robot's values
        (their states ln θ), with zero bias; P0 is diagonal with variances 1e-10 rad² on
        the angles, 1e-6 (rad/s)² on the velocities, parameter_prior² on the ln θ,
        0.01 (m/s²)² on any accelerometer bias states and 1e-4 (rad/s)² on any gyro bias
        states.

        Parameters
        ----------
        data : DataSet
            The log to be filtered.
        x0 : array_like, shape (n_state,), optional
            Prior mean; the default above if None.
        P0 : array_like, shape (n_state, n_state), optional
            Prior covariance; the default above if None.

        Returns
        -------
        x0 : ndarray, shape (n_state,)
        P0 : ndarray, shape (n_state, n_state)

        Raises
        ------
        DataError
            If `data` is empty, or `x0` is not given and no sample has every encoder.
        ShapeError, DTypeError, NonFiniteError, ParameterError
            If `x0` or `P0` has the wrong shape or bad values, `P0` is not a covariance,
            or either is beyond what the robot can be (as :meth:`reset` refuses them).

        Examples
        --------
        >>> import numpy as np
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> x0, P0 = flexrobot.Filter().prior(data)
        >>> x0.shape, P0.shape
        ((8,), (8, 8))
        >>> bool(np.abs(x0 - data.x_true[0]).max() < 1e-4)   # rad, within encoder noise
        True
        """
        if len(data) == 0:
            raise DataError("the data set is empty")
        if x0 is None:
            x0, P0_default = self._f.default_prior(data.z)
        else:
            P0_default = self._f.default_prior_covariance()
        # checked as run and reset check it
        return self._f.checked_prior(x0, P0 if P0 is not None else P0_default)

    def _check_ts(self, data: DataSet) -> None:
        if not isinstance(data, DataSet):
            raise DataError(
                f"data is a flexrobot.DataSet, got {type(data).__name__} "
                "(make one with flexrobot.DataSet(u=..., z=..., ts=...))"
            )
        ts = self.settings["ts"]
        if abs(data.ts - ts) > _TS_RTOL * ts:
            raise ParameterError(f"the data set is sampled at {data.ts} s but the filter's model at ts = {ts} s")

    def _robot_truth(self, data: DataSet, full: bool = False) -> Optional[NDArray[np.float64]]:
        """`data.x_true`, checked to be of this filter's robot (4 N columns or, with `full`,
        the filter's whole state), or None."""
        if data.x_true is None:
            return None
        nx = 4 * self.robot.n_joints
        if data.x_true.shape[1] != nx and not (full and data.x_true.shape[1] == self.n_state):
            raise ShapeError(
                f"data.x_true has {data.x_true.shape[1]} columns, but this filter's robot of "
                f"{self.robot.n_joints} joints has a state of {nx}"
            )
        return data.x_true

    def run(
        self,
        data: DataSet,
        x0: Optional[ArrayLike] = None,
        P0: Optional[ArrayLike] = None,
        store_covariance: bool = False,
        parallel: bool = True,
        divergence: Optional[Sequence[float]] = None,
    ) -> Estimate:
        """Filter a whole log in one call into Rust (the GIL is released meanwhile).

        Missing measurements (NaN in ``data.z``) are skipped in the update of their
        sample, so multi-rate sensors need no special treatment.

        Parameters
        ----------
        data : DataSet
            The log, sampled at this filter's ts. If it has ``x_true`` (and the filter
            has no parameter or bias states) the NEES against it is computed too.
        x0 : array_like, shape (n_state,), optional
            Prior mean; see :meth:`prior` for the default.
        P0 : array_like, shape (n_state, n_state), optional
            Prior covariance, positive semi-definite; see :meth:`prior` for the default.
            The UKF's sigma points and the NEES against a true state need it positive
            definite (a singular P0, such as zero, is a DivergenceError there).
        store_covariance : bool, default False
            Also return the full P_{k|k} per sample (``Estimate.p``).
        parallel : bool, default True
            A UKF on a robot of 16 states or more (the six-axis robot) evaluates its
            sigma points on two threads of the Rust pool (``RAYON_NUM_THREADS`` sizes
            it); the estimates are the same to the bit. False keeps the run on the
            calling thread, e.g. to time it with ``time.thread_time``. Other filters
            always run on the calling thread.
        divergence : pair (float, int), optional
            Stop with :class:`DivergenceError` where the NIS per measured row has been
            above the threshold for that many samples, e.g. ``(1e4, 100)`` (any pair, as
            the filter's `divergence`); by default only a non-finite state stops a run
            (an overconfident filter can still track).

        Returns
        -------
        Estimate
            x̂_{k|k}, its covariance diagonal, the tool position and its covariance,
            innovations, NIS, log-likelihood and (with the truth) NEES per sample.

        Raises
        ------
        ParameterError
            If `data` is sampled at another ts, or `P0` is not positive semi-definite.
        ShapeError, NonFiniteError
            If an array in `data`, `x0` or `P0` has the wrong shape or bad values.
        DataError
            If `data` is empty or gives no prior (see :meth:`prior`).
        DivergenceError
            If the filter diverges (or, with `divergence`, its innovations stay
            inconsistent); the message names the sample.

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> est = flexrobot.Filter(scheme="rk4", noise="torque").run(data)
        >>> est.tool.shape, est.nees.shape
        ((4462, 2), (4462,))
        """
        self._check_ts(data)
        x0, P0 = self.prior(data, x0, P0)
        truth = self._robot_truth(data, full=True)
        if truth is not None and self.n_state > truth.shape[1]:  # parameter or bias states: not in the truth
            truth = None
        nis, samples = _divergence_pair(divergence) or (None, 100)
        out = self._f.run(data.u, data.z, x0, P0, truth, store_covariance, parallel,
                          nis, samples)
        return Estimate(**out)

    def smooth(self, data: DataSet, x0: Optional[ArrayLike] = None, P0: Optional[ArrayLike] = None) -> Smoothed:
        """The extended Rauch–Tung–Striebel smoother over a whole log (EKF only).

        A forward EKF run followed by the backward pass
        x̂_{k|M} = x̂_{k|k} + G_k (x̂_{k+1|M} − x̂_{k+1|k}) with the smoother gain
        G_k = P_{k|k} A_kᵀ P_{k+1|k}⁻¹, and P_{k|M} = P_{k|k} + G_k (P_{k+1|M} − P_{k+1|k}) G_kᵀ.

        Parameters
        ----------
        data : DataSet
            The log, sampled at this filter's ts.
        x0 : array_like, shape (n_state,), optional
            Prior mean; see :meth:`prior` for the default.
        P0 : array_like, shape (n_state, n_state), optional
            Prior covariance; see :meth:`prior` for the default. The backward pass needs
            every predicted covariance P_{k+1|k} positive definite (a ParameterError
            names the state where one is not).

        Returns
        -------
        Smoothed
            x̂_{k|M}, the diagonal of P_{k|M} and the tool position per sample.

        Raises
        ------
        ParameterError
            If the filter is not an EKF, or `data` is sampled at another ts.
        DivergenceError
            If the forward pass diverges.

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> f = flexrobot.Filter(scheme="rk4", noise="torque")
        >>> sm = f.smooth(data)
        >>> sm.tool.shape
        (4462, 2)
        >>> bool(sm.tool_error(data).mean() < f.run(data).tool_error(data).mean())
        True
        """
        self._check_ts(data)
        x0, P0 = self.prior(data, x0, P0)
        out = self._f.smooth(data.u, data.z, x0, P0)
        return Smoothed(x=out["x"], p_diag=out["p_diag"], tool=out["tool"])

    def crb(self, data: DataSet, P0: Optional[ArrayLike] = None) -> CramerRaoBound:
        """The posterior Cramér–Rao bound along the data set's true states (EKF only).

        The bound uses this filter's robot and noise models, so with the true robot and
        the true noise levels it is the floor no estimator can beat on this log.

        Parameters
        ----------
        data : DataSet
            A simulated log with ``x_true`` of shape (n_samples, 4 * n_joints).
        P0 : array_like, shape (n_state, n_state), optional
            Prior covariance; see :meth:`prior` for the default.

        Returns
        -------
        CramerRaoBound
            The state bound's diagonal, the tool position bound and its RMS (m), the
            tool orientation bound and its RMS (rad).

        Raises
        ------
        DataError
            If `data` has no true state, or no samples.
        ParameterError
            If the filter is not an EKF, or `data` is sampled at another ts.
        ShapeError
            If the filter has parameter or bias states (the true state has none).

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> b = flexrobot.Filter(scheme="rk4", noise="torque").crb(data)
        >>> b.tool_rms.shape, b.tool_cov.shape, b.orientation_cov.shape
        ((4462,), (4462, 2, 2), (4462, 3, 3))
        >>> bool(b.tool_rms.mean() < 1e-4)   # below 0.1 mm
        True
        """
        self._check_ts(data)
        truth = self._robot_truth(data)
        if truth is None:
            raise DataError("the bound needs the true state (a simulated data set)")
        if len(data) == 0:
            raise DataError("the data set is empty")
        if self.n_state != truth.shape[1]:
            raise ShapeError(
                f"the bound is on the robot's {truth.shape[1]} states, but this filter has "
                f"{self.n_state - truth.shape[1]} parameter or bias states more (the true state has none): "
                "make the filter without bias= and estimate="
            )
        _, P0 = self.prior(data, truth[0], P0)
        out = self._f.crb(data.x_true, data.u, P0)
        return CramerRaoBound(**out)

    def reset(self, x0: ArrayLike, P0: ArrayLike) -> None:
        """Start online filtering from the prior (x0, P0); then call :meth:`step` per sample.

        Parameters
        ----------
        x0 : array_like, shape (n_state,)
            Prior mean x̂_{0|−1}.
        P0 : array_like, shape (n_state, n_state)
            Prior covariance P_{0|−1}.

        Raises
        ------
        ShapeError, NonFiniteError, ParameterError
            If `x0` or `P0` has the wrong shape, bad values, or `P0` is not a covariance.
        """
        self._f.reset(x0, P0)

    def step(self, z: ArrayLike, u: ArrayLike) -> tuple[NDArray[np.float64], float]:
        """One sample online: the update with z_k, then the time update with u_k.

        Gives the same numbers as :meth:`run` on the same samples.

        Parameters
        ----------
        z : array_like, shape (n_joints + n_acc,)
            Measurement (rad, m/s², rad/s); NaN marks an entry not measured this sample.
        u : array_like, shape (n_joints,)
            Applied motor torque, arm side (Nm).

        Returns
        -------
        x : ndarray, shape (n_state,)
            x̂_{k|k}.
        nis : float
            The normalised innovation squared of this update.

        Raises
        ------
        FlexrobotError
            If :meth:`reset` was not called first.
        ShapeError, NonFiniteError
            If `z` or `u` has the wrong shape or infinite entries.
        DivergenceError
            With ``on_divergence="raise"``, if the step fails or completes a run of
            inconsistent innovations (the message names the sample); the filter then
            needs a new :meth:`reset`. The other policies recover and go on.

        Examples
        --------
        >>> import numpy as np
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> f = flexrobot.Filter(scheme="rk4", noise="torque")
        >>> f.reset(*f.prior(data))
        >>> x, nis = f.step(data.z[0], data.u[0])
        >>> x.shape, bool(np.isfinite(nis))
        ((8,), True)
        """
        return self._f.step(z, u)

    def step_batch(self, z: ArrayLike, u: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """:meth:`step` over a block of samples, in one call into Rust.

        For samples that arrive in blocks (a fieldbus frame, a buffer of a logger): the
        numbers of ``len(z)`` calls of :meth:`step`, without a crossing into Rust per
        sample (``python benches/python/online_step.py`` measures both).

        Parameters
        ----------
        z : array_like, shape (n, n_joints + n_acc)
            Measurements, a row per sample; NaN marks an entry not measured.
        u : array_like, shape (n, n_joints)
            Applied motor torques, arm side (Nm), a row per sample.

        Returns
        -------
        x : ndarray, shape (n, n_state)
            x̂_{k|k} of each sample.
        nis : ndarray, shape (n,)
            The normalised innovation squared of each update.

        Raises
        ------
        FlexrobotError, ShapeError, NonFiniteError, DivergenceError
            As :meth:`step`. A wrong shape or a bad entry anywhere in the block is found
            before its first sample, so the filter is unchanged; a divergence names its
            sample, and the block's estimates before it are not returned (:meth:`step`
            keeps each one).

        Examples
        --------
        Two blocks of ten samples, as a logger might hand them over:

        >>> import flexrobot
        >>> log = flexrobot.simulate("sim1", seed=1)
        >>> ukf = flexrobot.Filter(kind="ukf", scheme="rk4")
        >>> x0, P0 = ukf.prior(log)
        >>> ukf.reset(x0, P0)
        >>> blocks = [ukf.step_batch(log.z[k : k + 10], log.u[k : k + 10]) for k in (0, 10)]
        >>> [(x.shape, nis.shape) for x, nis in blocks]
        [((10, 8), (10,)), ((10, 8), (10,))]
        """
        return self._f.step_batch(z, u)

    def soak(self, steps: int = 1_000_000, window: int = 1000, seed: int = 1) -> dict[str, Any]:
        """A long run against the filter's own model: is it sound and consistent for hours?

        The truth is the filter's robot as it discretises it, driven along the reference
        path (over and over) by the simulator's controller, with the filter's own Qv and
        R as disturbances and sensor noise; P must be finite, symmetric and positive
        definite at every step, and the NEES is χ²(n_state) up to linearisation
        (``flexrobot::estimation::soak``, in Rust with the GIL released).

        Parameters
        ----------
        steps : int, default 1_000_000
            Steps (10⁶ is about 8 minutes of robot time at 2 kHz).
        window : int, default 1000
            Steps per NEES window (≥ 10; at least three windows: the first is the
            prior's transient, the standard error needs two after it).
        seed : int, default 1
            Seed of the disturbances and the sensor noise.

        Returns
        -------
        dict
            ``steps``; ``failure`` (None, or the first unsound step and why);
            ``nees_mean`` after the first window with its batch-means ``nees_std_error``
            and ``nees_halves``; ``dof``; ``window_range``; ``max_asymmetry`` of P;
            ``step_time`` (s) over the first and the last tenth.

        Raises
        ------
        ParameterError
            For additive noise, parameter states, or a bad `window`.

        Examples
        --------
        >>> import flexrobot
        >>> r = flexrobot.Filter(scheme="rk4", noise="torque").soak(steps=20_000)
        >>> r["failure"] is None, abs(r["nees_mean"] / r["dof"] - 1) < 0.1
        (True, True)
        """
        return dict(self._f.soak(steps, window, seed))

    @property
    def recoveries(self) -> list[int]:
        """The samples since the last :meth:`reset` at which :meth:`step` recovered from a divergence."""
        return list(self._f.recoveries)
