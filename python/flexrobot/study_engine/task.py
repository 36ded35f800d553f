"""One run of a study: rebuild the truth, simulate, filter, measure; return a row.

:func:`run_task` is what a Dask worker executes. It receives the spec and the run as
plain data (a few kilobytes), rebuilds the robot, path and filters itself, runs the
simulation and every estimator in Rust with the GIL released, and returns one flat
row: the run's identity, every factor's value, every metric and, if the run failed,
the error instead of the metrics (so a failing run never stops the study).

The truth of a run is the nominal robot (``Robot.nominal()`` or ``Robot.six_axis()``)
with each factor applied:

- a ``parameter`` factor sets that physical parameter, for every joint/axis it names,
  to ``nominal · (1 + x)`` (relative) or ``nominal + x`` (absolute);
- a ``noise`` factor multiplies the scenario's noise level (sim1's or six1's);
- a ``path`` factor sets that number of the path;
- an ``individual`` factor multiplies every joint quantity (k1, k3, d, fv, fc, Jm) and
  link mass by ``1 + spread · N(0, 1)`` (truncated at ±3σ), drawn from
  ``default_rng((design_seed, 7919, x))`` — individual x is the same robot in every
  run and study with that design seed.

The filters always use the nominal robot and its default noise: the study measures
what the differences cost an estimator that does not know them.
"""

from __future__ import annotations

import time
from typing import Any, Mapping, Optional

import numpy as np

from .. import _core
from ..errors import FlexrobotError
from .spec import ESTIMATORS, StudySpec

__all__ = ["nominal_robot", "build_truth", "build_noise", "build_path", "build_scenario", "run_task", "metric_columns"]

#: The joint quantities and link masses an individual draws.
INDIVIDUAL_QUANTITIES = ("k1", "k3", "d", "fv", "fc", "jm", "mass")


def nominal_robot(spec: StudySpec) -> _core.Robot:
    """The study's nominal robot (the filters' model).

    Parameters
    ----------
    spec : StudySpec

    Returns
    -------
    Robot
    """
    return _core.Robot.six_axis() if spec.robot == "six_axis" else _core.Robot.nominal()


def _base_scenario(spec: StudySpec) -> _core.Scenario:
    return _core.Scenario.by_name("six1" if spec.robot == "six_axis" else "sim1")


def build_truth(spec: StudySpec, values: Mapping[str, float]) -> _core.Robot:
    """The true robot of a run.

    Parameters
    ----------
    spec : StudySpec
    values : mapping of str to float
        Every factor's value.

    Returns
    -------
    Robot

    Raises
    ------
    ParameterError
        If a parameter does not exist on the robot or a value makes it unphysical (the
        message names the factor).
    """
    base = robot = nominal_robot(spec)
    for f in spec.factors:
        x = values[f.name]
        if f.target == "parameter":
            try:
                # of the nominal robot: each factor's change is its own, in any order
                names, nominal = _core.parameter_values(base, [str(f.key)])
                new = [v * (1.0 + x) if f.mode == "relative" else v + x for v in nominal]
                robot = _core.with_parameter_values(robot, names, new)
            except FlexrobotError as e:
                raise type(e)(f"factor {f.name!r} = {x}: {e}") from None
        elif f.target == "individual":
            names, nominal = _core.parameter_values(base, list(INDIVIDUAL_QUANTITIES))
            rng = np.random.default_rng((spec.design_seed, 7919, int(x)))
            draw = np.clip(rng.standard_normal(len(names)), -3.0, 3.0)
            new = [v * (1.0 + float(f.key) * d) for v, d in zip(nominal, draw)]
            robot = _core.with_parameter_values(robot, names, new)
    return robot


def build_noise(spec: StudySpec, values: Mapping[str, float]) -> dict[str, Any]:
    """The scenario noise levels of a run: the base scenario's, scaled by ``noise`` factors.

    Parameters
    ----------
    spec, values
        As for :func:`build_truth`.

    Returns
    -------
    dict
    """
    noise = dict(_base_scenario(spec).noise)
    for f in spec.factors:
        if f.target == "noise":
            level = noise[str(f.key)]
            x = values[f.name]
            noise[str(f.key)] = [v * x for v in level] if isinstance(level, list) else level * x
    return noise


