"""``flexrobot reproduce``: the paper's study (Table 3.1, Figures 3.1–3.2) and what goes
beyond it, on the embedded default robot, in one command.

1. Simulate sim1, sim2, sim3 on the reference path (the paper's Figure 3.1).
2. Tune Cov1–Cov3 with the paper's filter (EKF, Euler, additive Q, λ1…λ5) on each, and
   evaluate all nine combinations: Table 3.1, the best of each row marked.
3. Per scenario, what goes beyond the paper: Euler vs RK4 vs sub-steps, additive vs B(x)
   noise, EKF vs UKF, bias states, the RTS smoother, the Cramér–Rao floor, ALS vs
   supervised tuning, and held-out paths.
4. The six-axis robot of MODEL6.md with its IMU (:mod:`flexrobot.reproduce_six`):
   estimators × six1–six3, with and without the gyro, tool position and orientation
   errors, time per sample and a 3-D figure; it runs in a thread beside steps 1–3.
5. Figures (PNG) and a Markdown report in ``--out``.

``quick=True`` (``--quick``) runs the same steps on shortened paths with small budgets.
"""

from __future__ import annotations

import concurrent.futures
import dataclasses
import os
import platform
import sys
import threading
import time
from typing import Any, Callable, Optional

import numpy as np

from . import _core, reproduce_six
from .data import DataSet
from .errors import ParameterError
from .estimation import Filter
from .simulation import simulate, tool_deflection

__all__ = ["SCENARIOS", "BEYOND_FILTERS", "BEYOND_EXTRAS", "PAPER_FILTER", "Progress", "table_3_1", "run"]

#: The scenarios of Table 3.1, in its row order.
SCENARIOS: tuple[str, ...] = ("sim1", "sim2", "sim3")
#: The filters of the table beyond the paper, by the key ``--filters`` takes:
#: (label, :class:`Filter` keyword arguments, evaluations of f per sample).
BEYOND_FILTERS: dict[str, tuple[str, dict[str, Any], int]] = {
    "euler": ("EKF-Euler, additive Q (paper, untuned)", dict(kind="ekf", scheme="euler", noise="additive"), 1),
    "euler4": ("EKF-Euler ×4 sub-steps, additive Q", dict(kind="ekf", scheme="euler", substeps=4, noise="additive"), 4),
    "rk4": ("EKF-RK4, additive Q", dict(kind="ekf", scheme="rk4", noise="additive"), 4),
    "bx": ("EKF-RK4, B(x) noise (4.2)", dict(kind="ekf", scheme="rk4", noise="torque"), 4),
    "ukf": ("UKF-RK4, augmented torque noise", dict(kind="ukf", scheme="rk4", noise="torque"), 4 * 25),
    "bias": ("EKF-RK4, B(x) noise + bias states", dict(kind="ekf", scheme="rk4", noise="torque", bias=True), 4),
}
#: The further rows, by key: the RTS smoother, the Cramér–Rao floor, ALS tuning,
#: held-out paths and Table 3.1 again with the tuned EKF-RK4 with B(x) noise.
BEYOND_EXTRAS: tuple[str, ...] = ("smoother", "bound", "als", "heldout", "tuned-rk4")
#: The paper's filter: EKF, forward Euler, additive Q.
PAPER_FILTER: dict[str, Any] = dict(kind="ekf", scheme="euler", noise="additive")


@dataclasses.dataclass
class Progress:
    """A progress reporter for :func:`run`: one line per step with the elapsed time.

    Lines go to stderr, so that tables printed to stdout stay clean.

    Parameters
    ----------
    quiet : bool, default False
        Print nothing.
    start : float, optional
        The ``time.perf_counter()`` the elapsed times count from; now by default.

    Examples
    --------
    >>> from flexrobot.reproduce import Progress
    >>> say = Progress(quiet=True)
    >>> say("tuning Cov1")         # prints "[   0.0 s] tuning Cov1" to stderr unless quiet
    """

    quiet: bool = False
    start: float = dataclasses.field(default_factory=time.perf_counter)

    def __call__(self, message: str) -> None:
        """Print a message after the seconds elapsed since `start`, unless quiet.

        Parameters
        ----------
        message : str
            One line, without the newline.
        """
        if not self.quiet:
            print(f"[{time.perf_counter() - self.start:6.1f} s] {message}", file=sys.stderr, flush=True)


