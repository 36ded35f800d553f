"""Shared fixtures: the nominal robot, seeded random states near equilibrium, and one
six-axis simulation."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot

try:
    from hypothesis import settings
except ImportError:  # only test_fuzz.py needs it (python/requirements-test.txt)
    settings = None

if settings is not None:
    # test_fuzz.py's budgets: "ci" (the default) keeps the file under a minute on two
    # cores, with the same examples every run; "long" is scripts/fuzz.sh's (>= 1e5 calls,
    # pytest --hypothesis-profile=long). Each test scales max_examples by its cost.
    settings.register_profile("ci", max_examples=10, deadline=None, derandomize=True, print_blob=True)
    settings.register_profile("long", max_examples=500, deadline=None, print_blob=True)
    settings.load_profile("ci")


@pytest.fixture(scope="session")
def robot() -> flexrobot.Robot:
    return flexrobot.Robot.nominal()


@pytest.fixture(scope="session")
def six1_seed1() -> flexrobot.DataSet:
    """six1 on MODEL6.md's whole 3-D path with seed 1 (8690 samples, a few seconds to
    simulate), shared by the tests that need it."""
    return flexrobot.simulate("six1", seed=1)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)


def random_states(robot: flexrobot.Robot, rng: np.random.Generator, count: int):
    """States near static equilibria with ~1e-3 rad deflections and ~1 rad/s rates."""
    n = robot.n_joints
    qa = rng.uniform(-1.2, 1.2, size=(count, n))
    x, u = robot.static_equilibrium(qa)
    x = x.copy()
    x[:, n : 2 * n] += rng.uniform(-1e-3, 1e-3, size=(count, n))
    x[:, 2 * n : 3 * n] = rng.uniform(-1.0, 1.0, size=(count, n))
    x[:, 3 * n :] = x[:, 2 * n : 3 * n] + rng.uniform(-0.05, 0.05, size=(count, n))
    return x, u + rng.uniform(-200, 200, size=(count, n))


def fd_jacobian(fun, x: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Central finite differences of fun: R^n -> R^m, batched over the 2n perturbations."""
    n = x.size
    pert = np.repeat(x[None, :], 2 * n, axis=0)
    for c in range(n):
        pert[2 * c, c] += steps[c]
        pert[2 * c + 1, c] -= steps[c]
    f = fun(pert)
    return ((f[0::2] - f[1::2]) / (2 * steps[:, None])).T


def state_steps(n: int) -> np.ndarray:
    return np.concatenate([np.full(2 * n, 1e-7), np.full(2 * n, 1e-5)])


def assert_columns_close(a: np.ndarray, b: np.ndarray, tol: float, what: str) -> None:
    scale = np.maximum(np.abs(b).max(axis=0), 1e-12)
    err = np.abs(a - b) / scale
    assert err.max() < tol, f"{what}: worst relative error {err.max():.2e} at {np.unravel_index(err.argmax(), err.shape)}"
