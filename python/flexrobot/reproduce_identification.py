"""The report's "Identification" section: the robot identified from its own logs, and its
parameters tracked online.

Offline (:func:`flexrobot.identify`), per scenario: an excitation log of random
rest-to-rest moves (about 10 s; another path and other seeds than the reference path's),
the parameters identified from its ``u`` and ``z`` alone, then the reference path filtered
by EKF-RK4 B(x) with the nominal, the identified and the true robot:

- sim2: every joint's k1, k3, d, fv, fc, Jm, the second link's mass and the
  accelerometer's bias, offset and rotation (22 parameters);
- sim3: the accelerometer's bias, offset and rotation (9).

With ``six_axis=True`` (about 40 minutes more) also the six-axis scenarios of MODEL6.md
from multisine excitations (:data:`SIX_EXCITATIONS`: f0 0.2 Hz, 3 harmonics per joint,
seed 3, simulated with seed 8 + seed), filtered on their reference paths against six1:

- six3: the accelerometer's and the gyro's bias and rotation and the accelerometer's
  offset (15 parameters), from 6 s at 0.15 rad;
- six2: every joint's k1, k3, d, fv, fc, Jm, the spindle's mass, its centre of mass
  along the flange axis and its three moments of inertia (41), from 21 s with the
  wrist at its rate limit (the wrist's cubic stiffness needs both).

Online (``Filter(estimate=["fv"])``): sim1's robot whose viscous friction steps up by
20 % on both joints 0.8 s into the reference path; how soon the estimate follows.

:func:`run` computes the section and draws its figures; ``flexrobot reproduce
--identification`` adds it to the report (it takes about a minute of the machine's two
cores, so the default report, which must take under a minute, leaves it out).
"""

from __future__ import annotations

import dataclasses
import os
import time
from typing import Callable, Optional

import numpy as np

from . import _core
from .data import DataSet
from .estimation import Filter
from .identification import IdentifyResult, identify, multisine_excitation
from .simulation import scenario, simulate

__all__ = [
    "IdentificationSection", "run", "PARAMETERS", "SIX_PARAMETERS", "SIX_EXCITATIONS", "SIX_AXIS_VELOCITY_LIMITS",
    "true_values", "parameter_table", "tracking_time", "identify_six_axis",
]

TS = 5e-4
#: The box of the excitation moves (tool x, z in m), inside the two-axis robot's reach.
BOX = ((1.15, 0.65), (1.5, 1.1))
#: What is identified per scenario.
PARAMETERS = {
    "sim2": ["k1", "k3", "d", "fv", "fc", "jm", "mass[1]", "acc_bias", "acc_offset", "acc_rotation"],
    "sim3": ["acc_bias", "acc_offset", "acc_rotation"],
}
#: What is identified per six-axis scenario (MODEL6.md).
SIX_PARAMETERS = {
    "six3": ["acc_bias", "acc_offset", "acc_rotation", "gyro_bias", "gyro_rotation"],
    # the last link merges spindle and tool: a heavier tool changes its inertia in ways
    # its mass and centre of mass alone cannot express
    "six2": ["k1", "k3", "d", "fv", "fc", "jm", "mass[5]", "com_x[5]", "inertia_xx[5]", "inertia_yy[5]", "inertia_zz[5]"],
}
#: The six-axis URDF's joint rate limits, ``<limit velocity>`` (rad/s).
SIX_AXIS_VELOCITY_LIMITS = (2.1468, 2.0071, 1.9548, 3.1241, 3.0020, 3.8223)
#: The multisine excitation per six-axis scenario (:func:`multisine_excitation`'s
#: arguments; f0 0.2 Hz, 3 harmonics per joint, seed 3). six2's wrist moves 0.24 rad,
#: which its rate limit allows, over 4 periods (21 s with the ramps): at the nominal
#: robot :func:`excitation_information` predicts σ(k3 of joint 6) 5.7 % from six3's
#: 6 s excitation simulated on six2, 2.3 % from 6 s with the wrist at its limit and
#: 1.2 % from 4 periods of it; at the true robot, 2.53 % from the 4 periods, what the
#: identification then reports (its k3 came back 0.56 % off).
SIX_EXCITATIONS = {
    "six3": {"amplitude": 0.15, "base_frequency": 0.2, "seed": 3},
    "six2": {"amplitude": [0.15] * 5 + [0.24], "base_frequency": 0.2, "periods": 4, "seed": 3,
             "velocity_limits": SIX_AXIS_VELOCITY_LIMITS},
}
#: The online step: when (s) and by how much the true viscous friction changes.
STEP_AT, STEP = 0.8, 1.2


