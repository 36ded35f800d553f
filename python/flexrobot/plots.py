"""Figures (matplotlib, PNG): the reference path (the paper's Figure 3.1), true and
estimated paths magnified (Figure 3.2), tool deflection and tool error over time, and
error against discretisation cost.

matplotlib is imported on first use with the non-interactive Agg backend, so the
functions work on a headless machine; each returns the figure and, given ``path``,
writes a PNG.
"""

from __future__ import annotations

import os
from typing import Mapping, Optional, Sequence

import numpy as np

__all__ = ["plot_path", "plot_deflection", "plot_tool_errors", "plot_paths_magnified", "plot_error_vs_cost"]


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _finish(fig, path: Optional[str | os.PathLike[str]]):
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120, bbox_inches="tight")
    return fig


def plot_path(trajectory, path=None, zero_position=(1.40, 1.10), magnified: Optional[tuple[int, int]] = None):
    """The reference path (Figure 3.1): start marked with a star, clockwise, the tool at the
    zero position as a circle, and optionally the magnified stretch (sample range) thick."""
    plt = _plt()
    p = np.asarray(trajectory.position)
    fig, ax = plt.subplots(figsize=(5.5, 4.5))
    ax.plot(p[:, 0], p[:, 1], "k-", lw=1, label="reference path")
    if magnified is not None:
        a, b = magnified
        ax.plot(p[a:b, 0], p[a:b, 1], "k-", lw=3.5, label="magnified in the path figures")
    ax.plot(p[0, 0], p[0, 1], "k*", ms=12, label="start")
    ax.plot(*zero_position, "ko", mfc="none", ms=9, label="tool at the zero position")
    # the direction of travel
    k = len(p) // 8
    ax.annotate("", xy=p[k + 40], xytext=p[k], arrowprops=dict(arrowstyle="->", lw=1.5))
    ax.set_xlabel("x direction [m]")
    ax.set_ylabel("z direction [m]")
    ax.set_title("Reference path")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    return _finish(fig, path)


def plot_deflection(t, deflection, path=None, title="Tool deflection ‖p(qa) − p(qm)‖"):
    """Tool deflection over time in mm."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, 1e3 * np.asarray(deflection), lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("deflection [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return _finish(fig, path)


def plot_tool_errors(t, errors: Mapping[str, np.ndarray], path=None, title="Tool position error", floor=None):
    """Tool error over time (mm) for several estimators; `floor` an RMS bound to draw."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for name, e in errors.items():
        ax.plot(t, 1e3 * np.asarray(e), lw=0.7, label=name)
    if floor is not None:
        ax.plot(t, 1e3 * np.asarray(floor), "k--", lw=1, label="Cramér–Rao floor (RMS)")
    ax.set_yscale("log")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("‖p − p̂‖ [mm]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return _finish(fig, path)


def plot_paths_magnified(true_path, estimates: Mapping[str, np.ndarray], window: tuple[int, int], path=None, title=""):
    """True (grey) and estimated tool paths over a stretch of samples, like Figure 3.2."""
    plt = _plt()
    a, b = window
    fig, ax = plt.subplots(figsize=(5, 4.5))
    tp = np.asarray(true_path)[a:b]
    ax.plot(tp[:, 0], tp[:, 1], color="0.6", lw=4, label="true path")
    styles = ["-", "--", "-.", ":"]
    for i, (name, e) in enumerate(estimates.items()):
        e = np.asarray(e)[a:b]
        ax.plot(e[:, 0], e[:, 1], styles[i % 4], lw=1.2, label=name)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.ticklabel_format(useOffset=False)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_error_vs_cost(rows: Sequence[Mapping], path=None, title="Tool error against discretisation cost"):
    """Mean tool error (mm) against evaluations of f per sample, one point per scheme."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for r in rows:
        ax.plot(r["cost"], 1e3 * r["mean_error"], "o")
        ax.annotate(r["name"], (r["cost"], 1e3 * r["mean_error"]), fontsize=8, xytext=(4, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    from matplotlib.ticker import FixedLocator, ScalarFormatter

    costs = sorted({r["cost"] for r in rows})
    ax.xaxis.set_major_locator(FixedLocator(costs))
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_locator(FixedLocator([]))
    ax.set_xlim(min(costs) / 1.5, max(costs) * 8)
    ax.set_xlabel("evaluations of f per sample")
    ax.set_ylabel("mean tool error [mm]")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    return _finish(fig, path)
