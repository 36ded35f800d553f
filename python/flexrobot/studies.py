"""Studies that go beyond the paper, as functions returning rows (dicts) so that the
command line, the report and a notebook share them.

Examples
--------
>>> import flexrobot
>>> from flexrobot.studies import FILTERS, compare_filters, format_table
>>> data = {"sim1": flexrobot.simulate("sim1", seed=1)}
>>> rows = compare_filters(data, FILTERS[3:4])
>>> [r["filter"] for r in rows]
['EKF-RK4, B(x) noise', 'Cramér–Rao floor (RMS, true noise model)']
>>> print(format_table(rows, ["sim1"], digits=1).splitlines()[0])
| filter | sim1 max | sim1 mean |
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Optional, Sequence

import numpy as np

from .data import DataSet
from .estimation import Filter

__all__ = ["FILTERS", "compare_filters", "format_table"]

#: The filters compared in issue 4: (label, keyword arguments of :class:`Filter`).
FILTERS: list[tuple[str, dict[str, Any]]] = [
    ("EKF-Euler, additive Q", dict(kind="ekf", scheme="euler", noise="additive")),
    ("EKF-Euler, B(x) noise", dict(kind="ekf", scheme="euler", noise="torque")),
    ("EKF-RK4, additive Q", dict(kind="ekf", scheme="rk4", noise="additive")),
    ("EKF-RK4, B(x) noise", dict(kind="ekf", scheme="rk4", noise="torque")),
    ("UKF-RK4, additive Q", dict(kind="ukf", scheme="rk4", noise="additive")),
    ("UKF-RK4, augmented (torque)", dict(kind="ukf", scheme="rk4", noise="torque")),
]


def compare_filters(
    data: Mapping[str, DataSet],
    filters: Optional[Iterable[tuple[str, Mapping[str, Any]]]] = None,
    bound: bool = True,
) -> list[dict[str, Any]]:
    """Max and mean tool error of each filter on each data set, untuned.

    Every filter runs on the nominal robot with :func:`default_noise`'s covariances. A
    filter that fails on a data set is not an error: its cells are NaN and the reason
    is kept in the row's ``"failures"``.

    Parameters
    ----------
    data : mapping of str to DataSet
        The data sets by column name; each needs ``p_true`` (and ``x_true`` for the
        bound).
    filters : iterable of (str, mapping), optional
        (label, :class:`Filter` keyword arguments) per row; :data:`FILTERS` if None.
    bound : bool, default True
        Append a row with the posterior Cramér–Rao floor (EKF-RK4 with the true torque
        noise model, :meth:`Filter.crb`): max and mean of its RMS per sample.

    Returns
    -------
    list of dict
        One row per filter (then the bound): ``"filter"`` the label, and per data set
        name a pair (max, mean) of the tool error in m; ``"failures"``, a list of
        messages, where a filter failed.

    Raises
    ------
    DataError
        If ``bound`` is True and a data set has no true state.
    """
    rows = []
    for label, kw in filters or FILTERS:
        row = {"filter": label}
        for name, d in data.items():
            try:
                e = Filter(ts=d.ts, **kw).run(d).tool_error(d)
                row[name] = (float(e.max()), float(e.mean()))
            except Exception as exc:  # a diverging filter is reported in the table
                row[name] = (float("nan"), float("nan"))
                row.setdefault("failures", []).append(f"{name}: {exc}")
        rows.append(row)
    if bound:
        row = {"filter": "Cramér–Rao floor (RMS, true noise model)"}
        for name, d in data.items():
            b = Filter(ts=d.ts, kind="ekf", scheme="rk4", noise="torque").crb(d).tool_rms
            row[name] = (float(b.max()), float(b.mean()))
        rows.append(row)
    return rows


def format_table(rows: Sequence[Mapping[str, Any]], columns: Sequence[str], unit: float = 1e3, digits: int = 4) -> str:
    """A Markdown table of the (max, mean) pairs of :func:`compare_filters`' rows.

    Parameters
    ----------
    rows : sequence of mapping
        Rows with a ``"filter"`` label and a (max, mean) pair per column name; a
        missing pair prints as NaN.
    columns : sequence of str
        The column names to print, in order.
    unit : float, default 1e3
        Factor applied to every value: 1e3 prints metres as mm.
    digits : int, default 4
        Digits after the decimal point.

    Returns
    -------
    str
        The table, one line per row after the header and separator lines.

    Examples
    --------
    >>> from flexrobot.studies import format_table
    >>> print(format_table([{"filter": "EKF", "sim1": (2e-5, 1e-5)}], ["sim1"]))
    | filter | sim1 max | sim1 mean |
    |---|---|---|
    | EKF | 0.0200 | 0.0100 |
    """
    head = "| filter | " + " | ".join(f"{c} max | {c} mean" for c in columns) + " |"
    sep = "|---|" + "---|---|" * len(columns)
    lines = [head, sep]
    for r in rows:
        cells = []
        for c in columns:
            mx, mn = r.get(c, (np.nan, np.nan))
            cells += [f"{unit * mx:.{digits}f}", f"{unit * mn:.{digits}f}"]
        lines.append(f"| {r['filter']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