def build_path(spec: StudySpec, values: Mapping[str, float], robot: Optional[_core.Robot] = None) -> Any:
    """The tool path of a run: the spec's ``[path]`` with the ``path`` factors' numbers.

    ``kind = "reference"`` is the robot's reference path; ``"circle"`` takes
    ``center_x``, ``center_z`` (and ``center_y`` for the six-axis robot), ``radius``,
    ``turns``, ``v_max``; ``"random_moves"`` (two-axis) takes ``lo``, ``hi``,
    ``n_moves``, ``seed``.

    Parameters
    ----------
    spec, values
        As for :func:`build_truth`.
    robot : Robot, optional
        The robot random moves are planned for (the nominal one by default).

    Returns
    -------
    Trajectory or SpatialTrajectory
    """
    p = dict(spec.path)
    for f in spec.factors:
        if f.target == "path":
            p[str(f.key)] = values[f.name]
    kind = p.pop("kind", "reference")
    six = spec.robot == "six_axis"
    if kind == "reference":
        return _core.SpatialTrajectory.model6_path() if six else _core.Trajectory.reference_path()
    limits = {k: float(p[k]) for k in ("v_max", "a_max", "j_max", "rest") if k in p}
    if kind == "circle":
        radius, turns = float(p.get("radius", 0.1)), float(p.get("turns", 1.0))
        if six:
            center = (float(p.get("center_x", 1.2)), float(p.get("center_y", 0.0)), float(p.get("center_z", 1.2)))
            return _core.SpatialTrajectory.circle(center, radius, turns, **limits)
        center2 = (float(p.get("center_x", 1.3)), float(p.get("center_z", 0.85)))
        return _core.Trajectory.circle(center2, radius, turns, **limits)
    # random moves
    lo = tuple(float(v) for v in p.get("lo", (1.15, 0.6)))
    hi = tuple(float(v) for v in p.get("hi", (1.5, 1.1)))
    return _core.Trajectory.random_moves(
        robot or nominal_robot(spec), lo, hi, int(p.get("n_moves", 6)), int(p.get("seed", 0)), **limits
    )


def build_scenario(spec: StudySpec, values: Mapping[str, float]) -> _core.Scenario:
    """The scenario of a run: nominal and true robots, noise levels, controller.

    Parameters
    ----------
    spec, values
        As for :func:`build_truth`.

    Returns
    -------
    Scenario
    """
    truth = build_truth(spec, values)
    differences = ", ".join(f"{f.name} = {values[f.name]:g}" for f in spec.factors)
    return _core.Scenario.custom(
        f"{spec.name}", nominal_robot(spec), truth, noise=build_noise(spec, values), differences=differences
    )


def metric_columns(spec: StudySpec) -> list[str]:
    """The metric columns of the results: ``<estimator>.<metric>`` (mm for errors).

    Parameters
    ----------
    spec : StudySpec

    Returns
    -------
    list of str
    """
    return [f"{e}.{m}" for e in spec.estimators for m in spec.metrics]


def _metrics(spec: StudySpec, name: str, data: Any, filt: Any, crb_rms: Optional[float]) -> dict[str, float]:
    est = filt.run(data)
    err = est.tool_error(data) * 1e3
    out: dict[str, float] = {}
    for m in spec.metrics:
        if m == "max":
            v = float(err.max())
        elif m == "mean":
            v = float(err.mean())
        elif m == "rms":
            v = float(np.sqrt(np.mean(err**2)))
        elif m == "nees":
            nees = est.nees
            v = float(np.nanmean(nees)) if nees is not None else float("nan")
        else:  # pcrb_ratio
            v = float(np.sqrt(np.mean(err**2)) / crb_rms) if crb_rms else float("nan")
        out[f"{name}.{m}"] = v
    return out


def run_task(spec_dict: Mapping[str, Any], run: Mapping[str, Any]) -> dict[str, Any]:
    """Run one study run; never raises for a failure of the run itself.

    Parameters
    ----------
    spec_dict : mapping
        :meth:`StudySpec.to_dict` of the study.
    run : mapping
        :meth:`flexrobot.study_engine.design.Run.to_dict` of the run.

    Returns
    -------
    dict
        ``run_id``, ``part``, ``point``, ``seed``, each factor's value, each metric
        column, ``error`` (None, or the failure's type and message with the metrics NaN)
        and ``seconds`` (the run's wall time).
    """
    from ..estimation import Filter
    from ..simulation import simulate
    from ..tuning import tune

    spec = StudySpec.from_dict(spec_dict)
    values = run["values"]
    row: dict[str, Any] = {k: run[k] for k in ("run_id", "part", "point", "seed")}
    row.update({f.name: float(values[f.name]) for f in spec.factors})
    row.update({c: float("nan") for c in metric_columns(spec)})
    row["error"] = None
    start = time.perf_counter()
    try:
        scenario = build_scenario(spec, values)
        path = build_path(spec, values, scenario.nominal)
        data = simulate(scenario, path, seed=int(run["seed"]))
        crb_rms = None
        if "pcrb_ratio" in spec.metrics:
            bound = Filter(scenario.truth, scheme="rk4", noise="torque").crb(data)
            crb_rms = float(np.sqrt(np.mean(bound.tool_rms**2))) * 1e3
        for name in spec.estimators:
            kwargs = dict(ESTIMATORS[name])
            robot = scenario.nominal
            if spec.tune:
                settings = {k: kwargs[k] for k in ("kind", "scheme", "noise")}
                samples = min(8, spec.tune_budget // 4)
                tuned = tune(data, robot=robot, budget=spec.tune_budget, n_samples=samples, n_starts=1, **settings)
                cov = {"Q": tuned.Q} if kwargs["noise"] == "additive" else {"Qv": tuned.Q}
                kwargs.update(cov, R=tuned.R)
            row.update(_metrics(spec, name, data, Filter(robot, **kwargs), crb_rms))
    except Exception as e:  # any failure of this run is its row's, not the study's
        row["error"] = f"{type(e).__name__}: {e}"
    row["seconds"] = time.perf_counter() - start
    return row
