"""Identification of the robot from its own logs: its physical parameters by maximum
likelihood on the EKF's innovations (the prediction-error method).

:func:`identify` needs only what a robot logs — motor torques ``u`` and the
measurements ``z`` (encoders, accelerometer, gyro) — never the tool's true position.
It returns the estimates with standard errors, names what the logs cannot determine,
and gives the identified :class:`~flexrobot.Robot` to filter with.
:func:`excitation_information` tells beforehand how well a log (or a planned
experiment's simulated log) determines the parameters, and :func:`plan_excitation`
picks the best of several candidate experiments by it: random rest-to-rest moves of the
planar robot, or multisine joint references (:func:`multisine_excitation`) within joint
and torque limits for any robot.
"""

from __future__ import annotations

import dataclasses
import numbers
from typing import Any, Callable, Optional, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from . import _core
from .data import DataSet, _common_ts, _names
from .errors import DataError, ParameterError
from .tuning import robot_of

__all__ = ["identify", "IdentifyResult", "excitation_information", "plan_excitation", "ExcitationInfo", "multisine_excitation"]


def _per_joint(v: Any, n: int) -> Any:
    """A number as `n` copies of it (one per joint), else `v` as a list; the core reads
    and checks the values (a value that is not a number is its TypeError)."""
    if isinstance(v, (numbers.Number, str, bytes)) or (isinstance(v, np.ndarray) and v.ndim == 0):
        return [v.item() if isinstance(v, np.ndarray) else v] * n
    return list(v)


@dataclasses.dataclass(frozen=True)
class IdentifyResult:
    """Identified physical parameters, as :func:`identify` returns them.

    Attributes
    ----------
    names : list of str
        The parameters, e.g. ``"k1[0]"`` (joint 0's linear gear stiffness).
    nominal : ndarray, shape (n_params,)
        Their values in the robot the search started from.
    estimate : ndarray, shape (n_params,)
        The maximum-likelihood estimates θ̂ (SI units: Nm/rad, Nm/rad³, Nm s/rad, Nm,
        kg m², kg, m/s²).
    std_error : ndarray, shape (n_params,)
        Standard errors of θ̂ from the Fisher information (NaN where it is singular).
    robust_std_error : ndarray, shape (n_params,), optional
        Standard errors that hold when the filter's model is not exactly the truth: the
        sandwich F⁻¹ J F⁻¹, J the long-run covariance of the per-sample scores
        (Newey–West). About `std_error` when the model is right (F, Gauss–Newton, leaves
        out how log det S bends, so a parameter that moves S much reads somewhat larger).
    correlation : ndarray, shape (n_params, n_params)
        Correlations of the estimates (of log θ for positive parameters).
    not_identifiable : list of str
        The parameters these logs do not determine: a standard error above half the
        value (for a signed parameter, above half of its search range's half-width), or
        no information at all.
    log_likelihood : float
        ℓ(θ̂), the innovations' Gaussian log-likelihood summed over the logs.
    initial_log_likelihood : float
        ℓ at the nominal values.
    evaluations : int
        Likelihood evaluations (filter runs over all the logs) in the search.
    reason : str
        Why the search stopped (as :attr:`TuneResult.reason`).
    history : list of float
        −ℓ per sample, the best so far: after the global sampling, then per iteration.
    interrupted : bool
        Whether Ctrl-C stopped the search (the result is then the best so far).
    robot : Robot
        The nominal robot with the estimates: filter with it.
    noise : dict, optional
        With ``identify(noise=[...])``: the noise groups' ``names``, the factor on each
        group's standard deviations ``scale`` with its ``std_error``, the filter's
        covariances ``Qv`` and ``R`` with the factors applied, the ``log_likelihood``
        after the noise stage, its ``evaluations`` and ``reason``; else None.
    discretisation_shift : ndarray, shape (n_params,), optional
        How far each estimate would move, in its standard errors, were the filter's
        model integrated with twice the sub-steps (one Gauss–Newton step of that
        likelihood from θ̂); None when not checked or interrupted.
    discretisation_biased : list of str
        The parameters it moves by more than one standard error: the filter's
        discretisation biases them; identify again with more ``substeps``.
    """

    names: list[str]
    nominal: NDArray[np.float64]
    estimate: NDArray[np.float64]
    std_error: NDArray[np.float64]
    correlation: NDArray[np.float64]
    not_identifiable: list[str]
    log_likelihood: float
    initial_log_likelihood: float
    evaluations: int
    reason: str
    history: list[float]
    interrupted: bool
    robot: _core.Robot
    noise: Optional[dict[str, Any]] = None
    discretisation_shift: Optional[NDArray[np.float64]] = None
    robust_std_error: Optional[NDArray[np.float64]] = None
    discretisation_biased: list[str] = dataclasses.field(default_factory=list)

    def table(self) -> str:
        """The estimates as a Markdown table: parameter, nominal, identified ± σ.

        Returns
        -------
        str
            One row per parameter; those not identifiable, or biased by the filter's
            discretisation, are marked.

        Examples
        --------
        >>> r = IdentifyResult(["k1[0]"], np.array([7e5]), np.array([7.7e5]), np.array([350.0]),
        ...     np.eye(1), [], 0.0, -1.0, 10, "GradientTolerance", [], False, None)
        >>> print(r.table().splitlines()[2])
        | k1[0] | 7e+05 | 7.7e+05 ± 350 |  |
        """
        rows = ["| parameter | nominal | identified ± σ | |", "|---|---|---|---|"]
        for n, v0, v, s in zip(self.names, self.nominal, self.estimate, self.std_error):
            marks = ["not identifiable"] if n in self.not_identifiable else []
            if n in self.discretisation_biased and self.discretisation_shift is not None:
                shift = self.discretisation_shift[self.names.index(n)]
                marks.append(f"discretisation moves it {shift:+.1f}σ: more substeps")
            mark = "; ".join(marks)
            rows.append(f"| {n} | {v0:.4g} | {v:.4g} ± {s:.3g} | {mark} |")
        return "\n".join(rows)


