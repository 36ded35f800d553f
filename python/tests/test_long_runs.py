"""Long runs on the release build: each filter against its own model for as many steps
as CI affords (``Filter.soak``), its covariance sound at every step and its NEES
χ²(n_state) on average without drift; ``cargo run --release --example long_run`` runs
10⁷ steps of each."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot

CASES = [
    ("two-axis EKF-RK4 B(x)", flexrobot.Robot.nominal, dict(kind="ekf", scheme="rk4", noise="torque"), 1_000_000),
    ("two-axis UKF-RK4", flexrobot.Robot.nominal, dict(kind="ukf", scheme="rk4", noise="torque"), 100_000),
    ("six-axis EKF-RK4 B(x)", flexrobot.Robot.six_axis, dict(kind="ekf", scheme="rk4", noise="torque"), 20_000),
    ("six-axis UKF-RK4", flexrobot.Robot.six_axis, dict(kind="ukf", scheme="rk4", noise="torque"), 5_000),
]


@pytest.mark.parametrize("name, robot, kwargs, steps", CASES, ids=[c[0] for c in CASES])
def test_a_long_run_keeps_the_covariance_sound_and_the_nees_consistent(name, robot, kwargs, steps):
    window = min(1000, steps // 20)
    r = flexrobot.Filter(robot(), **kwargs).soak(steps=steps, window=window, seed=11)
    assert r["failure"] is None and r["steps"] == steps
    assert r["max_asymmetry"] <= 1e-9
    n = r["dof"]
    assert abs(r["nees_mean"] / n - 1) < 0.1, r
    lo, hi = r["window_range"]
    assert 0.5 * n < lo and hi < 2 * n, r
    a, b = r["nees_halves"]
    assert abs(a / b - 1) < 0.1, r


def test_a_long_run_needs_a_filter_whose_truth_it_can_build():
    with pytest.raises(flexrobot.ParameterError, match="torque noise"):
        flexrobot.Filter(noise="additive").soak(steps=100)
    with pytest.raises(flexrobot.ParameterError, match="window"):
        flexrobot.Filter(scheme="rk4", noise="torque").soak(steps=100, window=5)
    # two windows left one window mean after the transient and a NaN standard error
    # (found by the fuzz suite): three are needed, and three give a finite one
    with pytest.raises(flexrobot.ParameterError, match="three windows"):
        flexrobot.Filter(scheme="euler", noise="torque").soak(steps=20, window=10)
    r = flexrobot.Filter(scheme="euler", noise="torque").soak(steps=30, window=10, seed=0)
    assert np.isfinite(r["nees_std_error"]) and r["nees_std_error"] >= 0, r
