"""The six-axis section of ``flexrobot reproduce``: MODEL6.md's robot with its IMU.

For the scenarios six1–six3 (MODEL6.md: the true robot; model errors; IMU calibration
errors), each estimator runs twice — with the IMU (accelerometer + gyro, z of 12 rows)
and with the accelerometer alone (the robot without its gyro, z of 9 rows) — and is
scored by the tool pose error against the truth: the position error ‖p − p̂‖ (mm) and
the orientation error ∠(R̂ᵀR) (mrad), max and mean over the samples, with the CPU time
per sample that each run took. The estimators: the paper-style EKF (Euler, additive Q,
untuned), EKF-RK4 with B(x) torque noise (4.2), the same with IMU bias states, the UKF,
the RTS smoother, the posterior Cramér–Rao floor (RMS) with the true robot and noise, and
the paper's λ1…λ5 tuned on six1.

What makes it fit in ``reproduce``'s minute: the six-axis filters (24 states, 12
measurements) cost tens of times the two-axis ones (8 and 4) per sample, so the section
runs on one corner of MODEL6.md's rectangle
(:func:`report_path`) rather than the whole 8690-sample path; the UKF, by far the
dearest, runs on six1 only; the tuning has a small budget; and the independent runs are
spread over the machine's cores (the filters release the GIL). The report says so.

Examples
--------
>>> from flexrobot import reproduce_six
>>> sec = reproduce_six.run(out="report", quick=True)   # doctest: +SKIP
>>> print(sec.table)                                    # doctest: +SKIP
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import os
import threading
import time
from typing import Any, Callable, Optional

import numpy as np
from numpy.typing import NDArray

from . import _core
from .data import DataSet
from .errors import ParameterError
from .estimation import Filter
from .simulation import simulate

__all__ = [
    "SIX_SCENARIOS",
    "SENSORS",
    "ESTIMATORS",
    "UKF_SCENARIOS",
    "BURN_IN",
    "SixAxisRow",
    "SixAxisSection",
    "report_path",
    "accelerometer_only",
    "six_axis_table",
    "run",
]

#: MODEL6.md's scenarios, in the table's column order.
SIX_SCENARIOS: tuple[str, ...] = ("six1", "six2", "six3")
#: The sensor sets compared: key → label.
SENSORS: dict[str, str] = {"imu": "IMU", "acc": "acc. only"}
#: The estimators of the table, by key: (label, :class:`Filter` keyword arguments).
#: "smoother" smooths with its filter, "bound" bounds with it on the true robot, and
#: "tuned" is the filter with λ1…λ5 tuned on six1.
ESTIMATORS: dict[str, tuple[str, dict[str, Any]]] = {
    "euler": ("EKF-Euler, additive Q (paper-style, untuned)", dict(kind="ekf", scheme="euler", noise="additive")),
    "bx": ("EKF-RK4, B(x) noise (4.2)", dict(kind="ekf", scheme="rk4", noise="torque")),
    "bias": ("EKF-RK4, B(x) noise + IMU bias states", dict(kind="ekf", scheme="rk4", noise="torque", bias=True)),
    "ukf": ("UKF-RK4, augmented torque noise", dict(kind="ukf", scheme="rk4", noise="torque")),
    "smoother": ("RTS smoother (EKF-RK4, B(x)), offline", dict(kind="ekf", scheme="rk4", noise="torque")),
    "bound": ("Cramér–Rao floor (RMS; true robot and noise)", dict(kind="ekf", scheme="rk4", noise="torque")),
    "tuned": ("EKF-Euler, additive Q, λ1…λ5 tuned on six1", dict(kind="ekf", scheme="euler", noise="additive")),
}
#: Where the UKF runs: it costs about five EKF-RK4 runs per sample.
UKF_SCENARIOS: tuple[str, ...] = ("six1",)
#: Samples left out of the RMS errors: the prior's transient (0.1 s).
BURN_IN: int = 200


@dataclasses.dataclass(frozen=True)
class SixAxisRow:
    """One estimator with one sensor set, over the scenarios it ran on.

    Attributes
    ----------
    key : str
        The estimator's key in :data:`ESTIMATORS`.
    label : str
        Its label.
    sensors : {"imu", "acc"}
        With the IMU (accelerometer + gyro) or the accelerometer alone.
    cells : dict of str to (float, float, float, float)
        Per scenario: max and mean position error (m), max and mean orientation error
        (rad). For the bound: max and mean of the RMS floors √tr(J_p J⁻¹ J_pᵀ) (m) and
        √tr(J_ω J⁻¹ J_ωᵀ) (rad).
    rms : dict of str to (float, float)
        Per scenario: the RMS of the position (m) and orientation (rad) errors,
        √(mean e_k²) over the samples after the first :data:`BURN_IN` (for the bound,
        of its per-sample floors).
    cpu_us : float
        CPU time per sample (µs) of the runs, averaged over the scenarios: the thread's
        own time, which load from other processes does not inflate.
    wall_us : float
        Wall-clock time per sample (µs), averaged likewise.
    """

    key: str
    label: str
    sensors: str
    cells: dict[str, tuple[float, float, float, float]]
    rms: dict[str, tuple[float, float]]
    cpu_us: float
    wall_us: float


@dataclasses.dataclass(frozen=True)
class SixAxisSection:
    """What :func:`run` returns: the table, its reading, the figures and the record.

    Attributes
    ----------
    rows : list of SixAxisRow
        Every estimator × sensor set that ran, in the table's order.
    scenarios : tuple of str
        The table's columns.
    samples : int
        Samples of each scenario's log.
    path : str
        The tool path's description.
    table : str
        The Markdown table (:func:`six_axis_table`).
    summary : str
        What the table says, in sentences computed from its numbers (Markdown).
    reductions : list of str
        What was cut to fit the time budget, for the report.
    figures : dict of str to str
        Figure key to file name in the output directory.
    tuned : TuneResult or None
        The λ tuning on six1, if it ran.
    elapsed : float
        Wall time of the section (s).
    markdown : str
        The section as it goes into ``report.md``.
    """

    rows: list[SixAxisRow]
    scenarios: tuple[str, ...]
    samples: int
    path: str
    table: str
    summary: str
    reductions: list[str]
    figures: dict[str, str]
    tuned: Optional[Any]
    elapsed: float
    markdown: str


def report_path(quick: bool = False, ts: float = 5e-4) -> _core.SpatialTrajectory:
    """The tool path of the six-axis section: one corner of MODEL6.md's rectangle.

    The corners c0 (start), c1, c2 of MODEL6.md's rectangle are read off its path
    (:meth:`SpatialTrajectory.model6_path`, the samples where the tool stands still).
    The section's path runs rest-to-rest from c1 + (c0 − c1)/4 to c1 and on to
    c1 + (c2 − c1)/3 — 0.10 m along each side, in the plane tilted 30°, tool down, with
    MODEL6.md's limits (it reaches a_max, not v_max) — with 0.05 s rests; `quick` takes
    0.03 m along each side with 0.02 s rests.

    Parameters
    ----------
    quick : bool, default False
        The shorter corner.
    ts : float, default 5e-4
        Sample time (s).

    Returns
    -------
    SpatialTrajectory
        About 1080 samples (quick: about 600).

    Examples
    --------
    >>> from flexrobot.reproduce_six import report_path
    >>> p = report_path(quick=True)
    >>> p.position.shape[1], 500 < len(p) < 800
    (3, True)
    """
    points, rest, orientation = _corner(quick, ts)
    return _core.SpatialTrajectory.polyline(
        [tuple(float(v) for v in p) for p in points], orientation=orientation, rest=rest, ts=ts
    )


def _corner(quick: bool, ts: float) -> tuple[list[NDArray[np.float64]], float, NDArray[np.float64]]:
    """The three points of :func:`report_path`, its rest (s) and the tool orientation."""
    full = _core.SpatialTrajectory.model6_path(ts)
    pos, still = np.asarray(full.position), np.linalg.norm(np.asarray(full.velocity), axis=1) == 0.0
    corners: list[NDArray[np.float64]] = []
    for p in pos[still]:
        if not corners or np.linalg.norm(p - corners[-1]) > 1e-6:
            corners.append(p)
    c0, c1, c2 = corners[:3]
    (f1, f2, rest) = (0.075, 0.1, 0.02) if quick else (0.25, 1.0 / 3.0, 0.05)
    return [c1 + f1 * (c0 - c1), c1, c1 + f2 * (c2 - c1)], rest, np.asarray(full.orientation)


def accelerometer_only(data: DataSet, robot: _core.Robot) -> DataSet:
    """The log as a robot without its gyro would have it: z and a_true without the gyro rows.

    The measurement is z = (qm, a_s, ω_s) (MODEL6.md), so the first
    ``robot.with_gyro(None).n_measurement`` columns are kept.

    Parameters
    ----------
    data : DataSet
        A log of `robot`, z of shape (n_samples, n_joints + n_acc + n_gyro).
    robot : Robot
        The robot with its gyro.

    Returns
    -------
    DataSet
        The same log with z of shape (n_samples, n_joints + n_acc) and a_true of shape
        (n_samples, n_acc), if present.

    Raises
    ------
    ParameterError
        If `data` does not have `robot`'s measurement rows.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> from flexrobot.reproduce_six import accelerometer_only
    >>> robot = flexrobot.Robot.six_axis()
    >>> d = flexrobot.DataSet(t=[0.0], u=np.zeros((1, 6)), z=np.zeros((1, 12)), ts=5e-4)
    >>> accelerometer_only(d, robot).z.shape
    (1, 9)
    """
    if data.z.shape[1] != robot.n_measurement:
        raise ParameterError(f"the log has {data.z.shape[1]} measurement rows, the robot {robot.n_measurement}")
    keep = robot.with_gyro(None).n_measurement
    n = robot.n_joints
    a_true = None if data.a_true is None else data.a_true[:, : keep - n]
    return dataclasses.replace(data, z=data.z[:, :keep], a_true=a_true)


def _mm(v: float) -> str:
    return f"{1e3 * v:.4f}" if np.isfinite(v) else "—"


def six_axis_table(rows: list[SixAxisRow], scenarios: tuple[str, ...]) -> str:
    """The six-axis table in Markdown: per row, the cost and per scenario the pose errors.

    Parameters
    ----------
    rows : list of SixAxisRow
        The rows, in order.
    scenarios : tuple of str
        The scenarios (column groups); a row without a scenario prints "—" there.

    Returns
    -------
    str
        Columns: estimator, sensors, CPU µs per sample, then per scenario the max and
        mean position error (mm, four decimals) and the max and mean orientation error
        (mrad, four decimals).

    Examples
    --------
    >>> from flexrobot.reproduce_six import SixAxisRow, six_axis_table
    >>> r = SixAxisRow("bx", "EKF", "imu", {"six1": (2e-5, 1e-6, 3e-5, 2e-6)}, {}, 80.0, 90.0)
    >>> print(six_axis_table([r], ("six1",)))
    | estimator | sensors | µs/sample | six1 pos max | six1 pos mean | six1 ori max | six1 ori mean |
    |---|---|---|---|---|---|---|
    | EKF | IMU | 80 | 0.0200 | 0.0010 | 0.0300 | 0.0020 |
    """
    head = "| estimator | sensors | µs/sample | " + " | ".join(
        f"{s} pos max | {s} pos mean | {s} ori max | {s} ori mean" for s in scenarios
    ) + " |"
    lines = [head, "|---|---|---|" + "---|---|---|---|" * len(scenarios)]
    for r in rows:
        cells = []
        for s in scenarios:
            c = r.cells.get(s, (np.nan,) * 4)
            cells += [_mm(v) for v in c]
        lines.append(f"| {r.label} | {SENSORS[r.sensors]} | {r.cpu_us:.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _scored(
    robot: _core.Robot, qa_hat: NDArray[np.float64], tool: NDArray[np.float64], data: DataSet
) -> tuple[tuple[float, float, float, float], tuple[float, float]]:
    assert data.p_true is not None and data.x_true is not None
    n = robot.n_joints
    pos = np.linalg.norm(data.p_true - tool, axis=1)
    ori = np.asarray(robot.pose_error(qa_hat[:, :n], data.x_true[:, :n]))[:, 1]
    cells = (float(pos.max()), float(pos.mean()), float(ori.max()), float(ori.mean()))
    return cells, _rms(pos, ori)


def _rms(pos: NDArray[np.float64], ori: NDArray[np.float64]) -> tuple[float, float]:
    k = BURN_IN if len(pos) > 2 * BURN_IN else 0
    return float(np.sqrt(np.mean(pos[k:] ** 2))), float(np.sqrt(np.mean(ori[k:] ** 2)))


def _job(
    key: str, robot: _core.Robot, truth: _core.Robot, data: DataSet, tuned: Optional[Any], cancel: Optional[threading.Event]
) -> dict[str, Any]:
    """One estimator on one log: its scores and CPU and wall time; NaN if it fails."""
    _, kw = ESTIMATORS[key]
    wall, cpu = time.perf_counter(), time.thread_time()
    tool, error = None, None
    try:
        if cancel is not None and cancel.is_set():
            raise RuntimeError("cancelled")
        if key == "bound":
            b = Filter(truth, ts=data.ts, **kw).crb(data)
            cells = (float(b.tool_rms.max()), float(b.tool_rms.mean()), float(b.orientation_rms.max()), float(b.orientation_rms.mean()))
            rms = _rms(b.tool_rms, b.orientation_rms)
        else:
            f = tuned.filter(robot) if key == "tuned" else Filter(robot, ts=data.ts, **kw)
            # on this thread, so that thread_time is the filter's CPU time
            est = f.smooth(data) if key == "smoother" else f.run(data, parallel=False)
            cells, rms = _scored(robot, est.x, est.tool, data)
            tool = est.tool
    except Exception as exc:  # a diverged filter is a result, reported as such
        cells, rms, error = (np.nan,) * 4, (np.nan, np.nan), str(exc)
    return dict(cells=cells, rms=rms, tool=tool, cpu=time.thread_time() - cpu, wall=time.perf_counter() - wall, error=error)


def _ratio(a: float, b: float) -> str:
    if not (np.isfinite(a) and np.isfinite(b) and b > 0):
        return "n/a"
    return f"{a / b:.2f}×" if a / b < 10 else f"{a / b:.0f}×"


def _summary(rows: dict[tuple[str, str], SixAxisRow], scenarios: tuple[str, ...]) -> str:
    """Sentences read off the table's numbers (nothing in them is written by hand)."""
    out = []
    s0 = scenarios[0]

    def cell(key: str, sensors: str, s: str, i: int) -> float:
        r = rows.get((key, sensors))
        return r.cells.get(s, (np.nan,) * 4)[i] if r else np.nan

    bx_imu, bx_acc = cell("bx", "imu", s0, 3), cell("bx", "acc", s0, 3)
    if np.isfinite(bx_imu) and np.isfinite(bx_acc):
        out.append(
            f"What the gyro buys: on {s0} the mean orientation error of EKF-RK4 B(x) is {1e3 * bx_imu:.4f} mrad with the IMU "
            f"against {1e3 * bx_acc:.4f} mrad with the accelerometer alone ({_ratio(bx_acc, bx_imu)} larger without the gyro), "
            f"and the mean position error {1e3 * cell('bx', 'imu', s0, 1):.4f} against {1e3 * cell('bx', 'acc', s0, 1):.4f} mm."
        )
    b, f = rows.get(("bound", "imu")), rows.get(("bx", "imu"))
    if b and f and s0 in b.rms and s0 in f.rms:
        out.append(
            f"On {s0}, after the first {BURN_IN} samples (the prior's transient), the RMS position error of EKF-RK4 B(x) with the IMU "
            f"is {_ratio(f.rms[s0][0], b.rms[s0][0])} its Cramér–Rao floor ({1e3 * f.rms[s0][0]:.4f} against {1e3 * b.rms[s0][0]:.4f} mm) "
            f"and its RMS orientation error {_ratio(f.rms[s0][1], b.rms[s0][1])} the floor ({1e3 * f.rms[s0][1]:.4f} against {1e3 * b.rms[s0][1]:.4f} mrad)."
        )
    e = cell("euler", "imu", s0, 1)
    if np.isfinite(e) and f:
        out.append(f"Euler's discretisation costs the paper-style filter accuracy: its mean position error on {s0} is {_ratio(e, cell('bx', 'imu', s0, 1))} EKF-RK4's.")
    t = cell("tuned", "imu", s0, 1)
    if np.isfinite(t) and np.isfinite(e):
        out.append(f"Tuning λ1…λ5 on {s0} takes its mean position error there from {1e3 * e:.4f} to {1e3 * t:.4f} mm.")
    for s, why in (("six2", "Model errors"), ("six3", "IMU calibration errors")):
        if s in scenarios and s != s0 and f and s in f.cells and s0 in f.cells:
            sentence = (
                f"{why} ({s}) take the mean position error of EKF-RK4 B(x) with the IMU to {1e3 * f.cells[s][1]:.4f} mm "
                f"({_ratio(f.cells[s][1], f.cells[s0][1])} {s0}) and its mean orientation error to {1e3 * f.cells[s][3]:.4f} mrad"
            )
            bias = rows.get(("bias", "imu"))
            if bias and s in bias.cells:
                sentence += f"; with bias states, {1e3 * bias.cells[s][1]:.4f} mm and {1e3 * bias.cells[s][3]:.4f} mrad"
            out.append(sentence + ".")
    u = rows.get(("ukf", "imu"))
    if u and f and s0 in u.cells:
        out.append(
            f"Per sample the UKF costs {u.cpu_us:.0f} µs of CPU against EKF-RK4's {f.cpu_us:.0f} µs ({_ratio(u.cpu_us, f.cpu_us)}), "
            f"for mean position errors on {s0} of {1e3 * u.cells[s0][1]:.4f} and {1e3 * f.cells[s0][1]:.4f} mm."
        )
    return " ".join(out)


