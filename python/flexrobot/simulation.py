"""Simulated data: scenarios sim1–sim3 of MODEL.md (the paper's Sim1–Sim3) and yours."""

from __future__ import annotations

from typing import Optional, Union

from . import _core
from .data import DataSet
from .errors import DataError

__all__ = ["simulate", "scenario", "tool_deflection"]


def scenario(name: Union[str, "_core.Scenario"]) -> "_core.Scenario":
    """A scenario by name ("sim1", "sim2", "sim3") or the scenario itself."""
    if isinstance(name, _core.Scenario):
        return name
    return _core.Scenario.by_name(str(name))


def simulate(
    scenario_: Union[str, "_core.Scenario"] = "sim1",
    trajectory: Optional["_core.Trajectory"] = None,
    seed: int = 0,
) -> DataSet:
    """Simulate a scenario along a trajectory (MODEL.md's reference path by default).

    The loop runs in Rust with the GIL released: the truth is integrated with RK4 at
    Ts/10 with u held per sample, torque disturbances drawn once per sample, encoder and
    accelerometer noise added. The same seed gives bit-identical data on the same build.
    """
    s = scenario(scenario_)
    raw = _core.simulate_raw(s, trajectory, int(seed))
    description = f"{s.name} ({s.differences}); {raw.pop('description')}; seed {seed}"
    return DataSet(description=description, **raw)


def tool_deflection(robot: "_core.Robot", data: DataSet):
    """‖p(qa) − p(qm)‖ (m) per sample: how far the tool is from where the motors say."""
    import numpy as np

    if data.x_true is None:
        raise DataError("tool deflection needs the true state (a simulated data set)")
    n = robot.n_joints
    p_arm = robot.tool_position(data.x_true[:, :n])
    p_motor = robot.tool_position(data.x_true[:, n : 2 * n])
    return np.linalg.norm(p_arm - p_motor, axis=1)
