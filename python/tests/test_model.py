"""The Python surface of the model checked against mathematics and physics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import assert_columns_close, fd_jacobian, random_states, state_steps

import flexrobot


def test_dynamics_jacobians_equal_central_differences(robot, rng):
    x, u = random_states(robot, rng, 20)
    w = rng.uniform(-10, 10, size=(20, robot.n_disturbance))
    xdot, fx, fw = robot.dynamics_jacobians(x, u, w)
    assert xdot.shape == (20, 8) and fx.shape == (20, 8, 8) and fw.shape == (20, 8, 4)
    for k in range(20):
        fd = fd_jacobian(lambda xs: robot.dynamics(xs, np.tile(u[k], (len(xs), 1)), np.tile(w[k], (len(xs), 1))), x[k], state_steps(2))
        assert_columns_close(fx[k], fd, 1e-6, "df/dx")
        fd_w = fd_jacobian(lambda ws: robot.dynamics(np.tile(x[k], (len(ws), 1)), np.tile(u[k], (len(ws), 1)), ws), w[k], np.full(4, 1e-3))
        assert_columns_close(fw[k], fd_w, 1e-6, "df/dw")


def test_measurement_jacobian_equals_central_differences(robot, rng):
    x, u = random_states(robot, rng, 20)
    z, hx = robot.measurement_jacobian(x, u)
    np.testing.assert_array_equal(z, robot.measurement(x, u))
    for k in range(20):
        fd = fd_jacobian(lambda xs: robot.measurement(xs, np.tile(u[k], (len(xs), 1))), x[k], state_steps(2))
        assert_columns_close(hx[k], fd, 1e-6, "dh/dx")


def test_tool_position_is_model_md_formula(robot, rng):
    qa = rng.uniform(-2, 2, size=(50, 2))
    p = robot.tool_position(qa)
    x = 1.10 * np.sin(qa[:, 0]) + 1.40 * np.cos(qa.sum(axis=1))
    z = 1.10 * np.cos(qa[:, 0]) - 1.40 * np.sin(qa.sum(axis=1))
    np.testing.assert_allclose(p, np.stack([x, z], axis=1), atol=1e-14)
    j = robot.tool_jacobian(qa)
    for k in range(5):
        fd = fd_jacobian(robot.tool_position, qa[k], np.full(2, 1e-6))
        np.testing.assert_allclose(j[k], fd, atol=1e-8)


def test_static_equilibrium_is_at_rest_and_deflection_solves_the_cubic(robot, rng):
    qa = rng.uniform(-1.5, 1.5, size=(30, 2))
    x, u = robot.static_equilibrium(qa)
    assert np.abs(robot.dynamics(x, u)).max() < 1e-9
    g = robot.gravity_torque(qa)
    delta = x[:, :2] - x[:, 2:4]
    for i, j in enumerate(robot.params()["joints"]):
        residual = j["k1"] * delta[:, i] + j["k3"] * delta[:, i] ** 3 + g[:, i]
        assert np.abs(residual).max() < 1e-9 * np.abs(g).max()
    np.testing.assert_allclose(u, g, rtol=1e-12)


def test_mass_matrix_is_spd_and_mdot_minus_2c_is_skew(robot, rng):
    qa = rng.uniform(-3, 3, size=(40, 2))
    qd = rng.uniform(-2, 2, size=(40, 2))
    m = robot.mass_matrix(qa)
    np.testing.assert_array_equal(m, np.swapaxes(m, 1, 2))
    assert np.linalg.eigvalsh(m).min() > 0
    e = 1e-6
    mdot = (robot.mass_matrix(qa + e * qd) - robot.mass_matrix(qa - e * qd)) / (2 * e)
    n = mdot - 2 * robot.coriolis_matrix(qa, qd)
    assert np.abs(n + np.swapaxes(n, 1, 2)).max() < 1e-6


def test_energy_is_conserved_without_dissipation_and_decreases_with_it(robot):
    lossless = robot.with_joints([{"damping": 0.0, "viscous_friction": 0.0, "coulomb_friction": 0.0}] * 2)
    x0, _ = lossless.static_equilibrium([0.3, -0.2])
    x0 = x0.copy()
    x0[2:4] += 2e-3  # pluck the gears: the flexible modes ring
    x0[4:6] = [0.5, -0.4]
    for model, conserved in [(lossless, True), (robot, False)]:
        fine = flexrobot.DiscreteModel(model, "rk4", ts=1e-3, substeps=100)
        x = x0.copy()
        e = [float(model.energy(x))]
        for _ in range(1000):  # 1 s
            x = fine.step(x, np.zeros(2))
            e.append(float(model.energy(x)))
        e = np.array(e)
        if conserved:
            assert np.abs(e - e[0]).max() < 1e-8 * abs(e[0]), f"energy drift {np.abs(e - e[0]).max():.3e} J"
        else:
            assert np.all(np.diff(e) < 1e-9 * abs(e[0])), "energy increased with dissipation on"
            assert e[-1] < e[0] - 1.0


def test_rk4_is_fourth_order_and_euler_first_order(robot):
    # a plucked gear rings at the flexible modes; one sample of 2 ms from there
    x0, u = robot.static_equilibrium([0.3, -0.2])
    x0 = x0.copy()
    x0[2:4] += 1e-3
    x0[4:8] = [0.8, -0.6, 0.81, -0.61]
    ts = 2e-3
    ref = flexrobot.DiscreteModel(robot, "rk4", ts=ts, substeps=4000).step(x0, u)
    for scheme, subs, lo, hi in [("rk4", (1, 2, 4), 12, 20), ("euler", (16, 32, 64), 1.7, 2.3)]:
        errs = [np.abs(flexrobot.DiscreteModel(robot, scheme, ts=ts, substeps=n).step(x0, u) - ref).max() for n in subs]
        for a, b in zip(errs, errs[1:]):
            assert lo < a / b < hi, f"{scheme}: error ratio {a / b:.2f} when h halves (errors {errs})"


def _rk4_amplification(z):
    return 1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24


def test_discrete_map_at_rest_is_the_scheme_polynomial_of_the_linearisation(robot):
    # at an equilibrium every stage sits at x*, so Φ_euler = I + hA and Φ_rk4 = R(hA):
    # their eigenvalues are 1 + hλ and R(hλ) of the continuous eigenvalues λ
    x, u = robot.static_equilibrium([0.3, -0.2])
    _, a, _ = robot.dynamics_jacobians(x, u)
    lam = np.linalg.eigvals(a)
    h = 1e-3
    for scheme, amp in [("euler", lambda z: 1 + z), ("rk4", _rk4_amplification)]:
        _, phi, _ = flexrobot.DiscreteModel(robot, scheme, ts=h).step_jacobians(x, u)
        mu = np.sort_complex(np.linalg.eigvals(phi))
        np.testing.assert_allclose(mu, np.sort_complex(amp(h * lam)), rtol=1e-9, atol=1e-12)


def test_euler_unstable_at_1ms_and_rk4_stable_on_the_flexible_modes(robot):
    # the open loop also has a slow real mode (the arm falls: gravity), unstable in any
    # scheme; the discretisation question is whether the decaying flexible modes decay
    for qa in ([0.3, -0.2], [0.0, 0.0], [0.6, 0.3]):
        modes = robot.modes(qa)
        lam = np.array([complex(m["re"], m["im"]) for m in modes])
        assert np.all(lam.real < 0)
        for h, euler_stable in [(1e-3, False), (0.25e-3, True)]:
            assert np.all(np.abs(1 + h * lam) < 1) == euler_stable, (qa, h, np.abs(1 + h * lam))
        assert np.all(np.abs(_rk4_amplification(1e-3 * lam)) < 1)
        assert np.all(np.abs(_rk4_amplification(2e-3 * lam)) < 1)


def test_discrete_jacobians_equal_central_differences(robot, rng):
    x, u = random_states(robot, rng, 5)
    for scheme, n in [("euler", 1), ("rk4", 1), ("rk4", 3)]:
        model = flexrobot.DiscreteModel(robot, scheme, ts=5e-4, substeps=n)
        _, a, b = model.step_jacobians(x, u)
        for k in range(5):
            fd = fd_jacobian(lambda xs: model.step(xs, np.tile(u[k], (len(xs), 1))), x[k], state_steps(2))
            assert_columns_close(a[k], fd, 1e-6, f"{scheme}x{n} dF/dx")
            fdw = fd_jacobian(
                lambda ws: model.step(np.tile(x[k], (len(ws), 1)), np.tile(u[k], (len(ws), 1)), ws), np.zeros(4), np.full(4, 1e-2)
            )
            assert_columns_close(b[k], fdw, 1e-6, f"{scheme}x{n} dF/dw")


def test_process_noise_is_b_qv_bt(robot, rng):
    x, u = random_states(robot, rng, 3)
    qv = np.diag([2.0**2, 2.0**2, 5.0**2, 5.0**2])
    model = flexrobot.DiscreteModel(robot, "rk4", ts=5e-4)
    q = model.process_noise(x, u, qv)
    _, _, b = model.step_jacobians(x, u)
    np.testing.assert_allclose(q, b @ qv @ np.swapaxes(b, 1, 2), rtol=1e-12, atol=1e-30)
    assert np.linalg.eigvalsh(q).min() > -1e-12 * np.abs(q).max()


def test_modes_are_two_lightly_damped_flexible_modes(robot):
    modes = robot.modes([0.3, -0.2])
    assert len(modes) == 2
    assert 13 < modes[0]["frequency_hz"] < 20 and 20 < modes[1]["frequency_hz"] < 32
    assert all(0.04 < m["damping_ratio"] < 0.12 for m in modes)


def test_batch_equals_row_by_row(robot, rng):
    x, u = random_states(robot, rng, 7)
    batch = robot.measurement(x, u)
    for k in range(7):
        np.testing.assert_array_equal(batch[k], robot.measurement(x[k], u[k]))
    # non-contiguous and integer-convertible inputs are accepted
    xf = np.asfortranarray(x)
    np.testing.assert_array_equal(robot.measurement(xf, u), batch)
    assert robot.tool_position([0, 0]).tolist() == [1.40, 1.10]


def test_urdf_robot_equals_closed_form(robot, rng):
    urdf = flexrobot.Robot.two_axis_from_urdf()
    assert urdf.kind == "chain"
    x, u = random_states(robot, rng, 20)
    w = rng.uniform(-10, 10, size=(20, 4))
    for a, b in zip(urdf.dynamics_jacobians(x, u, w), robot.dynamics_jacobians(x, u, w)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-9 * np.abs(b).max())
    for a, b in zip(urdf.measurement_jacobian(x, u), robot.measurement_jacobian(x, u)):
        np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * np.abs(b).max())
    np.testing.assert_allclose(urdf.mass_matrix(x[:, :2]), robot.mass_matrix(x[:, :2]), rtol=1e-12)


def test_parameters_round_trip_and_override(robot):
    p = robot.params()
    assert p["arm"]["l1"] == 1.10 and p["joints"][1]["gear_ratio"] == 150.0
    heavier = flexrobot.Robot.two_axis(arm={"m2": 84.0})
    assert heavier.params()["arm"]["m2"] == 84.0
    x, u = robot.static_equilibrium([0.3, -0.2])
    assert np.abs(heavier.dynamics(x, u)).max() > 1e-3, "a heavier link changes the dynamics"
    mounted = robot.with_accelerometer({"rotation": np.eye(3).tolist(), "offset": [0.01, 0, 0.005], "bias": [0.08, 0, -0.05]})
    z0, z1 = robot.measurement(x, u), mounted.measurement(x, u)
    np.testing.assert_allclose(z1[2:] - z0[2:], [0.08, -0.05], atol=1e-9)  # at rest: only the bias shows


def test_accelerometer_reads_gravity_at_rest(robot):
    qa = np.array([0.4, -0.1])
    x, u = robot.static_equilibrium(qa)
    phi = qa.sum()
    np.testing.assert_allclose(robot.measurement(x, u)[2:], [-9.81 * math.sin(phi), 9.81 * math.cos(phi)], atol=1e-9)