@dataclasses.dataclass
class _Runs:
    """The computing half of :func:`run`, before the figures and the Markdown."""

    path: _core.SpatialTrajectory
    sims: dict[str, DataSet]
    done: dict[tuple[str, str, str], dict[str, Any]]
    tuned: Optional[Any]
    workers: int
    seed: int
    scenarios: tuple[str, ...]
    quick: bool
    elapsed: float


def _compute(
    seed: int, quick: bool, scenarios: tuple[str, ...], say: Callable[[str], None], tune_budget: Optional[int],
    workers: Optional[int], cancel: Optional[threading.Event] = None,
) -> _Runs:
    """Simulate, tune and run every job; `cancel` set makes the jobs not yet started return NaN."""
    unknown = [s for s in scenarios if s not in SIX_SCENARIOS]
    if unknown or not scenarios:
        raise ParameterError(f"six-axis scenarios must be some of {', '.join(SIX_SCENARIOS)}, got {', '.join(scenarios) or 'none'}")
    workers = workers if workers is not None else min(4, os.cpu_count() or 1)
    if workers < 1:
        raise ParameterError(f"workers must be at least 1, got {workers}")
    budget = tune_budget if tune_budget is not None else (6 if quick else 30)
    if budget < 0:
        raise ParameterError(f"tune_budget must be at least 0, got {budget}")
    from .tuning import tune

    t0 = time.perf_counter()
    ts = 5e-4
    path = report_path(quick, ts)
    imu = _core.Robot.six_axis()
    acc = imu.with_gyro(None)
    say(f"six-axis: simulating {', '.join(scenarios)} on {len(path)} samples, {workers} thread(s)")
    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        sims = dict(zip(scenarios, pool.map(lambda s: simulate(s, path, seed), scenarios)))
        logs = {(s, "imu"): d for s, d in sims.items()}
        logs.update({(s, "acc"): accelerometer_only(d, imu) for s, d in sims.items()})
        truths = {s: _core.Scenario.by_name(s).truth for s in scenarios}
        tuning = None
        if budget > 0:
            say(f"six-axis: tuning λ1…λ5 of the paper-style EKF on {scenarios[0]} (IMU), budget {budget} evaluations")
            tuning = pool.submit(
                tune, [sims[scenarios[0]]], kind="ekf", scheme="euler", noise="additive", budget=budget,
                n_samples=min(6, budget - 1), n_starts=1, seed=seed, robot=imu,
            )
        jobs = {}
        for key in ESTIMATORS:
            for sensors in SENSORS if key != "tuned" else ():
                for s in scenarios:
                    if key == "ukf" and (s not in UKF_SCENARIOS or (quick and sensors != "imu")):
                        continue
                    robot, truth = (imu, truths[s]) if sensors == "imu" else (acc, truths[s].with_gyro(None))
                    jobs[(key, sensors, s)] = pool.submit(_job, key, robot, truth, logs[(s, sensors)], None, cancel)
        say(f"six-axis: {len(jobs)} filter, smoother and bound runs")
        tuned = tuning.result() if tuning is not None else None
        if tuned is not None:
            for s in scenarios:
                jobs[("tuned", "imu", s)] = pool.submit(_job, "tuned", imu, truths[s], logs[(s, "imu")], tuned, cancel)
        done = {k: j.result() for k, j in jobs.items()}
    for k, v in done.items():
        if v["error"]:
            say(f"  six-axis: {k[0]} ({k[1]}) on {k[2]} failed: {v['error']}")
    return _Runs(path=path, sims=sims, done=done, tuned=tuned, workers=workers, seed=seed, scenarios=tuple(scenarios), quick=quick, elapsed=time.perf_counter() - t0)