@dataclasses.dataclass(frozen=True)
class IdentificationSection:
    """What :func:`run` made.

    Attributes
    ----------
    results : dict
        Scenario name → its :class:`IdentifyResult`.
    truth : dict
        Scenario name → the true value of each identified parameter, by name.
    tool_errors : dict
        Scenario name → mean tool error (m) on its reference path with the "nominal",
        "identified" and "true" robot; and "sim1" → {"nominal": …}.
    log_seconds : dict
        Scenario name → the excitation log's length (s).
    seconds : dict
        Scenario name → the identification's wall time (s).
    tracking : dict
        Parameter name → seconds from the step until the online estimate stays within
        20 % of the step of the new value (inf if it never does).
    tables : dict
        "sim2", "sim3" → Markdown parameter tables; "tool" → the tool-error table.
    figures : dict
        Figure key → file name in the report directory.
    markdown : str
        The section.
    elapsed : float
        Wall time (s).
    """

    results: dict[str, IdentifyResult]
    truth: dict[str, dict[str, float]]
    tool_errors: dict[str, dict[str, float]]
    log_seconds: dict[str, float]
    seconds: dict[str, float]
    tracking: dict[str, float]
    tables: dict[str, str]
    figures: dict[str, str]
    markdown: str
    elapsed: float


def true_values(robot: _core.Robot, names: list[str]) -> dict[str, float]:
    """The value of each parameter of `names` ("k1[0]", …) in `robot`.

    Parameters
    ----------
    robot : Robot
        E.g. a scenario's true robot.
    names : list of str
        Parameter names, as :func:`identify` takes them.

    Returns
    -------
    dict
        Name (one per parameter, "k1" expanded to "k1[0]", "k1[1]") → value (SI units).

    Examples
    --------
    >>> import flexrobot
    >>> from flexrobot.reproduce_identification import true_values
    >>> true_values(flexrobot.scenario("sim2").truth, ["fv"])
    {'fv[0]': 180.0, 'fv[1]': 96.0}
    """
    expanded, values = _core.parameter_values(robot, list(names))
    return dict(zip(expanded, values))


def parameter_table(r: IdentifyResult, truth: dict[str, float]) -> str:
    """Parameter, true, nominal, identified ± σ, error and error/σ as a Markdown table.

    Parameters
    ----------
    r : IdentifyResult
        What :func:`flexrobot.identify` returned.
    truth : dict of str to float
        The true value of every parameter of `r` (:func:`true_values`).

    Returns
    -------
    str
        The table, one row per parameter; the error in % of the true value (absolute
        where that is zero), and "not identifiable" where the logs do not determine it.
    """
    rows = ["| parameter | true | nominal | identified ± σ | error | error/σ |", "|---|---|---|---|---|---|"]
    for n, v0, v, s in zip(r.names, r.nominal, r.estimate, r.std_error):
        t = truth[n]
        if n in r.not_identifiable:
            rows.append(f"| {n} | {t:.5g} | {v0:.5g} | not identifiable | | |")
            continue
        err = f"{100 * (v - t) / t:+.2f} %" if t else f"{v - t:+.3g}"
        rows.append(f"| {n} | {t:.5g} | {v0:.5g} | {v:.5g} ± {s:.3g} | {err} | {abs(v - t) / s:.2f} |")
    return "\n".join(rows)


def _tool_error(robot: _core.Robot, data: DataSet) -> float:
    return float(Filter(robot, scheme="rk4", noise="torque").run(data).tool_error(data).mean())