def identify(
    datasets: Union[Sequence[DataSet], DataSet],
    params: Union[str, Sequence[str]],
    robot: Optional[_core.Robot] = None,
    bound_factor: float = 2.0,
    budget: int = 400,
    n_samples: int = 0,
    n_starts: int = 1,
    seed: int = 0,
    progress: Optional[Callable[[dict[str, Any]], None]] = None,
    noise: Union[str, Sequence[str], None] = (),
    substeps: int = 1,
    check_discretisation: bool = True,
    score_lag: Optional[int] = None,
) -> IdentifyResult:
    """Identify physical parameters of the robot from its logs (no tool truth needed).

    The EKF-RK4 with the torque noise B(x) of (4.2) runs over every log with the robot
    the parameters θ describe; the Gaussian log-likelihood of its innovations,
    ℓ(θ) = −½ Σ_k (log det 2πS_k + ν_kᵀ S_k⁻¹ ν_k), is maximised by the tuner's bounded
    SQP with Gauss–Newton steps (the innovations' sensitivities by central differences,
    2 runs per parameter in parallel) from the nominal values (and, if asked,
    Latin-hypercube samples of the whole search box), in log θ within a factor `bound_factor` either side of the
    nominal value (accelerometer biases within ±0.5 m/s², gyro biases ±0.05 rad/s, sensor
    offsets and centres of mass ±50 mm, rotations ±0.05
    rad). The standard errors come from the Gauss–Newton matrix of the whitened
    innovations, to first order the prediction-error method's Fisher information
    Σ_k ψ_kᵀ S_k⁻¹ ψ_k with ψ_k = ∂ν_k/∂φ (φ = log θ, or θ for a signed parameter).
    The filter's noise covariances are the robot description's (:func:`default_noise`).
    Ctrl-C stops the search and returns the best so far.

    Parameters
    ----------
    datasets : DataSet or sequence of DataSet
        The logs, sampled at the same ts; only ``u`` and ``z`` are used.
    params : str or sequence of str
        What to identify (one name is a list of that one): ``"k1"``, ``"k3"``, ``"d"``,
        ``"fv"``, ``"fc"``, ``"jm"`` (every joint's gear stiffnesses, damping, viscous
        and Coulomb friction, motor inertia), ``"mass"`` (every link's mass, its inertia
        scaled with it),
        ``"com_x"``, ``"com_y"``, ``"com_z"`` (every link's centre of mass along its
        frame's axes, m; the planar arm's along the link only), ``"inertia_xx"``,
        ``"inertia_yy"``, ``"inertia_zz"`` (every link's moments of inertia about its
        centre of mass about its frame's axes, kg m²; the planar arm's about y only: a
        payload that is not a scaled copy of the link needs them), ``"gyro_bias"``,
        ``"gyro_rotation"`` (a robot with a gyro),
        ``"acc_bias"``, ``"acc_offset"``, ``"acc_rotation"`` (the accelerometer's three
        biases, its position in the tool frame and the components of its rotation
        vector); ``"k1[0]"`` for one joint (0-based).
    robot : Robot, optional
        The nominal robot to start from; if None, the embedded robot of the data's
        sizes (:func:`flexrobot.tuning.robot_of`).
    bound_factor : float, default 2.0
        Positive parameters are searched within [θ₀ / f, θ₀ · f]; must exceed 1.
    budget : int, default 400
        Maximum likelihood evaluations.
    n_samples : int, default 0
        Global samples before the local searches (they scatter the parameters the logs
        cannot determine too, which then stay where a sample put them).
    n_starts : int, default 1
        Local searches, from the nominal values and the best samples.
    seed : int, default 0
        Seed of the global sampling.
    progress : callable, optional
        Called with a dict (``evaluations``, ``best`` = −ℓ per sample, ``phase``: "global
        search", or "local run 0, iteration 3") as the search goes; if it raises, the
        search stops with the best so far.
    noise : str or sequence of str, optional
        Noise levels to estimate too, in the same likelihood after the physical
        parameters (which stay at their estimates): a factor on the standard deviations
        of each of ``"arm_torque"``, ``"motor_torque"`` (Qv's va and vm rows),
        ``"encoder"``, ``"accelerometer"``, ``"gyro"`` (R's rows), searched within 10×
        either way of the robot description's levels, with standard errors from the
        outer product of the per-sample scores; this stage has a `budget` of its own.
        Filter with them:
        ``Filter(result.robot, noise="torque", Qv=result.noise["Qv"], R=result.noise["R"])``.
    substeps : int, default 1
        RK4 sub-steps per sample of the filter's model: more where the discretisation's
        own error at ts biases the most precisely determined parameters beyond their
        standard errors (each sub-step costs one more filter evaluation per sample).
    check_discretisation : bool, default True
        After the search, estimate how far the filter's discretisation moves each
        estimate (one Gauss–Newton step of the likelihood with twice the sub-steps, 2P
        runs at twice the cost) into :attr:`IdentifyResult.discretisation_shift`, and
        name those it moves by more than a standard error in
        :attr:`IdentifyResult.discretisation_biased`. A fast excitation (one that
        reaches the flexible modes) can bias the maximum-likelihood estimate by many of
        its own standard errors at ``substeps=1``.
    score_lag : int, optional
        Lag (samples) of the scores' long-run covariance behind
        :attr:`IdentifyResult.robust_std_error`; default Newey and West's pilot rule
        ⌊4 (M/100)^(2/9)⌋ for M samples (11 for 6 s at 2 kHz). Where the noise model is
        far off near a flexible mode, set it to a mode's period or more.

    Returns
    -------
    IdentifyResult
        Estimates, standard errors, correlations, what is not identifiable, and the
        identified robot.

    Raises
    ------
    ParameterError
        An unknown parameter name or index, one given twice, or a setting out of range.
    DataError
        No data set, one whose ``u`` and ``z`` differ in length, or logs of different
        sample times.
    ShapeError
        A data set that does not fit the robot's sizes.
    DivergenceError
        If the filter fails on the nominal robot.

    Examples
    --------
    >>> import flexrobot
    >>> data = flexrobot.simulate("sim2", seed=1).slice(0, 1500)
    >>> r = flexrobot.identify(data, ["k1[0]"], budget=30)
    >>> r.names, bool(r.log_likelihood >= r.initial_log_likelihood)
    (['k1[0]'], True)
    """
    if isinstance(datasets, DataSet):
        datasets = [datasets]
    if not datasets:
        raise DataError("no data sets to identify from")
    ts = _common_ts(datasets)
    robot = robot if robot is not None else robot_of(datasets)
    logs = [dict(u=d.u, z=d.z) for d in datasets]
    noise = [noise] if isinstance(noise, str) else list(noise or ())
    out = _core.identify_raw(
        robot, logs, _names(params, "params", "['k1', 'fv[0]']"), ts, bound_factor, budget, n_samples, n_starts, seed, progress,
        [str(n) for n in noise], substeps, check_discretisation, score_lag,
    )
    if out["noise"] is not None:
        out["noise"] = {k: (np.asarray(v, dtype=float) if k in ("scale", "std_error", "Qv", "R") else v) for k, v in out["noise"].items()}
    arrays = {k: np.asarray(out[k], dtype=float) for k in ("nominal", "estimate", "std_error")}
    return IdentifyResult(
        names=out["names"], correlation=np.asarray(out["correlation"]), not_identifiable=out["not_identifiable"],
        log_likelihood=out["log_likelihood"], initial_log_likelihood=out["initial_log_likelihood"],
        evaluations=out["evaluations"], reason=out["reason"], history=out["history"], interrupted=out["interrupted"],
        robot=out["robot"], noise=out["noise"], **arrays,
        discretisation_shift=np.asarray(out["discretisation_shift"], dtype=float) if out["discretisation_shift"] else None,
        discretisation_biased=out["discretisation_biased"],
        robust_std_error=np.asarray(out["robust_std_error"], dtype=float),
    )


