"""`flexrobot reproduce --quick` end to end, and the tuning API."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

import flexrobot
from flexrobot import reproduce


def test_reproduce_quick_writes_the_report_and_a_sane_table_3_1(tmp_path):
    out = tmp_path / "report"
    r = subprocess.run(
        [sys.executable, "-m", "flexrobot.cli", "reproduce", "--quick", "--out", str(out)],
        capture_output=True, text=True, timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "tuning Cov1" in r.stderr  # progress is shown
    report = (out / "report.md").read_text()
    for png in ["reference_path", "paths_sim1", "paths_sim2", "paths_sim3", "tool_deflection", "tool_error_over_time", "error_vs_cost"]:
        data = (out / f"{png}.png").read_bytes()
        assert data[:4] == b"\x89PNG" and f"({png}.png)" in report
    # Table 3.1: three rows of six finite numbers (max, mean for Cov1–Cov3)
    rows = {}
    for line in r.stdout.splitlines():
        m = re.match(r"\| (Sim[123]) \|(.*)\|$", line)
        if m:
            rows[m.group(1)] = [float(v.strip(" *")) for v in m.group(2).split("|")]
    assert set(rows) == {"Sim1", "Sim2", "Sim3"}
    for v in rows.values():
        assert len(v) == 6 and all(np.isfinite(v))
    # sim1 has no model errors: its errors are below sim2's for every covariance set
    assert all(a < b for a, b in zip(rows["Sim1"], rows["Sim2"]))
    # each row marks its best max (bold) and best mean (italic)
    assert r.stdout.count("**") >= 6
    check_six_axis_section(r.stdout, report, out)


def six_axis_rows(stdout: str) -> dict[tuple[str, str], dict[str, list[float]]]:
    """The six-axis table of stdout: (estimator key, sensors key) → scenario → its four
    numbers (position max, mean in mm; orientation max, mean in mrad), and "cost" → [µs]."""
    from flexrobot.reproduce_six import ESTIMATORS, SENSORS

    by_label = {label: key for key, (label, _) in ESTIMATORS.items()}
    by_sensors = {label: key for key, label in SENSORS.items()}
    lines = stdout.splitlines()
    head = next(i for i, line in enumerate(lines) if line.startswith("| estimator | sensors | µs/sample"))
    scenarios = re.findall(r"(six\d) pos max", lines[head])
    rows = {}
    for line in lines[head + 2 :]:
        if not line.startswith("|"):
            break
        cells = [c.strip() for c in line.strip("|").split("|")]
        key = (by_label[cells[0]], by_sensors[cells[1]])
        vals = [float("nan") if c == "—" else float(c) for c in cells[3:]]
        rows[key] = {s: vals[4 * i : 4 * i + 4] for i, s in enumerate(scenarios)}
        rows[key]["cost"] = [float(cells[2])]
    return rows


def check_six_axis_section(stdout: str, report: str, out) -> None:
    rows = six_axis_rows(stdout)
    assert "## The six-axis robot (MODEL6.md)" in report
    for s in ("six1", "six2", "six3"):
        png = (out / f"paths3d_{s}.png").read_bytes()
        assert png[:4] == b"\x89PNG" and f"(paths3d_{s}.png)" in report
    # every estimator with both sensor sets (the quick UKF: the IMU only, on six1 only)
    expected = {(k, s) for k in ("euler", "bx", "bias", "smoother", "bound") for s in ("imu", "acc")}
    assert expected | {("ukf", "imu"), ("tuned", "imu")} == set(rows)
    for key, row in rows.items():
        ran = ("six1",) if key[0] == "ukf" else ("six1", "six2", "six3")
        for s in ran:
            assert len(row[s]) == 4 and all(np.isfinite(row[s])) and all(v >= 0 for v in row[s]), (key, s, row[s])
            assert row[s][0] >= row[s][1] and row[s][2] >= row[s][3]  # max ≥ mean
        assert row["cost"][0] > 0
    imu, acc = rows[("bx", "imu")], rows[("bx", "acc")]
    # the gyro measures the tool's rotation rate: without it the orientation is only
    # inferred through the joint model (measured: 3–6× larger over seeds 0–3)
    assert imu["six1"][3] < 0.5 * acc["six1"][3]
    # more measurements never raise the Cramér–Rao floor; the gyro lowers it clearly (4–5×)
    for s in ("six1", "six2", "six3"):
        assert rows[("bound", "imu")][s][3] < 0.5 * rows[("bound", "acc")][s][3]
    # six3's gyro bias (2e-3 rad/s) corrupts the orientation unless the filter has bias states
    assert rows[("bias", "imu")]["six3"][3] < 0.5 * imu["six3"][3]
    # model errors (six2) dominate: far above six1, where filter and truth agree
    assert imu["six2"][1] > 5 * imu["six1"][1]
    # the smoother uses the future samples too; Euler's discretisation error costs accuracy
    assert rows[("smoother", "imu")]["six1"][1] < imu["six1"][1]
    assert rows[("euler", "imu")]["six1"][1] > 3 * imu["six1"][1]
    # the summary is computed from the numbers: the RMS against the floor is given, and
    # on six1 (exact model and noise) the EKF is near the floor (measured 0.88–1.18×)
    m = re.search(r"RMS position error of EKF-RK4 B\(x\) with the IMU is ([0-9.]+)× its Cramér–Rao floor", stdout)
    assert m and 0.6 < float(m.group(1)) < 1.6, m and m.group(0)


def test_reproduce_refuses_unknown_six_axis_scenarios_before_any_work(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "flexrobot.cli", "reproduce", "--quick", "--six-scenarios", "six9", "--out", str(tmp_path / "r")],
        capture_output=True, text=True, timeout=60,
    )
    assert r.returncode == 2 and "six9" in r.stderr
    with pytest.raises(flexrobot.ParameterError, match="six9"):
        reproduce.run(out=str(tmp_path / "r"), six_scenarios=("six9",))


def test_tuning_lowers_the_error_and_is_deterministic():
    d = flexrobot.simulate("sim1", seed=4).slice(0, 1500)
    a = flexrobot.tune(d, budget=80, seed=3)
    b = flexrobot.tune(d, budget=80, seed=3)
    assert a.params == b.params and a.objective == b.objective
    assert a.objective < a.initial_objective
    assert a.evaluations <= 80 + 12  # the budget, up to one gradient's worth
    untuned = flexrobot.Filter(ts=d.ts).run(d).tool_error(d).mean()
    tuned = a.filter().run(d).tool_error(d).mean()
    assert tuned < untuned
    assert a.names == ["λ1", "λ2", "λ3", "λ4", "λ5"]


def test_tuning_reports_progress_and_bad_inputs_raise():
    d = flexrobot.simulate("sim1", seed=4).slice(0, 600)
    seen = []
    flexrobot.tune(d, budget=40, progress=seen.append)
    assert seen and all(s["evaluations"] > 0 for s in seen)
    with pytest.raises(flexrobot.DataError):
        flexrobot.tune([], budget=10)
    no_truth = flexrobot.DataSet(t=d.t, u=d.u, z=d.z, ts=d.ts)
    with pytest.raises(ValueError, match="p_true"):
        flexrobot.tune(no_truth, budget=10)
    with pytest.raises(ValueError, match="parameterisation"):
        flexrobot.tune(d, noise="torque", parameterisation="lambda")


@pytest.mark.parametrize("form", ["time-varying", "stationary"])
def test_als_recovers_the_noise_without_ground_truth(form):
    d = flexrobot.simulate("sim1", seed=6)
    a = flexrobot.als(d, form=form)
    # R is what the innovations determine best: σ_enc² = 1e-12, σ_acc² = 2.5e-3
    np.testing.assert_allclose(np.diag(a.R), [1e-12, 1e-12, 2.5e-3, 2.5e-3], rtol=0.15)
    # the motor-side torque σ² (25 Nm²) is seen well; the arm side of joint 1 hardly at all
    np.testing.assert_allclose(np.diag(a.Qv)[2:], [25.0, 25.0], rtol=0.6)
    e = a.filter().run(d).tool_error(d)
    assert e.mean() < 2 * flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(d).tool_error(d).mean()


def test_psd_als_recovers_a_correlated_process_noise():
    # a linear two-state system with correlated noise: the full ALS through the binding
    rng = np.random.default_rng(3)
    a = np.array([[0.9, 0.2], [-0.1, 0.7]])
    c = np.eye(2)
    g = np.eye(2)
    qw = np.array([[0.5, 0.25], [0.25, 0.5]])
    r = np.diag([0.2, 0.3])
    m = 100_000
    w = rng.multivariate_normal([0, 0], qw, size=m)
    v = rng.multivariate_normal([0, 0], r, size=m)
    x = np.zeros(2)
    y = np.empty((m, 2))
    for k in range(m):
        y[k] = c @ x + v[k]
        x = a @ x + g @ w[k]
    l = flexrobot._core.steady_state_gain(a, c, np.eye(2), np.eye(2))
    xh, e = np.zeros(2), np.empty((m, 2))
    for k in range(m):
        e[k] = y[k] - c @ xh
        xh = a @ (xh + l @ e[k])
    out = flexrobot._core.als_raw(a, c, g, l, e, 10, 100, 0.0, True)
    # 1e5 samples: autocovariance errors ~ C0/√M ≈ 3e-3, amplified by the inverse: 0.08
    np.testing.assert_allclose(out["q"], qw, atol=0.08)
    np.testing.assert_allclose(out["r"], r, atol=0.08)
    assert np.linalg.eigvalsh(out["q"]).min() >= -1e-12 and out["converged"]


def test_tuned_covariances_hold_on_a_held_out_path():
    # tuned on the reference path, evaluated on a circle it never saw: the mean error
    # may grow, but by no more than a factor 2 (measured: 0.004 → 0.003 mm), and the
    # tuned filter still beats the untuned one there
    d = flexrobot.simulate("sim1", seed=8)
    r = flexrobot.tune(d, budget=150, seed=1)
    tuned_here = r.filter().run(d).tool_error(d).mean()
    circle = flexrobot.simulate("sim1", flexrobot.Trajectory.circle((1.32, 0.85), 0.12), seed=9)
    tuned_there = r.filter().run(circle).tool_error(circle).mean()
    untuned_there = flexrobot.Filter().run(circle).tool_error(circle).mean()
    assert tuned_there < 2 * tuned_here, (tuned_here, tuned_there)
    assert tuned_there < untuned_there
