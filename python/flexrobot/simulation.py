"""Simulated data: the paper's scenarios Sim1–Sim3 and your own.

- ``"sim1"``: the true robot is the nominal one; only noise separates filter and truth.
- ``"sim3"``: the nominal robot with accelerometer calibration errors (rotated 0.5°
  about y, mounted 10 mm and 5 mm off, bias (0.08, −0.05) m/s²).
- ``"sim2"``: sim3's sensor errors plus model errors (stiffness +10 %, damping −30 %,
  friction ±20 %, motor inertia +5 %, link 2 5 % heavier).

:class:`Scenario.custom <flexrobot.Scenario>` builds any other pair of nominal and
true robot.

Examples
--------
>>> import flexrobot
>>> data = flexrobot.simulate("sim1", seed=1)
>>> data.x_true.shape, data.z.shape     # (n_samples, 4 * n_joints), (n_samples, n_joints + n_acc)
((4462, 8), (4462, 4))
"""

from __future__ import annotations

from typing import Optional, Union

import numpy as np
from numpy.typing import NDArray

from . import _core
from .data import DataSet
from .errors import DataError, ShapeError

__all__ = ["simulate", "scenario", "tool_deflection"]


def scenario(name: Union[str, _core.Scenario]) -> _core.Scenario:
    """A scenario by name, or the scenario itself.

    Parameters
    ----------
    name : {"sim1", "sim2", "sim3", "six1", "six2", "six3"} or Scenario
        The scenario's name (case-insensitive), or a :class:`Scenario`, returned as is.

    Returns
    -------
    Scenario

    Raises
    ------
    ParameterError
        If the name is not one of the scenarios.

    Examples
    --------
    >>> import flexrobot
    >>> flexrobot.scenario("sim2").name
    'sim2'
    """
    if isinstance(name, _core.Scenario):
        return name
    return _core.Scenario.by_name(str(name))


def simulate(
    scenario_: Union[str, _core.Scenario] = "sim1",
    trajectory: Optional[Union[_core.Trajectory, _core.SpatialTrajectory, _core.Excitation]] = None,
    seed: int = 0,
) -> DataSet:
    """Simulate a scenario's true robot under closed-loop control along a trajectory.

    The loop runs in Rust with the GIL released: the truth is integrated with RK4 at
    the scenario's ts / substeps (0.05 ms for the built-in scenarios) with u held over
    each sample, torque disturbances w = (va, vm) drawn once per sample, and encoder,
    accelerometer and (where the robot has one) gyro noise added to z. The same seed gives bit-identical data on the
    same build.

    Parameters
    ----------
    scenario_ : {"sim1", "sim2", "sim3", "six1", "six2", "six3"} or Scenario, default "sim1"
        What to simulate; see :func:`scenario`.
    trajectory : Trajectory or SpatialTrajectory or Excitation, optional
        The tool reference (a SpatialTrajectory for a six-axis robot), or a joint-space
        reference (:func:`multisine_excitation`); if None, the robot's reference path: the paper's Figure 3.1
        (:meth:`Trajectory.reference_path`) for the two-axis robot, MODEL6.md's tilted
        rectangle and circle in 3-D for the six-axis robot (six1–six3).
    seed : int, default 0
        Seed of the disturbances and the sensor noise.

    Returns
    -------
    DataSet
        Every field filled: t, u, z, ts and the truth x_true, p_true, a_true, p_ref, w.

    Raises
    ------
    ParameterError
        If the scenario name is unknown or the trajectory is sampled at another ts.
    FlexrobotError
        If the trajectory leaves the robot's reach or the simulation fails (the
        message says which).

    Examples
    --------
    >>> import flexrobot
    >>> a = flexrobot.simulate("sim3", seed=7)
    >>> b = flexrobot.simulate("sim3", seed=7)
    >>> bool((a.z == b.z).all())
    True
    >>> a.description.split(" (")[0], a.ts
    ('sim3', 0.0005)
    """
    s = scenario(scenario_)
    raw = _core.simulate_raw(s, trajectory, seed)
    description = f"{s.name} ({s.differences}); {raw.pop('description')}; seed {seed}"
    return DataSet(description=description, **raw)


def tool_deflection(robot: _core.Robot, data: DataSet) -> NDArray[np.float64]:
    """How far the tool is from where the motors say: ‖p(qa) − p(qm)‖ per sample.

    The motor angles qm are taken on the arm side of the gearbox, so p(qm) is where a
    rigid robot with the same motor angles would hold the tool.

    Parameters
    ----------
    robot : Robot
        The robot whose kinematics p(·) is used.
    data : DataSet
        A simulated data set with ``x_true`` of shape (n_samples, 4 * n_joints).

    Returns
    -------
    ndarray, shape (n_samples,)
        The deflection (m).

    Raises
    ------
    DataError
        If `data` has no true state.
    ShapeError
        If `data`'s true state is not of `robot` (``4 * n_joints`` columns).

    Examples
    --------
    >>> import flexrobot
    >>> data = flexrobot.simulate("sim1", seed=1)
    >>> d = flexrobot.tool_deflection(flexrobot.Robot.nominal(), data)
    >>> d.shape, bool(1e-4 < d.max() < 1e-2)          # between 0.1 mm and 1 cm
    ((4462,), True)
    """
    if data.x_true is None:
        raise DataError("tool deflection needs the true state (a simulated data set)")
    n = robot.n_joints
    if data.x_true.shape[1] != 4 * n:
        raise ShapeError(
            f"data.x_true has {data.x_true.shape[1]} columns, but the robot of {n} joints has a "
            f"state of {4 * n}: give the robot the data was simulated with"
        )
    p_arm = robot.tool_position(data.x_true[:, :n])
    p_motor = robot.tool_position(data.x_true[:, n : 2 * n])
    return np.linalg.norm(p_arm - p_motor, axis=1)