def _finish(r: _Runs, out: str, say: Callable[[str], None], beside: str = "") -> SixAxisSection:
    """Rows, table, summary, figures (pyplot: call it from one thread) and Markdown;
    `beside` names what ran at the same time, for the report."""
    from . import plots

    t0 = time.perf_counter()
    os.makedirs(out, exist_ok=True)
    n, scenarios, done = len(r.path), r.scenarios, r.done
    rows: dict[tuple[str, str], SixAxisRow] = {}
    for key, (label, _) in ESTIMATORS.items():
        for sensors in SENSORS:
            mine = {k[2]: v for k, v in done.items() if k[0] == key and k[1] == sensors}
            if mine:
                rows[(key, sensors)] = SixAxisRow(
                    key=key, label=label, sensors=sensors,
                    cells={s: v["cells"] for s, v in mine.items()}, rms={s: v["rms"] for s, v in mine.items()},
                    cpu_us=1e6 * float(np.mean([v["cpu"] for v in mine.values()])) / n,
                    wall_us=1e6 * float(np.mean([v["wall"] for v in mine.values()])) / n,
                )
    ordered = list(rows.values())

    # the 3-D figure per scenario, magnified around the largest error of the filters drawn
    import matplotlib.pyplot as plt

    figures = {}
    drawn = {("euler", "imu"): "EKF-Euler, IMU", ("bx", "imu"): "EKF-RK4 B(x), IMU", ("bx", "acc"): "EKF-RK4 B(x), acc. only", ("smoother", "imu"): "RTS smoother, IMU"}
    for s in scenarios:
        est = {name: done[(k, sn, s)]["tool"] for (k, sn), name in drawn.items() if (k, sn, s) in done and done[(k, sn, s)]["tool"] is not None}
        d = r.sims[s]
        assert d.p_true is not None
        worst = np.max([np.linalg.norm(d.p_true - e, axis=1) for e in est.values()], axis=0) if est else np.zeros(len(d))
        k = int(np.argmax(worst))
        win = (max(0, k - 40), min(len(d), k + 40))
        figures[f"paths3d_{s}"] = f"paths3d_{s}.png"
        fig = plots.plot_paths_3d(
            d.p_true, est, win, os.path.join(out, figures[f"paths3d_{s}"]),
            title=f"{s}: true (grey) and estimated tool paths, magnified around the largest error (t = {d.t[win[0]]:.3f}–{d.t[win[1] - 1]:.3f} s)",
        )
        plt.close(fig)

    elapsed = r.elapsed + time.perf_counter() - t0
    table = six_axis_table(ordered, scenarios)
    summary = _summary(rows, scenarios)
    tuned = r.tuned
    reductions = [
        f"one corner of MODEL6.md's rectangle ({n} samples, {r.path.duration:.2f} s) instead of its whole 8690-sample path",
        f"the UKF on {', '.join(s for s in UKF_SCENARIOS if s in scenarios) or 'no scenario'} only" + (" and with the IMU only" if r.quick else ""),
        f"the λ tuning with {tuned.evaluations} objective evaluations (stopped: {tuned.reason}; the two-axis tunings have 600)" if tuned is not None else "no tuning",
    ]
    tuned_md = ""
    if tuned is not None:
        tuned_md = (
            f"\nTuned on {scenarios[0]} (IMU): "
            + ", ".join(f"{nm} = {v:.3g}" for nm, v in zip(tuned.names, tuned.params))
            + f"; objective {tuned.initial_objective:.4g} → {tuned.objective:.4g} mm (2-norm) in {tuned.evaluations} evaluations.\n"
        )
    failed = "".join(f"\n- {k[0]} ({k[1]}) on {k[2]} failed: {v['error']}" for k, v in done.items() if v["error"])
    (start, corner, end), _, _ = _corner(r.quick, r.path.ts)
    along = [float(np.linalg.norm(corner - start)), float(np.linalg.norm(end - corner))]
    markdown = f"""## The six-axis robot (MODEL6.md): tool position (mm) and orientation (mrad) errors

The corner ({corner[0]:.3f}, {corner[1]:.3f}, {corner[2]:.3f}) m of MODEL6.md's rectangle, {1e3 * along[0]:.0f} mm along its first side to it and {1e3 * along[1]:.0f} mm along the second
({r.path.description}); {n} samples at Ts = {r.path.ts * 1e3} ms, seed {r.seed}; this section took {elapsed:.1f} s (wall) on {r.workers} thread(s){beside}.
Each estimator runs with the IMU (accelerometer + gyro) and with the accelerometer alone (the robot without its gyro). Position
error ‖p − p̂‖, orientation error ∠(R̂ᵀR), max and mean over the samples; the Cramér–Rao row gives the floors on the RMS errors
(its max is at the first sample, where the prior sets it). µs/sample: the CPU time of the run divided by its samples (mean over the
scenarios it ran on), measured in this run.

To fit `reproduce` into a minute: {'; '.join(reductions)}.

{table}
{tuned_md}
{summary}
{failed}
""" + "\n".join(f"![{k}]({v})" for k, v in figures.items()) + "\n"
    say(f"six-axis: done ({elapsed:.1f} s)")
    return SixAxisSection(
        rows=ordered, scenarios=scenarios, samples=n, path=r.path.description, table=table, summary=summary,
        reductions=reductions, figures=figures, tuned=tuned, elapsed=elapsed, markdown=markdown,
    )


