"""What a result depends on is defined once, in Rust: the Python path to a tuned filter
(DataSet → flexrobot.tune, with its slicing, prior and untuned noise) solves the same
problem as the Rust tests' path (tuner::RobotProblem::scenario), to the last bit."""

from __future__ import annotations

import numpy as np

import flexrobot
from flexrobot import _core


def test_python_and_rust_tune_the_same_problem_to_the_same_lambda():
    samples, budget = 600, 40
    data = flexrobot.simulate("sim1", seed=1).slice(0, samples)
    py = flexrobot.tune(data, budget=budget, n_samples=6, n_starts=1, seed=0)
    rs = _core.tune_scenario("sim1", 1, samples=samples, budget=budget, n_samples=6, n_starts=1, opt_seed=0)
    assert py.initial_objective == rs["initial_objective"]
    assert py.params == rs["params"]
    assert py.objective == rs["objective"]
    assert py.evaluations == rs["evaluations"]
    # and the search did something: the objective moved off λ = 1
    assert py.objective < py.initial_objective


def test_the_untuned_filter_starts_where_the_tuner_does():
    data = flexrobot.simulate("sim1", seed=1).slice(0, 300)
    qv, q, r = flexrobot.default_noise(flexrobot.Robot.nominal(), data.ts)
    tuned = flexrobot.tune(data, budget=4, n_samples=1, n_starts=1)
    # λ = 1 of the tuner is the untuned filter: the same covariances
    f0 = flexrobot.Filter(Q=q, R=r)
    f1 = flexrobot.Filter()
    e0 = f0.run(data).tool_error(data)
    e1 = f1.run(data).tool_error(data)
    np.testing.assert_array_equal(e0, e1)
    assert abs(np.sqrt(np.sum((1e3 * e1) ** 2)) - tuned.initial_objective) <= 1e-9 * tuned.initial_objective


def test_initial_state_names_a_bad_measurement():
    robot = flexrobot.Robot.nominal()
    import pytest

    with pytest.raises(flexrobot.ShapeError, match="z0 has shape"):
        flexrobot.initial_state(robot, np.zeros((2, 4)))
    with pytest.raises(flexrobot.NonFiniteError, match="motor angles"):
        flexrobot.initial_state(robot, [np.nan, 0.0, 0.0, 0.0])
    # the accelerometer is not used: a missing one is fine
    x = flexrobot.initial_state(robot, [0.1, 0.2, np.nan, np.nan])
    assert x.shape == (8,) and np.all(np.isfinite(x))