def tracking_time(t: np.ndarray, value: np.ndarray, new: float, step: float, at: float) -> float:
    """Seconds from `at` until an online estimate settles within 20 % of a step at its new value.

    Parameters
    ----------
    t : ndarray, shape (n_samples,)
        Sample times (s).
    value : ndarray, shape (n_samples,)
        The estimate per sample.
    new : float
        The value after the step.
    step : float
        The size of the step (new − old).
    at : float
        When the step happened (s).

    Returns
    -------
    float
        The time (s) after `at` from which |value − new| < 0.2 |step| to the end; 0 if it
        always is, inf if it never settles.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.reproduce_identification import tracking_time
    >>> t = np.arange(10.0)
    >>> tracking_time(t, np.where(t < 6, 0.0, 1.0), new=1.0, step=1.0, at=2.0)
    4.0
    """
    bad = np.where((t >= at) & (np.abs(value - new) > 0.2 * abs(step)))[0]
    if len(bad) and bad[-1] == len(t) - 1:
        return float("inf")
    return float(t[bad[-1] + 1] - at) if len(bad) else 0.0


def identify_six_axis(
    seed: int = 0, budget: int = 1500, progress: Optional[Callable[[str], None]] = None
) -> dict[str, dict]:
    """Identify six3 and six2 (:data:`SIX_PARAMETERS`) from a multisine excitation log each (:data:`SIX_EXCITATIONS`).

    Parameters
    ----------
    seed : int, default 0
        The reference paths' seed; the excitation logs are simulated with 8 + seed.
    budget : int, default 1500
        Likelihood evaluations per identification.
    progress : callable, optional
        Called with a one-line message per step.

    Returns
    -------
    dict
        ``results``, ``truths``, ``tables`` (Markdown, per scenario), ``errors`` (mean
        tool error in m on the reference path with the nominal, identified and true
        robot, per scenario, and ``six1``'s), ``seconds``, ``log_seconds``.
    """
    say = progress or (lambda message: None)
    six = _core.Robot.six_axis()
    six1 = simulate("six1", seed=seed)
    out: dict[str, dict] = {k: {} for k in ("results", "truths", "tables", "errors", "seconds", "log_seconds")}
    out["errors"]["six1"] = {"nominal": _tool_error(six, six1)}
    for name, params in SIX_PARAMETERS.items():
        sc = scenario(name)
        log = simulate(sc, multisine_excitation(six, **SIX_EXCITATIONS[name]), seed=8 + seed)
        out["log_seconds"][name] = len(log) * TS
        say(f"identification: {name}, {len(params)} kinds of parameter from a {len(log) * TS:.1f} s multisine log")
        t0 = time.perf_counter()
        r = identify(log, params, robot=six, budget=budget)
        if r.interrupted:
            raise KeyboardInterrupt
        out["seconds"][name] = time.perf_counter() - t0
        out["results"][name] = r
        out["truths"][name] = true_values(sc.truth, params)
        out["tables"][name] = parameter_table(r, out["truths"][name])
        ref = simulate(sc, seed=seed)
        out["errors"][name] = {label: _tool_error(robot, ref) for label, robot in
                               [("nominal", six), ("identified", r.robot), ("true", sc.truth)]}
        say(f"identification: {name} done in {out['seconds'][name]:.1f} s ({r.evaluations} filter runs, {r.reason})")
    return out


