"""The rigid arm, the tool pose and the IMU agree with Pinocchio, an independent library.

On the six-axis default and on two robots the project did not write (the UR5 and the
seven-axis Franka Panda of ``example-robot-data``), at random states:

- the mass matrix (``crba``), gravity (``computeGeneralizedGravity``) and inverse
  dynamics (``rnea``);
- the arm acceleration of the flexible model: Pinocchio's forward dynamics (``aba``)
  driven by the gear torque ``-A(x)`` that the joint model applies to the arm;
- the arm rows of the exact ∂f/∂x and ∂f/∂w against Pinocchio's analytic forward
  dynamics derivatives (``computeABADerivatives``);
- the tool pose (``framesForwardKinematics``) and the full 6 x N tool Jacobian
  (``computeFrameJacobian``, ``LOCAL_WORLD_ALIGNED``);
- the accelerometer, from Pinocchio's classical frame acceleration minus gravity in tool
  axes, and the gyro, from the frame's angular velocity in tool axes — both through a
  mounting rotation and bias.

Agreement is to round-off: measured at most 5e-15 relative (50 states per robot), asserted
at 1e-11 (the forward dynamics under stiff gear torques at 1e-8).
"""

from __future__ import annotations

import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import flexrobot

pin = pytest.importorskip("pinocchio")


def _erd_urdf(name: str) -> str:
    """The text of a URDF shipped by the ``example-robot-data`` wheel."""
    for f in importlib.metadata.files("example-robot-data") or []:
        if f.name == name:
            return Path(f.locate()).read_text()
    raise FileNotFoundError(f"{name} is not in example-robot-data")


def _without_links(urdf: str, links: set[str]) -> str:
    """The URDF with the named links and the joints that carry them removed.

    The Panda's fingers hang off the hand on prismatic joints; flexrobot leaves subtrees
    behind movable joints off the tool's path out (documented), Pinocchio keeps them, so
    both are given the arm without them.
    """
    root = ET.fromstring(urdf)
    for el in list(root):
        if el.tag == "link" and el.get("name") in links:
            root.remove(el)
        elif el.tag == "joint" and el.find("child").get("link") in links:
            root.remove(el)
    return ET.tostring(root, encoding="unicode")


# sensor mounting shared by every robot: askew, biased, all axes
ACC_RPY, ACC_BIAS, ACC_OFFSET = (0.1, -0.2, 0.3), (0.05, -0.02, 0.01), (0.03, -0.02, 0.05)
GYRO_RPY, GYRO_BIAS = (-0.3, 0.2, 0.5), (2e-3, -1e-3, 1.5e-3)


def _flex(tool_link: str, joints: list[str]) -> str:
    """A flexibility file for ``joints`` with an askew IMU at ``tool_link``."""
    lines = [
        f'tool_link = "{tool_link}"',
        'task_axes = ["x", "y", "z"]',
        "encoder_noise_std = 1e-6",
        "gravity = 9.81",
        "[accelerometer]",
        f"offset = {list(ACC_OFFSET)}",
        f"rpy = {list(ACC_RPY)}",
        f"bias = {list(ACC_BIAS)}",
        'axes = ["x", "y", "z"]',
        "noise_std = 0.05",
        "[gyro]",
        f"rpy = {list(GYRO_RPY)}",
        f"bias = {list(GYRO_BIAS)}",
        'axes = ["x", "y", "z"]',
        "noise_std = 1e-3",
    ]
    for i, name in enumerate(joints):
        lines += [
            f"[joints.{name}]",
            "gear_ratio = 100.0",
            "motor_inertia = 1e-4",
            f"k1 = {2e4 * (1 + i)}",
            f"k3 = {2e4 * (1 + i) * 1.7e5}",
            "damping = 20.0",
            "viscous_friction = 5.0",
            "coulomb_friction = 2.0",
            "coulomb_smoothing = 100.0",
        ]
    return "\n".join(lines) + "\n"


def _rpy(r: tuple[float, float, float]) -> np.ndarray:
    return np.asarray(pin.rpy.rpyToMatrix(*r))


