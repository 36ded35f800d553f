"""The estimators on simulated data: consistency, the bound, the smoother, bias states."""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot


@pytest.fixture(scope="module")
def sim1():
    return flexrobot.simulate("sim1", seed=1)


def test_ekf_with_the_true_noise_model_is_consistent():
    # Monte Carlo over seeds: at each sample the average NEES (NIS) over R runs times R is
    # χ²(nR) for a consistent filter; ≥ 90 % of the samples must fall in the 95 % interval
    # (95 % expected; the samples are not independent in time, so not more is asked)
    runs, nees, nis = 12, [], []
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    for seed in range(runs):
        d = flexrobot.simulate("sim1", seed=100 + seed)
        e = f.run(d)
        nees.append(e.nees)
        nis.append(e.nis)
    nees, nis = np.mean(nees, axis=0)[200:], np.mean(nis, axis=0)[200:]  # after the prior's transient
    for name, series, dof in [("NEES", nees, 8), ("NIS", nis, 4)]:
        lo, hi = flexrobot.chi2_interval(dof, runs)
        inside = np.mean((series > lo) & (series < hi))
        assert inside > 0.90, f"{name}: only {inside:.1%} of samples inside [{lo:.2f}, {hi:.2f}]"
        assert abs(series.mean() / dof - 1) < 0.1, f"{name} mean {series.mean():.2f} for {dof} dof"


def test_euler_ekf_is_not_consistent_and_rk4_is_better(sim1):
    # the paper's open problem: Euler's discretisation error is an unmodelled error
    eu = flexrobot.Filter(kind="ekf", scheme="euler", noise="torque").run(sim1)
    rk = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(sim1)
    assert eu.nees.mean() > 10 * rk.nees.mean()
    assert rk.tool_error(sim1).mean() < eu.tool_error(sim1).mean()


def test_error_is_near_the_cramer_rao_bound(sim1):
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    e = f.run(sim1)
    crb = f.crb(sim1)
    m = len(sim1)
    assert crb.p_diag.shape == (m, 8) and crb.tool_cov.shape == (m, 2, 2) and crb.tool_rms.shape == (m,)
    np.testing.assert_allclose(crb.tool_rms**2, np.trace(crb.tool_cov, axis1=1, axis2=2), rtol=1e-12)
    bound = crb.tool_rms
    rms = np.sqrt(np.mean(e.tool_error(sim1) ** 2))
    floor = np.sqrt(np.mean(bound**2))
    assert floor <= rms * 1.05, "the bound lies below what the filter reaches (up to sampling)"
    assert rms < 1.5 * floor, f"filter RMS {rms * 1e6:.2f} µm vs bound {floor * 1e6:.2f} µm"


def test_smoother_beats_the_filter(sim1):
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    e = f.run(sim1)
    s = f.smooth(sim1)
    assert isinstance(s, flexrobot.Smoothed)
    assert s.x.shape == s.p_diag.shape == (len(sim1), 8) and s.tool.shape == (len(sim1), 2)
    with pytest.raises(AttributeError):
        s.tool = e.tool  # a result, not a workspace
    err_s = s.tool_error(sim1)
    assert err_s.mean() < 0.9 * e.tool_error(sim1).mean()
    assert np.all(s.p_diag[:-1, :4].sum(axis=1) <= e.p_diag[:-1, :4].sum(axis=1) + 1e-18)


def test_ukf_matches_the_ekf_on_sim1(sim1):
    ek = flexrobot.Filter(kind="ekf", scheme="rk4", noise="additive").run(sim1)
    uk = flexrobot.Filter(kind="ukf", scheme="rk4", noise="additive").run(sim1)
    aug = flexrobot.Filter(kind="ukf", scheme="rk4", noise="torque").run(sim1)
    for e in (uk, aug):
        assert abs(e.tool_error(sim1).mean() / ek.tool_error(sim1).mean() - 1) < 0.2