@dataclasses.dataclass(frozen=True)
class ExcitationInfo:
    """How well an experiment determines a set of parameters, before identifying them.

    Attributes
    ----------
    names : list of str
        The parameters.
    condition : float
        Condition number of the Fisher information scaled to a unit diagonal (inf if a
        parameter carries no information): large means some combination of the
        parameters is nearly invisible in the logs.
    std_error : ndarray, shape (n_params,)
        The standard errors an identification would have (at the nominal values).
    not_identifiable : list of str
        The parameters the experiment would not determine.
    fisher : ndarray, shape (n_params, n_params)
        The Fisher information in the identification coordinates (log θ, or θ for the
        signed parameters).
    nominal : ndarray, shape (n_params,)
        The parameters' values in the nominal robot.
    trajectory : Trajectory or Excitation, optional
        The planned experiment (:func:`plan_excitation`), else None.
    """

    names: list[str]
    condition: float
    std_error: NDArray[np.float64]
    not_identifiable: list[str]
    fisher: NDArray[np.float64]
    nominal: NDArray[np.float64]
    trajectory: Optional[Union[_core.Trajectory, _core.Excitation]] = None


def excitation_information(
    datasets: Union[Sequence[DataSet], DataSet], params: Union[str, Sequence[str]], robot: Optional[_core.Robot] = None,
) -> ExcitationInfo:
    """How well logs determine `params` of the nominal robot, without a search.

    The measure is the Fisher information of the prediction-error method at the nominal
    values.

    Parameters
    ----------
    datasets : DataSet or sequence of DataSet
        The logs (of the robot, or simulated along a candidate experiment).
    params : str or sequence of str
        The parameters, as for :func:`identify`.
    robot : Robot, optional
        The nominal robot; if None, the embedded robot of the data's sizes.

    Returns
    -------
    ExcitationInfo

    Raises
    ------
    ParameterError, DataError, ShapeError
        As :func:`identify`.

    Examples
    --------
    >>> import flexrobot
    >>> info = flexrobot.excitation_information(flexrobot.simulate("sim1", seed=1).slice(0, 1000), ["k1", "acc_bias"])
    >>> info.not_identifiable            # the planar accelerometer has no y axis
    ['acc_bias[1]']
    """
    if isinstance(datasets, DataSet):
        datasets = [datasets]
    if not datasets:
        raise DataError("no data sets")
    robot = robot if robot is not None else robot_of(datasets)
    ts = _common_ts(datasets)
    empty = [i for i, d in enumerate(datasets) if len(d) == 0]
    if empty:
        raise DataError(f"data set(s) {empty} have no samples")
    out = _core.information_raw(robot, [dict(u=d.u, z=d.z) for d in datasets], _names(params, "params", "['k1', 'fv[0]']"), ts)
    return ExcitationInfo(
        names=out["names"], condition=float(out["condition"]), std_error=np.asarray(out["std_error"], dtype=float),
        not_identifiable=out["not_identifiable"], fisher=np.asarray(out["fisher"], dtype=float),
        nominal=np.asarray(out["nominal"], dtype=float),
    )


