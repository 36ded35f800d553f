"""The tuner on the six-axis robot with its IMU: the robot is taken from the data, the
parameters have the robot's sizes and names, the objective is the 3-D tool error, and
tuning from a torque noise 100× too small moves the σ²'s the right way and helps on a
seed it never saw."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot
from flexrobot import _core

SIGMAS = [f"σ²_a{i}" for i in range(1, 7)] + [f"σ²_m{i}" for i in range(1, 7)] + ["λ5"]


@pytest.fixture(scope="module")
def corner():
    """six1 on a short corner of MODEL6.md's rectangle (600 samples), two seeds: 30 mm
    along its first side to the corner (2.0, −0.15 cos 30°, 1 − 0.15 sin 30°) m, then
    30 mm along the second, in the plane tilted 30° about x, tool down."""
    c, up = np.array([2.0, -0.15 * np.cos(np.pi / 6), 1.0 - 0.15 * np.sin(np.pi / 6)]), np.array([0.0, np.cos(np.pi / 6), np.sin(np.pi / 6)])
    points = [tuple(c - [0.03, 0, 0]), tuple(c), tuple(c + 0.03 * up)]
    path = flexrobot.SpatialTrajectory.polyline(points, rest=0.02)
    return flexrobot.simulate("six1", path, seed=1), flexrobot.simulate("six1", path, seed=2)


def test_torque_tuning_from_a_noise_100_times_too_small_moves_towards_the_truth(corner):
    data, held_out = corner
    robot = flexrobot.Robot.six_axis()
    qv, _, _ = flexrobot.default_noise(robot, data.ts)  # six1's true torque noise
    start = qv / 100.0
    r = flexrobot.tune(data, scheme="rk4", noise="torque", budget=30, n_samples=2, n_starts=1, seed=0, initial=(start, None))
    # the robot came from the data: six joints, encoders + accelerometer + gyro
    assert r.robot is not None and r.robot.n_joints == 6 and r.robot.n_measurement == 12
    assert r.names == SIGMAS
    assert r.Q.shape == (12, 12) and r.R.shape == (12, 12) and r.noise == "torque"
    # the objective is the 3-D tool error at θ = 1: the start's √Σ‖p − p̂‖² in mm
    e0 = flexrobot.Filter(robot, scheme="rk4", noise="torque", Qv=start).run(data).tool_error(data)
    assert r.initial_objective == pytest.approx(np.sqrt(np.sum((1e3 * e0) ** 2)), rel=1e-9)
    assert r.objective < r.initial_objective
    # the model was trusted too much: the tuner raises the torque variances on average
    assert np.mean(np.log(r.params[:12])) > 0.0, r.params
    # and the tuned filter is better than its start on a noise seed it never saw
    tuned = r.filter().run(held_out).tool_error(held_out).mean()
    before = flexrobot.Filter(robot, scheme="rk4", noise="torque", Qv=start).run(held_out).tool_error(held_out).mean()
    assert tuned < before, (tuned, before)


def test_the_papers_lambda_tuning_runs_on_the_six_axis_robot_with_and_without_gyro(corner):
    data, _ = corner
    acc_only = flexrobot.DataSet(t=data.t, u=data.u, z=data.z[:, :9], ts=data.ts, p_true=data.p_true)
    for log, nz in ((data, 12), (acc_only, 9)):
        r = flexrobot.tune(log, budget=8, n_samples=6, n_starts=1, seed=1)
        assert r.robot.n_measurement == nz
        assert r.names == ["λ1", "λ2", "λ3", "λ4", "λ5"]
        assert r.Q.shape == (24, 24) and r.R.shape == (nz, nz)
        assert r.objective <= r.initial_objective
        # λ5 scales the six encoder rows only; the IMU rows keep R̃ and fix the scale
        _, _, r0 = flexrobot.default_noise(r.robot, data.ts)
        np.testing.assert_allclose(np.diag(r.R)[:6], r.params[4] * np.diag(r0)[:6], rtol=1e-12)
        np.testing.assert_array_equal(np.diag(r.R)[6:], np.diag(r0)[6:])


def test_python_and_rust_tune_the_same_six_axis_problem(six1_seed1):
    # tuner::RobotProblem::scenario simulates six1 along MODEL6.md's path in Rust: the
    # Python path (simulate, the robot taken from the data, its prior and noise) is the
    # same problem to the last bit
    samples, budget = 300, 12
    py = flexrobot.tune(six1_seed1.slice(0, samples), budget=budget, n_samples=4, n_starts=1, seed=0)
    rs = _core.tune_scenario("six1", 1, samples=samples, budget=budget, n_samples=4, n_starts=1, opt_seed=0)
    assert py.initial_objective == rs["initial_objective"]
    assert py.params == rs["params"] and py.objective == rs["objective"]
    assert py.names == rs["names"] == ["λ1", "λ2", "λ3", "λ4", "λ5"]


def test_a_log_of_no_embedded_robot_is_a_named_error(corner):
    data, _ = corner
    odd = flexrobot.DataSet(t=data.t, u=data.u, z=data.z[:, :10], ts=data.ts, p_true=data.p_true)
    with pytest.raises(flexrobot.ParameterError, match="6 joints and 10 measurement rows"):
        flexrobot.tune(odd, budget=4)
    with pytest.raises(flexrobot.ShapeError, match="Q̃v"):
        flexrobot.tune(data, noise="torque", budget=4, n_samples=2, initial=(np.eye(4), None))
