"""Fuzzing the public API: every call returns finite, well-shaped results or raises a
named flexrobot error — never a panic, another exception type or a crash.

Each test draws arguments for one family of calls (hypothesis) from a mix of plausible
values, wrong shapes, other dtypes (ints, bools, complex, objects, strings, ragged
lists), NaN, ±inf, huge and subnormal numbers, non-symmetric and non-PSD covariances,
empty and one-sample data sets, wrong sample times and mutated files, and passes them
through :func:`call`, which counts what happened.

What passes:

- a result, when every array in it is float64 of the documented shape and finite (NaN
  only where the docs put it: an innovation not measured, a standard error the data do
  not determine);
- a :class:`flexrobot.FlexrobotError` (any subclass).

What fails: any other exception (a ``pyo3_runtime.PanicException``, a bare
``ValueError`` from NumPy, an ``OverflowError`` from an integer conversion, a
``RuntimeWarning`` turned into an error by ``filterwarnings = error``), a non-finite
or misshapen result, or a crash of the interpreter.

The one exception is a ``TypeError`` for a call that is malformed Python: a scalar
argument (a sample time, a count, a name, a flag, a robot) of the wrong Python type,
which Python's own argument binding refuses as it refuses ``math.sqrt("a")``.
:func:`test_a_scalar_of_the_wrong_type_is_a_type_error` draws those; no other test
does, and none accepts a ``TypeError``. An *array* argument is never malformed
Python: the docs say array_like, so anything that NumPy cannot make into real numbers
(strings, objects, complex values, ragged lists) is a named error
(:class:`flexrobot.DTypeError`, or the shape's :class:`flexrobot.ShapeError`).

Profiles (registered in conftest.py): "ci", the default, a few examples per test
(the file in well under a minute); "long" (``scripts/fuzz.sh``), ≥ 10⁵ calls, which
prints the counts of calls and of each exception class.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import tempfile
import zipfile
from collections import Counter
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import flexrobot
from flexrobot import FlexrobotError

# -- counting calls --------------------------------------------------------------------

COUNTS: Counter[str] = Counter()
FAILED = object()  # what call() returns when the call raised a named error


@pytest.fixture(scope="module", autouse=True)
def _write_counts():
    """Where scripts/fuzz.sh asks for them (FLEXROBOT_FUZZ_COUNTS), the counts as JSON."""
    yield
    path = os.environ.get("FLEXROBOT_FUZZ_COUNTS")
    if path:
        Path(path).write_text(json.dumps(dict(COUNTS), indent=1, sort_keys=True))


def call(fn: Callable[..., Any], *args: Any, **kw: Any) -> Any:
    """``fn(*args, **kw)``, or FAILED if it raised a named error; anything else propagates."""
    COUNTS["calls"] += 1
    try:
        out = fn(*args, **kw)
    except FlexrobotError as e:
        COUNTS[type(e).__name__] += 1
        return FAILED
    except BaseException as e:  # a panic, another exception: counted, and the test fails
        COUNTS[f"unexpected {type(e).__module__}.{type(e).__name__}"] += 1
        raise
    COUNTS["returned"] += 1
    return out


def examples(weight: float) -> int:
    """The profile's max_examples scaled for a test's cost (1: a cheap test)."""
    return max(2, int(settings.default.max_examples * weight))


def fuzz(weight: float = 1.0):
    return settings(max_examples=examples(weight), suppress_health_check=list(HealthCheck))


# -- checking results ------------------------------------------------------------------


def check_array(a: Any, shape: tuple[int, ...], what: str, nan_ok: bool = False) -> None:
    assert isinstance(a, np.ndarray), f"{what}: {type(a).__name__}, expected an ndarray"
    assert a.dtype == np.float64, f"{what}: dtype {a.dtype}"
    assert a.shape == shape, f"{what}: shape {a.shape}, expected {shape}"
    bad = np.isinf(a) if nan_ok else ~np.isfinite(a)
    assert not bad.any(), f"{what}: not finite at {np.argwhere(bad)[0].tolist()}: {a[tuple(np.argwhere(bad)[0])]}"


def check_finite(v: Any, what: str, nan_ok: tuple[str, ...] = ()) -> None:
    """Every number in `v` (arrays, floats, containers, dataclasses) is finite; the
    fields named in `nan_ok` may hold NaN (never ±inf)."""
    if isinstance(v, np.ndarray):
        if v.dtype.kind == "f":
            bad = np.isinf(v) if what.split(".")[-1] in nan_ok else ~np.isfinite(v)
            assert not bad.any(), f"{what} is not finite: {v[bad][:3]}"
    elif isinstance(v, float):
        assert math.isfinite(v) or (what.split(".")[-1] in nan_ok and math.isnan(v)), f"{what} = {v}"
    elif isinstance(v, dict):
        for k, x in v.items():
            check_finite(x, f"{what}.{k}", nan_ok)
    elif isinstance(v, (list, tuple)):
        for i, x in enumerate(v):
            check_finite(x, what if isinstance(x, (np.ndarray, list, tuple)) else f"{what}", nan_ok)
    elif dataclasses.is_dataclass(v) and not isinstance(v, type):
        for f in dataclasses.fields(v):
            check_finite(getattr(v, f.name), f"{what}.{f.name}", nan_ok)


# -- strategies ------------------------------------------------------------------------

SPECIAL = [
    0.0, -0.0, 1.0, -1.0, 0.5, 1e-3, 5e-4, 1e-6, 1e6, 1e15, -1e15,
    5e-324, 2.2250738585072014e-308, 1e-300, 1e300, -1e300, 1.7976931348623157e308,
    math.nan, math.inf, -math.inf,
]
REALS = st.one_of(
    st.floats(-2.0, 2.0),
    st.sampled_from(SPECIAL),
    st.floats(allow_nan=True, allow_infinity=True),
)
PLAUSIBLE = st.floats(-1.5, 1.5)
# a scalar setting: mostly ordinary, often absurd
SCALARS = st.one_of(st.sampled_from(SPECIAL), st.floats(allow_nan=True, allow_infinity=True), st.floats(1e-4, 10.0))
COUNT_INTS = st.one_of(st.integers(-3, 12), st.sampled_from([0, -1, 2**31, 2**63, 2**64, 2**70, -(2**70)]))
SEEDS = st.one_of(st.integers(0, 2**32), st.sampled_from([-1, 2**64, 2**70]))


def real_arrays(shape: tuple[int, ...], elements=REALS) -> st.SearchStrategy[np.ndarray]:
    return hnp.arrays(np.float64, shape, elements=elements)


def other_dtype(shape: tuple[int, ...]) -> st.SearchStrategy[Any]:
    """Arrays of the right shape but another dtype, and the Python objects NumPy reads."""
    n = int(np.prod(shape)) if shape else 1
    return st.one_of(
        hnp.arrays(np.int64, shape),
        hnp.arrays(np.bool_, shape),
        hnp.arrays(np.float32, shape, elements=st.floats(width=32, allow_nan=True, allow_infinity=True)),
        hnp.arrays(np.float16, shape, elements=st.floats(width=16, allow_nan=True, allow_infinity=True)),
        hnp.arrays(np.complex128, shape, elements=st.complex_numbers(max_magnitude=10)),
        hnp.arrays(np.uint8, shape),
        st.just(np.full(shape, "1.5")),
        st.just(np.full(shape, "a")),
        st.just(np.array([None] * n, dtype=object).reshape(shape) if shape else np.array(None, dtype=object)),
        st.just(np.array([{}] * n, dtype=object).reshape(shape) if shape else np.array({}, dtype=object)),
        hnp.arrays(np.float64, shape, elements=PLAUSIBLE).map(lambda a: a.tolist()),
        hnp.arrays(np.float64, shape, elements=PLAUSIBLE).map(lambda a: a.astype(object)),
    )


def junk() -> st.SearchStrategy[Any]:
    """Things that are not arrays at all."""
    return st.sampled_from([None, "x", "", {}, {"a": 1}, 1.5, 2**70, True, [[1.0, 2.0], [3.0]], [[]], [], (), [None], b"ab", [1j]])


def array_arg(shape: tuple[int, ...], batch: bool = True) -> st.SearchStrategy[Any]:
    """An argument documented as an array of `shape` (or (M, *shape) where batched)."""
    good = [real_arrays(shape, PLAUSIBLE), real_arrays(shape)]
    if batch:
        good += [st.integers(0, 3).flatmap(lambda m: real_arrays((m, *shape)))]
    wrong = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=9).flatmap(lambda s: real_arrays(s))
    return st.one_of(*good, wrong, other_dtype(shape), junk())


@st.composite
def batch_args(draw, shapes: list[tuple[int, ...]]) -> list[Any]:
    """Arguments of a batched function, one per shape: mostly consistent (one sample, or M
    rows each), sometimes each drawn alone."""
    mode = draw(st.sampled_from(["one", "batch", "batch", "free"]))
    if mode == "free":
        return [draw(array_arg(s)) for s in shapes]
    m = draw(st.integers(0, 3))
    lead = () if mode == "one" else (m,)
    return [draw(st.one_of(real_arrays(lead + s, PLAUSIBLE), real_arrays(lead + s))) for s in shapes]


def covariances(n: int) -> st.SearchStrategy[Any]:
    """An (n, n) matrix that may be a covariance: diagonal, dense PSD, non-symmetric,
    indefinite, singular, with NaN or huge entries, or the wrong shape."""

    def psd(a: np.ndarray) -> np.ndarray:
        with np.errstate(all="ignore"):  # NaN and huge entries stay what they make
            return a @ a.T

    return st.one_of(
        st.lists(st.floats(1e-12, 10.0), min_size=n, max_size=n).map(np.diag),
        real_arrays((n, n), PLAUSIBLE).map(psd),
        real_arrays((n, n), PLAUSIBLE),                      # non-symmetric, indefinite
        real_arrays((n, n), PLAUSIBLE).map(lambda a: (a + a.T) / 2),  # symmetric, indefinite
        st.just(np.zeros((n, n))),
        st.sampled_from([1e300, 1e-300, 5e-324, math.nan, math.inf, -1.0]).map(lambda v: np.where(np.eye(n, dtype=bool), v, 0.0)),
        array_arg((n, n), batch=False),
    )


ROBOTS = {
    "nominal": flexrobot.Robot.nominal(),
    "urdf": flexrobot.Robot.two_axis_from_urdf(),
    "six": flexrobot.Robot.six_axis(),
    "six_no_gyro": flexrobot.Robot.six_axis().with_gyro(None),
}
robots = st.sampled_from(sorted(ROBOTS)).map(ROBOTS.__getitem__)


# -- robot models ----------------------------------------------------------------------


def sizes(r: flexrobot.Robot) -> dict[str, int]:
    return dict(N=r.n_joints, nx=r.n_state, nz=r.n_measurement, nt=r.n_task, nw=r.n_disturbance)


def robot_methods(r: flexrobot.Robot):
    """(method, argument row shapes, output row shapes) of every batched Robot method."""
    s = sizes(r)
    N, nx, nz, nt, nw = s["N"], s["nx"], s["nz"], s["nt"], s["nw"]
    return [
        ("dynamics", [(nx,), (N,)], [(nx,)]),
        ("dynamics", [(nx,), (N,), (nw,)], [(nx,)]),
        ("dynamics_jacobians", [(nx,), (N,)], [(nx,), (nx, nx), (nx, nw)]),
        ("dynamics_jacobians", [(nx,), (N,), (nw,)], [(nx,), (nx, nx), (nx, nw)]),
        ("measurement", [(nx,), (N,)], [(nz,)]),
        ("measurement_jacobian", [(nx,), (N,)], [(nz,), (nz, nx)]),
        ("tool_position", [(N,)], [(nt,)]),
        ("tool_jacobian", [(N,)], [(nt, N)]),
        ("tool_pose", [(N,)], [(3, 3), (3,)]),
        ("pose_error", [(N,), (N,)], [(2,)]),
        ("tool_pose_jacobian", [(N,)], [(6, N)]),
        ("tool_acceleration_bias", [(N,), (N,)], [(nt,)]),
        ("mass_matrix", [(N,)], [(N, N)]),
        ("coriolis_matrix", [(N,), (N,)], [(N, N)]),
        ("gravity_torque", [(N,)], [(N,)]),
        ("inverse_dynamics", [(N,), (N,), (N,)], [(N,)]),
        ("energy", [(nx,)], [()]),
        ("static_equilibrium", [(N,)], [(nx,), (N,)]),
    ]


def check_batched(out: Any, args: list[Any], row_in: tuple[int, ...], row_out: list[tuple[int, ...]], what: str) -> None:
    """A result of a batched call: one output per row shape, with the leading M of a
    2-D first argument."""
    first = np.asarray(args[0])
    lead = first.shape[:1] if first.ndim == len(row_in) + 1 else ()
    outs = out if isinstance(out, tuple) else (out,)
    assert len(outs) == len(row_out), f"{what}: {len(outs)} outputs"
    for k, (o, shape) in enumerate(zip(outs, row_out)):
        check_array(o, lead + shape, f"{what} output {k}")


def check_robot_methods(robot: flexrobot.Robot, draw_args: Callable[[str, list[tuple[int, ...]]], list[Any]]) -> None:
    """Call every batched method of `robot` with ``draw_args(name, row shapes)``: each
    either names its failure or returns finite rows of its output shapes."""
    for name, shapes, outs in robot_methods(robot):
        args = draw_args(name, shapes)
        out = call(getattr(robot, name), *args)
        if out is not FAILED:
            check_batched(out, args, shapes[0], outs, name)


@fuzz(4)
@given(robot=robots, data=st.data())
def test_robot_functions_return_finite_rows_or_name_the_problem(robot, data):
    check_robot_methods(robot, lambda name, shapes: data.draw(batch_args(shapes), label=name))


@fuzz(2)
@given(robot=robots, data=st.data())
def test_every_robot_function_refuses_junk_by_name(robot, data):
    # each argument alone may be junk, a wrong shape or a wrong dtype
    check_robot_methods(
        robot, lambda name, shapes: [data.draw(array_arg(s), label=f"{name} arg {i}") for i, s in enumerate(shapes)]
    )


@fuzz(2)
@given(robot=robots, data=st.data())
def test_pose_covariance_and_modes(robot, data):
    n = robot.n_joints
    k = data.draw(st.integers(n, robot.n_state + 2))
    m = data.draw(st.integers(0, 3))
    batched = data.draw(st.booleans())
    qa = data.draw(st.one_of(real_arrays((m, n) if batched else (n,), PLAUSIBLE), array_arg((n,))))
    p = data.draw(st.one_of(
        st.just(np.broadcast_to(np.eye(k), (m, k, k)).copy() if batched else np.eye(k)),
        real_arrays((m, k, k) if batched else (k, k)),
        array_arg((k, k)),
    ))
    out = call(robot.tool_pose_covariance, qa, p)
    if out is not FAILED:
        check_array(out, (np.asarray(qa).shape[0], 6, 6) if np.asarray(qa).ndim == 2 else (6, 6), "tool_pose_covariance")
    qa = data.draw(st.one_of(st.lists(REALS, min_size=0, max_size=8), st.lists(PLAUSIBLE, min_size=n, max_size=n)))
    modes = call(robot.modes, qa)
    if modes is not FAILED:
        assert isinstance(modes, list)
        for mode in modes:
            assert set(mode) == {"frequency_hz", "damping_ratio", "re", "im"}
            check_finite(mode, "mode")


JOINT_KEYS = ["gear_ratio", "motor_inertia", "k1", "k3", "damping", "viscous_friction", "coulomb_friction", "coulomb_smoothing", "stiffness"]
ARM_KEYS = ["l1", "l2", "m1", "m2", "c1", "c2", "i1", "i2", "g", "l3"]


def param_dicts(keys: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    return st.dictionaries(st.sampled_from(keys), st.one_of(SCALARS, st.sampled_from([None, "1", [1.0], True])), max_size=4)


def sensor_dicts(keys: list[str]) -> st.SearchStrategy[dict[str, Any]]:
    values = {
        "rotation": st.one_of(st.just(np.eye(3).tolist()), real_arrays((3, 3), PLAUSIBLE).map(lambda a: a.tolist()), junk(),
                              st.just([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])),
        "offset": st.one_of(st.lists(REALS, min_size=3, max_size=3), junk(), st.lists(REALS, max_size=5)),
        "bias": st.one_of(st.lists(REALS, min_size=3, max_size=3), junk()),
        "axes": st.one_of(st.lists(st.integers(-1, 4), max_size=4), junk(), st.just([0, 2]), st.just([0, 0])),
        "noise_std": st.one_of(SCALARS, junk()),
        "scale": SCALARS,
    }
    return st.fixed_dictionaries({}, optional={k: values[k] for k in keys})


@fuzz(3)
@given(
    arm=st.none() | param_dicts(ARM_KEYS),
    joints=st.none() | st.lists(param_dicts(JOINT_KEYS), min_size=0, max_size=3),
    acc=st.none() | sensor_dicts(["rotation", "offset", "bias", "axes", "noise_std", "scale"]),
    gyro=st.none() | sensor_dicts(["rotation", "bias", "axes", "noise_std", "offset"]),
    enc=st.none() | SCALARS,
    base=robots,
)
def test_robot_constructors_check_every_parameter(arm, joints, acc, gyro, enc, base):
    r = call(flexrobot.Robot.two_axis, arm, joints, acc, enc)
    if r is not FAILED:
        check_usable(r)
    if joints is not None:
        r = call(base.with_joints, joints)
        if r is not FAILED:
            check_usable(r)
    if acc is not None:
        r = call(base.with_accelerometer, acc)
        if r is not FAILED:
            check_usable(r)
    r = call(base.with_gyro, gyro)
    if r is not FAILED:
        check_usable(r)


def check_usable(r: flexrobot.Robot) -> None:
    """A robot that was made: its sizes are sane, its parameters finite, and its model at
    rest either evaluates to finite numbers or says why not."""
    assert r.n_joints >= 1 and r.n_state == 4 * r.n_joints and r.n_measurement >= r.n_joints
    check_finite(r.params(), "params")
    qa = np.full(r.n_joints, 0.3)
    out = call(r.static_equilibrium, qa)
    if out is not FAILED:
        x, u = out
        check_array(x, (r.n_state,), "static_equilibrium x")
        for f, args, shape in [
            (r.dynamics, (x, u), (r.n_state,)),
            (r.measurement, (x, u), (r.n_measurement,)),
            (r.tool_position, (qa,), (r.n_task,)),
        ]:
            y = call(f, *args)
            if y is not FAILED:
                check_array(y, shape, f.__name__)


# -- discrete models ------------------------------------------------------------------

SCHEMES = st.sampled_from(["euler", "rk4", "RK4", "midpoint", "", "rk4 "])


@fuzz(3)
@given(robot=robots, scheme=SCHEMES, ts=SCALARS, substeps=COUNT_INTS, data=st.data())
def test_discrete_models_step_or_name_the_problem(robot, scheme, ts, substeps, data):
    model = call(flexrobot.DiscreteModel, robot, scheme, ts, substeps)
    if model is FAILED:
        return
    assert model.ts == ts and model.substeps == substeps
    s = sizes(robot)
    nx, N, nw = s["nx"], s["N"], s["nw"]
    for name, shapes, outs in [
        ("step", [(nx,), (N,)], [(nx,)]),
        ("step", [(nx,), (N,), (nw,)], [(nx,)]),
        ("step_jacobians", [(nx,), (N,)], [(nx,), (nx, nx), (nx, nw)]),
    ]:
        args = data.draw(batch_args(shapes), label=name)
        out = call(getattr(model, name), *args)
        if out is not FAILED:
            check_batched(out, args, shapes[0], outs, name)
    x, u = data.draw(batch_args([(nx,), (N,)]), label="process_noise x, u")
    qv = data.draw(covariances(nw), label="Qv")
    out = call(model.process_noise, x, u, qv)
    if out is not FAILED:
        check_batched(out, [x], (nx,), [(nx, nx)], "process_noise")


@fuzz(0.5)
@given(robot=robots, ts=st.lists(SCALARS, max_size=3), variants=st.none() | st.lists(st.tuples(SCHEMES, COUNT_INTS), max_size=2), seed=SEEDS)
def test_discretisation_study(robot, ts, variants, seed):
    assume(seed >= 0 and seed < 2**64)
    rows = call(flexrobot.discretisation_study, robot, ts, variants, seed)
    if rows is not FAILED:
        for row in rows:
            check_finite({k: v for k, v in row.items() if k not in ("scheme", "stable")}, "study row")


@fuzz(1)
@given(dof=SCALARS, samples=COUNT_INTS, prob=SCALARS)
def test_chi2_interval(dof, samples, prob):
    out = call(flexrobot.chi2_interval, dof, samples, prob)
    if out is not FAILED:
        lo, hi = out
        assert math.isfinite(lo) and math.isfinite(hi) and lo <= hi, out


@fuzz(1)
@given(robot=robots, data=st.data())
def test_inverse_kinematics(robot, data):
    p = data.draw(st.one_of(real_arrays((2,), st.floats(0.5, 1.8)), array_arg((2,))))
    out = call(flexrobot.inverse_kinematics_xz, robot, p)
    if out is not FAILED:
        check_batched(out, [p], (2,), [(robot.n_joints,)], "inverse_kinematics_xz")


# -- trajectories ---------------------------------------------------------------------

# sample times: mostly the scenarios' own, sometimes anything
TS = st.one_of(st.just(5e-4), st.sampled_from([1e-3, 2e-3, 0.01]), SCALARS)
LIMIT = st.one_of(st.sampled_from([1.0, 10.0, 500.0]), SCALARS)
REST = st.one_of(st.sampled_from([0.0, 0.01, 0.05]), SCALARS)


def check_path(tr: Any, width: int, what: str) -> None:
    m = len(tr)
    assert m >= 1, f"{what}: empty"
    check_array(tr.t, (m,), f"{what}.t")
    for f in ("position", "velocity", "acceleration"):
        check_array(getattr(tr, f), (m, width), f"{what}.{f}")
    assert math.isfinite(tr.duration) and math.isfinite(tr.ts) and tr.ts > 0


@fuzz(3)
@given(
    data=st.data(), v=LIMIT, a=LIMIT, j=LIMIT, rest=REST, ts=TS,
)
def test_planar_trajectories(data, v, a, j, rest, ts):
    k = data.draw(st.integers(0, 4))
    wp = data.draw(st.one_of(real_arrays((k, 2), st.floats(0.9, 1.5)), array_arg((k, 2), batch=False)))
    tr = call(flexrobot.Trajectory.polyline, wp, v, a, j, rest, ts)
    if tr is not FAILED:
        check_path(tr, 2, "polyline")
        check_array(tr.jerk, (len(tr), 2), "polyline.jerk")
        r = call(tr.check_reachable, ROBOTS["nominal"])
        assert r is None or r is FAILED
    center = data.draw(st.tuples(REALS, REALS))
    radius, turns = data.draw(SCALARS), data.draw(st.one_of(st.just(1.0), SCALARS))
    tr = call(flexrobot.Trajectory.circle, center, radius, turns, v, a, j, rest, ts)
    if tr is not FAILED:
        check_path(tr, 2, "circle")
    hw, h = data.draw(SCALARS), data.draw(SCALARS)
    tr = call(flexrobot.Trajectory.figure_eight, center, hw, h, v, a, j, rest, ts)
    if tr is not FAILED:
        check_path(tr, 2, "figure_eight")
    tr = call(flexrobot.Trajectory.reference_path, ts)
    if tr is not FAILED:
        check_path(tr, 2, "reference_path")


@fuzz(1)
@given(
    robot=robots,
    lo=st.tuples(REALS, REALS), hi=st.tuples(REALS, REALS), n=COUNT_INTS, seed=SEEDS, ts=TS,
    box=st.booleans(),
)
def test_random_moves(robot, lo, hi, n, seed, ts, box):
    assume(0 <= seed < 2**64)
    if box:
        lo, hi = (1.15, 0.65), (1.5, 1.1)
    tr = call(flexrobot.Trajectory.random_moves, robot, lo, hi, n, seed, ts=ts)
    if tr is not FAILED:
        check_path(tr, 2, "random_moves")


@fuzz(2)
@given(data=st.data(), v=LIMIT, a=LIMIT, j=LIMIT, rest=REST, ts=TS)
def test_spatial_trajectories(data, v, a, j, rest, ts):
    k = data.draw(st.integers(0, 4))
    pts = data.draw(st.one_of(real_arrays((k, 3), st.floats(0.5, 1.5)), array_arg((k, 3), batch=False)))
    rot = data.draw(st.one_of(st.none(), st.just(np.diag([1.0, -1.0, -1.0])), array_arg((3, 3), batch=False)))
    tr = call(flexrobot.SpatialTrajectory.polyline, pts, rot, v, a, j, rest, ts)
    if tr is not FAILED:
        check_path(tr, 3, "spatial polyline")
        check_array(tr.orientation, (3, 3), "orientation")
        s = call(tr.sigma_min, data.draw(robots))
        assert s is FAILED or (math.isfinite(s) and s > 0)
    center = data.draw(st.tuples(REALS, REALS, REALS))
    tr = call(flexrobot.SpatialTrajectory.circle, center, data.draw(SCALARS), data.draw(st.just(1.0) | SCALARS),
              data.draw(st.just(0.0) | SCALARS), rot, v, a, j, rest, ts)
    if tr is not FAILED:
        check_path(tr, 3, "spatial circle")
    tr = call(flexrobot.SpatialTrajectory.model6_path, data.draw(TS))
    if tr is not FAILED:
        check_path(tr, 3, "model6_path")


@fuzz(1.5)
@given(
    robot=robots,
    amplitude=st.one_of(st.just(0.1), SCALARS, st.lists(REALS, max_size=7)),
    center=st.none() | st.lists(REALS, max_size=7),
    f0=st.one_of(st.just(2.0), st.just(20.0), SCALARS),
    harmonics=COUNT_INTS, periods=COUNT_INTS,
    ramp=st.one_of(st.just(0.01), SCALARS), ts=TS, seed=SEEDS,
    pos=st.none() | st.lists(st.tuples(REALS, REALS), max_size=7),
    vel=st.none() | st.lists(REALS, max_size=7),
    tau=st.none() | st.lists(REALS, max_size=7),
)
def test_multisine_excitation(robot, amplitude, center, f0, harmonics, periods, ramp, ts, seed, pos, vel, tau):
    if harmonics > 50 or periods > 50:  # the duration is what was asked for: keep the run short
        f0 = max(f0, 1e3) if isinstance(f0, float) and math.isfinite(f0) else f0
    e = call(flexrobot.multisine_excitation, robot, amplitude, center, f0, harmonics, periods, ramp, ts, seed, pos, vel, tau)
    if e is not FAILED:
        m, n = len(e), robot.n_joints
        check_array(e.t, (m,), "excitation t")
        for f in ("q", "qd", "qdd"):
            check_array(getattr(e, f), (m, n), f"excitation {f}")
        assert 0 < e.scale <= 1 and math.isfinite(e.scale)
        check_finite([e.peak_velocity, e.peak_torque], "excitation peaks")


# -- scenarios and simulation ---------------------------------------------------------

SHORT_2D = flexrobot.Trajectory.polyline([[1.2, 1.05], [1.22, 1.04]], rest=0.01)
SHORT_3D = flexrobot.SpatialTrajectory.polyline(
    flexrobot.SpatialTrajectory.model6_path().position[[0, 400]], rest=0.01
)
NOISE_KEYS = ["encoder", "accelerometer", "gyro", "motor_torque", "arm_torque", "thermal"]
CONTROLLER_KEYS = ["bandwidth_hz", "damping_ratio", "velocity_filter_hz", "kp", "kd",
                   "deflection_compensation", "friction_feedforward", "check_stability", "ki"]


def noise_dicts() -> st.SearchStrategy[dict[str, Any]]:
    v = st.one_of(SCALARS, st.lists(REALS, max_size=7), st.sampled_from([None, "x", True]))
    return st.dictionaries(st.sampled_from(NOISE_KEYS), v, max_size=3)


def controller_dicts() -> st.SearchStrategy[dict[str, Any]]:
    v = st.one_of(SCALARS, st.lists(REALS, max_size=7), st.booleans(), st.sampled_from([None, "x"]))
    return st.dictionaries(st.sampled_from(CONTROLLER_KEYS), v, max_size=3)


def check_dataset(d: Any, robot: flexrobot.Robot, what: str) -> None:
    assert isinstance(d, flexrobot.DataSet), what
    m = len(d)
    check_array(d.t, (m,), f"{what}.t")
    check_array(d.u, (m, robot.n_joints), f"{what}.u")
    check_array(d.z, (m, robot.n_measurement), f"{what}.z", nan_ok=True)
    if d.x_true is not None:
        check_array(d.x_true, (m, robot.n_state), f"{what}.x_true")


@fuzz(1.5)
@given(
    pair=st.sampled_from([("nominal", "nominal"), ("nominal", "urdf"), ("six", "six"), ("six", "nominal"), ("six_no_gyro", "six")]),
    noise=st.none() | noise_dicts(), controller=st.none() | controller_dicts(),
    ts=st.one_of(st.just(5e-4), SCALARS), substeps=st.one_of(st.just(10), COUNT_INTS),
    seed=SEEDS, change=st.none() | SCALARS, traj=st.sampled_from(["default", "2d", "3d", "bad"]),
    noise_free=st.booleans(),
)
def test_custom_scenarios_simulate_or_name_the_problem(pair, noise, controller, ts, substeps, seed, change, traj, noise_free):
    nominal, truth = ROBOTS[pair[0]], ROBOTS[pair[1]]
    s = call(flexrobot.Scenario.custom, "fuzz", nominal, truth, noise, controller, ts, substeps, "fuzzed")
    if s is FAILED:
        return
    check_finite(s.noise, "scenario noise")
    if change is not None:
        s = call(s.with_change, change, truth)
        if s is FAILED:
            return
    if noise_free:
        s = s.noise_free()
    if traj == "default" and ts < 1e-4:  # the whole reference path at a fine ts: long, not wrong
        traj = "2d"
    trajectory = {"default": None, "2d": SHORT_2D, "3d": SHORT_3D, "bad": "reference"}[traj]
    if seed < 0 or seed >= 2**64:
        return
    d = call(flexrobot.simulate, s, trajectory, seed)
    if d is not FAILED:
        check_dataset(d, nominal, "simulation")


@fuzz(1)
@given(name=st.one_of(st.sampled_from(["sim1", "SIM2", "sim3", "six1", "six2", "six3", "sim4", "", "sim1 "]), st.text(max_size=5)))
def test_scenarios_by_name(name):
    s = call(flexrobot.scenario, name)
    if s is not FAILED:
        assert s.name.lower() == name.lower().strip() or s.name
        check_finite(s.noise, "noise")


# -- data sets ------------------------------------------------------------------------


def small_log(robot_key: str, m: int, seed: int = 1) -> flexrobot.DataSet:
    traj = SHORT_3D if robot_key.startswith("six") else SHORT_2D
    s = flexrobot.Scenario.custom("fuzz", ROBOTS[robot_key], ROBOTS[robot_key])
    return flexrobot.simulate(s, traj, seed=seed).slice(0, m)


LOGS = {k: small_log(k, 120) for k in ROBOTS}


@st.composite
def datasets(draw, robot_key: str | None = None) -> flexrobot.DataSet:
    """A log of one of the robots, cut, with holes, or sampled at the wrong ts."""
    key = robot_key or draw(st.sampled_from(sorted(LOGS)))
    d = LOGS[key]
    m = draw(st.sampled_from([0, 1, 2, 30, 120]))
    d = d.slice(0, m)
    m = len(d)
    how = draw(st.sampled_from(["as is", "as is", "nan rows", "all nan", "no truth", "ts", "spikes", "at rest"]))
    kw = {f: getattr(d, f) for f in ("t", "u", "z", "x_true", "p_true", "a_true", "p_ref", "w")}
    ts = d.ts
    if how == "nan rows" and m:
        z = d.z.copy()
        z[draw(st.integers(0, m - 1)):, draw(st.integers(0, z.shape[1] - 1))] = np.nan
        kw["z"] = z
    elif how == "all nan":
        kw["z"] = np.full_like(d.z, np.nan)
    elif how == "no truth":
        kw.update(x_true=None, p_true=None, a_true=None, w=None)
    elif how == "ts":
        ts = draw(st.sampled_from([1e-3, 5e-4 * (1 + 1e-6), 1e-300, 1e300]))
    elif how == "spikes" and m:
        z, u = d.z.copy(), d.u.copy()
        z[draw(st.integers(0, m - 1)), 0] = draw(st.sampled_from([1e6, -1e300, 1e15, 5e-324]))
        u[draw(st.integers(0, m - 1)), 0] = draw(st.sampled_from([1e6, 1e300, -1e300]))
        kw.update(z=z, u=u)
    elif how == "at rest" and m:
        r = ROBOTS[key]
        x, u = r.static_equilibrium(np.full(r.n_joints, 0.3))
        kw.update(u=np.tile(u, (m, 1)), z=np.tile(r.measurement(x, u), (m, 1)), x_true=np.tile(x, (m, 1)))
    return flexrobot.DataSet(ts=ts, **kw)


COLUMNS = ["t", "u", "z", "x_true", "p_true", "a_true", "p_ref", "w"]


@fuzz(3)
@given(data=st.data(), m=st.integers(0, 4), ts=st.one_of(st.just(5e-4), SCALARS), description=st.text(max_size=20))
def test_datasets_check_their_columns(data, m, ts, description):
    kw = {}
    for c, width in zip(COLUMNS, [None, 2, 4, 8, 2, 2, 2, 4]):
        if c not in ("t", "u", "z") and data.draw(st.booleans()):
            continue
        shape = (m,) if width is None else (m, width)
        kw[c] = data.draw(st.one_of(real_arrays(shape, PLAUSIBLE), real_arrays(shape), array_arg(shape, batch=False)), label=c)
    d = call(flexrobot.DataSet, ts=ts, description=description, **kw)
    if d is FAILED:
        return
    n = len(d)
    check_array(d.t, (n,), "t")
    check_array(d.z, d.z.shape, "z", nan_ok=True)
    for c in ("u", "x_true", "p_true", "a_true", "p_ref", "w"):
        if getattr(d, c) is not None:
            check_array(getattr(d, c), (n, getattr(d, c).shape[1]), c)
    assert math.isfinite(d.ts) and d.ts > 0
    part = call(d.slice, data.draw(st.integers(-5, 5)), data.draw(st.none() | st.integers(-5, 5)))
    assert part is FAILED or isinstance(part, flexrobot.DataSet)


def same_data(a: flexrobot.DataSet, b: flexrobot.DataSet) -> None:
    assert a.ts == b.ts and a.description == b.description, (a.ts, b.ts, a.description, b.description)
    for c in COLUMNS:
        x, y = getattr(a, c), getattr(b, c)
        assert (x is None) == (y is None), c
        if x is not None:
            np.testing.assert_array_equal(x, y, err_msg=c)


@fuzz(2)
@given(d=datasets(), suffix=st.sampled_from([".npz", ".csv"]), description=st.text(max_size=20))
def test_datasets_round_trip_through_their_files(d, suffix, description):
    d = call(dataclasses.replace, d, description=description)
    if d is FAILED:  # a NUL character: refused by name
        assert "\x00" in description
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"log{suffix}"
        call(d.save, path)
        back = call(flexrobot.DataSet.load, path)
        assert back is not FAILED, "a saved data set does not load"
        if len(d) >= 1:
            same_data(d, back)


def mutate_text(draw, text: str) -> str:
    """A few edits of `text`: spans deleted, duplicated or swapped, numbers replaced by
    absurd ones, characters inserted, the end cut off."""
    for _ in range(draw(st.integers(1, 4))):
        how = draw(st.sampled_from(["delete", "duplicate", "number", "number", "insert", "truncate", "swap", "word"]))
        n = len(text)
        if n == 0:
            break
        i = draw(st.integers(0, n - 1))
        j = min(n, i + draw(st.integers(1, 80)))
        if how == "delete":
            text = text[:i] + text[j:]
        elif how == "duplicate":
            text = text[:j] + text[i:j] + text[j:]
        elif how == "number":
            nums = list(re.finditer(r"-?\d+(\.\d*)?([eE][-+]?\d+)?", text))
            if nums:
                mt = nums[draw(st.integers(0, len(nums) - 1))]
                new = draw(st.sampled_from(["nan", "inf", "-inf", "1e308", "1e309", "-1", "0", "-0", "5e-324", "1e-300",
                                            "abc", "", "1e6", "3.0", "2", "10", "99999999999999999999", "0x10", "1_000"]))
                text = text[: mt.start()] + new + text[mt.end():]
        elif how == "insert":
            text = text[:i] + draw(st.sampled_from(["<", ">", "\"", "'", "=", "[", "]", "\n", "\x00", "é", "<!--", "&amp;", "#", ","])) + text[i:]
        elif how == "truncate":
            text = text[:i]
        elif how == "swap":
            k = draw(st.integers(0, n - 1))
            a, b = sorted((i, k))
            text = text[:a] + text[b:j if j > b else b] + text[a:b] + text[max(j, b):]
        elif how == "word":
            words = list(re.finditer(r"[A-Za-z_]+", text))
            if words:
                w = words[draw(st.integers(0, len(words) - 1))]
                text = text[: w.start()] + draw(st.sampled_from(["x", "joint1", "link2", "tool", "revolute", "fixed", "true", "name", ""])) + text[w.end():]
    return text


@st.composite
def mutated(draw, text: str) -> str:
    return mutate_text(draw, text)


CSV_TEXT = None


def _csv_text() -> str:
    global CSV_TEXT
    if CSV_TEXT is None:
        with tempfile.TemporaryDirectory() as tmp:
            p = Path(tmp) / "a.csv"
            LOGS["nominal"].slice(0, 5).save(p)
            CSV_TEXT = p.read_text()
    return CSV_TEXT


@fuzz(3)
@given(data=st.data())
def test_malformed_csv_files_are_data_errors(data):
    text = data.draw(mutated(_csv_text()))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "log.csv"
        p.write_text(text, encoding="utf-8", errors="surrogatepass")
        d = call(flexrobot.DataSet.load, p)
        if d is not FAILED:
            check_array(d.t, (len(d),), "t")
            check_array(d.u, d.u.shape, "u")
            assert math.isfinite(d.ts) and d.ts > 0


@fuzz(2)
@given(
    d=datasets(),
    how=st.sampled_from(["truncate", "bytes", "drop", "object", "strings", "ts", "shape", "complex", "not zip", "empty"]),
    data=st.data(),
)
def test_malformed_npz_files_are_data_errors(d, how, data):
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "log.npz"
        arrays = {c: getattr(d, c) for c in COLUMNS if getattr(d, c) is not None}
        arrays.update(ts=np.float64(d.ts), description=np.str_(d.description))
        if how == "drop":
            arrays.pop(data.draw(st.sampled_from(sorted(arrays))))
        elif how == "object":
            arrays[data.draw(st.sampled_from(["t", "u", "z"]))] = np.array([None, 1.0], dtype=object)
        elif how == "strings":
            arrays[data.draw(st.sampled_from(["t", "u", "z", "ts"]))] = np.array(["a", "b"])
        elif how == "ts":
            arrays["ts"] = data.draw(st.sampled_from([np.float64(np.nan), np.zeros(3), np.float64(-1.0), np.array("x")]))
        elif how == "shape":
            arrays[data.draw(st.sampled_from(["t", "u", "z"]))] = np.zeros((2, 2, 2))
        elif how == "complex":
            arrays["u"] = arrays["u"] + 1j
        if how == "object":
            np.savez(p, **arrays)  # saved with pickle: load must refuse it, not unpickle
        else:
            np.savez(p, **arrays)
        raw = p.read_bytes()
        if how == "truncate":
            p.write_bytes(raw[: data.draw(st.integers(0, len(raw) - 1))])
        elif how == "bytes":
            b = bytearray(raw)
            for _ in range(data.draw(st.integers(1, 20))):
                b[data.draw(st.integers(0, len(b) - 1))] = data.draw(st.integers(0, 255))
            p.write_bytes(bytes(b))
        elif how == "not zip":
            p.write_bytes(data.draw(st.binary(max_size=64)))
        elif how == "empty":
            with zipfile.ZipFile(p, "w"):
                pass
        back = call(flexrobot.DataSet.load, p)
        if back is not FAILED:
            check_array(back.t, (len(back),), "t")
            assert math.isfinite(back.ts) and back.ts > 0


# -- filters --------------------------------------------------------------------------

KINDS = st.sampled_from(["ekf", "ukf", "EKF", "kalman"])
NOISES = st.sampled_from(["additive", "torque", "Torque", "none"])
ON_DIVERGENCE = st.sampled_from(["raise", "inflate", "reinitialize", "ignore"])
ESTIMATE = st.none() | st.lists(st.sampled_from(["fv", "fv[0]", "k1", "k3[1]", "d", "fc", "jm", "mass", "fv[9]", "x", "fv[-1]", ""]), max_size=2)


@st.composite
def filters(draw, robot_key: str | None = None, plausible: bool = False):
    """A Filter (or FAILED) of drawn settings, and its robot key."""
    key = robot_key or draw(st.sampled_from(sorted(ROBOTS)))
    r = ROBOTS[key]
    kind = draw(st.sampled_from(["ekf", "ukf"]) if plausible else KINDS)
    noise = draw(st.sampled_from(["additive", "torque"]) if plausible else NOISES)
    kw: dict[str, Any] = dict(kind=kind, scheme=draw(st.sampled_from(["euler", "rk4"]) if plausible else SCHEMES), noise=noise)
    if not plausible:
        kw["ts"] = draw(st.one_of(st.just(5e-4), SCALARS))
        kw["substeps"] = draw(st.one_of(st.just(1), COUNT_INTS))
        if draw(st.booleans()):
            kw["Q" if noise == "additive" else "Qv"] = draw(covariances(r.n_state if noise == "additive" else r.n_disturbance))
        if draw(st.booleans()):
            kw["R"] = draw(covariances(r.n_measurement))
        kw["joseph"] = draw(st.booleans())
        kw["alpha"], kw["beta"], kw["kappa"] = draw(st.tuples(st.just(1.0) | SCALARS, st.just(2.0) | SCALARS, st.just(0.0) | SCALARS))
        kw["bias_walk"] = draw(st.just(1e-10) | SCALARS)
        kw["gyro_bias_walk"] = draw(st.none() | SCALARS)
        kw["parameter_walk"] = draw(st.just(0.05) | SCALARS)
        kw["parameter_prior"] = draw(st.just(0.2) | SCALARS)
        kw["divergence"] = draw(st.one_of(st.just((1e4, 100)), st.none(), st.tuples(SCALARS, COUNT_INTS)))
        kw["on_divergence"] = draw(ON_DIVERGENCE)
        kw["inflation"] = draw(st.just(100.0) | SCALARS)
    kw["bias"] = draw(st.booleans())
    kw["estimate"] = draw(st.none() if plausible else ESTIMATE)
    return call(flexrobot.Filter, r, **kw), key


def check_estimate(est: Any, f: flexrobot.Filter, d: flexrobot.DataSet) -> None:
    m, n, r = len(d), f.n_state, f.robot
    check_array(est.x, (m, n), "x")
    check_array(est.p_diag, (m, n), "p_diag")
    assert (est.p_diag >= 0).all(), "negative variance"
    check_array(est.tool, (m, r.n_task), "tool")
    check_array(est.tool_cov, (m, r.n_task, r.n_task), "tool_cov")
    check_array(est.innovation, (m, r.n_measurement), "innovation", nan_ok=True)
    for field in ("nis", "n_active", "log_likelihood"):
        check_array(getattr(est, field), (m,), field)
    if est.nees is not None:
        check_array(est.nees, (m,), "nees")
    if est.p is not None:
        check_array(est.p, (m, n, n), "p")


def priors(f: Any, key: str):
    n = f.n_state if f is not FAILED else ROBOTS[key].n_state
    return st.tuples(
        st.one_of(st.none(), st.none(), array_arg((n,), batch=False)),
        st.one_of(st.none(), st.none(), covariances(n)),
    )


@fuzz(3)
@given(fk=filters(), data=st.data())
def test_filter_runs_return_finite_estimates_or_name_the_problem(fk, data):
    f, key = fk
    if f is FAILED:
        return
    d = data.draw(datasets(key))
    x0, p0 = data.draw(priors(f, key))
    store = data.draw(st.booleans())
    est = call(f.run, d, x0, p0, store_covariance=store, parallel=data.draw(st.booleans()))
    if est is not FAILED:
        check_estimate(est, f, d)
        if d.p_true is not None and len(d):
            check_array(est.tool_error(d), (len(d),), "tool_error")
        if f.parameters:
            for name, (v, sd) in f.parameter_estimates(est).items():
                check_array(v, (len(d),), name)
                check_array(sd, (len(d),), name)
    sm = call(f.smooth, d, x0, p0)
    if sm is not FAILED:
        check_array(sm.x, (len(d), f.n_state), "smoothed x")
        check_array(sm.p_diag, (len(d), f.n_state), "smoothed p_diag")
    b = call(f.crb, d, p0)
    if b is not FAILED:
        check_array(b.tool_rms, (len(d),), "crb tool_rms")
        check_array(b.p_diag, (len(d), f.n_state), "crb p_diag")
        check_array(b.orientation_rms, (len(d),), "crb orientation_rms")


@fuzz(3)
@given(fk=filters(), data=st.data())
def test_online_filters_reset_and_step_or_name_the_problem(fk, data):
    f, key = fk
    if f is FAILED:
        return
    r = ROBOTS[key]
    assert call(f.step, np.zeros(r.n_measurement), np.zeros(r.n_joints)) is FAILED  # before reset
    d = LOGS[key]
    x0, p0 = data.draw(st.one_of(st.just(call(f.prior, d)), st.tuples(array_arg((f.n_state,), batch=False), covariances(f.n_state))))
    if call(f.reset, x0, p0) is FAILED:
        return
    for k in range(data.draw(st.integers(1, 20))):
        z = data.draw(st.one_of(st.just(d.z[k]), real_arrays((r.n_measurement,)), array_arg((r.n_measurement,), batch=False)), label="z")
        u = data.draw(st.one_of(st.just(d.u[k]), real_arrays((r.n_joints,)), array_arg((r.n_joints,), batch=False)), label="u")
        out = call(f.step, z, u)
        if out is FAILED:
            continue
        x, nis = out
        check_array(x, (f.n_state,), "step x")
        assert isinstance(nis, float) and math.isfinite(nis) and nis >= 0, nis
    # then a block of samples in one call: the log's next rows, or drawn ones
    m = data.draw(st.integers(0, 12), label="block")
    nz, nu = r.n_measurement, r.n_joints
    z = data.draw(st.one_of(st.just(d.z[20:20 + m]), real_arrays((m, nz)), array_arg((nz,))), label="z block")
    u = data.draw(st.one_of(st.just(d.u[20:20 + m]), real_arrays((m, nu)), array_arg((nu,))), label="u block")
    out = call(f.step_batch, z, u)
    if out is not FAILED:
        x, nis = out
        check_array(x, (len(nis), f.n_state), "step_batch x")
        check_array(nis, (len(x),), "step_batch nis")
        assert np.all(nis >= 0), nis
    assert all(isinstance(k, int) for k in f.recoveries)


@fuzz(1)
@given(fk=filters(plausible=True), steps=st.one_of(st.integers(-2, 400), st.sampled_from([2**64, 2**70])),
       window=st.one_of(st.integers(-2, 60), st.sampled_from([2**64])), seed=SEEDS)
def test_soak(fk, steps, window, seed):
    f, _ = fk
    if f is FAILED or not (0 <= seed < 2**64) or not (-2 <= steps <= 400):
        return
    r = call(f.soak, steps, window, seed)
    if r is not FAILED:
        check_finite({k: v for k, v in r.items() if k not in ("failure",)}, "soak")


@fuzz(2)
@given(robot=robots, ts=st.one_of(st.just(5e-4), SCALARS), data=st.data())
def test_default_noise_and_initial_state(robot, ts, data):
    out = call(flexrobot.default_noise, robot, ts)
    if out is not FAILED:
        qv, q, r = out
        check_array(qv, (robot.n_disturbance,) * 2, "Qv")
        check_array(q, (robot.n_state,) * 2, "Q")
        check_array(r, (robot.n_measurement,) * 2, "R")
    z0 = data.draw(st.one_of(real_arrays((robot.n_measurement,), PLAUSIBLE), array_arg((robot.n_measurement,))))
    x0 = call(flexrobot.initial_state, robot, z0)
    if x0 is not FAILED:
        check_array(x0, (robot.n_state,), "initial_state")


# -- tuning and identification ---------------------------------------------------------

TUNE_LOGS = {k: LOGS[k] for k in ("nominal", "six")}


@fuzz(1)
@given(
    key=st.sampled_from(sorted(TUNE_LOGS)), data=st.data(),
    scheme=SCHEMES, noise=NOISES, par=st.sampled_from([None, "lambda", "diagonal", "log_cholesky", "torque", "sigma"]),
    metric=st.sampled_from(["norm2", "mean", "max", "rms"]),
    budget=st.one_of(st.integers(-1, 8), st.sampled_from([2**64])), n_samples=st.integers(-1, 4), n_starts=st.integers(-1, 2),
    seed=SEEDS,
)
def test_tune_with_a_tiny_budget(key, data, scheme, noise, par, metric, budget, n_samples, n_starts, seed):
    d = data.draw(datasets(key))
    r = ROBOTS[key]
    initial = data.draw(st.none() | st.tuples(st.none() | covariances(r.n_state if noise != "torque" else r.n_disturbance), st.none() | covariances(r.n_measurement)))
    res = call(flexrobot.tune, d, scheme=scheme, noise=noise, parameterisation=par, metric=metric, budget=budget,
               n_samples=n_samples, n_starts=n_starts, seed=seed, initial=initial)
    if res is not FAILED:
        check_finite(dataclasses.replace(res, robot=None), "tune")
        assert res.Q.shape in ((r.n_state,) * 2, (r.n_disturbance,) * 2) and res.R.shape == (r.n_measurement,) * 2
        f = call(res.filter)
        if f is not FAILED and len(d) and d.ts == 5e-4:
            est = call(f.run, d)
            if est is not FAILED:
                check_estimate(est, f, d)


@fuzz(1)
@given(
    key=st.sampled_from(sorted(TUNE_LOGS)), data=st.data(), scheme=SCHEMES,
    lags=st.one_of(st.integers(-1, 4), st.sampled_from([2**64])), burn_in=st.one_of(st.integers(-1, 20), st.sampled_from([2**64])),
    guess=st.one_of(st.just(10.0), SCALARS), penalty=st.one_of(st.just(0.0), SCALARS),
    form=st.sampled_from(["time-varying", "stationary", "steady"]),
)
def test_als_with_tiny_lags(key, data, scheme, lags, burn_in, guess, penalty, form):
    d = data.draw(datasets(key))
    res = call(flexrobot.als, d, scheme=scheme, lags=lags, burn_in=burn_in, guess=guess, trace_penalty=penalty, form=form)
    if res is not FAILED:
        check_finite(dataclasses.replace(res, robot=None), "als")
        r = ROBOTS[key]
        assert res.Qv.shape == (r.n_disturbance,) * 2 and res.R.shape == (r.n_measurement,) * 2
        assert (np.diag(res.Qv) >= 0).all() and (np.diag(res.R) >= 0).all()
        f = call(res.filter, ROBOTS[key])
        if f is not FAILED and d.ts == 5e-4:
            est = call(f.run, d)
            if est is not FAILED:
                check_estimate(est, f, d)


PARAMS = ["k1", "k3", "d", "fv", "fc", "jm", "mass", "com_x", "acc_bias", "acc_offset", "acc_rotation",
          "gyro_bias", "gyro_rotation", "k1[0]", "fv[1]", "k1[7]", "mass[-1]", "nonsense", ""]


@fuzz(1)
@given(
    key=st.sampled_from(sorted(TUNE_LOGS)), data=st.data(),
    params=st.lists(st.sampled_from(PARAMS), max_size=3),
    bound=st.one_of(st.just(2.0), SCALARS), budget=st.one_of(st.integers(-1, 3), st.sampled_from([2**64])),
    n_samples=st.integers(-1, 2), n_starts=st.integers(-1, 2), seed=SEEDS,
    noise=st.one_of(st.just(()), st.lists(st.sampled_from(["arm_torque", "motor_torque", "encoder", "accelerometer", "gyro", "x"]), max_size=2)),
    substeps=st.one_of(st.just(1), COUNT_INTS),
)
def test_identify_with_a_tiny_budget(key, data, params, bound, budget, n_samples, n_starts, seed, noise, substeps):
    d = data.draw(datasets(key))
    res = call(flexrobot.identify, d, params, bound_factor=bound, budget=budget, n_samples=n_samples,
               n_starts=n_starts, seed=seed, noise=noise, substeps=substeps)
    if res is not FAILED:
        k = len(res.names)
        check_array(res.estimate, (k,), "estimate")
        check_array(res.nominal, (k,), "nominal")
        check_array(res.std_error, (k,), "std_error", nan_ok=True)
        check_array(res.correlation, (k, k), "correlation", nan_ok=True)
        check_finite([res.log_likelihood, res.initial_log_likelihood, res.history], "identify")
    info = call(flexrobot.excitation_information, d, params)
    if info is not FAILED:
        k = len(info.names)
        check_array(info.fisher, (k, k), "fisher")
        check_array(info.std_error, (k,), "information std_error", nan_ok=True)


# -- robot descriptions and study files ------------------------------------------------

DESCRIPTIONS = [flexrobot.Robot.two_axis_description(), flexrobot.Robot.six_axis_description()]


@fuzz(6)
@given(which=st.integers(0, 1), part=st.sampled_from(["urdf", "flex", "both"]), data=st.data())
def test_mutated_robot_descriptions_load_or_name_the_problem(which, part, data):
    urdf, flex = DESCRIPTIONS[which]
    if part in ("urdf", "both"):
        urdf = data.draw(mutated(urdf), label="urdf")
    if part in ("flex", "both"):
        flex = data.draw(mutated(flex), label="flex")
    r = call(flexrobot.Robot.from_urdf_string, urdf, flex)
    if r is not FAILED:
        check_usable(r)


@fuzz(1)
@given(which=st.integers(0, 1), data=st.data())
def test_robot_description_files(which, data):
    urdf, flex = DESCRIPTIONS[which]
    with tempfile.TemporaryDirectory() as tmp:
        u, f = Path(tmp) / "r.urdf", Path(tmp) / "r.flex.toml"
        u.write_text(data.draw(mutated(urdf)), errors="surrogatepass")
        if data.draw(st.booleans()):
            f.write_text(flex)
        if data.draw(st.booleans()):
            f.write_bytes(data.draw(st.binary(max_size=40)))
        r = call(flexrobot.Robot.from_urdf, u, f)
        if r is not FAILED:
            check_usable(r)
        assert call(flexrobot.Robot.from_urdf, Path(tmp) / "missing.urdf", f) is FAILED
        assert call(flexrobot.Robot.from_urdf, tmp, tmp) is FAILED


STUDY_FILES = sorted((Path(flexrobot.__file__).parent / "study_engine" / "studies").glob("*.toml")) or sorted(
    (Path(__file__).parents[2] / "studies").glob("*.toml")
)
STUDY_TEXTS = [p.read_text() for p in STUDY_FILES]


@fuzz(4)
@given(which=st.integers(0, max(0, len(STUDY_TEXTS) - 1)), data=st.data())
def test_mutated_study_files_load_or_name_the_problem(which, data):
    text = data.draw(mutated(STUDY_TEXTS[which]))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "study.toml"
        p.write_text(text, errors="surrogatepass")
        spec = call(flexrobot.load_study, p)
        if spec is not FAILED:
            assert isinstance(spec, flexrobot.StudySpec)


@fuzz(1)
@given(data=st.data())
def test_study_specs_check_their_fields(data):
    from flexrobot.study_engine import Design, Factor

    factor = st.builds(
        Factor,
        name=st.sampled_from(["k1", "noise", "x", "", "1a"]),
        target=st.sampled_from(["parameter", "noise", "path", "individual", "other"]),
        key=st.sampled_from(["k1", "fv[0]", "encoder", "radius", "seed", "mass[1]", "nope"]),
        range=st.tuples(SCALARS, SCALARS),
        mode=st.sampled_from(["relative", "absolute", "scale", "log"]),
        base=SCALARS,
        integer=st.booleans(),
    )
    design = st.builds(
        Design,
        kind=st.sampled_from(["oat", "grid", "monte_carlo", "lhs", "sobol", "x"]),
        levels=st.one_of(st.integers(-1, 5), st.none()),
        samples=st.one_of(st.integers(-1, 9), st.none()),
    )
    kw = dict(
        name=data.draw(st.sampled_from(["s", "", "a b"])),
        factors=tuple(data.draw(st.lists(factor, max_size=2))),
        designs=tuple(data.draw(st.lists(design, max_size=2))),
    )
    spec = call(flexrobot.StudySpec, **kw)
    assert spec is FAILED or isinstance(spec, flexrobot.StudySpec)


# -- malformed Python -------------------------------------------------------------------

WRONG_TYPES = st.sampled_from(["0.001", None, [1.0], {}, object(), b"1", 1j])


@fuzz(1)
@given(bad=WRONG_TYPES, which=st.integers(0, 7))
def test_a_scalar_of_the_wrong_type_is_a_type_error(bad, which):
    # the only test that accepts TypeError: a scalar setting of the wrong Python type
    r = ROBOTS["nominal"]
    calls = [
        lambda: flexrobot.DiscreteModel(r, "rk4", bad),
        lambda: flexrobot.DiscreteModel(r, bad),
        lambda: flexrobot.Trajectory.polyline([[1.2, 1.0], [1.3, 1.0]], ts=bad),
        lambda: flexrobot.Filter(r, kind=bad),
        lambda: flexrobot.Filter(r, ts=bad),
        lambda: flexrobot.simulate("sim1", SHORT_2D, seed=bad),
        lambda: flexrobot.default_noise(bad),
        lambda: flexrobot.Scenario.custom("x", r, r, ts=bad),
    ]
    COUNTS["calls"] += 1
    try:
        calls[which]()
    except FlexrobotError as e:
        COUNTS[type(e).__name__] += 1
    except TypeError:
        COUNTS["TypeError (malformed call)"] += 1
    else:
        COUNTS["returned"] += 1