def test_bias_states_recover_a_pure_accelerometer_bias():
    nominal = flexrobot.Robot.nominal()
    truth = nominal.with_accelerometer({"bias": [0.08, 0.0, -0.05]})
    scenario = flexrobot.Scenario.custom("bias", nominal, truth, differences="bias (0.08, −0.05)")
    d = flexrobot.simulate(scenario, seed=5)
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque", bias=True)
    e = f.run(d)
    b, sd = e.x[-1, 8:], np.sqrt(e.p_diag[-1, 8:])
    assert np.all(np.abs(b - [0.08, -0.05]) < 3 * sd), f"bias {b} ± {sd}"
    plain = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(d)
    assert e.tool_error(d).mean() < plain.tool_error(d).mean()


def test_bias_states_absorb_sim3s_offset():
    # in sim3 the 0.5° mounting rotation projects gravity onto the sensor's x axis
    # (−g sin 0.5° = −0.086 m/s²), so the constant offset the bias state sees at rest is
    # 0.08 − 0.086 on x: check the estimate against that effective offset at rest
    d = flexrobot.simulate("sim3", seed=2)
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque", bias=True)
    e = f.run(d)
    nominal = flexrobot.Robot.nominal()
    effective = (d.a_true - nominal.measurement(d.x_true, d.u)[:, 2:])[-200:].mean(axis=0)
    assert abs(e.x[-1, 8] - effective[0]) < 3 * np.sqrt(e.p_diag[-1, 8])
    assert abs(effective[0] - (0.08 - 9.81 * np.sin(np.radians(0.5)))) < 0.01


def test_missing_measurements_are_tolerated(sim1):
    z = sim1.z.copy()
    z[::2, 2:] = np.nan  # accelerometer at 1 kHz, encoders at 2 kHz
    d = flexrobot.DataSet(t=sim1.t, u=sim1.u, z=z, ts=sim1.ts, x_true=sim1.x_true, p_true=sim1.p_true)
    e = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(d)
    assert np.all(np.isfinite(e.x))
    assert np.all(e.n_active[::2] == 2) and np.all(e.n_active[1::2] == 4)
    assert np.all(np.isnan(e.innovation[::2, 2:]))
    assert e.tool_error(d).mean() < 3 * flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque").run(sim1).tool_error(sim1).mean()


def test_online_step_equals_the_batch(sim1):
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    x0, p0 = f.prior(sim1)
    batch = f.run(sim1.slice(0, 50))
    f.reset(x0, p0)
    for k in range(50):
        x, nis = f.step(sim1.z[k], sim1.u[k])
        np.testing.assert_array_equal(x, batch.x[k])
        assert nis == batch.nis[k]
    # the same 50 samples as blocks of 20, 20 and 10 in one call each
    f.reset(x0, p0)
    xs, nis = zip(*(f.step_batch(sim1.z[a:b], sim1.u[a:b]) for a, b in [(0, 20), (20, 40), (40, 50)]))
    np.testing.assert_array_equal(np.vstack(xs), batch.x)
    np.testing.assert_array_equal(np.concatenate(nis), batch.nis)


def test_a_bad_block_of_online_samples_is_refused_whole(sim1):
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    x0, p0 = f.prior(sim1)
    with pytest.raises(flexrobot.FlexrobotError, match="reset"):
        f.step_batch(sim1.z[:5], sim1.u[:5])
    f.reset(x0, p0)
    u = sim1.u[:30].copy()
    u[12, 0] = np.inf
    with pytest.raises(flexrobot.NonFiniteError, match="row 12"):
        f.step_batch(sim1.z[:30], u)
    with pytest.raises(flexrobot.ShapeError, match="z has 29 rows but u has 30"):
        f.step_batch(sim1.z[:29], sim1.u[:30])
    with pytest.raises(flexrobot.ShapeError):
        f.step_batch(sim1.z[0], sim1.u[0])
    # nothing was stepped: the first sample is still sample 0
    x, _ = f.step(sim1.z[0], sim1.u[0])
    np.testing.assert_array_equal(x, f.run(sim1.slice(0, 1)).x[0])


