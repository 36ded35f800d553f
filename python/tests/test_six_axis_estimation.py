"""The filters run on the six-axis robot with its IMU, and are consistent there.

The six-axis default held at the centre of MODEL6.md's path by its holding torque, with
MODEL6.md-sized torque disturbances and sensor noise drawn from the filter's own
covariances (so the filter's model is exact): the EKF and UKF on the 24 states with 12
measurements (encoders, accelerometer, gyro) and without the gyro (9 measurements) must
be consistent — the mean NEES near the state dimension 24 — and locate the tool to
micrometres.
"""

from __future__ import annotations

import numpy as np
import pytest

import flexrobot

QA_CENTRE = np.array([0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0])
TS, M, BURN_IN = 5e-4, 600, 100


@pytest.fixture(scope="module")
def held():
    """A log of the six-axis robot held at the path's centre, truth from RK4 at Ts/10."""
    robot = flexrobot.Robot.six_axis()
    x, u = robot.static_equilibrium(QA_CENTRE)
    qv, _, r = flexrobot.default_noise(robot, TS)
    truth = flexrobot.DiscreteModel(robot, "rk4", TS, 10)
    rng = np.random.default_rng(7)
    nz = robot.n_measurement
    xs, zs = np.zeros((M, 24)), np.zeros((M, nz))
    for k in range(M):
        xs[k] = x
        zs[k] = robot.measurement(x, u) + np.sqrt(np.diag(r)) * rng.standard_normal(nz)
        x = truth.step(x, u, np.sqrt(np.diag(qv)) * rng.standard_normal(12))
    p = robot.tool_position(xs[:, :6])
    data = flexrobot.DataSet(t=np.arange(M) * TS, u=np.tile(u, (M, 1)), z=zs, ts=TS, x_true=xs, p_true=p)
    return robot, data


@pytest.mark.parametrize("kind", ["ekf", "ukf"])
@pytest.mark.parametrize("gyro", [True, False], ids=["imu", "accelerometer-only"])
def test_six_axis_filter_is_consistent_and_locates_the_tool(held, kind, gyro):
    robot, data = held
    if not gyro:
        robot = robot.with_gyro(None)
        data = flexrobot.DataSet(t=data.t, u=data.u, z=data.z[:, :9], ts=TS, x_true=data.x_true, p_true=data.p_true)
    assert robot.n_measurement == (12 if gyro else 9)
    est = flexrobot.Filter(robot, kind=kind, scheme="rk4", noise="torque").run(data)
    nees = est.nees[BURN_IN:].mean()
    # 500 correlated samples of a χ²(24): the mean is 24, well inside 16–32 when consistent
    assert 16.0 < nees < 32.0, f"mean NEES {nees:.2f} for 24 states"
    err_mm = 1e3 * np.linalg.norm(est.tool - data.p_true, axis=1)[BURN_IN:]
    assert err_mm.max() < 0.05, f"tool error up to {err_mm.max():.4f} mm"


@pytest.mark.parametrize("noise", ["additive", "torque"])
def test_six_axis_ukf_on_two_threads_gives_the_one_thread_estimates(held, noise):
    # the sigma points split over the Rust pool's threads; each is computed as alone
    robot, data = held
    short = flexrobot.DataSet(t=data.t[:80], u=data.u[:80], z=data.z[:80], ts=TS)
    f = flexrobot.Filter(robot, kind="ukf", scheme="rk4", noise=noise)
    split, alone = f.run(short, parallel=True), f.run(short, parallel=False)
    np.testing.assert_array_equal(split.x, alone.x)
    np.testing.assert_array_equal(split.p_diag, alone.p_diag)
    np.testing.assert_array_equal(split.tool, alone.tool)


def test_six1_is_simulated_along_the_3d_path_and_tracked_to_micrometres(six1_seed1):
    ds = six1_seed1
    assert ds.z.shape == (8690, 12) and ds.p_true.shape == (8690, 3)
    # the tool follows MODEL6.md's path (0.4 × 0.3 m in a plane tilted 30°) to within
    # its deflection of a few mm
    assert np.linalg.norm(ds.p_true - ds.p_ref, axis=1).max() < 5e-3
    part = ds.slice(0, 3000)
    est = flexrobot.Filter(flexrobot.Robot.six_axis(), scheme="rk4", noise="torque").run(part)
    err_mm = 1e3 * np.linalg.norm(est.tool - part.p_true, axis=1)
    assert err_mm.max() < 0.05, f"EKF-RK4 B(x) tool error up to {err_mm.max():.4f} mm"
    assert 16.0 < np.nanmean(est.nees[BURN_IN:]) < 32.0
    # the gyro measures the tool's rotation rate directly: without it the orientation
    # is only inferred through the joint model, and its error is several times larger
    robot = flexrobot.Robot.six_axis()
    ori = robot.pose_error(est.x[:, :6], part.x_true[:, :6])[:, 1]
    acc_only = flexrobot.DataSet(t=part.t, u=part.u, z=part.z[:, :9], ts=part.ts, x_true=part.x_true, p_true=part.p_true)
    est_acc = flexrobot.Filter(robot.with_gyro(None), scheme="rk4", noise="torque").run(acc_only)
    ori_acc = robot.pose_error(est_acc.x[:, :6], part.x_true[:, :6])[:, 1]
    assert ori.mean() < 0.5 * ori_acc.mean(), f"orientation error {ori.mean():.2e} with the gyro, {ori_acc.mean():.2e} rad without"


def test_tool_pose_covariance_maps_the_arm_covariance_through_the_pose_derivative():
    """J P Jᵀ with J from central differences of the tool pose alone (position, and the
    rotation vector of R(q + h e_j) R(q − h e_j)ᵀ), batched and single."""
    robot = flexrobot.Robot.six_axis()
    rng = np.random.default_rng(5)
    n = robot.n_joints
    qa = np.array([0.1, -1.2, 1.4, 0.2, 1.3, -0.3]) + rng.uniform(-0.2, 0.2, (3, n))
    a = rng.normal(size=(3, 4 * n, 4 * n))
    p = np.einsum("mij,mkj->mik", a, a) * 1e-6  # symmetric PSD, 24 × 24 each
    cov = robot.tool_pose_covariance(qa, p)
    assert cov.shape == (3, 6, 6)
    h = 1e-6
    for m in range(3):
        jac = np.empty((6, n))
        for j in range(n):
            dq = np.zeros(n)
            dq[j] = h
            (rp, pp), (rm, pm) = robot.tool_pose(qa[m] + dq), robot.tool_pose(qa[m] - dq)
            w = rp @ rm.T  # ≈ I + [2h ω]×
            jac[:3, j] = (pp - pm) / (2 * h)
            jac[3:, j] = np.array([w[2, 1] - w[1, 2], w[0, 2] - w[2, 0], w[1, 0] - w[0, 1]]) / (4 * h)
        expect = jac @ p[m, :n, :n] @ jac.T
        assert np.allclose(cov[m], expect, rtol=1e-6, atol=1e-9 * np.abs(expect).max())
    assert np.allclose(robot.tool_pose_covariance(qa[0], p[0]), cov[0])
    with pytest.raises(flexrobot.ShapeError, match="must be"):
        robot.tool_pose_covariance(qa, p[:, :3, :3])
