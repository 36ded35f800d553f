"""Figures (matplotlib, PNG): the reference path (the paper's Figure 3.1), true and
estimated paths magnified (Figure 3.2) in the plane and in 3-D, tool deflection and
tool error over time, and error against discretisation cost.

matplotlib is imported on first use with the non-interactive Agg backend (unless a
backend was chosen already), so the functions work on a headless machine. Each returns
the figure and, given ``path``, writes it as a PNG at 120 dpi. The figures are made with
pyplot and stay open there: close them with ``matplotlib.pyplot.close(fig)`` when many
are drawn.

Examples
--------
>>> import numpy as np
>>> import matplotlib.pyplot as plt
>>> from flexrobot import plots
>>> t = 5e-4 * np.arange(100)
>>> fig = plots.plot_deflection(t, 1e-3 * np.sin(t))
>>> fig.axes[0].get_ylabel()
'deflection [mm]'
>>> plt.close(fig)
"""

from __future__ import annotations

import itertools
import os
from typing import TYPE_CHECKING, Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import DataError, ShapeError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ._core import Trajectory

PathLike = Union[str, "os.PathLike[str]"]

__all__ = ["plot_path", "plot_deflection", "plot_tool_errors", "plot_paths_magnified", "plot_paths_3d", "plot_error_vs_cost", "plot_parameter_tracks"]