def _mm(v: float) -> str:
    return f"{1e3 * v:.3f}" if np.isfinite(v) else "diverged"


def table_3_1(results: dict[str, dict[str, tuple[float, float]]]) -> str:
    """Table 3.1 in Markdown: the smallest max (bold) and mean (italic) of each row marked.

    Parameters
    ----------
    results : dict of str to dict of str to (float, float)
        Per scenario (row), per covariance set (column pair), the (max, mean) tool error
        in m; NaN prints as "diverged". Every row has the same columns.

    Returns
    -------
    str
        The table, values in mm with three decimals.

    Examples
    --------
    >>> from flexrobot.reproduce import table_3_1
    >>> print(table_3_1({"sim1": {"Cov1": (2e-5, 1e-5), "Cov2": (3e-5, 0.9e-5)}}))
    | | Cov1 max | Cov1 mean | Cov2 max | Cov2 mean |
    |---|---|---|---|---|
    | Sim1 | **0.020** | 0.010 | 0.030 | *0.009* |
    """
    covs = list(next(iter(results.values())).keys())
    head = "| | " + " | ".join(f"{c} max | {c} mean" for c in covs) + " |"
    lines = [head, "|---|" + "---|---|" * len(covs)]
    for sim, row in results.items():
        mx = [row[c][0] for c in covs]
        mn = [row[c][1] for c in covs]
        best_max, best_mean = int(np.nanargmin(mx)), int(np.nanargmin(mn))
        cells = []
        for i, c in enumerate(covs):
            a, b = _mm(row[c][0]), _mm(row[c][1])
            cells += [f"**{a}**" if i == best_max else a, f"*{b}*" if i == best_mean else b]
        lines.append(f"| {sim.capitalize()} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _errors(f: Filter, d: DataSet) -> tuple[float, float, np.ndarray]:
    try:
        e = f.run(d).tool_error(d)
        return float(e.max()), float(e.mean()), e
    except Exception:
        return float("nan"), float("nan"), np.full(len(d), np.nan)


def run(
    out: str = "flexrobot-report",
    seed: int = 0,
    quick: bool = False,
    scenarios: tuple[str, ...] = SCENARIOS,
    beyond: bool = True,
    progress: Optional[Callable[[str], None]] = None,
    tune_budget: Optional[int] = None,
    filters: Optional[tuple[str, ...]] = None,
    six_axis: bool = True,
    six_scenarios: tuple[str, ...] = reproduce_six.SIX_SCENARIOS,
    six_tune_budget: Optional[int] = None,
    identification: bool = False,
    identification_six_axis: bool = False,
) -> dict[str, Any]:
    """Run the study: simulate, tune, evaluate, and write the report and figures.

    Parameters
    ----------
    out : str, default "flexrobot-report"
        Directory of ``report.md`` and the PNG figures (created if missing).
    seed : int, default 0
        Seed of the simulations and tunings (scenario i's tuning uses ``seed + i``).
    quick : bool, default False
        A shortened path (the reference path's first two corners) and budgets of 60
        evaluations: the same steps in a fraction of the time.
    scenarios : tuple of str, default SCENARIOS
        A subset of "sim1", "sim2", "sim3".
    beyond : bool, default True
        Also the table beyond the paper; False gives Table 3.1 and its figures only.
    progress : callable, optional
        Called with a one-line message per step; a :class:`Progress` if None.
    tune_budget : int, optional
        Objective evaluations per tuning; 600 (60 with `quick`) if None.
    filters : tuple of str, optional
        The rows beyond the paper, by the keys of :data:`BEYOND_FILTERS` and
        :data:`BEYOND_EXTRAS`; all if None.
    six_axis : bool, default True
        Also the six-axis section (:func:`flexrobot.reproduce_six.run`), computed in a
        thread beside the two-axis study (the filters release the GIL) and drawn after it.
    six_scenarios : tuple of str, default ("six1", "six2", "six3")
        Its scenarios.
    six_tune_budget : int, optional
        Objective evaluations of its λ tuning (30, or 6 with `quick`, if None; 0: none).
    identification : bool, default False
        Also the section "Identification" (:func:`flexrobot.reproduce_identification.run`):
        sim2 and sim3 identified from excitation logs, and a friction step tracked
        online. It runs after the rest (it uses both cores) and takes about a minute, so
        the default report, which fits in one, leaves it out.
    identification_six_axis : bool, default False
        With `identification`, also six3 and six2 identified from a multisine log
        (:func:`flexrobot.reproduce_identification.identify_six_axis`, about 40 minutes).

    Returns
    -------
    dict
        ``table_3_1`` and ``table_3_1_rk4`` and ``beyond`` and ``six_axis_table``
        (Markdown tables, "" when not made), ``t31`` (the (max, mean) errors in m of
        Table 3.1, by scenario and covariance set), ``tuned`` (the :class:`TuneResult`
        per "Cov1"…), ``six_axis`` (the :class:`~flexrobot.reproduce_six.SixAxisSection`
        or None), ``figures`` (figure key to file name), ``report`` (the report's path),
        ``elapsed`` (s) and ``elapsed_two_axis`` (s, the two-axis study alone), and
        ``identification`` (the
        :class:`~flexrobot.reproduce_identification.IdentificationSection` or None).

    Raises
    ------
    ParameterError
        If `filters` has an unknown key, or a six-axis setting is invalid.

    Examples
    --------
    >>> from flexrobot import reproduce
    >>> res = reproduce.run(out="report", quick=True, scenarios=("sim1",))  # doctest: +SKIP
    >>> print(res["table_3_1"])                                             # doctest: +SKIP
    """
    say = progress or Progress()
    chosen = set(filters) if filters else set(BEYOND_FILTERS) | set(BEYOND_EXTRAS)
    unknown = chosen - set(BEYOND_FILTERS) - set(BEYOND_EXTRAS)
    if unknown:
        raise ParameterError(f"unknown filter key(s) {', '.join(sorted(unknown))}; known: {', '.join(list(BEYOND_FILTERS) + list(BEYOND_EXTRAS))}")
    bad = [s for s in six_scenarios if s not in reproduce_six.SIX_SCENARIOS]
    if six_axis and (bad or not six_scenarios):
        raise ParameterError(f"six-axis scenarios must be some of {', '.join(reproduce_six.SIX_SCENARIOS)}, got {', '.join(six_scenarios) or 'none'}")
    os.makedirs(out, exist_ok=True)
    t_start = time.perf_counter()
    # the six-axis section computes beside the two-axis study: most of the latter's
    # work is one filter at a time, so the second core is free for it
    six_pool = concurrent.futures.ThreadPoolExecutor(max_workers=1) if six_axis else None
    six_future, cancel = None, threading.Event()
    if six_pool is not None:
        six_future = six_pool.submit(reproduce_six._compute, seed, quick, tuple(six_scenarios), say, six_tune_budget, None, cancel)
    try:
        res = _two_axis(out, seed, quick, scenarios, beyond, say, tune_budget, chosen, t_start)
        six = reproduce_six._finish(six_future.result(), out, say, ", beside the two-axis study") if six_future is not None else None
    except BaseException:
        cancel.set()  # Ctrl-C or a failure: the six-axis runs not yet started are skipped
        raise
    finally:
        if six_pool is not None:
            six_pool.shutdown(wait=False, cancel_futures=True)
    ident = None
    if identification:
        from . import reproduce_identification

        ident = reproduce_identification.run(out, seed, quick, say, six_axis=identification_six_axis)
    elapsed = time.perf_counter() - t_start
    report = res.pop("report_text").replace("{elapsed}", f"{elapsed:.1f}")
    if six is not None:
        report = report.replace("## Figures\n", six.markdown + "\n## Figures\n")
    if ident is not None:
        cov = f"Cov{scenarios.index('sim2') + 1}" if "sim2" in scenarios else ""
        tuned = res["t31"].get("sim2", {}).get(cov)
        paper = (f"\nThe paper's filter tuned on sim2 (Table 3.1, {cov}) has {1e3 * tuned[1]:.4f} mm on sim2; the identified robot's "
                 f"EKF-RK4 B(x) {ident.tool_errors['sim2']['identified'] / tuned[1]:.2f}× that.\n") if tuned else ""
        report = report.replace("## Figures\n", ident.markdown + paper + "\n## Figures\n")
    with open(os.path.join(out, "report.md"), "w") as f:
        f.write(report)
    say(f"done in {elapsed:.1f} s")
    return {
        **res, "six_axis": six, "six_axis_table": six.table if six is not None else "", "identification": ident,
        "elapsed": elapsed, "report": os.path.join(out, "report.md"),
        "figures": {**res["figures"], **(six.figures if six is not None else {})},
    }


def _two_axis(
    out: str, seed: int, quick: bool, scenarios: tuple[str, ...], beyond: bool, say: Callable[[str], None],
    tune_budget: Optional[int], chosen: set[str], t_start: float,
) -> dict[str, Any]:
    """Steps 1–3 and their figures; the report's text with an ``{elapsed}`` placeholder."""
    from . import plots
    from .tuning import als, tune

    ts = 5e-4
    path = _core.Trajectory.reference_path(ts)
    if quick:
        # the first two corners only: the same robot, sensors and limits, a shorter log
        path = _core.Trajectory.polyline([(1.20, 1.05), (1.45, 1.05), (1.45, 0.80)], ts=ts)
    say(f"simulating {', '.join(scenarios)} on {path.description} ({len(path)} samples)")
    data = {s: simulate(s, path, seed) for s in scenarios}
    scen = {s: _core.Scenario.by_name(s) for s in scenarios}

    # --- Table 3.1: tune Cov1–Cov3 with the paper's filter, evaluate the nine ------------
    budget = tune_budget or (60 if quick else 600)
    tuned = {}
    for i, s in enumerate(scenarios, 1):
        say(f"tuning Cov{i} (λ1…λ5, paper's filter) on {s}, budget {budget} evaluations")
        tuned[f"Cov{i}"] = tune(
            [data[s]], **PAPER_FILTER, budget=budget, seed=seed + i,
            progress=lambda p, i=i: say(f"  Cov{i}: {p['evaluations']} evaluations, best objective {p['best']:.4f} mm (2-norm)") if p["evaluations"] % 50 == 0 else None,
        )
    say("evaluating the nine combinations")
    t31 = {s: {c: _errors(r.filter(), data[s])[:2] for c, r in tuned.items()} for s in scenarios}
    table31 = table_3_1(t31)

    # --- the same study with the better filter: EKF-RK4 with B(x) torque noise ---------
    table31_rk4, tuned_rk4 = "", {}
    if beyond and "tuned-rk4" in chosen:
        for i, s in enumerate(scenarios, 1):
            say(f"tuning Cov{i} (torque σ's and λ5, EKF-RK4 with B(x) noise) on {s}")
            tuned_rk4[f"Cov{i}"] = tune([data[s]], kind="ekf", scheme="rk4", noise="torque", budget=budget // 2, seed=seed + i)
        t31_rk4 = {s: {c: _errors(r.filter(), data[s])[:2] for c, r in tuned_rk4.items()} for s in scenarios}
        table31_rk4 = table_3_1(t31_rk4)

    # --- beyond the paper -------------------------------------------------------------
    beyond_rows: list[tuple[str, dict[str, tuple[float, float]]]] = []
    cost_rows = []
    errors_over_time = {}
    if beyond:
        say("beyond the paper: discretisation, noise models, UKF, bias states, smoother, bound")
        variants = [v for k, v in BEYOND_FILTERS.items() if k in chosen]
        for label, kw, cost in variants:
            row = {}
            for s in scenarios:
                mx, mn, e = _errors(Filter(ts=ts, **kw), data[s])
                row[s] = (mx, mn)
                if s == scenarios[0]:
                    errors_over_time[label] = e
            beyond_rows.append((label, row))
            if not kw.get("bias"):
                cost_rows.append({"name": label.split(" (")[0], "cost": cost, "mean_error": row[scenarios[0]][1]})
        row = {}
        for s in scenarios if "smoother" in chosen else ():
            f = Filter(ts=ts, kind="ekf", scheme="rk4", noise="torque")
            e = f.smooth(data[s]).tool_error(data[s])
            row[s] = (float(e.max()), float(e.mean()))
        if row:
            beyond_rows.append(("RTS smoother (EKF-RK4, B(x)), offline", row))
        row, floors = {}, {}
        for s in scenarios if "bound" in chosen else ():
            truth_filter = Filter(scen[s].truth, ts=ts, kind="ekf", scheme="rk4", noise="torque")
            b = truth_filter.crb(data[s]).tool_rms
            floors[s] = b
            row[s] = (float(b.max()), float(b.mean()))
        if row:
            beyond_rows.append(("Cramér–Rao floor (RMS; true robot and noise)", row))
        # tuning without ground truth
        row = {}
        for s in scenarios if "als" in chosen else ():
            say(f"ALS on {s}: covariances from the innovations alone (no ground truth)")
            try:
                res = als(data[s], scheme="rk4")
                row[s] = _errors(res.filter(), data[s])[:2]
            except Exception as exc:  # not identifiable, reported as such
                say(f"  ALS on {s}: {exc}")
                row[s] = (float("nan"), float("nan"))
        if row:
            beyond_rows.append(("EKF-RK4 tuned by time-varying ALS (no ground truth)", row))
        row = {s: _errors(tuned[f"Cov{i}"].filter(), data[s])[:2] for i, s in enumerate(scenarios, 1)}
        beyond_rows.append(("paper's filter tuned on the same data (Cov_i on Sim_i)", row))
        # held-out paths
        held = {} if "heldout" not in chosen else {
            "circle": _core.Trajectory.circle((1.32, 0.85), 0.12, ts=ts),
            "figure-eight": _core.Trajectory.figure_eight((1.32, 0.85), 0.15, 0.08, ts=ts),
            "random moves": _core.Trajectory.random_moves(_core.Robot.nominal(), (1.15, 0.65), (1.5, 1.1), 3 if quick else 6, seed=seed, ts=ts),
        }
        held_rows = []
        if held:
            say("held-out paths: covariances tuned on the reference path, evaluated elsewhere")
        for name, tr in held.items():
            row = {}
            for i, s in enumerate(scenarios, 1):
                d = simulate(s, tr, seed + 100)
                row[s] = _errors(tuned[f"Cov{i}"].filter(), d)[:2]
            held_rows.append((f"Cov_i on Sim_i, held-out path: {name}", row))
        beyond_rows += held_rows

    # --- figures -------------------------------------------------------------------------
    say(f"writing figures and the report to {out}/")
    figs = {}
    n = len(path)
    windows = {}
    for s in scenarios:
        est, worst = {}, []
        for c, r in tuned.items():
            try:
                tool = r.filter().run(data[s]).tool
                est[c] = tool
                worst.append(np.linalg.norm(data[s].p_true - tool, axis=1))
            except Exception:
                pass
        # magnify, like Figure 3.2, the 40 ms around the largest error of the estimates
        k = int(np.argmax(np.max(worst, axis=0))) if worst else n // 2
        win = (max(0, k - 40), min(n, k + 40))
        windows[s] = win
        figs[f"paths_{s}"] = f"paths_{s}.png"
        plots.plot_paths_magnified(
            data[s].p_true, est, win, os.path.join(out, figs[f"paths_{s}"]),
            title=f"{s.capitalize()}: true (grey) and estimated paths, t = {data[s].t[win[0]]:.3f}–{data[s].t[win[1] - 1]:.3f} s",
        )
    # Figure 3.1 with the stretch magnified for the first scenario drawn thick
    figs = {"reference_path": "reference_path.png", **figs}
    plots.plot_path(path, os.path.join(out, figs["reference_path"]), magnified=windows.get(scenarios[0]))
    figs["deflection"] = "tool_deflection.png"
    d0 = data[scenarios[0]]
    plots.plot_deflection(d0.t, tool_deflection(_core.Robot.nominal(), d0), os.path.join(out, figs["deflection"]))
    if errors_over_time:
        figs["errors"] = "tool_error_over_time.png"
        plots.plot_tool_errors(d0.t, errors_over_time, os.path.join(out, figs["errors"]), title=f"Tool error on {scenarios[0]}", floor=floors.get(scenarios[0]))
    if cost_rows:
        figs["cost"] = "error_vs_cost.png"
        plots.plot_error_vs_cost(cost_rows, os.path.join(out, figs["cost"]))

    # --- report --------------------------------------------------------------------------
    cols = list(scenarios)
    beyond_md = ""
    if beyond_rows:
        head = "| estimator | " + " | ".join(f"{c} max | {c} mean" for c in cols) + " |"
        lines = [head, "|---|" + "---|---|" * len(cols)]
        for label, row in beyond_rows:
            lines.append(f"| {label} | " + " | ".join(f"{_mm(row[c][0])} | {_mm(row[c][1])}" for c in cols) + " |")
        beyond_md = "\n".join(lines)
    elapsed = time.perf_counter() - t_start

    def describe(results):
        return "\n".join(
            f"- {c}: {', '.join(f'{n} = {v:.3g}' for n, v in zip(r.names, r.params))}; {r.evaluations} evaluations, "
            f"stopped: {r.reason}; {len(r.minima)} local minima found (objective "
            + ", ".join(f"{m['objective']:.4g}" for m in r.minima) + " mm)"
            for c, r in results.items()
        )

    lam = describe(tuned)
    rk4_section = ""
    if table31_rk4:
        rk4_section = f"""
## Table 3.1 again with EKF-RK4 and B(x) torque noise (4.2), tuned (torque σ² multipliers and λ5)

{table31_rk4}

{describe(tuned_rk4)}
"""
    machine = f"{platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}, flexrobot {_core.__version__}"
    report = f"""# flexrobot reproduce

{time.strftime('%Y-%m-%d %H:%M')} on {machine}; seed {seed}; {'quick (a shortened path)' if quick else 'full reference path'}, {len(path)} samples at Ts = {ts * 1e3} ms; wall time {{elapsed}} s, of which the two-axis study {elapsed:.1f} s; load average at its end {_load()}.

## Table 3.1: max and mean tool error (mm) of the paper's filter (EKF, Euler, additive Q)

Rows: simulated data; columns: covariances tuned (λ1…λ5) on Sim1–Sim3. Bold: the smallest max of the row; italic: the smallest mean.

{table31}

{lam}
{rk4_section}
## Beyond the paper: max and mean tool error (mm)

Untuned filters use MODEL.md's noise levels (torque σ 2 and 5 Nm, encoder 1e-6 rad, accelerometer 0.05 m/s²).

{beyond_md}

## Figures

""" + "\n".join(f"![{k}]({v})" for k, v in figs.items()) + "\n"
    say(f"two-axis study done in {elapsed:.1f} s")
    return {"table_3_1": table31, "table_3_1_rk4": table31_rk4, "beyond": beyond_md, "t31": t31, "tuned": tuned,
            "elapsed_two_axis": elapsed, "figures": figs, "report_text": report}


def _load() -> str:
    try:
        return ", ".join(f"{v:.2f}" for v in os.getloadavg()) + " (1, 5, 15 min)"
    except OSError:
        return "unknown"
