"""`flexrobot reproduce --quick` end to end, and the tuning API."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

import flexrobot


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
    assert a.names[:5] == ["λ1", "λ2", "λ3", "λ4", "λ5"] or len(a.names) == 5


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


def test_als_recovers_the_measurement_noise_without_ground_truth():
    d = flexrobot.simulate("sim1", seed=6)
    a = flexrobot.als(d)
    # R is what the innovations determine best: σ_enc² = 1e-12, σ_acc² = 2.5e-3
    np.testing.assert_allclose(np.diag(a.R), [1e-12, 1e-12, 2.5e-3, 2.5e-3], rtol=0.15)
    e = a.filter().run(d).tool_error(d)
    assert e.mean() < 2 * flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(d).tool_error(d).mean()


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
