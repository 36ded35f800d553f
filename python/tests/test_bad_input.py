"""Bad input raises an exception that names the problem; it never crashes."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot
from flexrobot import DescriptionError, NonFiniteError, ParameterError, ShapeError


@pytest.fixture(scope="module")
def robot():
    return flexrobot.Robot.nominal()


def test_wrong_shapes_name_the_array(robot):
    with pytest.raises(ShapeError, match=r"x has shape \(7,\), expected \(8,\)"):
        robot.dynamics(np.zeros(7), np.zeros(2))
    with pytest.raises(ShapeError, match=r"u has shape"):
        robot.dynamics(np.zeros((3, 8)), np.zeros((4, 2)))
    with pytest.raises(ShapeError, match=r"w has shape"):
        robot.dynamics(np.zeros(8), np.zeros(2), np.zeros(3))
    with pytest.raises(ShapeError):
        robot.tool_position(np.zeros((2, 2, 2)))
    with pytest.raises(ShapeError, match="Qv"):
        flexrobot.DiscreteModel(robot).process_noise(np.zeros(8), np.zeros(2), np.eye(3))
    assert issubclass(ShapeError, ValueError)


def test_nan_and_inf_are_named_with_their_position(robot):
    x = np.zeros((4, 8))
    x[2, 5] = np.nan
    with pytest.raises(NonFiniteError, match=r"x is not finite at row 2, column 5"):
        robot.dynamics(x, np.zeros((4, 2)))
    with pytest.raises(NonFiniteError, match=r"u is not finite"):
        flexrobot.DiscreteModel(robot).step(np.zeros(8), [np.inf, 0.0])


def test_invalid_parameters_are_rejected_by_name():
    with pytest.raises(ParameterError, match="m2"):
        flexrobot.Robot.two_axis(arm={"m2": -1.0})
    with pytest.raises(ParameterError, match="joint 2 k1"):
        flexrobot.Robot.two_axis(joints=[{}, {"k1": 0.0}])
    with pytest.raises(ParameterError, match='unknown joint parameter "stiffness"'):
        flexrobot.Robot.two_axis(joints=[{"stiffness": 1.0}, {}])
    with pytest.raises(ParameterError, match="gear_ratio"):
        flexrobot.Robot.two_axis(joints=[{"gear_ratio": float("nan")}, {}])
    with pytest.raises(ParameterError, match="rotation"):
        flexrobot.Robot.nominal().with_accelerometer({"rotation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]]})


def test_impossible_settings_are_rejected(robot):
    with pytest.raises(ParameterError, match="scheme"):
        flexrobot.DiscreteModel(robot, "midpoint")
    with pytest.raises(ParameterError, match="ts"):
        flexrobot.DiscreteModel(robot, "rk4", ts=0.0)
    with pytest.raises(ParameterError, match="substeps"):
        flexrobot.DiscreteModel(robot, "rk4", ts=1e-3, substeps=0)


def test_broken_urdf_files_are_named(tmp_path):
    urdf, flex = flexrobot.Robot.two_axis_description()
    with pytest.raises(DescriptionError):
        flexrobot.Robot.from_urdf_string("<robot name='x'><link", flex)
    with pytest.raises(DescriptionError, match="prismatic"):
        flexrobot.Robot.from_urdf_string(urdf.replace('type="revolute"', 'type="prismatic"', 1), flex)
    with pytest.raises(DescriptionError, match="missing.urdf"):
        flexrobot.Robot.from_urdf(tmp_path / "missing.urdf", tmp_path / "missing.toml")
    (tmp_path / "r.urdf").write_text(urdf)
    (tmp_path / "f.toml").write_text(flex)
    assert flexrobot.Robot.from_urdf(tmp_path / "r.urdf", tmp_path / "f.toml").n_joints == 2


def test_a_diverging_state_is_reported_not_returned(robot):
    # a huge velocity makes the RK4 stages overflow: an error, not a NaN
    x = np.zeros(8)
    x[4] = 1e200
    with pytest.raises((NonFiniteError, flexrobot.NumericalError)):
        flexrobot.DiscreteModel(robot, "rk4", ts=1e-3).step(x, np.zeros(2))


@pytest.fixture(scope="module")
def log_at_rest(robot):
    """A short log without ground truth, as a real robot's: 50 samples at rest."""
    x, u = robot.static_equilibrium([0.3, -0.2])
    m = 50
    z = np.tile(robot.measurement(x, u), (m, 1))
    return flexrobot.DataSet(t=5e-4 * np.arange(m), u=np.tile(u, (m, 1)), z=z, ts=5e-4)


def test_missing_ground_truth_is_a_data_error(robot, log_at_rest):
    d = log_at_rest
    est = flexrobot.Filter().run(d)
    with pytest.raises(flexrobot.DataError, match="true tool position"):
        est.tool_error(d)
    with pytest.raises(flexrobot.DataError, match="true state"):
        flexrobot.Filter().crb(d)
    with pytest.raises(flexrobot.DataError, match="true state"):
        flexrobot.tool_deflection(robot, d)
    with pytest.raises(flexrobot.DataError, match="p_true"):
        flexrobot.tune(d, budget=10)


def test_impossible_tuning_settings_are_parameter_errors(log_at_rest):
    d = log_at_rest
    with pytest.raises(ParameterError, match="kind='ekf'"):
        flexrobot.tune(d, kind="ukf")
    with pytest.raises(ParameterError, match="parameterisation"):
        flexrobot.tune(d, noise="torque", parameterisation="lambda")
    with pytest.raises(ParameterError, match="form"):
        flexrobot.als(d, form="steady")
    with pytest.raises(ParameterError, match="lags"):
        flexrobot.als(d, lags=0)
    with pytest.raises(flexrobot.DataError, match="samples, got 50"):
        flexrobot.als(d)
    from flexrobot import reproduce

    with pytest.raises(ParameterError, match="unknown filter key"):
        reproduce.run(filters=("kalman",))
