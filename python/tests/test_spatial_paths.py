"""3-D tool paths for the six-axis robot from Python, and the errors of bad ones."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot


def test_a_user_polyline_is_jerk_limited_and_simulated():
    a, b = np.array([1.7, 0.0, 0.9]), np.array([1.9, 0.1, 1.0])
    tr = flexrobot.SpatialTrajectory.polyline(np.stack([a, b]), v_max=0.5)  # any array-like
    assert np.allclose(tr.position[0], a) and np.allclose(tr.position[-1], b)
    assert np.linalg.norm(tr.velocity, axis=1).max() <= 0.5 + 1e-9
    # a straight line: every sample on the segment from a to b
    d = (b - a) / np.linalg.norm(b - a)
    off = (tr.position - a) - np.outer((tr.position - a) @ d, d)
    assert np.abs(off).max() < 1e-12
    assert np.allclose(tr.orientation, np.diag([-1.0, 1.0, -1.0]))  # tool z down
    robot = flexrobot.Robot.six_axis()
    assert tr.sigma_min(robot) > 0.3
    ds = flexrobot.simulate("six1", tr, seed=2)
    assert ds.z.shape == (len(tr), 12)
    assert np.linalg.norm(ds.p_true - ds.p_ref, axis=1).max() < 5e-3


def test_a_circle_lies_in_its_tilted_plane():
    c = np.array([1.8, 0.0, 1.0])
    tr = flexrobot.SpatialTrajectory.circle(tuple(c), 0.1, tilt=np.pi / 6)
    normal = np.array([0.0, -np.sin(np.pi / 6), np.cos(np.pi / 6)])
    r = tr.position - c
    assert np.abs(r @ normal).max() < 1e-12
    assert np.allclose(np.linalg.norm(r, axis=1), 0.1, atol=1e-12)


def test_model6_path_is_the_default_six_axis_reference():
    tr = flexrobot.SpatialTrajectory.model6_path()
    ds = flexrobot.simulate("six1", tr, seed=3)
    assert np.array_equal(ds.z, flexrobot.simulate("six1", seed=3).z)


def test_points_are_taken_as_any_sequence_and_a_wrong_length_names_the_argument():
    # a tuple, a list and a NumPy array are the same point
    made = [flexrobot.SpatialTrajectory.circle(c, 0.1) for c in ((1.6, 0.0, 1.1), [1.6, 0.0, 1.1], np.array([1.6, 0.0, 1.1]))]
    assert all(np.array_equal(m.position, made[0].position) for m in made[1:])
    planar = [flexrobot.Trajectory.circle(c, 0.1) for c in ((1.3, 0.9), np.array([1.3, 0.9]))]
    assert np.array_equal(planar[0].position, planar[1].position)
    with pytest.raises(flexrobot.ShapeError, match="center has length 2, expected length 3"):
        flexrobot.SpatialTrajectory.circle((1.6, 0.0), 0.1)
    with pytest.raises(flexrobot.ShapeError, match="center has length 3, expected length 2"):
        flexrobot.Trajectory.figure_eight((1.3, 0.9, 0.0), 0.1, 0.05)
    with pytest.raises(flexrobot.ShapeError, match="hi has length 1, expected length 2"):
        flexrobot.Trajectory.random_moves(flexrobot.Robot.nominal(), (1.15, 0.65), [1.5], 2)
    with pytest.raises(flexrobot.ShapeError, match=r"position_limits\[1\] has length 3, expected length 2"):
        flexrobot.multisine_excitation(position_limits=[np.array([-1.0, 1.0]), (-1.0, 1.0, 0.0)])


def test_bad_paths_and_mismatched_data_are_named_errors():
    robot = flexrobot.Robot.six_axis()
    far = flexrobot.SpatialTrajectory.polyline([(5.0, 0.0, 1.0), (5.1, 0.0, 1.0)])
    with pytest.raises(flexrobot.ParameterError, match="sample 0"):
        far.sigma_min(robot)
    with pytest.raises(flexrobot.ShapeError, match="task axes"):
        flexrobot.simulate("sim1", flexrobot.SpatialTrajectory.model6_path())
    with pytest.raises(flexrobot.ParameterError, match="SpatialTrajectory"):
        flexrobot.simulate("six1", "not a path")
    not_a_rotation = np.eye(3) * 2.0
    with pytest.raises(flexrobot.FlexrobotError):
        flexrobot.SpatialTrajectory.polyline([(1.7, 0, 1), (1.8, 0, 1)], orientation=not_a_rotation)
    with pytest.raises(flexrobot.ShapeError, match=r"points has shape \(2, 2\), expected \(M, 3\)"):
        flexrobot.SpatialTrajectory.polyline(np.zeros((2, 2)))
    with pytest.raises(flexrobot.ShapeError, match="waypoints"):
        flexrobot.Trajectory.polyline(np.zeros((3, 3)))
    with pytest.raises(flexrobot.NonFiniteError, match="points"):
        flexrobot.SpatialTrajectory.polyline([(1.7, 0, 1), (np.nan, 0, 1)])
    # a six-axis data set given to the two-axis filter
    six = flexrobot.simulate("six1", seed=1).slice(0, 50)
    with pytest.raises(flexrobot.ShapeError, match="z has shape"):
        flexrobot.Filter().run(six)