def multisine_excitation(
    robot: Optional[_core.Robot] = None,
    amplitude: Union[float, Sequence[float]] = 0.2,
    center: Optional[Sequence[float]] = None,
    base_frequency: float = 0.2,
    harmonics: int = 3,
    periods: int = 1,
    ramp: float = 0.5,
    ts: float = 5e-4,
    seed: int = 0,
    position_limits: Optional[Sequence[Sequence[float]]] = None,
    velocity_limits: Union[float, Sequence[float], None] = None,
    torque_limits: Union[float, Sequence[float], None] = None,
) -> _core.Excitation:
    """A multisine joint reference for an identification experiment, within joint and torque limits.

    Joint i moves about `center` by a sum of `harmonics` sines at (i + 1 + kN)·f0 (no two
    joints share a frequency), with Schroeder phases for a low crest factor, faded in
    and out over `ramp` seconds so the robot starts and ends at rest; between the ramps
    it runs `periods` periods of 1/f0. If the joint rates or the torque the reference
    needs (rigid inverse dynamics plus the motors' inertia and friction) exceed their
    limits, every amplitude is scaled by one factor until they do not (``scale``).
    Simulate it like a trajectory: ``flexrobot.simulate(scenario, excitation)``.

    Parameters
    ----------
    robot : Robot, optional
        The robot (default :meth:`Robot.nominal`).
    amplitude : float or sequence of float, default 0.2
        Largest excursion of each joint from the centre (rad), before any scaling.
    center : sequence of float, optional
        The centre pose (rad); default the first pose of the robot's reference path.
    base_frequency : float, default 0.2
        f0 (Hz). The highest frequency is harmonics × N × f0 (1.2 Hz for the two-axis
        robot, 3.6 Hz for the six-axis one by default), below the flexible modes; the
        torques grow with its square (the motors' reflected inertia J_m r² dominates).
    harmonics : int, default 3
        Sines per joint.
    periods : int, default 1
        Periods of 1/f0 at full amplitude.
    ramp : float, default 0.5
        Seconds of fade in and of fade out.
    ts : float, default 5e-4
        Sample time (s).
    seed : int, default 0
        Seed of the phase offsets.
    position_limits : sequence of (float, float), optional
        (lower, upper) per joint (rad): the centre ± amplitude must stay inside.
    velocity_limits : float or sequence of float, optional
        |q̇| limit per joint (rad/s); one number for every joint.
    torque_limits : float or sequence of float, optional
        Arm-side motor torque limit per joint (Nm); one number for every joint.

    Returns
    -------
    Excitation
        q, qd, qdd (M, N), the tool positions, the scale applied and the peak rates and
        torques.

    Raises
    ------
    ParameterError
        Settings out of range, the centre ± amplitude outside the position limits, or a
        torque limit below what holding the centre pose takes.
    ShapeError
        A per-joint setting of the wrong length.

    Examples
    --------
    >>> import flexrobot
    >>> e = flexrobot.multisine_excitation(torque_limits=[3000.0, 1500.0])
    >>> len(e) == len(e.t), round(float(e.t[-1]), 3), bool(e.scale < 1.0)   # 5 s at full amplitude, two 0.5 s ramps
    (True, 6.0, True)
    >>> bool(max(u / l for u, l in zip(e.peak_torque, [3000.0, 1500.0])) <= 1.0)
    True
    """
    robot = robot if robot is not None else _core.Robot.nominal()
    n = robot.n_joints
    return _core.Excitation.multisine(
        robot, _per_joint(amplitude, n), None if center is None else list(center), base_frequency, harmonics, periods,
        ramp, ts, seed,
        None if position_limits is None else [list(p) for p in position_limits],
        None if velocity_limits is None else _per_joint(velocity_limits, n),
        None if torque_limits is None else _per_joint(torque_limits, n),
    )


