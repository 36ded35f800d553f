"""Simulated data sets from Python: scenarios, trajectories, files, statistics."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot
from flexrobot import DataError, DataSet


@pytest.fixture(scope="module")
def sim1():
    return flexrobot.simulate("sim1", seed=3)


def test_reference_path_respects_limits_and_stops_at_corners():
    tr = flexrobot.Trajectory.reference_path()
    v = np.linalg.norm(tr.velocity, axis=1)
    a = np.linalg.norm(tr.acceleration, axis=1)
    j = np.linalg.norm(tr.jerk, axis=1)
    # each segment is straight: the norms are the 1-D profile's
    assert v.max() <= 1.0 + 1e-9 and a.max() <= 10.0 + 1e-9 and j.max() <= 500.0 + 1e-9
    for t, (x, z) in zip(tr.waypoint_times, tr.waypoints):
        k = int(round(t / tr.ts))
        # the corner time lies between samples: within half a sample the jerk-limited
        # start has reached at most v = j (Ts/2)² / 2 and moved j (Ts/2)³ / 6
        np.testing.assert_allclose(tr.position[k], [x, z], atol=500 * (tr.ts / 2) ** 3 / 6 + 1e-12)
        assert v[k] <= 500 * (tr.ts / 2) ** 2 / 2 + 1e-12
    # sampled derivatives agree with the returned rates
    dp = np.gradient(tr.position, tr.ts, axis=0)
    assert np.abs(dp - tr.velocity)[1:-1].max() < 2e-3
    assert tr.waypoints[0] == (1.20, 1.05)


def test_simulation_returns_consistent_arrays(sim1):
    m = len(sim1)
    assert m == len(flexrobot.Trajectory.reference_path())
    assert sim1.u.shape == (m, 2) and sim1.z.shape == (m, 4) and sim1.x_true.shape == (m, 8)
    robot = flexrobot.Robot.nominal()
    np.testing.assert_allclose(robot.tool_position(sim1.x_true[:, :2]), sim1.p_true, atol=1e-15)
    np.testing.assert_allclose(robot.measurement(sim1.x_true, sim1.u)[:, 2:], sim1.a_true, atol=1e-9)


def test_noise_matches_the_specified_sigma(sim1):
    robot = flexrobot.Robot.nominal()
    res = sim1.z - robot.measurement(sim1.x_true, sim1.u)
    m = len(sim1)
    for cols, sigma in [([0, 1], 1e-6), ([2, 3], 0.05)]:
        r = res[:, cols]
        assert np.abs(r.mean(axis=0)).max() < 4 * sigma / np.sqrt(m)
        # the sample σ of a normal has standard error σ/√(2m)
        assert np.abs(r.std(axis=0) / sigma - 1).max() < 4 / np.sqrt(2 * m)


def test_sim3_bias_shows_in_the_accelerometer():
    d = flexrobot.simulate(flexrobot.Scenario.sim3().noise_free(), seed=0)
    truth = flexrobot.Scenario.sim3().truth
    np.testing.assert_allclose(truth.measurement(d.x_true, d.u)[:, 2:], d.z[:, 2:], atol=1e-9)
    p = truth.params()["accelerometer"]
    assert p["bias"] == [0.08, 0.0, -0.05]
    np.testing.assert_allclose(p["offset"], [0.010, 0.0, 0.005])


def test_sim2_differs_by_the_listed_percentages():
    s2 = flexrobot.Scenario.sim2()
    nom, tru = s2.nominal.params(), s2.truth.params()
    for jn, jt in zip(nom["joints"], tru["joints"]):
        for key, factor in [("k1", 1.1), ("k3", 1.1), ("damping", 0.7), ("viscous_friction", 1.2), ("coulomb_friction", 0.8), ("motor_inertia", 1.05)]:
            assert jt[key] == pytest.approx(factor * jn[key], rel=1e-12), key
    assert tru["arm"]["m2"] == pytest.approx(1.05 * nom["arm"]["m2"], rel=1e-12)
    s1 = flexrobot.Scenario.sim1()
    assert s1.truth.params() == s1.nominal.params()


def test_seeds_reproduce_and_differ():
    a = flexrobot.simulate("sim2", seed=11)
    b = flexrobot.simulate("sim2", seed=11)
    c = flexrobot.simulate("sim2", seed=12)
    np.testing.assert_array_equal(a.z, b.z)
    np.testing.assert_array_equal(a.x_true, b.x_true)
    assert np.abs(a.z - c.z).max() > 0


def test_tracking_error_of_the_noise_free_sim1_is_bounded():
    d = flexrobot.simulate(flexrobot.Scenario.sim1().noise_free())
    err = np.linalg.norm(d.p_true - d.p_ref, axis=1)
    # the motor-side PD cannot see the arm: the dynamic deflection, up to a few mm, is
    # what remains (the Rust test derives the 3.27 mm bound from the deflection)
    assert err.max() < 3.27e-3
    defl = flexrobot.tool_deflection(flexrobot.Robot.nominal(), d)
    assert 1e-3 < defl.max() < 1e-2  # the path excites millimetres of deflection


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_data_set_round_trips_through_a_file(tmp_path, sim1, suffix):
    path = tmp_path / f"log{suffix}"
    sim1.save(path)
    back = DataSet.load(path)
    for name in ("t", "u", "z", "x_true", "p_true", "a_true", "p_ref", "w"):
        np.testing.assert_array_equal(getattr(back, name), getattr(sim1, name), err_msg=name)
    assert back.ts == sim1.ts
    assert back.description == sim1.description


def test_bad_data_files_raise_named_errors(tmp_path, sim1):
    np.savez(tmp_path / "no_z.npz", t=sim1.t, u=sim1.u)
    with pytest.raises(DataError, match="missing column.*z"):
        DataSet.load(tmp_path / "no_z.npz")
    np.savez(tmp_path / "short.npz", t=sim1.t, u=sim1.u[:-5], z=sim1.z)
    with pytest.raises(DataError, match="u has .* rows but t has"):
        DataSet.load(tmp_path / "short.npz")
    (tmp_path / "bad.csv").write_text("t,u0,u1\n0.0,1.0,2.0\n")
    with pytest.raises(DataError, match="missing column.*z"):
        DataSet.load(tmp_path / "bad.csv")
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(DataError, match="junk.npz"):
        DataSet.load(tmp_path / "junk.npz")
    with pytest.raises(DataError, match="no such file"):
        DataSet.load(tmp_path / "absent.npz")


@pytest.mark.parametrize("description", ["it's a\rlog\x9c", 'say "hi"\nthere', "ünïcode ∞"])
def test_any_description_round_trips_through_a_csv_file(tmp_path, sim1, description):
    # the comment line's description was read back with its escapes ("h\\r\\x9c"),
    # and one quoted with double quotes was lost
    d = sim1.slice(0, 3)
    d = DataSet(t=d.t, u=d.u, z=d.z, ts=d.ts, description=description)
    d.save(tmp_path / "log.csv")
    assert DataSet.load(tmp_path / "log.csv").description == description


def test_malformed_data_files_are_data_errors(tmp_path, sim1):
    d = sim1.slice(0, 3)
    # bytes that are not UTF-8, a comment line that is ours but broken: UnicodeDecodeError
    # and ValueError escaped
    (tmp_path / "latin.csv").write_bytes(b"t,u0,u1,z0,z1,z2,z3\n0.0,1,2,\xff,4,5,6\n")
    (tmp_path / "ts.csv").write_text("# ts=1e description=''\nt,u0,u1,z0,z1,z2,z3\n0,1,2,3,4,5,6\n")
    for name in ("latin.csv", "ts.csv"):
        with pytest.raises(DataError, match=name):
            DataSet.load(tmp_path / name)
    # columns that are not real numbers: NumPy's ValueError/TypeError escaped
    np.savez(tmp_path / "strings.npz", t=d.t, u=np.array([["a", "b"]] * 3), z=d.z)
    np.savez(tmp_path / "complex.npz", t=d.t, u=d.u + 1j, z=d.z)
    for name in ("strings.npz", "complex.npz"):
        with pytest.raises(DataError, match=f"{name}: u has"):
            DataSet.load(tmp_path / name)
    # a truncated NPZ is an error, and its file is closed (ResourceWarning is an error here)
    d.save(tmp_path / "whole.npz")
    (tmp_path / "cut.npz").write_bytes((tmp_path / "whole.npz").read_bytes()[:200])
    with pytest.raises(DataError, match="cut.npz"):
        DataSet.load(tmp_path / "cut.npz")
    with pytest.raises(DataError, match="u has complex values"):
        DataSet(t=d.t, u=d.u.astype(complex), z=d.z, ts=d.ts)


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_a_save_that_fails_part_way_leaves_the_old_file_whole(tmp_path, sim1, monkeypatch, suffix):
    path = tmp_path / f"log{suffix}"
    old = sim1.slice(0, 50)
    old.save(path)
    before = path.read_bytes()

    # the writer dies after some bytes are out: a full disk, a killed process (the
    # KeyboardInterrupt of Ctrl-C is what a naive except Exception would miss)
    def torn(*args, **kwargs):
        f = args[0]
        f.write(b"PK\x03\x04torn" if suffix == ".npz" else "# ts=0.0005 description=''\nt,u0\n0.0,")
        raise KeyboardInterrupt

    target = "savez" if suffix == ".npz" else None
    if target:
        monkeypatch.setattr(np, "savez", torn)
    else:
        monkeypatch.setattr(DataSet, "_write_csv", lambda self, f: torn(f))
    with pytest.raises(KeyboardInterrupt):
        sim1.save(path)
    monkeypatch.undo()

    assert path.read_bytes() == before, "the old file was overwritten by a torn one"
    np.testing.assert_array_equal(DataSet.load(path).z, old.z)
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name], "a temporary file was left behind"
    # and the next save replaces it whole
    sim1.save(path)
    assert len(DataSet.load(path)) == len(sim1)


def test_an_npz_name_without_the_suffix_gets_it_and_pickled_files_are_refused(tmp_path, sim1):
    d = sim1.slice(0, 3)
    d.save(tmp_path / "log")
    assert [p.name for p in tmp_path.iterdir()] == ["log.npz"]
    # an object array needs pickle to load: refused by name, never unpickled
    np.savez(tmp_path / "pickled.npz", t=d.t, u=np.array([object()] * 3), z=d.z)
    with pytest.raises(DataError, match="pickled.npz"):
        DataSet.load(tmp_path / "pickled.npz")


def test_user_trajectories_and_errors():
    robot = flexrobot.Robot.nominal()
    for tr in [
        flexrobot.Trajectory.circle((1.3, 0.85), 0.1),
        flexrobot.Trajectory.figure_eight((1.3, 0.85), 0.15, 0.08),
        flexrobot.Trajectory.random_moves(robot, (1.1, 0.6), (1.5, 1.1), 4, seed=2),
        flexrobot.Trajectory.polyline([(1.2, 0.9), (1.4, 0.9)]),
    ]:
        tr.check_reachable(robot)
        d = flexrobot.simulate("sim1", tr, seed=0)
        assert len(d) == len(tr)
    with pytest.raises(flexrobot.ParameterError, match=r"\(5, 0\)|5"):
        flexrobot.Trajectory.polyline([(1.2, 0.9), (5.0, 0.0)]).check_reachable(robot)
    with pytest.raises(flexrobot.ParameterError):
        flexrobot.Trajectory.polyline([(1.2, 0.9), (1.3, 0.9)], v_max=-1)
    with pytest.raises(flexrobot.ParameterError, match="sim9|scenario"):
        flexrobot.simulate("sim9")


def test_inverse_kinematics_round_trips():
    robot = flexrobot.Robot.nominal()
    p = np.array([[1.2, 1.05], [1.45, 0.8], [1.35, 0.65]])
    q = flexrobot.inverse_kinematics_xz(robot, p)
    np.testing.assert_allclose(robot.tool_position(q), p, atol=1e-12)
