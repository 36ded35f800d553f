"""Bad input raises an exception that names the problem; it never crashes."""

from __future__ import annotations

import dataclasses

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
    with pytest.raises(ParameterError, match='unknown joint 1 parameter "stiffness"'):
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


def test_a_mass_beyond_any_robot_and_an_overflowing_equilibrium_are_errors_not_nan():
    # the six-axis URDF with a flange of 1e308 kg loaded, and its static equilibrium was
    # NaN (found by the long fuzz run)
    urdf, flex = flexrobot.Robot.six_axis_description()
    heavy = urdf.replace('<mass value="5"/>', '<mass value="1e308"/>', 1)
    assert heavy != urdf
    with pytest.raises(ParameterError, match="link_6.*mass.*1e6 kg"):
        flexrobot.Robot.from_urdf_string(heavy, flex)
    # a gear of 5e-324 Nm/rad and no cubic term is admissible but cannot hold the arm:
    # its equilibrium deflection overflows, and says so instead of returning NaN
    limp = flexrobot.Robot.nominal().with_joints([{"k1": 5e-324, "k3": 0.0}, {}])
    with pytest.raises(NonFiniteError, match="equilibrium state.*qm of joint 1"):
        limp.static_equilibrium([0.3, -0.2])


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


def test_arrays_that_are_not_real_numbers_are_dtype_errors_naming_them(robot):
    # NumPy's ValueError ("could not convert string to float"), TypeError (objects) and
    # ComplexWarning (the imaginary part dropped) escaped as they were
    x, u = robot.static_equilibrium([0.3, -0.2])
    for bad in [np.full(8, "a"), np.full(8, "1.5"), np.zeros(8, dtype=complex), np.array([{}] * 8), [1j] * 8]:
        with pytest.raises(flexrobot.DTypeError, match="^x "):
            robot.dynamics(bad, u)
    with pytest.raises(ShapeError, match="x is not a rectangular array"):
        robot.dynamics([[1.0, 2.0], [3.0]], u)
    with pytest.raises(flexrobot.DTypeError, match="Q"):
        flexrobot.Filter(Q=np.full((8, 8), "x"))
    with pytest.raises(flexrobot.DTypeError, match="z0"):
        flexrobot.initial_state(robot, ["a"] * 4)
    # bools, integers, object arrays of numbers and narrow floats are real numbers
    for ok in [np.zeros(8, dtype=bool), np.zeros(8, dtype=np.int64), np.zeros(8).astype(object), np.zeros(8, dtype=np.float16)]:
        assert robot.energy(ok).shape == ()
    assert issubclass(flexrobot.DTypeError, TypeError) and issubclass(flexrobot.DTypeError, ValueError)


def test_integers_out_of_range_are_parameter_errors_naming_them(robot):
    # pyo3 raised OverflowError ("can't convert negative int to unsigned"), without the name
    with pytest.raises(ParameterError, match=r"substeps = -1 is out of range: it is negative or above 18446744073709551615"):
        flexrobot.DiscreteModel(robot, "rk4", 1e-3, -1)
    with pytest.raises(ParameterError, match="seed"):
        flexrobot.simulate("sim1", seed=-1)
    with pytest.raises(ParameterError, match="n_moves"):
        flexrobot.Trajectory.random_moves(robot, (1.15, 0.65), (1.5, 1.1), 2**64)
    with pytest.raises(ParameterError, match="window"):
        flexrobot.Filter(scheme="rk4", noise="torque").soak(100, 2**70)
    with pytest.raises(ParameterError, match="samples"):
        flexrobot.chi2_interval(8, -1)
    # a float where an integer belongs is malformed Python: the binding's TypeError
    with pytest.raises(TypeError):
        flexrobot.DiscreteModel(robot, "rk4", 1e-3, 1.5)


def test_a_trajectory_too_long_to_hold_is_refused_not_allocated():
    # ts = 1e-9 s: 5e9 samples, and the failed 5 GB allocation aborted the interpreter
    with pytest.raises(ParameterError, match="more than the 10000000"):
        flexrobot.Trajectory.polyline([[1.2, 1.05], [1.3, 1.0]], ts=1e-9)
    with pytest.raises(ParameterError, match="trajectory"):
        flexrobot.SpatialTrajectory.polyline([[1.2, 0.0, 1.0], [1.3, 0.0, 1.0]], v_max=1e-12)


def test_results_that_overflow_are_errors_not_infinities(robot):
    qa = np.array([0.3, -0.2])
    with pytest.raises(NonFiniteError, match="inverse dynamics"):
        robot.inverse_dynamics(qa, [1e155, 0.0], qa)
    with pytest.raises(NonFiniteError, match="acceleration bias"):
        robot.tool_acceleration_bias(qa, [1e155, 0.0])
    with pytest.raises(NonFiniteError, match="energy"):
        robot.energy(np.array([0.3, -0.2, 0.3, -0.2, 1e155, 0.0, 0.0, 0.0]))
    with pytest.raises(NonFiniteError, match="Q = B Qv"):
        flexrobot.default_noise(flexrobot.Robot.six_axis(), 3.8e16)


def test_chi2_intervals_of_any_size_return():
    # 1e300 degrees of freedom never returned, 1e18 panicked (PanicException)
    lo, hi = flexrobot.chi2_interval(1e15, 1000)
    assert lo < 1e15 < hi
    for dof, samples, prob in [(1e300, 1, 0.95), (float("inf"), 1, 0.95), (8, 1, 1 - 1e-16), (5e-324, 2, 0.5)]:
        try:
            lo, hi = flexrobot.chi2_interval(dof, samples, prob)
            assert np.isfinite([lo, hi]).all() and lo <= hi
        except ParameterError:
            pass


def test_an_empty_data_set_is_a_data_error(log_at_rest):
    empty = log_at_rest.slice(0, 0)
    with_truth = flexrobot.DataSet(t=empty.t, u=empty.u, z=empty.z, ts=empty.ts, x_true=np.zeros((0, 8)))
    with pytest.raises(flexrobot.DataError, match="empty"):
        flexrobot.Filter().crb(with_truth)  # was an IndexError
    with pytest.raises(flexrobot.DataError, match="empty"):
        flexrobot.Filter().run(empty)
    for form in ("time-varying", "stationary"):
        with pytest.raises(flexrobot.DataError, match="empty"):
            flexrobot.als(empty, form=form)  # stationary: an IndexError


def test_an_absurd_als_guess_and_a_nul_in_a_description_are_named(log_at_rest):
    # found by the long fuzz run: guess 1.8e308 overflowed the stationary gain's Q
    # (a RuntimeWarning, then inf), and a trailing NUL in a description was lost by NPZ
    for form in ("time-varying", "stationary"):
        for guess in (1.7976931348623157e308, 0.0, float("nan"), "10"):
            with pytest.raises(ParameterError, match="guess"):
                flexrobot.als(log_at_rest, form=form, guess=guess)
    with pytest.raises(flexrobot.DataError, match="NUL"):
        dataclasses.replace(log_at_rest, description="log\x00")
    with pytest.raises(flexrobot.DataError, match="description must be a str"):
        dataclasses.replace(log_at_rest, description=7)