def plan_excitation(
    params: Union[str, Sequence[str]],
    robot: Optional[_core.Robot] = None,
    moves: int = 12,
    candidates: int = 4,
    seed: int = 0,
    box: tuple[tuple[float, float], tuple[float, float]] = ((1.15, 0.65), (1.5, 1.1)),
    ts: float = 5e-4,
    kind: Optional[str] = None,
    **multisine: Any,
) -> ExcitationInfo:
    """The candidate identification experiment whose simulated log determines `params` best.

    Of `candidates` candidate experiments, simulated on the nominal robot with the
    robot's noise levels, the one with the smallest condition number wins, then the one
    with the smallest largest relative standard error.

    The candidates are random rest-to-rest trajectories of the planar robot (`moves`
    moves each, between reachable, well-conditioned points of `box`; ``kind="moves"``,
    the two-axis default) or multisine joint references (``kind="multisine"``, the
    default for other robots; :func:`multisine_excitation` with the keyword arguments
    given, e.g. ``amplitude``, ``torque_limits``), with seeds `seed`, `seed + 1`, ….

    Parameters
    ----------
    params : str or sequence of str
        The parameters to identify, as for :func:`identify`.
    robot : Robot, optional
        The nominal robot (default :meth:`Robot.nominal`).
    moves : int, default 12
        Moves per candidate trajectory (``kind="moves"``).
    candidates : int, default 4
        Experiments tried.
    seed : int, default 0
        The first seed.
    box : ((x_lo, z_lo), (x_hi, z_hi)), default ((1.15, 0.65), (1.5, 1.1))
        The tool's working box (m) of the moves.
    ts : float, default 5e-4
        Sample time (s).
    kind : {"moves", "multisine"}, optional
        The candidates; "moves" for a two-axis robot, "multisine" otherwise, if None.
    **multisine
        Settings of :func:`multisine_excitation` (``kind="multisine"``).

    Returns
    -------
    ExcitationInfo
        The best candidate's information, with its ``trajectory`` to run on the robot.

    Raises
    ------
    ParameterError
        Random moves for a robot that is not two-axis, an unknown kind or parameter, or
        `candidates` < 1; as :func:`multisine_excitation` for its settings.

    Examples
    --------
    >>> import flexrobot
    >>> plan = flexrobot.plan_excitation(["k1", "fv"], moves=3, candidates=2)
    >>> plan.trajectory is not None, plan.not_identifiable
    (True, [])
    """
    from .simulation import simulate

    params = _names(params, "params", "['k1', 'fv[0]']")  # before the first simulation
    robot = robot if robot is not None else _core.Robot.nominal()
    kind = kind if kind is not None else ("moves" if robot.n_joints == 2 else "multisine")
    if kind not in ("moves", "multisine"):
        raise ParameterError(f"kind {kind!r}: expected 'moves' or 'multisine'")
    if kind == "moves" and robot.n_joints != 2:
        raise ParameterError("random moves are planned in the plane of the two-axis robot: use kind='multisine'")
    if kind == "moves" and multisine:
        raise ParameterError(f"{', '.join(multisine)}: multisine settings, but kind='moves'")
    if candidates < 1:
        raise ParameterError(f"candidates must be >= 1, got {candidates}")
    best: Optional[ExcitationInfo] = None
    best_key = (np.inf, np.inf)
    scenario = _core.Scenario.custom("excitation", robot, robot, ts=ts)
    for k in range(candidates):
        if kind == "moves":
            traj: Union[_core.Trajectory, _core.Excitation] = _core.Trajectory.random_moves(robot, box[0], box[1], moves, seed=seed + k, ts=ts)
        else:
            traj = multisine_excitation(robot, ts=ts, seed=seed + k, **multisine)
        info = excitation_information(simulate(scenario, traj, seed=seed + k), params, robot=robot)
        info = dataclasses.replace(info, trajectory=traj)
        # relative errors; a sensor quantity's nominal 0 counts as 1e-12
        values = info.nominal
        worst = float(np.nanmax(np.where(np.isin(info.names, info.not_identifiable), np.nan, info.std_error / np.maximum(np.abs(values), 1e-12)), initial=0.0))
        key = (info.condition, worst)
        if best is None or key < best_key:
            best, best_key = info, key
    assert best is not None
    return best