def _cases():
    six_urdf = (
        Path(flexrobot.__file__).parents[2] / "crates/flexrobot/robots/six_axis.urdf"
    ).read_text()
    ur5 = _erd_urdf("ur5_robot.urdf")
    panda = _without_links(
        _erd_urdf("panda.urdf"), {"panda_leftfinger", "panda_rightfinger"}
    )
    ur5_joints = [
        "shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
        "wrist_1_joint", "wrist_2_joint", "wrist_3_joint",
    ]
    panda_joints = [f"panda_joint{i}" for i in range(1, 8)]
    six_joints = [f"joint_a{i}" for i in range(1, 7)]
    return {
        "six_axis": (six_urdf, "tcp", six_joints),
        "ur5": (ur5, "tool0", ur5_joints),
        "panda": (panda, "panda_hand_tcp", panda_joints),
    }


CASES = _cases()


@pytest.fixture(params=sorted(CASES), scope="module")
def pair(request):
    """(flexrobot robot, Pinocchio model, data, tool frame id) for one URDF."""
    urdf, tool, joints = CASES[request.param]
    robot = flexrobot.Robot.from_urdf_string(urdf, _flex(tool, joints))
    model = pin.buildModelFromXML(urdf)
    assert [model.names[i] for i in range(1, model.njoints)] == joints
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return robot, model, model.createData(), model.getFrameId(tool)


def _random_state(robot, rng):
    n = robot.n_joints
    qa = rng.uniform(-1.5, 1.5, n)
    x = np.concatenate(
        [qa, qa + rng.uniform(-2e-3, 2e-3, n), rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)]
    )
    return x, rng.uniform(-50, 50, n)


def _close(a, b, what, rel=1e-11):
    a, b = np.asarray(a), np.asarray(b)
    scale = max(np.abs(b).max(), 1e-12)
    err = np.abs(a - b).max() / scale
    assert err < rel, f"{what}: relative difference {err:.2e}\n{a}\nvs Pinocchio\n{b}"


def test_rigid_dynamics_match_pinocchio(pair):
    robot, model, data, _ = pair
    rng = np.random.default_rng(1)
    n = robot.n_joints
    for _ in range(10):
        q, v, a = rng.uniform(-1.5, 1.5, n), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n)
        m = pin.crba(model, data, q)
        m = np.triu(m) + np.triu(m, 1).T
        _close(robot.mass_matrix(q), m, "M(q)")
        _close(robot.gravity_torque(q), pin.computeGeneralizedGravity(model, data, q), "G(q)")
        _close(robot.inverse_dynamics(q, v, a), pin.rnea(model, data, q, v, a), "RNEA")


def test_flexible_arm_acceleration_is_pinocchio_forward_dynamics_under_the_gear_torque(pair):
    robot, model, data, _ = pair
    rng = np.random.default_rng(2)
    n = robot.n_joints
    joints = robot.params()["joints"]
    for _ in range(10):
        x, u = _random_state(robot, rng)
        qa, qm, qad, qmd = x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :]
        delta = qa - qm
        k1 = np.array([j["k1"] for j in joints])
        k3 = np.array([j["k3"] for j in joints])
        dmp = np.array([j["damping"] for j in joints])
        gear = dmp * (qad - qmd) + k1 * delta + k3 * delta**3
        qdd_pin = pin.aba(model, data, qa, qad, -gear)
        _close(robot.dynamics(x, u)[2 * n : 3 * n], qdd_pin, "q̈a", rel=1e-8)


