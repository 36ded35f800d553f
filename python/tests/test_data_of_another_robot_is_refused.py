"""A log, a truth or a covariance that does not fit what it is given to is refused with an
exception that says what does not fit: never a wrong number, a missing diagnostic or a
built-in error from deep inside."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import flexrobot
from flexrobot import DataError, ParameterError, ShapeError, plots
from flexrobot.cli import main


@pytest.fixture(scope="module")
def six_log(six1_seed1):
    return six1_seed1.slice(0, 400)


@pytest.fixture(scope="module")
def two_log():
    return flexrobot.simulate("sim1", seed=1).slice(0, 400)


def test_tool_deflection_refuses_a_truth_of_another_robot(six_log, two_log):
    # two-axis kinematics on a six-axis truth read 4 m of "deflection"
    with pytest.raises(ShapeError, match=r"data.x_true has 24 columns, but the robot of 2 joints has a state of 8"):
        flexrobot.tool_deflection(flexrobot.Robot.nominal(), six_log)
    with pytest.raises(ShapeError, match=r"8 columns, but the robot of 6 joints"):
        flexrobot.tool_deflection(flexrobot.Robot.six_axis(), two_log)
    d = flexrobot.tool_deflection(flexrobot.Robot.six_axis(), six_log)
    assert d.shape == (len(six_log),) and 0 < d.max() < 1e-2


def test_logs_of_different_sample_times_are_refused_by_every_multi_log_function(six_log):
    slow = dataclasses.replace(six_log, ts=1e-3)
    with pytest.raises(DataError, match=r"different sample times \[0.0005, 0.001\]"):
        flexrobot.tune([six_log, slow], budget=15, n_samples=6, n_starts=1)
    with pytest.raises(DataError, match="different sample times"):
        flexrobot.excitation_information([six_log, slow], ["gyro_bias"])
    with pytest.raises(DataError, match="different sample times"):
        flexrobot.identify([six_log, slow], ["gyro_bias"], budget=5)
    with pytest.raises(DataError, match=r"data set\(s\) \[0\] have no samples"):
        flexrobot.excitation_information(six_log.slice(0, 0), ["k1"])
    # a ts a few ulp off (a CSV log's median spacing) is the same sample time, as a filter
    # takes it
    near = dataclasses.replace(six_log, ts=six_log.ts * (1 + 1e-12))
    info = flexrobot.excitation_information([six_log, near], ["gyro_bias"])
    assert info.fisher.shape == (3, 3)


def test_a_truth_of_the_wrong_width_is_an_error_not_a_missing_nees(six_log, two_log):
    f = flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque")
    narrow = dataclasses.replace(six_log, x_true=six_log.x_true[:, :8])
    with pytest.raises(ShapeError, match=r"data.x_true has 8 columns, but this filter's robot of 6 joints has a state of 24"):
        f.run(narrow)
    with pytest.raises(ShapeError, match="data.x_true has 8 columns"):
        f.crb(two_log.slice(0, 10))
    # with bias states the truth (the robot's 24 states) fits, and only the NEES is left out
    est = flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque", bias=True).run(six_log)
    assert est.nees is None and est.x.shape[1] == 30
    assert flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque").run(six_log).nees is not None
    # a truth of the filter's whole state (the biases too: zero here) gives the NEES of all 30
    with_bias = flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque", bias=True)
    full = dataclasses.replace(six_log, x_true=np.hstack([six_log.x_true, np.zeros((len(six_log), 6))]))
    nees = with_bias.run(full).nees
    assert nees is not None and np.isfinite(nees).all()
    with pytest.raises(ShapeError, match=r"the bound is on the robot's 24 states, but this filter has 6 parameter or bias states more"):
        flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque", bias=True).crb(six_log)


def test_matrices_that_are_not_covariances_are_refused_where_a_covariance_is_taken(six_log):
    six = flexrobot.Robot.six_axis()
    m = flexrobot.DiscreteModel(six, "rk4", 5e-4, 1)
    x, u, qa = six_log.x_true[0], six_log.u[0], six_log.x_true[0, :6]
    with pytest.raises(ParameterError, match=r"Qv is not positive semi-definite: the variance of va of joint 1 \(row 0\) is -1e0"):
        m.process_noise(x, u, -np.eye(12))
    with pytest.raises(ParameterError, match=r"Qv is not symmetric: entry \(0, 1\) is 1e0 but \(1, 0\) is 0e0"):
        m.process_noise(x, u, np.triu(np.ones((12, 12))))
    corr = np.eye(12)
    corr[0, 1] = corr[1, 0] = 2.0  # a correlation of 2
    with pytest.raises(ParameterError, match=r"Qv is not positive semi-definite: the covariance of va of joint 1 and va of joint 2 is 2e0, beyond √\(product of their variances\) = 1e0"):
        m.process_noise(x, u, corr)
    with pytest.raises(ParameterError, match=r"P is not positive semi-definite: the variance of qa of joint 1"):
        six.tool_pose_covariance(qa, -np.eye(24))
    with pytest.raises(ParameterError, match=r"P is not symmetric: entry \(0, 1\)"):
        six.tool_pose_covariance(qa, np.triu(np.ones((24, 24))))
    # a covariance passes, and its pose covariance is J P Jᵀ
    q = m.process_noise(x, u, np.eye(12))
    assert np.allclose(q, q.T) and np.linalg.eigvalsh(q).min() > -1e-12 * abs(q).max()
    j = six.tool_pose_jacobian(qa)
    assert np.allclose(six.tool_pose_covariance(qa, np.eye(24)), j @ j.T)


def test_filter_settings_of_the_wrong_type_are_parameter_errors():
    for kw, match in [
        (dict(divergence=(1e4,)), r"divergence is None or a pair \(NIS threshold, samples\), got \(10000.0,\)"),
        (dict(divergence=1e4), "divergence is None or a pair"),
        (dict(divergence=(1e4, 2.5)), "divergence's samples is a whole number, got 2.5"),
        (dict(divergence=("x", 100)), "divergence's NIS threshold is a number, got 'x'"),
        (dict(estimate=42), r"estimate is a parameter name or a list of them, such as \['fv\[0\]'\], got 42"),
        (dict(inflation="x"), "inflation is a number"),
    ]:
        with pytest.raises(ParameterError, match=match):
            flexrobot.Filter(**kw)
    f = flexrobot.Filter(scheme="rk4", noise="torque")
    with pytest.raises(DataError, match="data is a flexrobot.DataSet, got dict"):
        f.run({"u": np.zeros((3, 2)), "z": np.zeros((3, 4))})
    with pytest.raises(ParameterError, match="divergence is None or a pair"):
        f.run(flexrobot.simulate("sim1", seed=1).slice(0, 10), divergence=(1e4,))
    with pytest.raises(DataError, match="ts must be a number of seconds, got '0.0005'"):
        flexrobot.DataSet(t=np.arange(3) * 5e-4, u=np.zeros((3, 2)), z=np.zeros((3, 4)), ts="0.0005")


def test_messages_name_the_argument_and_what_it_needs():
    six = flexrobot.Robot.six_axis()
    # the first input of a batch is not measured against itself
    with pytest.raises(ShapeError, match=r"^qa has shape \(500, 2\), expected \(M, 6\)$"):
        six.tool_position(np.zeros((500, 2)))
    with pytest.raises(ShapeError, match=r"u has shape \(3, 1\), expected \(3, 6\), as many rows as x"):
        six.dynamics(np.zeros((3, 24)), np.zeros((3, 1)))
    with pytest.raises(ParameterError, match=r"^substeps = -1 is out of range: it is negative or above"):
        flexrobot.DiscreteModel(six, "rk4", 5e-4, -1)
    with pytest.raises(ParameterError, match=r"max_evals: the budget 0 must be more than n_samples = 24"):
        flexrobot.tune(flexrobot.simulate("sim1", seed=1).slice(0, 100), budget=0)


def test_the_smoother_names_the_state_whose_covariance_fails(six_log):
    f = flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque")
    with pytest.raises(ParameterError, match=r"P_\{k\+1\|k\} \(smoother\) is not positive definite: the Cholesky pivot of q̇a of joint \d"):
        f.smooth(six_log, six_log.x_true[0], np.zeros((24, 24)))


def test_progress_reports_say_where_the_search_is_in_words():
    seen: list[dict] = []
    flexrobot.tune(flexrobot.simulate("sim1", seed=4).slice(0, 400), budget=40, n_samples=4, n_starts=1, progress=seen.append)
    phases = {p["phase"] for p in seen}
    assert "global search" in phases and any(p.startswith("local run 0, iteration ") for p in phases), phases


def test_a_six_axis_description_lists_the_gyro_noise(six_log, two_log):
    assert "gyro 0.001 rad/s" in six_log.description
    assert "gyro" not in two_log.description.split("; seed")[0]


def test_planar_figures_refuse_3d_paths_and_empty_inputs(six_log):
    with pytest.raises(ShapeError, match=r"trajectory.position has shape \(8690, 3\).*plot_paths_3d"):
        plots.plot_path(flexrobot.SpatialTrajectory.model6_path())
    with pytest.raises(ShapeError, match=r"true_path has shape \(400, 3\)"):
        plots.plot_paths_magnified(six_log.p_true, {"e": six_log.p_true}, (0, 100))
    with pytest.raises(DataError, match="rows is empty"):
        plots.plot_error_vs_cost([])
    with pytest.raises(DataError, match="no parameter tracks"):
        plots.plot_parameter_tracks(np.arange(3.0), {}, {})
    with pytest.raises(DataError, match=r"no true value for \['fv\[0\]'\]"):
        plots.plot_parameter_tracks(np.arange(3.0), {"fv[0]": (np.zeros(3), np.ones(3))}, {})


def test_the_command_line_filters_a_six_axis_log_without_being_told_the_robot(tmp_path, six_log, capsys):
    log = tmp_path / "six.npz"
    six_log.save(log)
    assert main(["filter", str(log), "--out", str(tmp_path / "est")]) == 0
    printed = capsys.readouterr().out
    assert f"estimates written to {tmp_path / 'est.npz'}" in printed
    assert np.load(tmp_path / "est.npz")["x"].shape == (400, 24)
    # the robot without its gyro, for a log of 9 measurement rows
    imu = flexrobot.Robot.six_axis()
    no_gyro = dataclasses.replace(six_log, z=six_log.z[:, :9], a_true=six_log.a_true[:, :3])
    no_gyro.save(tmp_path / "acc.npz")
    assert main(["filter", str(tmp_path / "acc.npz"), "--out", str(tmp_path / "acc_est.npz")]) == 0
    assert np.load(tmp_path / "acc_est.npz")["innovation"].shape == (400, 9) and imu.n_measurement == 12
    # identify from the command line: the robot of the logs' sizes, and a clear refusal
    # of a gyro-less six-axis log it could not write a flexibility file for
    assert main(["identify", str(tmp_path / "acc.npz"), "--params", "k1[0]", "--budget", "5",
                 "--out", str(tmp_path / "id.toml")]) == 2
    assert "logs with its gyro (12 measurement rows)" in capsys.readouterr().err
    # a file that cannot be written names its directory, not a temporary file
    assert main(["simulate", "--scenario", "sim1", "--out", str(tmp_path / "nowhere" / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert f"no directory {tmp_path / 'nowhere'}" in err and ".tmp" not in err
