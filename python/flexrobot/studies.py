"""Studies that go beyond the paper, as functions returning rows (dicts) so the CLI,
the report and a notebook share them."""

from __future__ import annotations

from typing import Iterable, Optional

import numpy as np

from .data import DataSet
from .estimation import Filter

__all__ = ["FILTERS", "compare_filters", "format_table"]

#: (label, Filter keyword arguments) of the comparison of issue 4
FILTERS = [
    ("EKF-Euler, additive Q", dict(kind="ekf", scheme="euler", noise="additive")),
    ("EKF-Euler, B(x) noise", dict(kind="ekf", scheme="euler", noise="torque")),
    ("EKF-RK4, additive Q", dict(kind="ekf", scheme="rk4", noise="additive")),
    ("EKF-RK4, B(x) noise", dict(kind="ekf", scheme="rk4", noise="torque")),
    ("UKF-RK4, additive Q", dict(kind="ukf", scheme="rk4", noise="additive")),
    ("UKF-RK4, augmented (torque)", dict(kind="ukf", scheme="rk4", noise="torque")),
]


def compare_filters(data: dict[str, DataSet], filters: Optional[Iterable] = None, bound: bool = True) -> list[dict]:
    """Max and mean tool error (m) of each filter on each data set, untuned (MODEL.md's
    noise levels), plus the Cramér–Rao floor's mean RMS where the truth is known."""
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


def format_table(rows: list[dict], columns: list[str], unit: float = 1e3, digits: int = 4) -> str:
    """A Markdown table of (max, mean) pairs in mm."""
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
