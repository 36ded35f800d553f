"""What a study found: sensitivity indices, error-vs-magnitude curves, work-area maps,
individual histograms, gathered into a Markdown report with its figures.

For each estimator the figure of merit is one metric column (the mean tool error by
default, ``<estimator>.mean``, in mm), averaged over the seeds of each design point.

- **One-at-a-time curves** (``oat`` parts): per factor, the metric against the factor's
  value, the mean over seeds with its 95 % confidence band (Student t over the seeds);
  the *doubling magnitude* is where the mean first reaches twice its value at the
  factor's base (linear interpolation between levels, walking away from the base), and
  the *swing* the largest change from the base over the range.
- **Sobol indices** (``sobol`` parts): first-order and total indices S1, ST of the
  metric to each factor, with their bootstrap 95 % confidence, by
  :func:`SALib.analyze.sobol.analyze` on Saltelli's sample.
- **Work-area map**: a ``grid`` part that varies two ``path`` factors (e.g. a circle's
  ``center_x`` and ``center_z``): the metric over those positions.
- **Individuals**: a part that varies an ``individual`` factor: the histogram of the
  metric over the robot individuals and its percentiles.

:func:`analyse` writes ``OUT/report.md`` and ``OUT/figures/*.png`` and returns the
tables as a :class:`StudyReport`.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ..errors import StudyError
from .design import oat_factors
from .runner import load_results
from .spec import StudySpec

__all__ = ["StudyReport", "analyse", "oat_curves", "sobol_indices", "doubling_magnitude"]


@dataclass
class StudyReport:
    """The analysis of a study.

    Attributes
    ----------
    spec : StudySpec
    metric : str
        The metric analysed (e.g. ``"mean"``).
    curves : dict
        ``curves[estimator][factor]``: dict of ``x``, ``mean``, ``lo``, ``hi`` arrays
        (over the levels) and ``n`` (seeds per level).
    findings : dict
        ``findings[estimator]``: rows (dicts) of factor, base error, swing, doubling
        magnitude, ranked by swing.
    sobol : dict
        ``sobol[estimator]``: rows of factor, S1, S1_conf, ST, ST_conf, ranked by ST.
    individuals : dict
        ``individuals[estimator]``: percentiles of the metric over the individuals.
    maps : dict
        ``maps[estimator]``: (x values, z values, metric grid) of the work-area map.
    failed : int
        Rows whose run failed (left out of every table).
    report : Path
        The Markdown report written.
    figures : list of Path
    """

    spec: StudySpec
    metric: str
    curves: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)
    findings: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    sobol: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    individuals: dict[str, dict[str, float]] = field(default_factory=dict)
    maps: dict[str, tuple[Any, Any, Any]] = field(default_factory=dict)
    failed: int = 0
    report: Optional[Path] = None
    figures: list[Path] = field(default_factory=list)


def _columns(table: Any) -> dict[str, np.ndarray]:
    return {name: np.asarray(table.column(name).to_numpy(zero_copy_only=False)) for name in table.column_names}


def _t95(n: int) -> float:
    if n < 2:
        return float("nan")
    from scipy.stats import t

    return float(t.ppf(0.975, n - 1))


def doubling_magnitude(x: np.ndarray, y: np.ndarray, base: float) -> float:
    """Where a curve first reaches twice its value at the base.

    Walking away from the base along the levels, on either side, with linear
    interpolation between levels; the nearer side wins.

    Parameters
    ----------
    x : ndarray
        The factor's levels.
    y : ndarray
        The metric at each.
    base : float
        The factor's base value.

    Returns
    -------
    float
        The factor's value there; NaN if the curve never doubles.

    Examples
    --------
    >>> doubling_magnitude(np.array([0.0, 0.1, 0.2]), np.array([1.0, 1.5, 3.0]), 0.0)
    0.1333...
    """
    order = np.argsort(x)
    x, y = np.asarray(x, float)[order], np.asarray(y, float)[order]
    i0 = int(np.argmin(np.abs(x - base)))
    target = 2.0 * y[i0]
    best = float("nan")
    for step in (1, -1):
        i = i0
        while 0 <= i + step < len(x):
            j = i + step
            if y[j] >= target > y[i] or (y[j] >= target and y[i] >= target):
                t = 1.0 if y[j] == y[i] else (target - y[i]) / (y[j] - y[i])
                v = x[i] + min(max(t, 0.0), 1.0) * (x[j] - x[i])
                if math.isnan(best) or abs(v - base) < abs(best - base):
                    best = float(v)
                break
            i = j
    return best


def oat_curves(spec: StudySpec, table: Any, metric: str = "mean") -> dict[str, dict[str, dict[str, Any]]]:
    """The one-at-a-time curves of every ``oat`` part (see the module docs).

    Parameters
    ----------
    spec : StudySpec
    table : pyarrow.Table
        The results (:func:`load_results`).
    metric : str
        The metric.

    Returns
    -------
    dict
        ``curves[estimator][factor]``: ``x``, ``mean``, ``lo``, ``hi``, ``n``.
    """
    c = _columns(table)
    ok = np.array([e is None for e in c["error"]])
    curves: dict[str, dict[str, dict[str, Any]]] = {e: {} for e in spec.estimators}
    for index, d in enumerate(spec.designs):
        if d.kind != "oat":
            continue
        part = d.name or d.kind
        varies = oat_factors(spec, index)
        for est in spec.estimators:
            y_all = c[f"{est}.{metric}"]
            for name in dict.fromkeys(varies):
                points = [p for p, f in enumerate(varies) if f == name]
                xs, means, los, his, ns = [], [], [], [], []
                for p in points:
                    sel = (c["part"] == part) & (c["point"] == p) & ok
                    y = y_all[sel]
                    if len(y) == 0:
                        continue
                    x = float(c[name][sel][0])
                    m = float(np.mean(y))
                    half = _t95(len(y)) * float(np.std(y, ddof=1)) / math.sqrt(len(y)) if len(y) > 1 else float("nan")
                    xs.append(x)
                    means.append(m)
                    los.append(m - half)
                    his.append(m + half)
                    ns.append(len(y))
                curves[est][name] = {
                    "x": np.array(xs), "mean": np.array(means), "lo": np.array(los), "hi": np.array(his),
                    "n": np.array(ns),
                }
    return curves


def _findings(spec: StudySpec, curves: dict[str, dict[str, dict[str, Any]]]) -> dict[str, list[dict[str, Any]]]:
    out: dict[str, list[dict[str, Any]]] = {}
    for est, per in curves.items():
        rows = []
        for name, cv in per.items():
            if len(cv["x"]) == 0:
                continue
            f = spec.factor(name)
            i0 = int(np.argmin(np.abs(cv["x"] - f.base)))
            base = float(cv["mean"][i0])
            k = int(np.argmax(np.abs(cv["mean"] - base)))
            rows.append({
                "factor": name,
                "base": base,
                "swing": float(cv["mean"][k] - base),
                "at": float(cv["x"][k]),
                "doubling": doubling_magnitude(cv["x"], cv["mean"], f.base),
            })
        rows.sort(key=lambda r: -abs(r["swing"]))
        out[est] = rows
    return out


def sobol_indices(spec: StudySpec, table: Any, metric: str = "mean") -> dict[str, list[dict[str, Any]]]:
    """First-order and total Sobol indices of every ``sobol`` part (see the module docs).

    A part with a failed run is left out (Saltelli's estimators need every point).

    Parameters
    ----------
    spec, table, metric
        As for :func:`oat_curves`.

    Returns
    -------
    dict
        ``sobol[estimator]``: rows of factor, S1, S1_conf, ST, ST_conf, by ST.
    """
    from SALib.analyze import sobol as sobol_analyze

    c = _columns(table)
    out: dict[str, list[dict[str, Any]]] = {}
    for index, d in enumerate(spec.designs):
        if d.kind != "sobol":
            continue
        part = d.name or d.kind
        varied = [f for f in spec.factors if not d.factors or f.name in d.factors]
        problem = {"num_vars": len(varied), "names": [f.name for f in varied], "bounds": [list(f.range) for f in varied]}
        sel = c["part"] == part
        points = c["point"][sel]
        expected = d.samples * (len(varied) + 2)
        seeds = len(d.seeds or spec.seeds)
        counts = np.bincount(points.astype(int), minlength=expected) if len(points) else np.zeros(expected)
        # every point with every seed and no failure (an interrupted study has holes)
        if len(counts) != expected or np.any(counts != seeds) or any(e is not None for e in c["error"][sel]):
            continue
        n_points = expected
        for est in spec.estimators:
            y = c[f"{est}.{metric}"][sel]
            means = np.array([np.mean(y[points == p]) for p in range(n_points)])
            res = sobol_analyze.analyze(
                problem, means, calc_second_order=False, print_to_console=False, seed=spec.design_seed
            )
            rows = [
                {"factor": f.name, "S1": float(res["S1"][i]), "S1_conf": float(res["S1_conf"][i]),
                 "ST": float(res["ST"][i]), "ST_conf": float(res["ST_conf"][i])}
                for i, f in enumerate(varied)
            ]
            rows.sort(key=lambda r: -r["ST"])
            out.setdefault(est, []).extend(rows)
    return out


def _point_means(c: dict[str, np.ndarray], part: str, y: np.ndarray, ok: np.ndarray) -> dict[int, float]:
    sel = (c["part"] == part) & ok
    pts = c["point"][sel]
    return {int(p): float(np.mean(y[sel][pts == p])) for p in np.unique(pts)}


def _fmt(v: float, digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "—"
    return f"{v:.{digits}g}"


def analyse(
    out: Union[str, PathLike[str]], metric: str = "mean", figures: bool = True
) -> StudyReport:
    """Analyse the study in `out` and write ``report.md`` and its figures there.

    Parameters
    ----------
    out : str or path-like
        A results directory of :func:`flexrobot.study`.
    metric : str, default "mean"
        The metric analysed (one of the study's metrics).
    figures : bool, default True
        Whether to draw the figures (matplotlib, PNG).

    Returns
    -------
    StudyReport

    Raises
    ------
    StudyError
        If `out` holds no study or the study has no such metric.
    """
    out = Path(out)
    table = load_results(out)
    spec = StudySpec.from_dict(json.loads((out / "study.json").read_text())["spec"])
    if metric not in spec.metrics:
        raise StudyError(f"metric {metric!r} is not one of the study's ({', '.join(spec.metrics)})")
    c = _columns(table)
    ok = np.array([e is None for e in c["error"]], dtype=bool)
    rep = StudyReport(spec=spec, metric=metric, failed=int((~ok).sum()))
    rep.curves = oat_curves(spec, table, metric)
    rep.findings = _findings(spec, rep.curves)
    rep.sobol = sobol_indices(spec, table, metric)
    fig_dir = out / "figures"
    individual = [f for f in spec.factors if f.target == "individual"]
    path_factors = [f.name for f in spec.factors if f.target == "path"]
    for index, d in enumerate(spec.designs):
        part = d.name or d.kind
        varied = [f.name for f in spec.factors if not d.factors or f.name in d.factors]
        if individual and individual[0].name in varied:
            for est in spec.estimators:
                means = np.array(list(_point_means(c, part, c[f"{est}.{metric}"], ok).values()))
                if len(means):
                    p = np.percentile(means, [5, 50, 95])
                    rep.individuals[est] = {"n": len(means), "p5": p[0], "median": p[1], "p95": p[2], "max": float(means.max()), "values": means}
        if d.kind == "grid" and len([n for n in varied if n in path_factors]) == 2 and len(varied) == 2:
            # x the first of the path numbers in order (center_x before center_y, center_z)
            fx, fz = sorted(varied, key=lambda n: str(spec.factor(n).key))
            for est in spec.estimators:
                pm = _point_means(c, part, c[f"{est}.{metric}"], ok)
                sel = c["part"] == part
                xs, zs = np.unique(c[fx][sel]), np.unique(c[fz][sel])
                grid = np.full((len(zs), len(xs)), np.nan)
                for p, v in pm.items():
                    row = sel & (c["point"] == p)
                    i = int(np.searchsorted(zs, c[fz][row][0]))
                    j = int(np.searchsorted(xs, c[fx][row][0]))
                    grid[i, j] = v
                rep.maps[est] = (xs, zs, grid)
    if figures:
        fig_dir.mkdir(exist_ok=True)
        rep.figures = _draw(rep, fig_dir)
    rep.report = out / "report.md"
    rep.report.write_text(_markdown(rep, table, c, ok))
    return rep


def _draw(rep: StudyReport, fig_dir: Path) -> list[Path]:
    from ..plots import _finish, _plt

    plt = _plt()
    paths: list[Path] = []

    def save(fig: Any, name: str) -> None:
        fig.tight_layout()
        paths.append(fig_dir / name)
        _finish(fig, paths[-1])
        plt.close(fig)

    unit = "mm" if rep.metric in ("max", "mean", "rms") else ""
    for est, per in rep.curves.items():
        if not per:
            continue
        n = len(per)
        cols = min(4, n)
        rows = math.ceil(n / cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), squeeze=False)
        for ax, (name, cv) in zip(axes.flat, per.items()):
            ax.fill_between(cv["x"], cv["lo"], cv["hi"], color="C0", alpha=0.25, lw=0)
            ax.plot(cv["x"], cv["mean"], "o-", color="C0", ms=3)
            f = rep.spec.factor(name)
            i0 = int(np.argmin(np.abs(cv["x"] - f.base))) if len(cv["x"]) else 0
            if len(cv["x"]):
                ax.axhline(2 * cv["mean"][i0], color="C3", lw=0.8, ls="--")
            ax.set_title(name, fontsize=9)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[n:]:
            ax.set_visible(False)
        fig.suptitle(f"{est}: {rep.metric} tool error {unit} vs factor (95 % band over seeds; dashed: 2× base)", fontsize=9)
        save(fig, f"oat_{est}.png")
    if rep.sobol:
        fig, ax = plt.subplots(figsize=(7, 3.2))
        ests = list(rep.sobol)
        names = [r["factor"] for r in rep.sobol[ests[0]]]
        w = 0.8 / (2 * len(ests))
        for k, est in enumerate(ests):
            by = {r["factor"]: r for r in rep.sobol[est]}
            xs = np.arange(len(names))
            ax.bar(xs + (2 * k) * w, [by[n]["S1"] for n in names], w, yerr=[by[n]["S1_conf"] for n in names], label=f"{est} S1")
            ax.bar(xs + (2 * k + 1) * w, [by[n]["ST"] for n in names], w, yerr=[by[n]["ST_conf"] for n in names], label=f"{est} ST")
        ax.set_xticks(np.arange(len(names)) + 0.4 - w / 2)
        ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
        ax.set_ylabel("Sobol index")
        ax.legend(fontsize=7)
        save(fig, "sobol.png")
    for est, (xs, zs, grid) in rep.maps.items():
        fig, ax = plt.subplots(figsize=(4.5, 3.6))
        im = ax.pcolormesh(xs, zs, grid, shading="nearest")
        fig.colorbar(im, ax=ax, label=f"{rep.metric} tool error {unit}")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("z (m)")
        ax.set_title(f"{est}: work-area map", fontsize=9)
        save(fig, f"map_{est}.png")
    if rep.individuals:
        fig, ax = plt.subplots(figsize=(5, 3.2))
        for est, s in rep.individuals.items():
            ax.hist(s["values"], bins=30, alpha=0.5, label=est)
        ax.set_xlabel(f"{rep.metric} tool error {unit}")
        ax.set_ylabel("robot individuals")
        ax.legend(fontsize=8)
        save(fig, "individuals.png")
    return paths


def _markdown(rep: StudyReport, table: Any, c: dict[str, np.ndarray], ok: np.ndarray) -> str:
    s = rep.spec
    unit = " (mm)" if rep.metric in ("max", "mean", "rms") else ""
    mm = " mm" if unit else ""
    lines = [
        f"# Study `{s.name}`",
        "",
        f"{table.num_rows} runs of the {s.robot.replace('_', '-')} robot ({len(s.seeds)} seed(s) per design point), "
        f"estimators {', '.join(s.estimators)}; figure of merit: the {rep.metric} tool error{unit} per run, "
        "averaged over the seeds of each design point. "
        f"{rep.failed} run(s) failed.",
        "",
    ]
    if any(rep.findings.values()):
        lines += ["## One factor at a time", ""]
        for est, rows in rep.findings.items():
            if not rows:
                continue
            top = rows[0]
            lines += [
                f"**{est}**: at the base point the error is {_fmt(top['base'])}{mm}. The factor that moves it most "
                f"is **{top['factor']}** ({_fmt(top['swing'], 3)}{mm} at {top['factor']} = {_fmt(top['at'], 3)}).",
                "",
                f"| factor | base error{unit} | largest change{unit} | at | doubles the error at |",
                "|---|---|---|---|---|",
            ]
            for r in rows:
                dbl = _fmt(r["doubling"], 3) if not math.isnan(r["doubling"]) else "not within range"
                lines.append(f"| {r['factor']} | {_fmt(r['base'])} | {_fmt(r['swing'], 3)} | {_fmt(r['at'], 3)} | {dbl} |")
            lines += ["", f"![one at a time](figures/oat_{est}.png)", ""]
    if rep.sobol:
        lines += ["## Sobol indices", ""]
        for est, rows in rep.sobol.items():
            lines += [f"**{est}**", "", "| factor | S1 | ± | ST | ± |", "|---|---|---|---|---|"]
            for r in rows:
                lines.append(f"| {r['factor']} | {_fmt(r['S1'], 3)} | {_fmt(r['S1_conf'], 2)} | {_fmt(r['ST'], 3)} | {_fmt(r['ST_conf'], 2)} |")
            lines.append("")
        lines += ["![Sobol indices](figures/sobol.png)", ""]
    if rep.individuals:
        lines += ["## Robot individuals", "", f"{rep.metric} tool error{unit} over the individuals:", "",
                  "| estimator | individuals | p5 | median | p95 | max |", "|---|---|---|---|---|---|"]
        for est, st in rep.individuals.items():
            lines.append(f"| {est} | {st['n']} | {_fmt(st['p5'])} | {_fmt(st['median'])} | {_fmt(st['p95'])} | {_fmt(st['max'])} |")
        lines += ["", "![individuals](figures/individuals.png)", ""]
    if rep.maps:
        lines += ["## Work-area map", ""]
        for est, (xs, zs, grid) in rep.maps.items():
            i, j = np.unravel_index(np.nanargmax(grid), grid.shape)
            k, l = np.unravel_index(np.nanargmin(grid), grid.shape)
            lines += [
                f"**{est}**: from {_fmt(grid[k, l])}{mm} at ({xs[l]:.3g}, {zs[k]:.3g}) m to "
                f"{_fmt(grid[i, j])}{mm} at ({xs[j]:.3g}, {zs[i]:.3g}) m.",
                "",
                f"![map](figures/map_{est}.png)",
                "",
            ]
    if rep.failed:
        errors = [e for e in c["error"] if e is not None]
        lines += ["## Failed runs", ""] + [f"- {e}" for e in dict.fromkeys(errors[:5])] + [""]
    secs = c["seconds"][ok]
    if len(secs):
        lines += [f"Mean run time {np.mean(secs):.3g} s (simulation and every estimator, on one worker)."]
    return "\n".join(lines) + "\n"