def test_bad_filter_inputs_raise_named_errors(sim1):
    f = flexrobot.Filter(kind="ekf", scheme="rk4", noise="torque")
    with pytest.raises(flexrobot.ShapeError, match="u has shape"):
        f._f.run(sim1.u[:, :1], sim1.z, *f.prior(sim1), None, False)
    with pytest.raises(flexrobot.ShapeError, match="z has 10 rows but u has"):
        f._f.run(sim1.u, sim1.z[:10], *f.prior(sim1), None, False)
    u = sim1.u.copy()
    u[7, 1] = np.nan
    with pytest.raises(flexrobot.NonFiniteError, match="u is not finite at row 7, column 1"):
        f._f.run(u, sim1.z, *f.prior(sim1), None, False)
    with pytest.raises(flexrobot.ParameterError, match="Qv is not positive semi-definite"):
        flexrobot.Filter(noise="torque", Qv=-np.eye(4))
    with pytest.raises(flexrobot.ParameterError, match="R is not positive definite"):
        flexrobot.Filter(R=np.zeros((4, 4)))
    with pytest.raises(flexrobot.ParameterError, match="Q is not symmetric"):
        flexrobot.Filter(Q=np.triu(np.ones((8, 8))))
    with pytest.raises(flexrobot.ParameterError, match="P0 is not positive semi-definite"):
        f.run(sim1, P0=-np.eye(8))
    with pytest.raises(flexrobot.ShapeError, match="Q has shape"):
        flexrobot.Filter(Q=np.eye(7))
    with pytest.raises(flexrobot.ParameterError, match="kind"):
        flexrobot.Filter(kind="pf")
    with pytest.raises(flexrobot.ParameterError, match="sampled at"):
        flexrobot.Filter(ts=1e-3).run(sim1)
    with pytest.raises(flexrobot.FlexrobotError, match="reset"):
        flexrobot.Filter().step(sim1.z[0], sim1.u[0])


def test_divergence_is_reported_with_its_sample(sim1):
    # a wildly wrong prior with a tiny covariance: the filter blows up and says where
    f = flexrobot.Filter(kind="ekf", scheme="euler", ts=2e-3, noise="additive")
    z = sim1.z.copy()
    z[100:, 2:] = 1e6
    with pytest.raises(flexrobot.DivergenceError, match="sample"):
        f.run(flexrobot.DataSet(t=4 * sim1.t, u=sim1.u, z=z, ts=2e-3))


FAULT = slice(1000, 1200)  # an encoder (joint 1) reads 0.05 rad off for 0.1 s


def _faulty(sim1):
    z = sim1.z.copy()
    z[FAULT, 0] += 0.05
    return z


def _online(f, sim1, z):
    f.reset(*f.prior(sim1))
    return np.array([f.step(z[k], sim1.u[k])[0] for k in range(len(sim1.t))])


def test_a_sensor_fault_is_a_divergence_at_the_sample_that_completes_the_inconsistent_run(sim1):
    # from sample 1000 every update is inconsistent (NIS per row far above 10⁴): the
    # default monitor's 100th such sample is 1099, online and in a batch run alike
    z = _faulty(sim1)
    with pytest.raises(flexrobot.DivergenceError, match=r"sample 1099: the innovations have been inconsistent .* for 100 samples"):
        _online(flexrobot.Filter(scheme="rk4", noise="torque"), sim1, z)
    faulty = flexrobot.DataSet(t=sim1.t, u=sim1.u, z=z, ts=sim1.ts)
    with pytest.raises(flexrobot.DivergenceError, match="sample 1099"):
        flexrobot.Filter(scheme="rk4", noise="torque").run(faulty, divergence=(1e4, 100))
    # a quicker monitor reports sooner; a batch run without one (its default) goes on
    with pytest.raises(flexrobot.DivergenceError, match="sample 1049: .* for 50 samples"):
        _online(flexrobot.Filter(scheme="rk4", noise="torque", divergence=(1e4, 50)), sim1, z)
    flexrobot.Filter(scheme="rk4", noise="torque").run(faulty)


@pytest.mark.parametrize("policy", ["inflate", "reinitialize"])
def test_a_recovery_policy_rides_out_a_transient_sensor_fault(sim1, policy):
    f = flexrobot.Filter(scheme="rk4", noise="torque", on_divergence=policy)
    x = _online(f, sim1, _faulty(sim1))
    # recovered when the fault was detected and again when it ended, then back to sim1's accuracy
    assert f.recoveries == [1099, 1299]
    err = np.linalg.norm(f.robot.tool_position(x[:, :2]) - sim1.p_true, axis=1)
    assert np.all(np.isfinite(x))
    assert err[-1000:].mean() < 2 * err[:1000].mean() < 0.005e-3
    f.reset(*f.prior(sim1))
    assert f.recoveries == []


