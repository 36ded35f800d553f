"""What a study is: its factors, designs, estimators, seeds and metrics.

A study is read from a TOML file (:func:`load_study`) or built as a :class:`StudySpec`.
Everything a run needs is in the spec, which is small: each run rebuilds its robot,
path and filters from it (:mod:`flexrobot.study_engine.task`), so nothing large is
shipped to the workers.

The file, in the shape of ``studies/sensitivity.toml``::

    [study]
    name = "sensitivity"
    robot = "two_axis"             # or "six_axis"
    seeds = [1, 2, 3]              # every design point runs once per seed
    estimators = ["paper", "ekf_rk4_bx"]
    metrics = ["max", "mean", "rms", "nees"]   # and "pcrb_ratio"
    design_seed = 0                # the random designs' seed

    [path]                         # the default: the robot's reference path
    kind = "reference"

    [[factor]]
    name = "k1"                    # a column of the results
    parameter = "k1"               # any parameter flexrobot.identify knows, every joint
    mode = "relative"              # truth = nominal · (1 + x); "absolute": nominal + x
    range = [0.0, 0.3]
    base = 0.0                     # its value when another factor varies

    [[factor]]
    name = "accelerometer_noise"
    noise = "accelerometer"        # the scenario's σ times x
    range = [0.5, 3.0]
    base = 1.0

    [[design]]
    kind = "oat"                   # one factor at a time over `levels` values
    levels = 7

    [[design]]
    kind = "sobol"                 # Saltelli's sample of N base points, N (D + 2) runs
    samples = 32

Factors are of five kinds, by the key that names their target:

- ``parameter``: a physical parameter of the true robot (``"k1"``, ``"fv[0]"``,
  ``"mass[1]"``, ``"acc_rotation[1]"``, ``"acc_offset"``, ``"gyro_bias[2]"``, … as
  :func:`flexrobot.identify` names them; a name without an index means every joint or
  axis), changed by ``mode`` = ``"relative"`` or ``"absolute"``;
- ``noise``: one of the scenario's noise levels (``"encoder"``, ``"accelerometer"``,
  ``"gyro"``, ``"motor_torque"``, ``"arm_torque"``), scaled by x (the filters keep the
  nominal levels: what mis-specified noise does);
- ``path``: a number of the path (``"center_x"``, ``"center_z"``, ``"radius"`` of a
  circle; ``"seed"`` of random moves): the work-area map;
- ``individual``: the robot individual: x (an integer) seeds a draw of every joint
  parameter (k1, k3, d, fv, fc, Jm) and link mass around nominal, each
  ``nominal · (1 + spread · N(0, 1))``, with ``spread`` the factor's value of the key;
- a factor's ``integer = true`` rounds its values (seeds, individuals).

Designs (``[[design]]``, any number, each a part of the results): ``"oat"`` (each
factor over ``levels`` values of its range, the others at ``base``), ``"grid"`` (the
full factorial of ``levels`` per factor, or per factor ``levels = {name = k}``),
``"monte_carlo"`` (``samples`` uniform draws), ``"lhs"`` (a Latin hypercube of
``samples``), ``"sobol"`` (Saltelli's scheme via SALib, for first-order and total
indices). A design may name the factors it varies (``factors = [...]``; the others
stay at ``base``) and its own ``seeds``.

Estimators: ``"paper"`` (EKF-Euler, additive Q: the paper's filter), ``"ekf_rk4_bx"``
(EKF-RK4 with the torque noise B(x) of (4.2)), ``"ekf_rk4_bx_bias"`` (with IMU bias
states), ``"ukf"`` (UKF-RK4, additive Q). ``tune = true`` tunes each estimator's
covariances on each run's own data first (slow). Metrics per estimator, tool position
error in mm: ``"max"``, ``"mean"``, ``"rms"``; ``"nees"`` (mean NEES over the state);
``"pcrb_ratio"`` (RMS error over the RMS of the posterior Cramér–Rao bound of the true
robot).
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from dataclasses import asdict, dataclass, field
from os import PathLike
from pathlib import Path
from typing import Any, Mapping, Optional, Sequence, Union

from ..errors import StudyError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "ESTIMATORS",
    "METRICS",
    "NOISE_LEVELS",
    "PATH_NUMBERS",
    "Factor",
    "Design",
    "StudySpec",
    "load_study",
    "spec_from_toml",
]

#: Estimator name → keyword arguments of :class:`flexrobot.Filter`.
ESTIMATORS: dict[str, dict[str, Any]] = {
    "paper": dict(kind="ekf", scheme="euler", noise="additive"),
    "ekf_rk4_bx": dict(kind="ekf", scheme="rk4", noise="torque"),
    "ekf_rk4_bx_bias": dict(kind="ekf", scheme="rk4", noise="torque", bias=True),
    "ukf": dict(kind="ukf", scheme="rk4", noise="additive"),
}

#: The metrics a run can report per estimator.
METRICS = ("max", "mean", "rms", "nees", "pcrb_ratio")

#: The scenario noise levels a ``noise`` factor can scale.
NOISE_LEVELS = ("encoder", "accelerometer", "gyro", "motor_torque", "arm_torque")

#: The numbers of a path a ``path`` factor can set, per path kind.
PATH_NUMBERS: dict[str, tuple[str, ...]] = {
    "reference": (),
    "circle": ("center_x", "center_y", "center_z", "radius"),
    "random_moves": ("seed",),
}

_DESIGNS = ("oat", "grid", "monte_carlo", "lhs", "sobol")
_TARGETS = ("parameter", "noise", "path", "individual")
_ROBOTS = ("two_axis", "six_axis")


@dataclass(frozen=True)
class Factor:
    """One factor of a study: what it changes and over which range.

    Parameters
    ----------
    name : str
        Its column in the results (letters, digits and ``_``).
    target : {"parameter", "noise", "path", "individual"}
        What it changes (see the module docs).
    key : str or float
        The parameter name, noise level or path number; for an individual, the relative
        spread of the draw.
    range : (float, float)
        Its lowest and highest value.
    mode : {"relative", "absolute", "scale"}
        How a parameter changes: ``nominal · (1 + x)`` or ``nominal + x``; noise and
        path factors are ``"scale"`` and ``"absolute"``.
    base : float
        Its value where it is not varied.
    integer : bool
        Whether its values are rounded to integers.
    """

    name: str
    target: str
    key: Union[str, float]
    range: tuple[float, float]
    mode: str = "relative"
    base: float = 0.0
    integer: bool = False

    def values(self, levels: int) -> list[float]:
        """Evenly spaced values over the range (rounded if integer).

        Parameters
        ----------
        levels : int
            How many (one: the middle of the range).

        Returns
        -------
        list of float
        """
        lo, hi = self.range
        if levels == 1:
            return [self.clip(0.5 * (lo + hi))]
        return [self.clip(lo + (hi - lo) * k / (levels - 1)) for k in range(levels)]

    def clip(self, v: float) -> float:
        """A value as this factor takes it: rounded if it is an integer factor.

        Parameters
        ----------
        v : float

        Returns
        -------
        float
        """
        return float(round(v)) if self.integer else float(v)


@dataclass(frozen=True)
class Design:
    """One part of a study's design.

    Parameters
    ----------
    kind : {"oat", "grid", "monte_carlo", "lhs", "sobol"}
    levels : int or mapping of str to int
        Values per factor (``oat``, ``grid``).
    samples : int
        Draws (``monte_carlo``, ``lhs``) or Saltelli base samples (``sobol``).
    factors : tuple of str, optional
        The factors this part varies (all if empty).
    name : str
        The part's name in the results (its kind by default).
    seeds : tuple of int, optional
        This part's seeds, if not the study's.
    """

    kind: str
    levels: Union[int, Mapping[str, int]] = 5
    samples: int = 32
    factors: tuple[str, ...] = ()
    name: str = ""
    seeds: tuple[int, ...] = ()


@dataclass(frozen=True)
class StudySpec:
    """A whole study: what varies, how it is sampled, what runs and what is measured.

    Build one from a TOML file with :func:`load_study`, or directly; either way
    :meth:`validate` has checked it (see the module docs for the file).

    Parameters
    ----------
    name : str
        Its name (letters, digits, ``-``, ``_``): the default results directory.
    factors : tuple of Factor
    designs : tuple of Design
        The parts of the design, each a part of the results.
    robot : {"two_axis", "six_axis"}
        The nominal robot (the filters' model; the truth is it with the factors).
    path : mapping
        The ``[path]`` table: ``kind`` ("reference", "circle", "random_moves") and its
        numbers.
    seeds : tuple of int
        Each design point runs once per seed (a part may have its own).
    estimators : tuple of str
        Keys of :data:`ESTIMATORS`.
    metrics : tuple of str
        Of :data:`METRICS`.
    tune : bool
        Tune each estimator's covariances on each run's own data first.
    tune_budget : int
        Objective evaluations per such tuning.
    design_seed : int
        Seed of the random designs and of the robot individuals.
    """

    name: str
    factors: tuple[Factor, ...]
    designs: tuple[Design, ...]
    robot: str = "two_axis"
    path: Mapping[str, Any] = field(default_factory=lambda: {"kind": "reference"})
    seeds: tuple[int, ...] = (1,)
    estimators: tuple[str, ...] = ("paper", "ekf_rk4_bx")
    metrics: tuple[str, ...] = ("max", "mean", "rms")
    tune: bool = False
    tune_budget: int = 120
    design_seed: int = 0

    def __post_init__(self) -> None:
        self.validate()

    # ------------------------------------------------------------------ checks

    def validate(self) -> None:
        """Check what can be checked without the robot; raise :class:`StudyError`."""
        if not self.name or not _is_name(self.name):
            raise StudyError(f"study name {self.name!r}: use letters, digits, '-' and '_'")
        if self.robot not in _ROBOTS:
            raise StudyError(f"study robot {self.robot!r}: expected one of {', '.join(_ROBOTS)}")
        if not self.factors:
            raise StudyError("a study needs at least one [[factor]]")
        if not self.designs:
            raise StudyError("a study needs at least one [[design]]")
        names = [f.name for f in self.factors]
        for f in self.factors:
            _check_factor(f, self)
            if names.count(f.name) > 1:
                raise StudyError(f"factor {f.name!r} is given twice")
        parts = [d.name or d.kind for d in self.designs]
        for d in self.designs:
            _check_design(d, names)
            if parts.count(d.name or d.kind) > 1:
                raise StudyError(f"design part {d.name or d.kind!r} is given twice: name them apart (name = ...)")
        for where, seeds in [("study", self.seeds)] + [(f"design {d.name or d.kind!r}", d.seeds) for d in self.designs]:
            if where == "study" and not seeds:
                raise StudyError("a study needs at least one seed")
            if any(not isinstance(s, int) or s < 0 for s in seeds):
                raise StudyError(f"{where} seeds {list(seeds)!r}: expected non-negative integers")
            if len(set(seeds)) != len(seeds):
                raise StudyError(f"{where} seeds {list(seeds)!r} repeat a seed")
        for e in self.estimators:
            if e not in ESTIMATORS:
                raise StudyError(f"estimator {e!r}: expected one of {', '.join(ESTIMATORS)}")
        if not self.estimators:
            raise StudyError("a study needs at least one estimator")
        for m in self.metrics:
            if m not in METRICS:
                raise StudyError(f"metric {m!r}: expected one of {', '.join(METRICS)}")
        kind = self.path.get("kind", "reference")
        if kind not in PATH_NUMBERS:
            raise StudyError(f"path kind {kind!r}: expected one of {', '.join(PATH_NUMBERS)}")
        if self.robot == "six_axis" and kind == "random_moves":
            raise StudyError("path kind 'random_moves' is for the two-axis robot; use 'reference' or 'circle'")
        if not isinstance(self.tune_budget, int) or self.tune_budget < 1:
            raise StudyError(f"tune_budget {self.tune_budget!r}: expected a positive integer")
        if self.tune:
            untunable = [e for e in self.estimators if e in ("ukf", "ekf_rk4_bx_bias")]
            if untunable:
                raise StudyError(
                    f"tune = true: {', '.join(untunable)} cannot be tuned (the tuner runs the EKF "
                    "without bias states); drop them or tune = false"
                )
        if "pcrb_ratio" in self.metrics and any(f.target == "noise" for f in self.factors):
            raise StudyError(
                "metric 'pcrb_ratio' with noise factors: the bound is computed with the robot's "
                "default noise, not a run's scaled noise; drop one of them"
            )

    # ------------------------------------------------------------------ identity

    def to_dict(self) -> dict[str, Any]:
        """The spec as plain data (what each task receives, and what is hashed).

        Returns
        -------
        dict
        """
        d = asdict(self)
        d["path"] = dict(self.path)
        for des in d["designs"]:
            if isinstance(des["levels"], Mapping):
                des["levels"] = dict(des["levels"])
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "StudySpec":
        """The spec of :meth:`to_dict`'s plain data.

        Parameters
        ----------
        d : mapping

        Returns
        -------
        StudySpec
        """
        d = dict(d)
        d["factors"] = tuple(
            Factor(**{**f, "range": tuple(f["range"])}) for f in d["factors"]
        )
        d["designs"] = tuple(
            Design(**{**x, "factors": tuple(x.get("factors", ())), "seeds": tuple(x.get("seeds", ()))})
            for x in d["designs"]
        )
        d["seeds"] = tuple(d.get("seeds", (1,)))
        d["estimators"] = tuple(d.get("estimators", ()))
        d["metrics"] = tuple(d.get("metrics", ()))
        return cls(**d)

    def fingerprint(self) -> str:
        """A hash of everything that decides the runs' numbers (a resumed study must match).

        Returns
        -------
        str
            16 hexadecimal digits.
        """
        text = json.dumps(self.to_dict(), sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def factor(self, name: str) -> Factor:
        """The factor of a name.

        Parameters
        ----------
        name : str

        Returns
        -------
        Factor

        Raises
        ------
        StudyError
            If the study has no such factor.
        """
        for f in self.factors:
            if f.name == name:
                return f
        raise StudyError(f"no factor {name!r}; the study has {', '.join(f.name for f in self.factors)}")


def _is_name(s: str) -> bool:
    return isinstance(s, str) and all(c.isalnum() or c in "-_" for c in s)


def _check_factor(f: Factor, spec: StudySpec) -> None:
    where = f"factor {f.name!r}"
    if not f.name or not all(c.isalnum() or c == "_" for c in f.name):
        raise StudyError(f"{where}: a name of letters, digits and '_' is needed")
    if f.target not in _TARGETS:
        raise StudyError(f"{where}: target {f.target!r}, expected one of {', '.join(_TARGETS)}")
    lo, hi = f.range
    if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (lo, hi, f.base)):
        raise StudyError(f"{where}: range {list(f.range)} and base {f.base} must be finite numbers")
    if lo > hi:
        raise StudyError(f"{where}: range {list(f.range)} is reversed (lowest first)")
    if f.target == "parameter":
        if f.mode not in ("relative", "absolute"):
            raise StudyError(f"{where}: mode {f.mode!r}, expected 'relative' or 'absolute'")
        if f.mode == "relative" and min(lo, f.base) <= -1.0:
            raise StudyError(
                f"{where}: a relative error of {min(lo, f.base)} makes the parameter zero or negative "
                "(truth = nominal · (1 + x) needs x > -1)"
            )
    elif f.target == "noise":
        if f.key not in NOISE_LEVELS:
            raise StudyError(f"{where}: noise {f.key!r}, expected one of {', '.join(NOISE_LEVELS)}")
        if min(lo, f.base) < 0:
            raise StudyError(f"{where}: a noise scale must be ≥ 0, the range starts at {lo}")
        if f.key == "gyro" and spec.robot != "six_axis":
            raise StudyError(f"{where}: the two-axis robot has no gyro")
    elif f.target == "path":
        kind = spec.path.get("kind", "reference")
        allowed = PATH_NUMBERS.get(kind, ())
        if f.key not in allowed:
            raise StudyError(
                f"{where}: path number {f.key!r} is not one of the {kind!r} path's "
                f"({', '.join(allowed) or 'it has none'})"
            )
        if f.key == "radius" and lo <= 0:
            raise StudyError(f"{where}: a circle's radius must be > 0, the range starts at {lo}")
    elif f.target == "individual":
        if not isinstance(f.key, (int, float)) or not (0 < float(f.key) < 1 / 3):
            raise StudyError(
                f"{where}: individual spread {f.key!r}, expected a relative σ in (0, 1/3) "
                "(the draws reach ±3σ, and every parameter must stay positive)"
            )
        if not f.integer or lo < 0:
            raise StudyError(f"{where}: an individual factor is a non-negative integer (integer = true)")


def _check_design(d: Design, names: Sequence[str]) -> None:
    where = f"design {d.name or d.kind!r}"
    if d.kind not in _DESIGNS:
        raise StudyError(f"{where}: kind {d.kind!r}, expected one of {', '.join(_DESIGNS)}")
    for n in d.factors:
        if n not in names:
            raise StudyError(f"{where}: factor {n!r} does not exist (factors: {', '.join(names)})")
    if d.name and not _is_name(d.name):
        raise StudyError(f"{where}: a name of letters, digits, '-' and '_' is needed")
    levels = d.levels if isinstance(d.levels, Mapping) else {None: d.levels}
    for n, k in levels.items():
        if n is not None and n not in names:
            raise StudyError(f"{where}: levels name factor {n!r}, which does not exist")
        if not isinstance(k, int) or k < 1:
            raise StudyError(f"{where}: levels {k!r}, expected a positive integer")
    if d.kind in ("monte_carlo", "lhs", "sobol") and (not isinstance(d.samples, int) or d.samples < 1):
        raise StudyError(f"{where}: samples {d.samples!r}, expected a positive integer")
    if d.kind == "sobol" and d.samples & (d.samples - 1):
        raise StudyError(f"{where}: Saltelli's scheme needs samples a power of 2, got {d.samples}")
    if d.kind == "oat" and isinstance(d.levels, int) and d.levels < 2:
        raise StudyError(f"{where}: one-at-a-time curves need levels ≥ 2")


def load_study(path: Union[str, PathLike[str]]) -> StudySpec:
    """Read a study file (TOML, see the module docs).

    Parameters
    ----------
    path : str or path-like
        The ``.toml`` file.

    Returns
    -------
    StudySpec
        The study, checked.

    Raises
    ------
    StudyError
        If the file cannot be read, is not TOML, or describes no valid study (the
        message names the table and key).

    Examples
    --------
    >>> import flexrobot
    >>> from flexrobot.study_engine import shipped_study
    >>> spec = flexrobot.load_study(shipped_study("sensitivity"))
    >>> spec.name, spec.robot
    ('sensitivity', 'two_axis')
    """
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise StudyError(f"cannot read the study file {p}: {e.strerror or e}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"study file {p} is not valid TOML: {e}") from None
    return spec_from_toml(doc, source=str(p))


def spec_from_toml(doc: Mapping[str, Any], source: str = "study") -> StudySpec:
    """A :class:`StudySpec` from a parsed TOML document (see :func:`load_study`).

    Parameters
    ----------
    doc : mapping
        The document's tables.
    source : str
        What to call it in messages.

    Returns
    -------
    StudySpec

    Raises
    ------
    StudyError
        Naming the table and key that is wrong.
    """
    known_top = {"study", "path", "factor", "design"}
    extra = set(doc) - known_top
    if extra:
        raise StudyError(f"{source}: unknown table(s) {', '.join(sorted(extra))}; expected {', '.join(sorted(known_top))}")
    study = dict(doc.get("study", {}))
    known_study = {"name", "robot", "seeds", "estimators", "metrics", "tune", "tune_budget", "design_seed"}
    extra = set(study) - known_study
    if extra:
        raise StudyError(f"{source}: unknown key(s) in [study]: {', '.join(sorted(extra))}")
    if "name" not in study:
        raise StudyError(f"{source}: [study] needs a name")
    for key in ("seeds", "estimators", "metrics"):
        if key in study and not isinstance(study[key], list):
            raise StudyError(f"{source}: [study] {key} must be a list, got {study[key]!r}")
    seed = study.get("design_seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise StudyError(f"{source}: [study] design_seed must be a whole number ≥ 0, got {seed!r}")
    factors = []
    for k, raw in enumerate(doc.get("factor", [])):
        factors.append(_factor_from_toml(raw, f"{source}: [[factor]] {k + 1}"))
    designs = []
    for k, raw in enumerate(doc.get("design", [])):
        raw = dict(raw)
        extra = set(raw) - {"kind", "levels", "samples", "factors", "name", "seeds"}
        if extra or "kind" not in raw:
            raise StudyError(
                f"{source}: [[design]] {k + 1} needs a kind and takes levels, samples, factors, name, seeds"
                + (f" (unknown: {', '.join(sorted(extra))})" if extra else "")
            )
        for key in ("factors", "seeds"):
            if not isinstance(raw.get(key, []), list):
                raise StudyError(f"{source}: [[design]] {k + 1} {key} must be a list, got {raw[key]!r}")
            raw[key] = tuple(raw.get(key, ()))
        designs.append(Design(**raw))
    try:
        return StudySpec(
            name=str(study["name"]),
            robot=str(study.get("robot", "two_axis")),
            factors=tuple(factors),
            designs=tuple(designs),
            path=dict(doc.get("path", {"kind": "reference"})),
            seeds=tuple(study.get("seeds", (1,))),
            estimators=tuple(study.get("estimators", ("paper", "ekf_rk4_bx"))),
            metrics=tuple(study.get("metrics", ("max", "mean", "rms"))),
            tune=bool(study.get("tune", False)),
            tune_budget=study.get("tune_budget", 120),
            design_seed=seed,
        )
    except StudyError as e:
        raise StudyError(f"{source}: {e}") from None


def _factor_from_toml(raw: Mapping[str, Any], where: str) -> Factor:
    raw = dict(raw)
    targets = [t for t in _TARGETS if t in raw]
    if len(targets) != 1:
        raise StudyError(f"{where}: name exactly one of {', '.join(_TARGETS)} (what the factor changes)")
    target = targets[0]
    extra = set(raw) - {"name", target, "mode", "range", "base", "integer"}
    if extra:
        raise StudyError(f"{where}: unknown key(s) {', '.join(sorted(extra))}")
    if "name" not in raw or "range" not in raw:
        raise StudyError(f"{where}: a factor needs a name and a range = [lowest, highest]")
    rng = raw["range"]
    if not (isinstance(rng, list) and len(rng) == 2):
        raise StudyError(f"{where}: range {rng!r}, expected [lowest, highest]")
    default_mode = {"parameter": "relative", "noise": "scale", "path": "absolute", "individual": "absolute"}[target]
    default_base = {"noise": 1.0}.get(target, float(rng[0]) if target in ("path", "individual") else 0.0)
    return Factor(
        name=str(raw["name"]),
        target=target,
        key=raw[target],
        range=(float(rng[0]), float(rng[1])),
        mode=str(raw.get("mode", default_mode)),
        base=float(raw.get("base", default_base)),
        integer=bool(raw.get("integer", target in ("individual",) or raw[target] == "seed")),
    )
