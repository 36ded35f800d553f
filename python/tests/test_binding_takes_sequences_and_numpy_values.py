"""The binding takes what a NumPy user passes — tuples, lists, arrays, NumPy scalars — for
the parameter dicts, joint lists and study arguments, and a value it cannot use is an
error that names the argument, the joint and the key."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot
from flexrobot import ParameterError, ShapeError


def test_joint_parameters_are_any_sequence_of_dicts_with_numpy_values():
    nominal = flexrobot.Robot.nominal()
    k1 = nominal.params()["joints"][0]["k1"]
    as_list = flexrobot.Robot.two_axis(joints=[{"k1": 2 * k1}, {}])
    as_tuple = flexrobot.Robot.two_axis(joints=({"k1": 2 * k1}, {}))
    with_numpy = flexrobot.Robot.two_axis(joints=[{"k1": np.float64(2 * k1)}, {"k1": np.array(nominal.params()["joints"][1]["k1"])}])
    for r in (as_list, as_tuple, with_numpy):
        assert r.params()["joints"][0]["k1"] == 2 * k1
        assert r.params()["joints"][1] == nominal.params()["joints"][1]
    # a stiffer first gear raises the first mode's frequency: the value was used
    assert as_tuple.modes((0.3, -0.2))[0]["frequency_hz"] > nominal.modes([0.3, -0.2])[0]["frequency_hz"]
    same = nominal.with_joints(tuple(nominal.params()["joints"]))
    assert same.params() == nominal.params()


def test_a_bad_parameter_names_the_joint_and_the_key():
    with pytest.raises(ParameterError, match=r"joint 2 parameter k1 = None: .*real number"):
        flexrobot.Robot.two_axis(joints=[{}, {"k1": None}])
    with pytest.raises(ParameterError, match=r"arm parameter m2 = '30'"):
        flexrobot.Robot.two_axis(arm={"m2": "30"})
    with pytest.raises(ParameterError, match='unknown joint 1 parameter "kk"; known: gear_ratio'):
        flexrobot.Robot.two_axis(joints=[{"kk": 1.0}, {}])
    with pytest.raises(ParameterError, match=r"joints must be a sequence \(a list or a tuple\), got str"):
        flexrobot.Robot.two_axis(joints="k1")
    with pytest.raises(ParameterError, match=r"joints\[1\] \(joint 2\) must be a dict"):
        flexrobot.Robot.two_axis(joints=[{}, 3])
    with pytest.raises(ShapeError, match="joints has 3 entries, the robot has 2"):
        flexrobot.Robot.two_axis(joints=[{}, {}, {}])


def test_noise_and_controller_dicts_take_numpy_arrays():
    nominal = flexrobot.Robot.nominal()
    listed = flexrobot.Scenario.custom("listed", nominal, nominal, noise={"motor_torque": [5.0, 5.0]}, controller={"kp": [1e6, 5e5]})
    arrays = flexrobot.Scenario.custom("arrays", nominal, nominal, noise={"motor_torque": np.array([5.0, 5.0])}, controller={"kp": np.array([1e6, 5e5])})
    a, b = flexrobot.simulate(listed, seed=3), flexrobot.simulate(arrays, seed=3)
    assert np.array_equal(a.x_true, b.x_true) and np.array_equal(a.z, b.z)


def test_modes_take_an_array_and_name_a_wrong_one():
    r = flexrobot.Robot.nominal()
    assert r.modes(np.array([0.3, -0.2])) == r.modes([0.3, -0.2])
    with pytest.raises(ShapeError, match=r"qa has shape \(1, 2\), expected \(2,\)"):
        r.modes(np.array([[0.3, -0.2]]))
    with pytest.raises(flexrobot.DTypeError, match="qa has dtype"):
        r.modes("ab")


def test_the_discretisation_study_takes_one_ts_and_variants_as_any_pairs():
    r = flexrobot.Robot.nominal()
    rows = flexrobot.discretisation_study(r, 5e-4, [["rk4", 1], ("euler", np.int64(2))])
    assert [(row["scheme"], row["substeps"], row["ts"]) for row in rows] == [("rk4", 1, 5e-4), ("euler", 2, 5e-4)]
    # the Euler step's one-sample error exceeds RK4's at the same Ts (order 1 against 4)
    assert rows[1]["tool_error"] > rows[0]["tool_error"]
    two = flexrobot.discretisation_study(r, np.array([5e-4, 1e-3]), [("rk4", 1)])
    assert [row["ts"] for row in two] == [5e-4, 1e-3]
    with pytest.raises(ParameterError, match=r"variants\[0\] must be a pair \(scheme, substeps\), got \['rk4'\]"):
        flexrobot.discretisation_study(r, 5e-4, [["rk4"]])
    with pytest.raises(ParameterError, match=r"variants\[0\] must be a pair"):
        flexrobot.discretisation_study(r, 5e-4, [["rk4", 1.5]])
    with pytest.raises(ParameterError, match=r"ts\[1\] must be a number, got a"):
        flexrobot.discretisation_study(r, [5e-4, "a"])