def test_priors_beyond_physical_limits_and_bad_divergence_settings_are_refused(sim1):
    f = flexrobot.Filter(scheme="rk4", noise="torque")
    x0, p0 = f.prior(sim1)
    far = x0.copy()
    far[0] = 1e6
    with pytest.raises(flexrobot.ParameterError, match=r"x0: qa of joint 1 \(entry 0\) is 1e6, beyond the physical limit ±1e3"):
        f.reset(far, p0)
    wide = p0.copy()
    wide[5, 5] = 1e300
    with pytest.raises(flexrobot.ParameterError, match=r"standard deviation of P0: q̇a of joint 2 .* beyond the physical limit ±1e4"):
        f.run(sim1, x0, wide)
    for kwargs, message in [
        (dict(on_divergence="ignore"), "on_divergence"),
        (dict(on_divergence="inflate", inflation=0.5), "inflation factor"),
        (dict(divergence=(0.5, 10)), "nis_per_row"),
        (dict(divergence=(1e4, 0)), "divergence samples"),
    ]:
        with pytest.raises(flexrobot.ParameterError, match=message):
            flexrobot.Filter(**kwargs)


def test_mismatched_or_empty_inputs_raise_named_errors(sim1):
    with pytest.raises(flexrobot.ParameterError, match="Qv .* is for noise='torque'"):
        flexrobot.Filter(noise="additive", Qv=np.eye(4))
    with pytest.raises(flexrobot.ParameterError, match="Q .* is for noise='additive'"):
        flexrobot.Filter(noise="torque", Q=np.eye(8))
    with pytest.raises(flexrobot.DataError, match="empty"):
        flexrobot.Filter().run(sim1.slice(0, 0))
    with pytest.raises(flexrobot.ParameterError, match="needs kind='ekf'"):
        flexrobot.Filter(kind="ukf").smooth(sim1)
    with pytest.raises(flexrobot.ParameterError, match="needs kind='ekf'"):
        flexrobot.Filter(kind="ukf").crb(sim1)
    with pytest.raises(flexrobot.ParameterError, match="augmented UKF"):
        flexrobot.Filter(kind="ukf", noise="torque", bias=True, bias_walk=0.0)
    f = flexrobot.Filter()
    f.reset(*f.prior(sim1))
    with pytest.raises(flexrobot.ShapeError, match=r"z has shape \(2, 2\)"):
        f.step(sim1.z[0].reshape(2, 2), sim1.u[0])
    # a missing encoder in the first sample: the prior comes from the next full one
    z = sim1.z.copy()
    z[0, 0] = np.nan
    d = flexrobot.DataSet(t=sim1.t, u=sim1.u, z=z, ts=sim1.ts)
    assert np.all(np.isfinite(flexrobot.Filter().run(d).x))


def test_low_level_helpers_check_their_inputs():
    with pytest.raises(flexrobot.ShapeError):
        flexrobot._core.steady_state_gain(1.0, np.eye(2), np.eye(2), np.eye(2))
    with pytest.raises(flexrobot.DataError, match="lo"):
        flexrobot._core.box_qp(np.eye(2), [1.0, 2.0], [0.0], [1.0, 1.0])
    with pytest.raises(flexrobot.ParameterError, match="bound 0"):
        flexrobot._core.box_qp(np.eye(2), [1.0, 2.0], [2.0, 0.0], [1.0, 1.0])
    with pytest.raises(flexrobot.NonFiniteError):
        flexrobot._core.box_qp(np.eye(2), [np.nan, 2.0], [0.0, 0.0], [1.0, 1.0])
    assert flexrobot._core.box_qp(np.eye(2), [-1.0, 1.0], [0.0, 0.0], [0.5, 0.5]) == pytest.approx([0.5, 0.0], abs=1e-6)
