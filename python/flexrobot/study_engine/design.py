"""The runs of a study: its design points, each run once per seed (the part's own
seeds, or the study's).

Every run has a stable integer ``run_id`` (its place in the design, part by part, point
by point, seed by seed), so a stopped study resumes by running the ids not yet in its
results, and the same spec always gives the same runs with the same numbers.

Designs (see :mod:`flexrobot.study_engine.spec`):

- ``oat``: for each factor in turn, ``levels`` evenly spaced values over its range (and
  its base value, if that is not one of them) with every other factor at its base value
  (the base point appears once per factor, so each curve stands on its own);
- ``grid``: the full factorial of ``levels`` values per factor;
- ``monte_carlo``: ``samples`` independent uniform draws over the box of ranges;
- ``lhs``: a Latin hypercube of ``samples`` points: each factor's range cut into
  ``samples`` equal strata, each stratum used once, the strata paired at random;
- ``sobol``: Saltelli's extension of the Sobol' sequence (SALib,
  ``calc_second_order=False``): ``samples · (D + 2)`` points in the order
  :func:`SALib.analyze.sobol.analyze` reads them.

The random designs draw from ``numpy.random.default_rng((design_seed, part index))``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .spec import Design, Factor, StudySpec

__all__ = ["Run", "design_points", "oat_factors", "runs"]


@dataclass(frozen=True)
class Run:
    """One run: a design point and a seed.

    Attributes
    ----------
    run_id : int
        Its stable index in the study.
    part : str
        The design part it belongs to.
    point : int
        Its design point within the part (runs of one point differ only in the seed).
    seed : int
        The simulation's seed (disturbances and sensor noise).
    values : dict of str to float
        Every factor's value (the base value for those the part does not vary).
    """

    run_id: int
    part: str
    point: int
    seed: int
    values: Mapping[str, float]

    def to_dict(self) -> dict[str, Any]:
        """Plain data for a task.

        Returns
        -------
        dict
        """
        return {"run_id": self.run_id, "part": self.part, "point": self.point, "seed": self.seed, "values": dict(self.values)}


def _varied(spec: StudySpec, d: Design) -> list[Factor]:
    return [f for f in spec.factors if not d.factors or f.name in d.factors]


def _levels(d: Design, f: Factor) -> int:
    if isinstance(d.levels, Mapping):
        return int(d.levels.get(f.name, 5))
    return int(d.levels)


def _oat_values(d: Design, f: Factor) -> list[float]:
    """A one-at-a-time curve's values: `levels` over the range, and the base value
    among them if it is not one (each curve stands on its own base point)."""
    values = f.values(_levels(d, f))
    b = f.clip(f.base)
    return values if b in values else sorted(values + [b])


def _scale(f: Factor, unit: np.ndarray) -> np.ndarray:
    lo, hi = f.range
    v = lo + (hi - lo) * unit
    return np.round(v) if f.integer else v


def design_points(spec: StudySpec, index: int) -> list[dict[str, float]]:
    """The points of design part `index` of `spec`: a dict of every factor's value each.

    Parameters
    ----------
    spec : StudySpec
    index : int
        The part, in the order of ``spec.designs``.

    Returns
    -------
    list of dict
        One entry per point.

    Examples
    --------
    >>> from flexrobot.study_engine.spec import Design, Factor, StudySpec
    >>> spec = StudySpec("s", (Factor("a", "parameter", "k1", (0.0, 0.2)),), (Design("oat", levels=3),))
    >>> [p["a"] for p in design_points(spec, 0)]
    [0.0, 0.1, 0.2]
    """
    d = spec.designs[index]
    base = {f.name: f.clip(f.base) for f in spec.factors}
    varied = _varied(spec, d)
    if d.kind == "oat":
        return [{**base, f.name: v} for f in varied for v in _oat_values(d, f)]
    if d.kind == "grid":
        axes = [f.values(_levels(d, f)) for f in varied]
        return [{**base, **{f.name: v for f, v in zip(varied, combo)}} for combo in itertools.product(*axes)]
    rng = np.random.default_rng((spec.design_seed, index))
    n, k = d.samples, len(varied)
    if d.kind == "monte_carlo":
        unit = rng.random((n, k))
    elif d.kind == "lhs":
        unit = np.empty((n, k))
        for j in range(k):
            unit[:, j] = (rng.permutation(n) + rng.random(n)) / n
    elif d.kind == "sobol":
        from SALib.sample import sobol as saltelli

        problem = {"num_vars": k, "names": [f.name for f in varied], "bounds": [[0.0, 1.0]] * k}
        unit = saltelli.sample(problem, n, calc_second_order=False, scramble=True, seed=int(rng.integers(2**31)))
    else:  # pragma: no cover - checked by the spec
        raise AssertionError(d.kind)
    cols = [_scale(f, unit[:, j]) for j, f in enumerate(varied)]
    return [{**base, **{f.name: float(c[i]) for f, c in zip(varied, cols)}} for i in range(unit.shape[0])]


def runs(spec: StudySpec) -> list[Run]:
    """Every run of a study, in ``run_id`` order: each part's points, each once per seed.

    Parameters
    ----------
    spec : StudySpec

    Returns
    -------
    list of Run

    Examples
    --------
    >>> from flexrobot.study_engine.spec import Design, Factor, StudySpec
    >>> spec = StudySpec("s", (Factor("a", "parameter", "k1", (0.0, 0.2)),), (Design("oat", levels=2),), seeds=(1, 2))
    >>> [(r.run_id, r.point, r.seed, r.values["a"]) for r in runs(spec)]
    [(0, 0, 1, 0.0), (1, 0, 2, 0.0), (2, 1, 1, 0.2), (3, 1, 2, 0.2)]
    """
    out: list[Run] = []
    for index, d in enumerate(spec.designs):
        part = d.name or d.kind
        for point, values in enumerate(design_points(spec, index)):
            for seed in d.seeds or spec.seeds:
                out.append(Run(len(out), part, point, seed, values))
    return out


def oat_factors(spec: StudySpec, index: int) -> list[str]:
    """For a one-at-a-time part: the factor each of its points varies, point by point.

    Parameters
    ----------
    spec, index
        As for :func:`design_points`.

    Returns
    -------
    list of str

    Examples
    --------
    >>> from flexrobot.study_engine.spec import Design, Factor, StudySpec
    >>> fs = (Factor("a", "parameter", "k1", (0.0, 0.2)), Factor("b", "parameter", "k3", (0.0, 0.2)))
    >>> oat_factors(StudySpec("s", fs, (Design("oat", levels=2),)), 0)
    ['a', 'a', 'b', 'b']
    """
    d = spec.designs[index]
    if d.kind != "oat":
        raise ValueError(f"design part {index} is {d.kind!r}, not 'oat'")
    return [f.name for f in _varied(spec, d) for _ in _oat_values(d, f)]