def test_dynamics_jacobian_is_pinocchios_analytic_aba_derivatives(pair):
    """∂f/∂x's arm rows against Pinocchio's computeABADerivatives (Carpentier & Mansard).

    q̈a = M⁻¹(τ − b(qa, q̇a)) with the gear torque τ = −A(x), which depends on qa − qm
    and q̇a − q̇m only: so ∂q̈a/∂qa + ∂q̈a/∂qm is the rigid arm's ∂q̈/∂q at that τ, and
    ∂q̈a/∂q̇a + ∂q̈a/∂q̇m its ∂q̈/∂v; ∂q̈a/∂va (∂f/∂w's arm columns) is M⁻¹.
    """
    robot, model, data, _ = pair
    rng = np.random.default_rng(6)
    n = robot.n_joints
    for _ in range(10):
        x, u = _random_state(robot, rng)
        qa, qad = x[:n], x[2 * n : 3 * n]
        xdot, fx, fw = robot.dynamics_jacobians(x, u)
        qdd = xdot[2 * n : 3 * n]
        pin.computeABADerivatives(model, data, qa, qad, pin.rnea(model, data, qa, qad, qdd))
        arm = fx[2 * n : 3 * n]
        _close(arm[:, :n] + arm[:, n : 2 * n], data.ddq_dq, "∂q̈a/∂qa + ∂q̈a/∂qm", rel=1e-8)
        _close(arm[:, 2 * n : 3 * n] + arm[:, 3 * n :], data.ddq_dv, "∂q̈a/∂q̇a + ∂q̈a/∂q̇m", rel=1e-8)
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        _close(fw[2 * n : 3 * n, :n], minv, "∂q̈a/∂va = M⁻¹", rel=1e-8)


def test_tool_pose_and_jacobian_match_pinocchio(pair):
    robot, model, data, fid = pair
    rng = np.random.default_rng(3)
    n = robot.n_joints
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, n)
        pin.framesForwardKinematics(model, data, q)
        pose = data.oMf[fid]
        r, p = robot.tool_pose(q)
        _close(p, pose.translation, "tool position")
        _close(r, pose.rotation, "tool rotation")
        _close(robot.tool_position(q), pose.translation, "tool_position")
        j = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        _close(robot.tool_pose_jacobian(q), j, "6 x N tool Jacobian")
        _close(robot.tool_jacobian(q), j[:3], "tool_jacobian")


def test_accelerometer_and_gyro_read_pinocchio_frame_motion(pair):
    robot, model, data, fid = pair
    rng = np.random.default_rng(4)
    n = robot.n_joints
    r_acc, r_gyro = _rpy(ACC_RPY), _rpy(GYRO_RPY)
    # the accelerometer is a frame of its own, at its offset in the tool frame (on a copy:
    # the fixture's model and data are shared with the other tests)
    model = pin.Model(model)
    tool = model.frames[fid]
    acc_id = model.addFrame(
        pin.Frame("accelerometer", tool.parentJoint, fid,
                  tool.placement * pin.SE3(np.eye(3), np.array(ACC_OFFSET)), pin.OP_FRAME)
    )
    data = model.createData()
    for _ in range(10):
        x, u = _random_state(robot, rng)
        qa, qad = x[:n], x[2 * n : 3 * n]
        qdd = robot.dynamics(x, u)[2 * n : 3 * n]
        pin.forwardKinematics(model, data, qa, qad, qdd)
        pin.updateFramePlacements(model, data)
        r_wt = data.oMf[fid].rotation
        a_local = pin.getFrameClassicalAcceleration(model, data, acc_id, pin.LOCAL).linear
        specific_force = a_local - r_wt.T @ np.array([0.0, 0.0, -9.81])
        omega_t = pin.getFrameVelocity(model, data, fid, pin.LOCAL).angular
        z = robot.measurement(x, u)
        _close(z[:n], x[n : 2 * n], "encoders")
        _close(z[n : n + 3], r_acc.T @ specific_force + ACC_BIAS, "accelerometer")
        _close(z[n + 3 :], r_gyro.T @ omega_t + GYRO_BIAS, "gyro")


def test_pose_error_is_pinocchios_log3_angle_and_offset(pair):
    robot, model, data, fid = pair
    rng = np.random.default_rng(5)
    n = robot.n_joints
    q = rng.uniform(-1.5, 1.5, (20, n))
    q_hat = q + rng.normal(0.0, 1e-3, (20, n))
    err = robot.pose_error(q_hat, q)
    for k in range(20):
        pin.framesForwardKinematics(model, data, q_hat[k])
        hat = data.oMf[fid].copy()
        pin.framesForwardKinematics(model, data, q[k])
        true = data.oMf[fid]
        _close(err[k, 0], np.linalg.norm(true.translation - hat.translation), "position error")
        angle = np.linalg.norm(pin.log3(hat.rotation.T @ true.rotation))
        _close(err[k, 1], angle, "orientation error", rel=1e-9)
