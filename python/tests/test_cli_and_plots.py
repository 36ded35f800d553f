"""The command line and the figures."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import flexrobot
from flexrobot import plots
from flexrobot.cli import main


def test_figures_are_written(tmp_path):
    tr = flexrobot.Trajectory.reference_path()
    d = flexrobot.simulate("sim1", seed=0)
    plots.plot_path(tr, tmp_path / "path.png", magnified=(1000, 1600))
    plots.plot_deflection(d.t, flexrobot.tool_deflection(flexrobot.Robot.nominal(), d), tmp_path / "defl.png")
    plots.plot_tool_errors(d.t, {"a": np.full(len(d), 1e-5)}, tmp_path / "err.png", floor=np.full(len(d), 1e-6))
    plots.plot_paths_magnified(d.p_true, {"est": d.p_true + 1e-5}, (100, 200), tmp_path / "mag.png")
    plots.plot_error_vs_cost([{"name": "rk4", "cost": 4, "mean_error": 1e-6}], tmp_path / "cost.png")
    for f in ["path", "defl", "err", "mag", "cost"]:
        data = (tmp_path / f"{f}.png").read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_simulate_then_filter_from_the_command_line(tmp_path, capsys):
    data = tmp_path / "d.npz"
    assert main(["simulate", "--scenario", "sim3", "--seed", "4", "--out", str(data)]) == 0
    assert main(["filter", str(data), "--bias", "--out", str(tmp_path / "e.npz")]) == 0
    out = capsys.readouterr().out
    assert "tool error: max" in out
    est = np.load(tmp_path / "e.npz")
    assert est["x"].shape == (len(flexrobot.DataSet.load(data)), 10)


def test_identify_from_the_command_line_writes_a_loadable_flexibility_file(tmp_path, capsys):
    data = tmp_path / "d.npz"
    assert main(["simulate", "--scenario", "sim2", "--seed", "3", "--out", str(data)]) == 0
    out_toml = tmp_path / "identified.flex.toml"
    assert main(["identify", str(data), "--params", "k1[0],fv[1]", "--budget", "60", "--out", str(out_toml)]) == 0
    printed = capsys.readouterr().out
    assert "| k1[0] |" in printed and "log-likelihood" in printed
    urdf, _ = flexrobot.Robot.two_axis_description()
    (tmp_path / "robot.urdf").write_text(urdf)
    robot = flexrobot.Robot.from_urdf(tmp_path / "robot.urdf", out_toml)
    before, after = (float(v) for v in printed.split("log-likelihood ")[1].split()[0:3:2])
    assert after > before
    # the file carries the two identified values (sim2's truth has both above the
    # nominal) and leaves every other joint parameter as it was
    nominal, joints = flexrobot.Robot.nominal().params()["joints"], robot.params()["joints"]
    assert joints[0]["k1"] > nominal[0]["k1"] and joints[1]["viscous_friction"] > nominal[1]["viscous_friction"]
    for i, (j, j0) in enumerate(zip(joints, nominal)):
        changed = {k for k in j if j[k] != j0[k]}
        assert changed == ({"k1"} if i == 0 else {"viscous_friction"}), (i, changed)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["filter", "missing.npz"], "no such file"),
        (["simulate", "--scenario", "sim7"], "invalid choice"),
        (["demo", "--ts", "0"], "ts"),
        (["bogus"], "invalid choice"),
        (["identify", "missing.npz", "--params", "k1"], "no such file"),
    ],
)
def test_bad_files_and_flags_exit_nonzero_with_one_line(tmp_path, argv, message):
    r = subprocess.run([sys.executable, "-m", "flexrobot.cli", *argv], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode != 0
    assert "Traceback" not in r.stderr
    assert message in r.stderr
    assert len([line for line in r.stderr.strip().splitlines() if "error" in line]) == 1


def test_a_malformed_file_is_one_line(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("garbage")
    r = subprocess.run([sys.executable, "-m", "flexrobot.cli", "filter", str(bad)], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "bad.npz" in r.stderr
