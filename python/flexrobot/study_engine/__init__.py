"""Sensitivity and robustness studies at scale, on Dask: the paper's "structured
sensitivity analysis" of the estimate to model errors, calibration errors, sensor
offsets and noise, over paths, the work area and robot individuals.

- :mod:`.spec`: what a study is (:class:`StudySpec`, :func:`load_study`, the TOML file);
- :mod:`.design`: its runs (one-at-a-time, grid, Monte Carlo, Latin hypercube, Saltelli);
- :mod:`.task`: one run (simulate → filter → metrics), what a worker executes;
- :mod:`.runner`: :func:`study`, the runs on a Dask cluster streamed into Parquet, resumable;
- :mod:`.analysis`: :func:`analyse`, Sobol indices, curves, maps, histograms, the report.

Two studies ship with the package (:func:`shipped_study`): ``sensitivity`` (the paper's
question: sim2/sim3's error magnitudes from 0 to 3× their scenario values) and
``individuals`` (200 robot individuals around nominal, two estimators).

Examples
--------
>>> import flexrobot
>>> spec = flexrobot.load_study(flexrobot.study_engine.shipped_study("individuals"))
>>> spec.estimators
('paper', 'ekf_rk4_bx')
"""

from __future__ import annotations

from pathlib import Path

from .analysis import StudyReport, analyse
from .design import Run, runs
from .runner import StudyResult, load_results, study
from .spec import Design, Factor, StudySpec, load_study

__all__ = [
    "Design",
    "Factor",
    "Run",
    "StudyReport",
    "StudyResult",
    "StudySpec",
    "analyse",
    "load_results",
    "load_study",
    "runs",
    "shipped_study",
    "study",
]

_SHIPPED = Path(__file__).parent / "studies"


def shipped_study(name: str) -> Path:
    """The path of a study file that ships with flexrobot.

    Parameters
    ----------
    name : {"sensitivity", "individuals", "work_area"}

    Returns
    -------
    Path

    Raises
    ------
    StudyError
        If there is no such study.
    """
    from ..errors import StudyError

    p = _SHIPPED / f"{name}.toml"
    if not p.exists():
        have = ", ".join(sorted(q.stem for q in _SHIPPED.glob("*.toml")))
        raise StudyError(f"no shipped study {name!r}; there are {have}")
    return p
