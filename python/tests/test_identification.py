"""identify() recovers what made a log from the log alone (u and z, no tool truth).

A custom scenario whose true robot differs from the nominal one only in the
accelerometer's bias (0.08, -0.05) m/s² on its measured axes and a 10 % heavier second
link: both come back within three of their own standard errors, the likelihood rises,
the filter with the identified robot tracks the tool better than the nominal one, and
the unmeasured y-axis bias is named as not identifiable. Bad names are named errors.
The report's section (``reproduce --identification``, quick) identifies sim2's 22
parameters and sim3's accelerometer from excitation logs against the issue's bars, and
tracks a friction step online within a second. On the six-axis robot the IMU's six
biases come back from a 3.5 s multisine.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot


@pytest.fixture(scope="module")
def biased_log():
    nominal = flexrobot.Robot.nominal()
    arm = nominal.params()["arm"]
    heavier = {**arm, "m2": 1.1 * arm["m2"], "i2": 1.1 * arm["i2"]}
    truth = flexrobot.Robot.two_axis(arm=heavier, accelerometer={"bias": [0.08, 0.0, -0.05]})
    sc = flexrobot.Scenario.custom("bias and payload", nominal, truth)
    return nominal, truth, flexrobot.simulate(sc, seed=5).slice(0, 2500)


def test_accelerometer_bias_and_link_mass_come_back_within_their_standard_errors(biased_log):
    nominal, truth, data = biased_log
    r = flexrobot.identify(data, ["acc_bias", "mass[1]"], robot=nominal, budget=200)
    assert r.names == ["acc_bias[0]", "acc_bias[1]", "acc_bias[2]", "mass[1]"]
    assert r.log_likelihood > r.initial_log_likelihood
    want = {"acc_bias[0]": 0.08, "acc_bias[2]": -0.05, "mass[1]": 1.1 * nominal.params()["arm"]["m2"]}
    for name, value in want.items():
        i = r.names.index(name)
        err = abs(r.estimate[i] - value)
        assert err <= 3 * r.std_error[i], f"{name}: {r.estimate[i]:.5g} ± {r.std_error[i]:.2g}, true {value:.5g}"
    # the two-axis accelerometer measures x and z of its frame: y is not in the data
    assert r.not_identifiable == ["acc_bias[1]"]
    # the coordinate with no information leaves the others' robust standard errors alone
    assert np.isnan(r.robust_std_error[1]) and np.all(np.isfinite(r.robust_std_error[[0, 2, 3]]))
    assert "acc_bias[1]" in r.table() and "not identifiable" in r.table()
    # filtering with the identified robot beats the nominal model on the tool error
    before = flexrobot.Filter(nominal, scheme="rk4", noise="torque").run(data).tool_error(data).mean()
    after = flexrobot.Filter(r.robot, scheme="rk4", noise="torque").run(data).tool_error(data).mean()
    assert after < 0.5 * before, f"mean tool error {before * 1e3:.4f} -> {after * 1e3:.4f} mm"


@pytest.mark.parametrize("bad", ["k9", "k1[5]", "k1[x]", "fv["])
def test_unknown_parameters_are_named(biased_log, bad):
    nominal, _, data = biased_log
    with pytest.raises(flexrobot.ParameterError, match=r"k9|out of range|expected quantity"):
        flexrobot.identify(data.slice(0, 50), [bad], robot=nominal)


def test_a_parameter_given_twice_is_refused(biased_log):
    nominal, _, data = biased_log
    with pytest.raises(flexrobot.ParameterError, match="twice"):
        flexrobot.identify(data.slice(0, 50), ["k1", "k1[0]"], robot=nominal)


@pytest.fixture(scope="module")
def section(tmp_path_factory):
    # the report's section (flexrobot reproduce --identification) with its quick
    # excitation logs: 12 random rest-to-rest moves (seed 12, simulated with seed 8),
    # the reference paths with seed 1
    from flexrobot import reproduce_identification

    out = tmp_path_factory.mktemp("identification")
    return out, reproduce_identification.run(out=str(out), seed=1, quick=True)


def _true_sim2():
    # the truth read from the scenario's robot description, not through the parameter names
    truth = flexrobot.scenario("sim2").truth.params()
    acc = truth["accelerometer"]
    true = {"mass[1]": truth["arm"]["m2"], "acc_rotation[1]": 0.5 * np.pi / 180}
    for i, j in enumerate(truth["joints"]):
        for key, field in [("k1", "k1"), ("k3", "k3"), ("d", "damping"), ("fv", "viscous_friction"),
                           ("fc", "coulomb_friction"), ("jm", "motor_inertia")]:
            true[f"{key}[{i}]"] = j[field]
    for i in (0, 2):
        true[f"acc_bias[{i}]"], true[f"acc_offset[{i}]"] = acc["bias"][i], acc["offset"][i]
    return true


def test_sim2_identified_from_an_excitation_log_closes_the_model_error_gap(section):
    # sim2's true robot: k1, k3 +10 %, d -30 %, fv +20 %, fc -20 %, Jm +5 %, link 2 +5 %,
    # the accelerometer rotated 0.5° about y, 10 and 5 mm off, biased; identified from a
    # separate log (random rest-to-rest moves, another seed), then the reference path
    # is filtered with the identified robot
    _, sec = section
    r, true = sec.results["sim2"], _true_sim2()
    # the planar robot's accelerometer sees neither y nor rotations about x and z
    assert sorted(r.not_identifiable) == ["acc_bias[1]", "acc_offset[1]", "acc_rotation[0]", "acc_rotation[2]"]
    for name, value in true.items():
        i = r.names.index(name)
        est, sd = r.estimate[i], r.std_error[i]
        assert abs(est - value) <= 3 * sd, f"{name}: {est:.6g} ± {sd:.2g}, true {value:.6g}"
        assert sec.truth["sim2"][name] == pytest.approx(value)
        if name[:2] in ("k1", "k3"):
            assert abs(est / value - 1) < 0.02, name
        if name[:2] in ("fv", "fc"):
            assert abs(est / value - 1) < 0.10, name
    assert abs(r.estimate[r.names.index("mass[1]")] / true["mass[1]"] - 1) < 0.01
    err = sec.tool_errors["sim2"]
    # the bar: at most half the paper's filter tuned on sim2 (0.031 mm), and
    # within 2× of the same filter with the true robot
    assert err["identified"] < 0.016e-3, err
    assert err["identified"] < 2 * err["true"], err
    assert err["nominal"] > 10 * err["identified"], err


def test_sim3_accelerometer_calibrated_from_an_excitation_log(section):
    # sim3: the accelerometer rotated 0.5° about y, 10 mm and 5 mm off, biased (0.08,
    # -0.05) m/s²; the bar: 0.05°, 1 mm, 0.005 m/s², and the tool error after
    # calibration at most 1.2× sim1's
    _, sec = section
    r = sec.results["sim3"]
    acc = flexrobot.scenario("sim3").truth.params()["accelerometer"]
    est = dict(zip(r.names, r.estimate))
    assert abs(est["acc_rotation[1]"] - np.radians(0.5)) < np.radians(0.05)
    for i in (0, 2):
        assert abs(est[f"acc_offset[{i}]"] - acc["offset"][i]) < 1e-3
        assert abs(est[f"acc_bias[{i}]"] - acc["bias"][i]) < 0.005
    assert sorted(r.not_identifiable) == ["acc_bias[1]", "acc_offset[1]", "acc_rotation[0]", "acc_rotation[2]"]
    e3, e1 = sec.tool_errors["sim3"]["identified"], sec.tool_errors["sim1"]["nominal"]
    assert e3 <= 1.2 * e1, f"sim3 after calibration {e3 * 1e3:.4f} mm, sim1 {e1 * 1e3:.4f} mm"


def test_the_report_section_tables_and_draws_what_it_measured(section):
    out, sec = section
    # one table row per identified parameter, the truth beside each estimate
    for name in ("sim2", "sim3"):
        rows = [line for line in sec.tables[name].splitlines()[2:]]
        assert len(rows) == len(sec.results[name].names)
        assert all(line.startswith(f"| {n} |") for line, n in zip(rows, sec.results[name].names))
    assert "not identifiable" in sec.tables["sim2"]
    # the online friction step is tracked within the second
    assert all(0 < t < 1.0 for t in sec.tracking.values()), sec.tracking
    for key, png in sec.figures.items():
        assert (out / png).read_bytes()[:4] == b"\x89PNG" and f"({png})" in sec.markdown, key
    assert "## Identification" in sec.markdown and sec.tables["tool"] in sec.markdown


def test_excitation_information_predicts_the_identification_accuracy():
    # the Fisher information at the nominal values, computed before any search, gives
    # the standard errors the identification then reports (within 20 %), and names the
    # same unmeasured axis
    nominal, sc = flexrobot.Robot.nominal(), flexrobot.scenario("sim3")
    moves = flexrobot.Trajectory.random_moves(nominal, (1.15, 0.65), (1.5, 1.1), 6, seed=3, ts=sc.ts)
    data = flexrobot.simulate(sc, moves, seed=2)
    params = ["k1", "acc_bias"]
    info = flexrobot.excitation_information(data, params, robot=nominal)
    r = flexrobot.identify(data, params, robot=nominal)
    assert info.names == r.names and info.not_identifiable == r.not_identifiable == ["acc_bias[1]"]
    ok = [n not in r.not_identifiable for n in r.names]
    np.testing.assert_allclose(info.std_error[ok], r.std_error[ok], rtol=0.2)
    assert np.isinf(info.condition)  # a parameter with no information at all
    assert np.isfinite(flexrobot.excitation_information(data, ["k1", "fv"], robot=nominal).condition)


def test_a_longer_experiment_determines_the_parameters_better():
    # planning: more moves, more information (smaller standard errors, same parameters)
    short = flexrobot.plan_excitation(["k1", "fv"], moves=2, candidates=1)
    long = flexrobot.plan_excitation(["k1", "fv"], moves=10, candidates=2)
    assert long.trajectory is not None and short.trajectory is not None
    assert np.all(long.std_error < short.std_error), (short.std_error, long.std_error)
    with pytest.raises(flexrobot.ParameterError, match="two-axis"):
        flexrobot.plan_excitation(["k1"], robot=flexrobot.Robot.six_axis(), kind="moves")


def test_a_multisine_plan_determines_the_six_axis_friction_within_its_torque_limits():
    # the six-axis robot's plan: multisine candidates within torque limits (random moves
    # are the planar robot's), whose simulated log determines the shoulder's and elbow's
    # friction; benches/python/identification.py then identifies them from it
    six = flexrobot.Robot.six_axis()
    limits = [12000.0, 13000.0, 5000.0, 350.0, 350.0, 75.0]  # about six1's reference path's peaks
    plan = flexrobot.plan_excitation(["fv[1]", "fv[2]"], robot=six, candidates=2, amplitude=0.15, base_frequency=0.4, torque_limits=limits)
    e = plan.trajectory
    assert isinstance(e, flexrobot.Excitation) and e.q.shape == (len(e), 6)
    assert all(u <= l * (1 + 1e-12) for u, l in zip(e.peak_torque, limits))
    assert e.scale < 1.0  # these limits bind at 0.15 rad
    assert plan.not_identifiable == [] and np.isfinite(plan.condition)
    assert np.all(plan.std_error < 0.05 * plan.nominal), plan.std_error / plan.nominal


def test_multisine_limits_are_kept_or_named():
    e = flexrobot.multisine_excitation(amplitude=0.3, torque_limits=[2500.0, 1200.0], velocity_limits=[0.8, 0.8])
    assert e.scale < 1.0 and max(e.peak_velocity) <= 0.8 + 1e-12
    assert np.abs(e.qd).max() <= 0.8 + 1e-12
    with pytest.raises(flexrobot.ParameterError, match="joint 1"):
        flexrobot.multisine_excitation(amplitude=0.3, center=[0.0, -1.0], position_limits=[(-0.2, 0.2), (-3, 3)])
    with pytest.raises(flexrobot.ShapeError):
        flexrobot.multisine_excitation(amplitude=[0.1, 0.1, 0.1])
    with pytest.raises(flexrobot.ParameterError, match="more than the 10000000 a signal may have"):
        flexrobot.multisine_excitation(periods=10**9)


def test_six2_excitation_drives_the_wrist_at_the_urdf_rate_limit_and_no_joint_beyond_it():
    # the report's six2 log: the wrist's k3 needs its rate, the URDF says how much is allowed
    import xml.etree.ElementTree as ET
    from pathlib import Path

    from flexrobot import reproduce_identification as ri

    urdf = ET.parse(Path(__file__).parents[2] / "crates/flexrobot/robots/six_axis.urdf")
    joints = {j.get("name"): j for j in urdf.getroot().iter("joint")}
    limits = [float(joints[f"joint_a{i}"].find("limit").get("velocity")) for i in range(1, 7)]
    assert list(ri.SIX_AXIS_VELOCITY_LIMITS) == limits
    e = flexrobot.multisine_excitation(flexrobot.Robot.six_axis(), **ri.SIX_EXCITATIONS["six2"])
    peak = np.abs(e.qd).max(axis=0)
    # the amplitudes as asked (no joint scaled down), and the wrist then within 5 % of its limit
    assert e.scale == 1.0 and np.all(peak <= np.asarray(limits)), peak
    assert peak[5] > 0.95 * limits[5], peak
    assert len(e) == 42001  # 4 periods of 5 s between two 0.5 s ramps


def test_a_gyro_bias_is_identified_and_a_robot_without_a_gyro_refuses_one():
    # the planar robot with a tool gyro whose three axes are biased: each bias comes back
    # within three standard errors from a short log
    nominal = flexrobot.Robot.nominal().with_gyro({})
    bias = [2e-3, -1e-3, 1.5e-3]
    truth = nominal.with_gyro({"bias": bias})
    data = flexrobot.simulate(flexrobot.Scenario.custom("gyro bias", nominal, truth), seed=4).slice(0, 2000)
    r = flexrobot.identify(data, ["gyro_bias"], robot=nominal, budget=60)
    for name, est, sd, t in zip(r.names, r.estimate, r.std_error, bias):
        assert abs(est - t) <= 3 * sd and sd < 2e-4, f"{name}: {est:.3g} ± {sd:.2g}, true {t}"
    with pytest.raises(flexrobot.ParameterError, match="no gyro"):
        flexrobot.identify(flexrobot.simulate("sim1").slice(0, 100), ["gyro_bias"], robot=flexrobot.Robot.nominal())


def test_the_six_axis_imu_biases_are_calibrated_from_a_multisine_log():
    # the six-axis default with six3's biases (MODEL6.md): the accelerometer's
    # (0.08, -0.05, 0.03) m/s² and the gyro's (2e-3, -1e-3, 1.5e-3) rad/s, from a 3.5 s
    # multisine of all six joints (f0 = 0.4 Hz, highest line 7.2 Hz, below the flexible
    # modes): each comes back within three of its standard errors, and the tool error falls
    six = flexrobot.Robot.six_axis()
    acc_bias, gyro_bias = [0.08, -0.05, 0.03], [2e-3, -1e-3, 1.5e-3]
    truth = six.with_accelerometer({"bias": acc_bias}).with_gyro({"bias": gyro_bias})
    excitation = flexrobot.multisine_excitation(six, amplitude=0.15, base_frequency=0.4, seed=3)
    data = flexrobot.simulate(flexrobot.Scenario.custom("six-axis IMU biases", six, truth), excitation, seed=9)
    r = flexrobot.identify(data, ["acc_bias", "gyro_bias"], robot=six, budget=60)
    assert r.not_identifiable == []
    for name, est, sd, t in zip(r.names, r.estimate, r.std_error, acc_bias + gyro_bias):
        assert abs(est - t) <= 3 * sd and sd < 0.05 * abs(t), f"{name}: {est:.4g} ± {sd:.2g}, true {t}"
    # RK4 at Ts is fine for this slow a log: twice the sub-steps would move nothing
    assert r.discretisation_biased == [] and np.all(np.abs(r.discretisation_shift) < 0.5), r.discretisation_shift
    before = flexrobot.Filter(six, scheme="rk4", noise="torque").run(data).tool_error(data).mean()
    after = flexrobot.Filter(r.robot, scheme="rk4", noise="torque").run(data).tool_error(data).mean()
    assert after < 0.8 * before, f"mean tool error {before * 1e3:.4f} -> {after * 1e3:.4f} mm"


def test_a_discretisation_bias_is_measured_and_named_not_presented_as_fine():
    # the same biases from a fast multisine (f0 = 1 Hz: lines up to 18 Hz, past the
    # lowest elastic mode at 12 Hz): with RK4 at Ts the maximum of the likelihood lies
    # tens of standard errors from the truth. The check (one Gauss–Newton step of the
    # likelihood with twice the sub-steps) names those estimates and predicts their
    # errors: the shift points back at the truth, to within half its size
    six = flexrobot.Robot.six_axis()
    acc_bias, gyro_bias = [0.08, -0.05, 0.03], [2e-3, -1e-3, 1.5e-3]
    truth = six.with_accelerometer({"bias": acc_bias}).with_gyro({"bias": gyro_bias})
    fast = flexrobot.multisine_excitation(six, amplitude=0.1, base_frequency=1.0, ramp=0.25, seed=3)
    data = flexrobot.simulate(flexrobot.Scenario.custom("fast IMU biases", six, truth), fast, seed=9)
    r = flexrobot.identify(data, ["acc_bias", "gyro_bias"], robot=six, budget=60)
    error = (r.estimate - np.array(acc_bias + gyro_bias)) / r.std_error
    far = [n for n, e in zip(r.names, error) if abs(e) > 3]
    assert far and set(far) <= set(r.discretisation_biased), (far, r.discretisation_biased)
    for name, e, s in zip(r.names, error, r.discretisation_shift):
        if abs(e) > 3:
            assert abs(e + s) <= 0.5 * abs(e), f"{name}: {e:+.1f}σ off, the check says it moves {s:+.1f}σ"
    assert "discretisation moves it" in r.table()


@pytest.mark.parametrize("seed", [0, 1])
def test_robust_standard_errors_equal_the_fisher_ones_unless_the_noise_model_is_wrong(seed):
    # fv 20 % up on both joints, identified from 1.5 s of sim1's path. With the noise the
    # filter assumes, the scores are white and the sandwich F⁻¹JF⁻¹ equals F⁻¹ (the
    # information equality): the two standard errors agree within 25 %. With three times
    # the accelerometer and motor-torque noise in the truth, F⁻¹ is too optimistic: the
    # sandwich is over 1.3 times larger, and the errors lie within three of it
    nominal = flexrobot.Robot.nominal()
    truth = nominal.with_joints([{"viscous_friction": 180.0}, {"viscous_friction": 96.0}])
    for noise, ratio in [(None, (0.8, 1.25)), ({"accelerometer": 0.15, "motor_torque": 15.0}, (1.3, 4.0))]:
        sc = flexrobot.Scenario.custom("fv up", nominal, truth, noise=noise)
        data = flexrobot.simulate(sc, seed=seed).slice(0, 3000)
        r = flexrobot.identify(data, ["fv"], robot=nominal, budget=40, check_discretisation=False)
        assert r.robust_std_error is not None
        q = r.robust_std_error / r.std_error
        assert np.all((ratio[0] < q) & (q < ratio[1])), f"noise {noise}: sandwich / Fisher {q}"
        error = r.estimate - np.array([180.0, 96.0])
        assert np.all(np.abs(error) <= 3 * r.robust_std_error), f"noise {noise}: {error} vs {r.robust_std_error}"


def test_noise_levels_are_estimated_in_the_same_likelihood_after_the_parameters():
    # the truth's accelerometer and motor-torque noise twice the robot description's,
    # its friction 20 % up: fv first, then the noise factors come back near 2 (and the
    # encoders' near 1) within three standard errors
    nominal = flexrobot.Robot.nominal()
    truth = nominal.with_joints([{"viscous_friction": 180.0}, {"viscous_friction": 96.0}])
    sc = flexrobot.Scenario.custom("noisier", nominal, truth, noise={"accelerometer": 0.1, "motor_torque": 10.0})
    data = flexrobot.simulate(sc, seed=6).slice(0, 3000)
    r = flexrobot.identify(data, ["fv"], robot=nominal, budget=80, noise=["accelerometer", "motor_torque", "encoder"])
    assert abs(r.estimate[0] / 180.0 - 1) < 0.05 and abs(r.estimate[1] / 96.0 - 1) < 0.05, r.estimate
    n = r.noise
    assert n is not None and n["names"] == ["accelerometer", "motor_torque", "encoder"]
    for name, s, sd, true in zip(n["names"], n["scale"], n["std_error"], [2.0, 2.0, 1.0]):
        assert abs(s - true) <= 3 * sd and abs(s / true - 1) < 0.15, f"{name}: {s:.3f} ± {sd:.2g}, true {true}"
    assert n["log_likelihood"] >= r.log_likelihood
    # the covariances to filter with: the description's accelerometer σ (0.05) times its factor
    np.testing.assert_allclose(np.diag(n["R"])[2:], (0.05 * n["scale"][0]) ** 2, rtol=1e-12)
    with pytest.raises(flexrobot.ParameterError, match="noise group"):
        flexrobot.identify(data.slice(0, 50), ["fv"], robot=nominal, noise=["thermal"])
    # a group the robot has no rows for is refused before the search, by name
    with pytest.raises(flexrobot.ParameterError, match="gyro: the robot has no such rows"):
        flexrobot.identify(data, ["fv"], robot=nominal, noise="gyro", budget=400)