def _planar(name: str, p: ArrayLike) -> NDArray[np.float64]:
    """`p` as (n_samples, 2) tool positions (x, z), or a ShapeError naming it."""
    a = np.asarray(p, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2:
        hint = "; a 3-D path (x, y, z) goes to plot_paths_3d" if a.ndim == 2 and a.shape[1] == 3 else ""
        raise ShapeError(f"{name} has shape {a.shape}, expected (n_samples, 2): the planar (x, z) path{hint}")
    return a


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _finish(fig: Figure, path: Optional[PathLike]) -> Figure:
    if path is not None:
        fig.savefig(os.fspath(path), dpi=120, bbox_inches="tight")
    return fig


# The line styles the estimates cycle through, in the order of their mapping.
_STYLES = ("-", "--", "-.", ":")


def _plot_magnified(
    ax: Any,
    true_path: ArrayLike,
    estimates: Mapping[str, ArrayLike],
    window: tuple[int, int],
    to_axes: Callable[[NDArray[np.float64]], NDArray[np.float64]] = lambda p: p,
) -> None:
    """Draw the samples ``window`` of the true path (thick grey) and of each estimate
    (labelled, the line styles cycling) into `ax`: columns (x, z) on 2-D axes, (x, y, z)
    on 3-D ones, each stretch first mapped by `to_axes` (e.g. to mm about a centre)."""
    a, b = window
    dims = 3 if ax.name == "3d" else 2

    def draw(p: ArrayLike, *args: Any, **kwargs: Any) -> None:
        ax.plot(*to_axes(np.asarray(p)[a:b])[:, :dims].T, *args, **kwargs)

    draw(true_path, color="0.6", lw=4, label="true path")
    for style, (name, e) in zip(itertools.cycle(_STYLES), estimates.items()):
        draw(e, style, lw=1.2, label=name)


def plot_path(
    trajectory: Trajectory,
    path: Optional[PathLike] = None,
    zero_position: tuple[float, float] = (1.40, 1.10),
    magnified: Optional[tuple[int, int]] = None,
) -> Figure:
    """The tool reference path in the (x, z) plane, like the paper's Figure 3.1.

    The start is marked with a star, an arrow shows the direction of travel, and the
    tool at the robot's zero position is a circle.

    Parameters
    ----------
    trajectory : Trajectory
        The reference; its ``position`` (n_samples, 2) in m is drawn.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    zero_position : (float, float), default (1.40, 1.10)
        The tool position (m) with all joint angles zero.
    magnified : (int, int), optional
        A sample range ``(start, stop)`` drawn thick: the stretch that a magnified
        figure shows.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ShapeError
        If the trajectory is not a planar (x, z) path (a SpatialTrajectory is drawn by
        :func:`plot_paths_3d`).

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> import flexrobot
    >>> from flexrobot import plots
    >>> fig = plots.plot_path(flexrobot.Trajectory.reference_path(), magnified=(1000, 1600))
    >>> fig.axes[0].get_title()
    'Reference path'
    >>> plt.close(fig)
    """
    p = _planar("trajectory.position", trajectory.position)
    plt = _plt()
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


def plot_deflection(
    t: ArrayLike,
    deflection: ArrayLike,
    path: Optional[PathLike] = None,
    title: str = "Tool deflection ‖p(qa) − p(qm)‖",
) -> Figure:
    """Tool deflection over time, drawn in mm.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Time (s).
    deflection : array_like, shape (n_samples,)
        Deflection (m), e.g. from :func:`flexrobot.tool_deflection`.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, optional
        The axes' title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3))
    ax.plot(t, 1e3 * np.asarray(deflection), lw=0.8)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("deflection [mm]")
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    return _finish(fig, path)


def plot_tool_errors(
    t: ArrayLike,
    errors: Mapping[str, ArrayLike],
    path: Optional[PathLike] = None,
    title: str = "Tool position error",
    floor: Optional[ArrayLike] = None,
) -> Figure:
    """Tool error over time of several estimators, in mm on a log scale.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Time (s).
    errors : mapping of str to array_like, each of shape (n_samples,)
        Tool error (m) per estimator, by legend label.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, optional
        The axes' title.
    floor : array_like, shape (n_samples,), optional
        An RMS bound (m) drawn dashed, e.g. :attr:`CramerRaoBound.tool_rms`.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> from flexrobot import plots
    >>> t = 5e-4 * np.arange(100)
    >>> fig = plots.plot_tool_errors(t, {"EKF": np.full(100, 2e-5)}, floor=np.full(100, 1e-5))
    >>> [line.get_label() for line in fig.axes[0].get_lines()]
    ['EKF', 'Cramér–Rao floor (RMS)']
    >>> plt.close(fig)
    """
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


def plot_paths_magnified(
    true_path: ArrayLike,
    estimates: Mapping[str, ArrayLike],
    window: tuple[int, int],
    path: Optional[PathLike] = None,
    title: str = "",
) -> Figure:
    """True (thick grey) and estimated tool paths over a stretch of samples, like Figure 3.2.

    Parameters
    ----------
    true_path : array_like, shape (n_samples, 2)
        True tool position (x, z) (m).
    estimates : mapping of str to array_like, each of shape (n_samples, 2)
        Estimated tool positions (m) by legend label; up to four line styles cycle.
    window : (int, int)
        The sample range ``(start, stop)`` drawn.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, default ""
        The axes' title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ShapeError
        If a path is not of shape (n_samples, 2) (3-D paths go to :func:`plot_paths_3d`).
    """
    true_path = _planar("true_path", true_path)
    estimates = {k: _planar(f"estimate {k!r}", e) for k, e in estimates.items()}
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 4.5))
    _plot_magnified(ax, true_path, estimates, window)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(title, fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.ticklabel_format(useOffset=False)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    return _finish(fig, path)


def plot_paths_3d(
    true_path: ArrayLike,
    estimates: Mapping[str, ArrayLike],
    window: tuple[int, int],
    path: Optional[PathLike] = None,
    title: str = "",
) -> Figure:
    """True and estimated 3-D tool paths (mplot3d), with a stretch of samples magnified.

    Left: the whole paths in m, the magnified stretch drawn thick. Right: that stretch
    in mm relative to the true position at its middle sample, where the estimates'
    µm-scale errors become visible.

    Parameters
    ----------
    true_path : array_like, shape (n_samples, 3)
        True tool position (x, y, z) in world axes (m).
    estimates : mapping of str to array_like, each of shape (n_samples, 3)
        Estimated tool positions (m) by legend label; up to four line styles cycle.
    window : (int, int)
        The sample range ``(start, stop)`` magnified, e.g. around the largest error.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, default ""
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> from flexrobot import plots
    >>> s = np.linspace(0, 1, 200)[:, None]
    >>> p = np.hstack([1.8 + 0.2 * s, 0.1 * s**2, 1.0 + 0 * s])
    >>> fig = plots.plot_paths_3d(p, {"EKF": p + 1e-6}, (80, 120))
    >>> [ax.name for ax in fig.axes]
    ['3d', '3d']
    >>> plt.close(fig)
    """
    plt = _plt()
    a, b = window
    tp = np.asarray(true_path)
    fig = plt.figure(figsize=(11, 5))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    ax.plot(tp[:, 0], tp[:, 1], tp[:, 2], color="0.6", lw=3, label="true path")
    ax.plot(tp[a:b, 0], tp[a:b, 1], tp[a:b, 2], color="k", lw=5, label="magnified on the right")
    for style, e in zip(itertools.cycle(_STYLES), estimates.values()):
        e = np.asarray(e)
        ax.plot(e[:, 0], e[:, 1], e[:, 2], style, lw=1)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("whole path", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    zoom = fig.add_subplot(1, 2, 2, projection="3d")
    c = tp[(a + b) // 2]
    _plot_magnified(zoom, tp, estimates, window, lambda p: 1e3 * (p - c))
    zoom.set_xlabel("x [mm]")
    zoom.set_ylabel("y [mm]")
    zoom.set_zlabel("z [mm]")
    zoom.set_title(f"samples {a}–{b}, relative to the true position at sample {(a + b) // 2} (mm)", fontsize=9)
    zoom.legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    return _finish(fig, path)


def plot_error_vs_cost(
    rows: Sequence[Mapping[str, Any]],
    path: Optional[PathLike] = None,
    title: str = "Tool error against discretisation cost",
) -> Figure:
    """Mean tool error against the evaluations of f per sample, one labelled point per scheme.

    Parameters
    ----------
    rows : sequence of mapping
        One per scheme: ``name`` (str, the label), ``cost`` (evaluations of the
        continuous dynamics f per sample, > 0) and ``mean_error`` (m).
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, optional
        The axes' title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    DataError
        If `rows` is empty.

    Examples
    --------
    >>> import matplotlib.pyplot as plt
    >>> from flexrobot import plots
    >>> fig = plots.plot_error_vs_cost([{"name": "Euler", "cost": 1, "mean_error": 2e-5},
    ...                                 {"name": "RK4", "cost": 4, "mean_error": 4e-6}])
    >>> [tx.get_text() for tx in fig.axes[0].texts]
    ['Euler', 'RK4']
    >>> plt.close(fig)
    """
    if not rows:
        raise DataError("no schemes to plot (rows is empty)")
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


def plot_parameter_tracks(
    t: ArrayLike,
    tracks: Mapping[str, tuple[ArrayLike, ArrayLike]],
    truth: Mapping[str, ArrayLike],
    path: Optional[PathLike] = None,
    title: str = "Parameters estimated online",
) -> Figure:
    """Online parameter estimates with their ±2σ band against the true values, one axes per parameter.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Time (s).
    tracks : mapping of str to (array_like, array_like)
        Per parameter name, its estimate and standard deviation per sample
        (:meth:`Filter.parameter_estimates`).
    truth : mapping of str to array_like
        Per parameter name, its true value per sample.
    path : str or os.PathLike, optional
        Write the figure to this PNG file.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    DataError
        If `tracks` is empty, or `truth` lacks one of its parameters.

    Examples
    --------
    >>> import numpy as np
    >>> import matplotlib.pyplot as plt
    >>> from flexrobot import plots
    >>> t = 5e-4 * np.arange(100)
    >>> fig = plots.plot_parameter_tracks(t, {"fv[0]": (np.full(100, 151.0), np.full(100, 2.0))}, {"fv[0]": np.full(100, 150.0)})
    >>> [line.get_label() for line in fig.axes[0].get_lines()]
    ['estimate', 'truth']
    >>> plt.close(fig)
    """
    if not tracks:
        raise DataError("no parameter tracks to plot")
    missing = [name for name in tracks if name not in truth]
    if missing:
        raise DataError(f"no true value for {missing} (truth has {sorted(truth)})")
    plt = _plt()
    fig, axes = plt.subplots(len(tracks), 1, figsize=(8, 2.2 * len(tracks) + 0.6), sharex=True, squeeze=False)
    t = np.asarray(t)
    for ax, (name, (value, sd)) in zip(axes[:, 0], tracks.items()):
        value, sd = np.asarray(value), np.asarray(sd)
        ax.fill_between(t, value - 2 * sd, value + 2 * sd, color="C0", alpha=0.25, lw=0)
        ax.plot(t, value, "C0", lw=1, label="estimate")
        ax.plot(t, np.asarray(truth[name]), "k--", lw=1, label="truth")
        ax.set_ylabel(name)
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=8, loc="upper left")
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    return _finish(fig, path)