def run(
    out: str = "flexrobot-report",
    seed: int = 0,
    quick: bool = False,
    progress: Optional[Callable[[str], None]] = None,
    budget: int = 400,
    six_axis: bool = False,
) -> IdentificationSection:
    """Identify sim2 and sim3 from excitation logs, track a friction step online, draw the figures.

    Parameters
    ----------
    out : str, default "flexrobot-report"
        Directory of the figures (created if missing).
    seed : int, default 0
        The reference paths' seed (as in the rest of the report); the moves' is 11 + seed,
        the excitation logs' 7 + seed, the friction step's 3 + seed.
    quick : bool, default False
        Excitation logs of 12 moves (about 5 s) instead of 30 (about 10 s).
    progress : callable, optional
        Called with a one-line message per step.
    budget : int, default 400
        Likelihood evaluations per identification.
    six_axis : bool, default False
        Also six3 and six2 (:func:`identify_six_axis`, about 40 minutes).

    Returns
    -------
    IdentificationSection

    Examples
    --------
    >>> from flexrobot import reproduce_identification
    >>> sec = reproduce_identification.run(out="report", quick=True)   # doctest: +SKIP
    >>> print(sec.tables["tool"])                                       # doctest: +SKIP
    """
    import matplotlib.pyplot as plt

    from . import plots

    say = progress or (lambda message: None)
    t_start = time.perf_counter()
    os.makedirs(out, exist_ok=True)
    nominal = _core.Robot.nominal()
    n_moves = 12 if quick else 30
    moves = _core.Trajectory.random_moves(nominal, *BOX, n_moves, seed=11 + seed, ts=TS)
    sim1 = simulate("sim1", seed=seed)
    errors: dict[str, dict[str, float]] = {"sim1": {"nominal": _tool_error(nominal, sim1)}}
    results, truths, log_s, secs, tables, figures = {}, {}, {}, {}, {}, {}
    tool_traces: dict[str, np.ndarray] = {}
    sim2_t = np.zeros(0)
    for name, params in PARAMETERS.items():
        sc = scenario(name)
        log = simulate(sc, moves, seed=7 + seed)
        log_s[name] = len(log) * TS
        say(f"identification: {name}, {len(params)} kinds of parameter from a {log_s[name]:.1f} s excitation log")
        t0 = time.perf_counter()
        r = identify(log, params, robot=nominal, budget=budget)
        if r.interrupted:
            raise KeyboardInterrupt  # Ctrl-C stopped the search: stop the section with it
        secs[name] = time.perf_counter() - t0
        results[name] = r
        truths[name] = true_values(sc.truth, params)
        tables[name] = parameter_table(r, truths[name])
        ref = simulate(sc, seed=seed)
        errors[name] = {}
        for label, robot in [("nominal", nominal), ("identified", r.robot), ("true", sc.truth)]:
            est = Filter(robot, scheme="rk4", noise="torque").run(ref)
            errors[name][label] = float(est.tool_error(ref).mean())
            if name == "sim2":
                tool_traces[f"{label} robot"] = est.tool_error(ref)
        say(f"identification: {name} done in {secs[name]:.1f} s ({r.evaluations} filter runs, {r.reason})")
        if name == "sim2":
            sim2_t = ref.t

    # the online step
    fv = true_values(nominal, ["fv"])
    hot = nominal.with_joints([{"viscous_friction": STEP * v} for v in fv.values()])
    stepped = simulate(scenario("sim1").with_change(STEP_AT, hot), seed=3 + seed)
    online = Filter(scheme="rk4", noise="torque", estimate=["fv"])
    est = online.run(stepped)
    tracks = online.parameter_estimates(est)
    true_tracks = {n: np.where(stepped.t >= STEP_AT, STEP * v, v) for n, v in fv.items()}
    tracking = {n: tracking_time(stepped.t, tracks[n][0], STEP * fv[n], (STEP - 1) * fv[n], STEP_AT) for n in fv}
    online_error = float(est.tool_error(stepped).mean())
    fixed_error = _tool_error(nominal, stepped)

    six = identify_six_axis(seed=seed, progress=say) if six_axis else None
    if six is not None:
        for key in ("results", "truths", "tables", "seconds", "log_seconds"):
            {"results": results, "truths": truths, "tables": tables, "seconds": secs, "log_seconds": log_s}[key].update(six[key])
        errors.update(six["errors"])

    rows = ["| scenario | nominal robot | identified robot | true robot | identified / sim1 (six1) |", "|---|---|---|---|---|"]
    for name in list(PARAMETERS) + (list(SIX_PARAMETERS) if six else []):
        e, base = errors[name], errors["six1" if name.startswith("six") else "sim1"]["nominal"]
        rows.append(f"| {name} | {1e3 * e['nominal']:.4f} | {1e3 * e['identified']:.4f} | {1e3 * e['true']:.4f} | {e['identified'] / base:.2f}× |")
    tables["tool"] = "\n".join(rows)
    e1 = errors["sim1"]["nominal"]

    figures["identification_tool_error"] = "identification_tool_error.png"
    fig = plots.plot_tool_errors(sim2_t, tool_traces, os.path.join(out, figures["identification_tool_error"]),
                                 title="sim2 reference path, EKF-RK4 B(x): before and after identification")
    plt.close(fig)
    figures["online_friction"] = "online_friction.png"
    fig = plots.plot_parameter_tracks(stepped.t, tracks, true_tracks, os.path.join(out, figures["online_friction"]),
                                      title=f"fv estimated online (±2σ); the true fv steps ×{STEP} at t = {STEP_AT} s")
    plt.close(fig)

    elapsed = time.perf_counter() - t_start
    r2, r3 = results["sim2"], results["sim3"]
    markdown = f"""## Identification: the robot from its own logs

Each scenario's parameters identified from an excitation log of {log_s['sim2']:.1f} s ({n_moves} random rest-to-rest moves,
seed {11 + seed}, simulated with seed {7 + seed}; only its motor torques u and measurements z are used, never the tool's truth) by
maximum likelihood on the EKF-RK4 B(x) innovations (`flexrobot.identify`, the prediction-error method); then the reference path
(seed {seed}, as in the tables above) filtered by EKF-RK4 B(x) with the default covariances and the nominal, the identified and the true robot. σ is
the standard error from the Fisher information; "not identifiable" means these logs do not determine it (the accelerometer's
y axis is not measured, and a rotation about it is all a planar arm's accelerometer can see). This section took {elapsed:.1f} s.

### sim2: model and sensor errors ({len(r2.names)} parameters, {secs['sim2']:.1f} s, {r2.evaluations} filter runs, stopped: {r2.reason})

{tables['sim2']}

### sim3: the accelerometer's mounting and bias ({len(r3.names)} parameters, {secs['sim3']:.1f} s, {r3.evaluations} filter runs, stopped: {r3.reason})

{tables['sim3']}

### Mean tool error (mm) on the reference path, before and after

{tables['tool']}

sim1 (the nominal robot is the truth): {1e3 * e1:.4f} mm.{_six_markdown(six, results)}

### Online: a friction step tracked

sim1's robot with its viscous friction ×{STEP} on both joints from t = {STEP_AT} s; `Filter(scheme="rk4", noise="torque",
estimate=["fv"])` (ln fv random walk 0.05/√s) starts from the nominal friction. Time from the step until the estimate stays within
20 % of the step of the new value: {', '.join(f'{n} {v:.2f} s' for n, v in tracking.items())}. Mean tool error {1e3 * online_error:.4f} mm,
against {1e3 * fixed_error:.4f} mm for the same filter keeping the nominal friction.

![identification_tool_error]({figures['identification_tool_error']})
![online_friction]({figures['online_friction']})
"""
    say(f"identification: done ({elapsed:.1f} s)")
    return IdentificationSection(
        results=results, truth=truths, tool_errors=errors, log_seconds=log_s, seconds=secs, tracking=tracking,
        tables=tables, figures=figures, markdown=markdown, elapsed=elapsed,
    )


def _six_markdown(six: Optional[dict], results: dict) -> str:
    """The six-axis subsections of the section's Markdown ('' without them)."""
    if six is None:
        return ""
    parts = [f" six1: {1e3 * six['errors']['six1']['nominal']:.4f} mm.", ""]
    for name, what in (("six3", "the IMU's mounting and biases"), ("six2", "model errors")):
        r = results[name]
        parts += [
            f"### {name}: {what} ({len(r.names)} parameters from a {six['log_seconds'][name]:.1f} s multisine log, "
            f"{six['seconds'][name]:.1f} s, {r.evaluations} filter runs, stopped: {r.reason})",
            "",
            six["tables"][name],
            "",
        ]
    return "\n".join(parts)