def run(
    out: str = "flexrobot-report",
    seed: int = 0,
    quick: bool = False,
    scenarios: tuple[str, ...] = SIX_SCENARIOS,
    progress: Optional[Callable[[str], None]] = None,
    tune_budget: Optional[int] = None,
    workers: Optional[int] = None,
) -> SixAxisSection:
    """Simulate six1–six3 on :func:`report_path`, run every estimator with and without the gyro, and draw the paths.

    Each scenario is simulated once with `seed` (the IMU's log; the accelerometer-only
    log is it without the gyro rows, :func:`accelerometer_only`). Position errors are
    e_p = ‖p_true − p(q̂a)‖, orientation errors e_R = ∠(R(q̂a)ᵀ R(qa)) with the true arm
    angles qa of the log and the filter robot's kinematics (the truth's too in
    six1–six3); the RMS errors √(mean e²) leave out the first :data:`BURN_IN` samples.
    The bound uses the scenario's true robot and the filter's noise. The paper's λ1…λ5
    are tuned on six1 with the IMU (EKF-Euler, additive Q) and evaluated on every
    scenario. The runs are spread over `workers` threads.

    Parameters
    ----------
    out : str, default "flexrobot-report"
        Directory of the figures ``paths3d_<scenario>.png`` (created if missing).
    seed : int, default 0
        Seed of the simulations (and of the tuning's sampling).
    quick : bool, default False
        The shorter path of :func:`report_path`, the UKF with the IMU only and a tuning
        budget of 6 evaluations.
    scenarios : tuple of str, default SIX_SCENARIOS
        A subset of "six1", "six2", "six3"; the first is the one the summary and the
        tuning use.
    progress : callable, optional
        Called with a one-line message per step; silent if None.
    tune_budget : int, optional
        Objective evaluations of the λ tuning: 30 (6 with `quick`) if None; 0 skips it.
    workers : int, optional
        Threads running the filters at once; the number of CPUs (at most 4) if None.

    Returns
    -------
    SixAxisSection
        The table, its reading, the figures and the record.

    Raises
    ------
    ParameterError
        If a scenario is not one of six1–six3, `workers` < 1 or `tune_budget` < 0.
    """
    say = progress or (lambda _m: None)
    return _finish(_compute(seed, quick, tuple(scenarios), say, tune_budget, workers), out, say)
