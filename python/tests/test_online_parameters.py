"""Filter(estimate=[...]) tracks drifting joint parameters online (the joint state and parameter filter).

The truth is sim1's robot whose viscous motor friction steps up by 20 % on both joints
0.8 s into the reference path (a scenario with a change of the true robot); the filter
starts from the nominal friction and is never told of the step. Before the step its
estimate sits at the old friction, from 1 s after it at the new one, the truth inside its
own 3σ; the tool error stays that of the filter on the unchanged robot, and is smaller
than that of the filter that keeps the nominal friction. Names the online filter cannot
estimate are refused by name.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot

FV = {"fv[0]": 150.0, "fv[1]": 80.0}  # MODEL.md's viscous friction (Nm s/rad)
STEP_AT = 0.8  # s


@pytest.fixture(scope="module")
def friction_step():
    nominal = flexrobot.Robot.nominal()
    hot = nominal.with_joints([{"viscous_friction": 1.2 * FV["fv[0]"]}, {"viscous_friction": 1.2 * FV["fv[1]"]}])
    sc = flexrobot.scenario("sim1").with_change(STEP_AT, hot)
    return flexrobot.simulate(sc, seed=3)


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
def test_a_viscous_friction_step_of_20_percent_is_tracked_within_one_second(friction_step, kind):
    data, t = friction_step, friction_step.t
    f = flexrobot.Filter(kind=kind, scheme="rk4", noise="torque", estimate=["fv"])
    assert f.parameters == ["fv[0]", "fv[1]"]
    est = f.run(data)
    for name, (value, sd) in f.parameter_estimates(est).items():
        old, new = FV[name], 1.2 * FV[name]
        step = new - old
        settled_before = (t >= 0.4) & (t < STEP_AT)
        after = t >= STEP_AT + 1.0
        assert after.sum() > 200, "the log must run on after the deadline"
        err_before = np.abs(value[settled_before] - old).max() / step
        err_after = np.abs(value[after] - new).max() / step
        assert err_before < 0.25, f"{kind} {name}: {err_before:.2f} of the step off before it"
        assert err_after < 0.25, f"{kind} {name}: {err_after:.2f} of the step off 1 s after it"
        assert abs(value[-1] - new) < 3 * sd[-1], f"{kind} {name}: {value[-1]} ± {sd[-1]} vs {new}"
    tracked = est.tool_error(data).mean()
    fixed = flexrobot.Filter(kind=kind, scheme="rk4", noise="torque").run(data).tool_error(data).mean()
    assert tracked < fixed, f"{kind}: {tracked * 1e3:.4f} mm tracking vs {fixed * 1e3:.4f} mm fixed"


def test_the_parameter_states_follow_the_robot_state_and_keep_its_prior():
    f = flexrobot.Filter(scheme="rk4", noise="torque", estimate="fv[1]", bias=True)
    data = flexrobot.simulate("sim1", seed=1).slice(0, 200)
    x0, P0 = f.prior(data)
    # 8 robot states, the parameter, then the two accelerometer biases
    assert f.n_state == 11 and x0.shape == (11,) and P0.shape == (11, 11)
    # the parameter's state is ln fv, its prior spread relative
    assert x0[8] == pytest.approx(np.log(FV["fv[1]"])) and np.all(x0[9:] == 0.0)
    assert P0[8, 8] == pytest.approx(0.2**2)
    assert "estimate=['fv[1]']" in repr(f)
    # a run's biases are the states after the parameter's
    est = f.run(data)
    assert est.bias(2, n_parameters=1).shape == (200, 2)
    assert f.parameter_estimates(est)["fv[1]"][0].shape == (200,)


@pytest.mark.parametrize(
    "names, what",
    [(["mass[1]"], "mass[1]"), (["acc_offset"], "acc_offset"), (["k9"], "k9"), (["fv[2]"], "fv[2]"), (["fv", "fv[0]"], "twice")],
)
def test_parameters_the_online_filter_cannot_estimate_are_named(names, what):
    with pytest.raises(flexrobot.ParameterError, match=what.replace("[", r"\[").replace("]", r"\]")):
        flexrobot.Filter(scheme="rk4", noise="torque", estimate=names)


@pytest.mark.parametrize("walk", [float("nan"), -0.05])
def test_a_random_walk_that_is_negative_or_not_a_number_is_refused(walk):
    with pytest.raises(flexrobot.ParameterError, match="parameter walk"):
        flexrobot.Filter(scheme="rk4", noise="torque", estimate=["fv"], parameter_walk=walk)


def test_a_parameter_that_is_zero_cannot_be_estimated_in_logarithms():
    linear = flexrobot.Robot.nominal().with_joints([{"k3": 0.0}, {}])
    with pytest.raises(flexrobot.ParameterError, match=r"k3\[0\] is 0"):
        flexrobot.Filter(linear, scheme="rk4", noise="torque", estimate=["k3"])


def test_the_ukf_estimating_every_joint_quantity_keeps_its_sigma_points_physical():
    # ln θ states: no sigma point makes a motor inertia negative, even with all twelve
    data = flexrobot.simulate("sim1", seed=2).slice(0, 1000)
    f = flexrobot.Filter(kind="ukf", scheme="rk4", noise="torque", estimate=["k1", "k3", "d", "fv", "fc", "jm"])
    est = f.run(data)
    for name, (value, _) in f.parameter_estimates(est).items():
        assert np.all(value > 0), name
    assert est.tool_error(data).mean() < 1e-4
