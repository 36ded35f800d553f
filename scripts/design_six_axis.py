#!/usr/bin/env python3
"""Design record of the embedded six-axis robot (MODEL6.md "Robot", "Path").

Writes crates/flexrobot/robots/six_axis.urdf and six_axis.flex.toml from the numbers
below, then measures what MODEL6.md asks of them along the path:

- the inverse kinematics of the path (damped least squares on the 6-D pose error of
  the `tcp` frame, Pinocchio), the smallest singular value of the 6 x 6 Jacobian and
  the joint angles at the rectangle's centre;
- the modes of the model linearised at the static equilibrium (`Robot.modes`), split
  into elastic (gear) modes and the rest by the gear's share of the mode's energy;
- the static tool deflection (`Robot.static_equilibrium`) and the quasi-static peak
  under the path's accelerations, k1 d + k3 d^3 = -(M qdd + C qd + G) per axis;
- the motor-side PD's sampled-loop stability limit (the check of
  crates/flexrobot/src/sim/controller.rs, re-done here in numpy) at the path's start.

Run:  /work/venv-six/bin/python scripts/design_six_axis.py [--no-write]
Only numpy, scipy, pinocchio and the installed flexrobot package are used. The
installed package may not know the [gyro] table yet, so the model is loaded from a
copy of the TOML without it.
"""

import argparse
import math
import os
import sys
import tempfile

import numpy as np
import scipy.linalg

import flexrobot
import pinocchio as pin

HERE = os.path.dirname(os.path.abspath(__file__))
ROBOTS = os.path.join(HERE, "..", "crates", "flexrobot", "robots")
URDF_PATH = os.path.join(ROBOTS, "six_axis.urdf")
FLEX_PATH = os.path.join(ROBOTS, "six_axis.flex.toml")

JOINTS = ["joint_a1", "joint_a2", "joint_a3", "joint_a4", "joint_a5", "joint_a6"]

# ---------------------------------------------------------------------------------
# Rigid arm: KUKA KR 210 R2700 extra (ROS-Industrial kuka_experimental geometry).
# Link masses: estimates that add up to KUKA's ~1.07 t robot mass (the base frame,
# ~190 kg, is fixed to the floor and plays no part). Inertias: uniform solid boxes
# a x b x c (m) about the centre of mass, I_xx = m (b^2 + c^2) / 12 etc.
# name: (mass, com xyz in the link frame, box sizes along the link's x y z)
LINKS = {
    "link_1": (420.0, (0.05, 0.0, -0.10), (0.95, 0.80, 0.70)),  # carousel + A1/A2 drives
    "link_2": (230.0, (0.55, 0.0, 0.0), (1.40, 0.35, 0.45)),  # rocker (upper arm)
    "link_3": (160.0, (0.05, 0.0, -0.041), (0.70, 0.45, 0.45)),  # arm housing, A4-A6 motors
    "link_4": (95.0, (0.60, 0.0, 0.0), (1.00, 0.26, 0.26)),  # forearm tube
    "link_5": (30.0, (0.08, 0.0, 0.0), (0.30, 0.25, 0.22)),  # wrist (A5 housing)
    "link_6": (5.0, (0.02, 0.0, 0.0), (0.04, 0.25, 0.25)),  # flange disc
}
# Spindle tool: 60 kg, solid cylinder r = 0.08 m, l = 0.40 m, its axis the flange
# axis, centre of mass 0.25 m out; the TCP 0.40 m out.
SPINDLE_MASS, SPINDLE_R, SPINDLE_L, SPINDLE_COM, TCP_OUT = 60.0, 0.08, 0.40, 0.25, 0.40

# ---------------------------------------------------------------------------------
# Joint flexibility, arm side (MODEL.md): gear ratio, motor inertia (motor side),
# k1, k3 = K3_RATIO * k1, gear damping d, viscous and Coulomb motor friction.
K3_RATIO = 1.7e5
GEAR = {
    #            r      Jm      k1      d       fv     fc    alpha
    "joint_a1": (240.0, 1.0e-2, 1.8e6, 1.1e3, 200.0, 60.0, 100.0),
    "joint_a2": (230.0, 8.0e-3, 8.0e6, 3.0e3, 200.0, 60.0, 100.0),
    "joint_a3": (200.0, 6.0e-3, 4.0e6, 1.5e3, 150.0, 40.0, 100.0),
    "joint_a4": (130.0, 2.0e-3, 6.0e5, 2.0e2, 30.0, 15.0, 100.0),
    "joint_a5": (120.0, 2.0e-3, 6.0e5, 2.0e2, 30.0, 15.0, 100.0),
    "joint_a6": (100.0, 1.2e-3, 2.5e4, 8.0, 10.0, 5.0, 100.0),
}

# ---------------------------------------------------------------------------------
# Path (MODEL6.md "Path")
CENTRE = np.array([1.8, 0.0, 1.0])
TILT = math.radians(30.0)
U_AX = np.array([1.0, 0.0, 0.0])  # the 0.40 m side
V_AX = np.array([0.0, math.cos(TILT), math.sin(TILT)])  # the 0.30 m side, tilted 30 deg about x
HALF_U, HALF_V, RADIUS = 0.20, 0.15, 0.15
R_TOOL = np.diag([-1.0, 1.0, -1.0])  # tool z down, tool x along world -x (= Ry(pi))
V_MAX, A_MAX = 1.0, 10.0
TS = 5e-4


def box_inertia(m, a, b, c):
    return (m * (b * b + c * c) / 12.0, m * (a * a + c * c) / 12.0, m * (a * a + b * b) / 12.0)


def fmt(v):
    return f"{v:.6g}"


def urdf_text():
    ins = {}
    for name, (m, com, size) in LINKS.items():
        ins[name] = (m, com, box_inertia(m, *size))
    ixx_s = SPINDLE_MASS * (3 * SPINDLE_R**2 + SPINDLE_L**2) / 12.0
    izz_s = SPINDLE_MASS * SPINDLE_R**2 / 2.0

    def link(name, m, com, inertia):
        ixx, iyy, izz = inertia
        return f"""  <link name="{name}">
    <inertial>
      <origin xyz="{fmt(com[0])} {fmt(com[1])} {fmt(com[2])}" rpy="0 0 0"/>
      <mass value="{fmt(m)}"/>
      <inertia ixx="{ixx:.4g}" ixy="0" ixz="0" iyy="{iyy:.4g}" iyz="0" izz="{izz:.4g}"/>
    </inertial>
  </link>
"""

    def inertial(name, comment):
        return f"  <!-- {comment} -->\n" + link(name, *ins[name])

    def box_comment(name, what):
        m, com, size = LINKS[name]
        return f"{what}: {fmt(m)} kg, box {size[0]} x {size[1]} x {size[2]} m"

    def joint(name, xyz, parent, child, motion=None, rpy="0 0 0"):
        # fixed, or revolute with motion = (axis, lower, upper limit (deg), velocity (deg/s))
        kind = "fixed" if motion is None else "revolute"
        text = f"""  <joint name="{name}" type="{kind}">
    <origin xyz="{xyz}" rpy="{rpy}"/>
    <parent link="{parent}"/>
    <child link="{child}"/>
"""
        if motion is not None:
            axis, lo, hi, vel = motion
            text += f"""    <axis xyz="{axis}"/>
    <limit lower="{math.radians(lo):.4f}" upper="{math.radians(hi):.4f}" effort="0" velocity="{math.radians(vel):.4f}"/>
"""
        return text + "  </joint>\n"

    head = f"""<?xml version="1.0"?>
<!--
  The embedded six-axis robot of MODEL6.md: a KUKA KR 210 R2700 extra (payload 210 kg,
  reach 2.70 m) with a 60 kg spindle on its flange. Generated by
  scripts/design_six_axis.py (edit the numbers there, not here). It is not KUKA's
  dynamic model: KUKA publishes none, and no identified parameter set of this robot
  was found; only the kinematics are KUKA's.

  Sources of the numbers:
  - Geometry, joint names, axes and signs, limits: the ROS-Industrial description
    kuka_experimental/kuka_kr210_support/urdf/kr210r2700extra_macro.xacro
    (github.com/ros-industrial/kuka_experimental), which follows KUKA's dimension
    drawing of the KR 210 R2700 extra: axis 1 at 0.675 m above the base, axis 2
    0.350 m ahead of axis 1, upper arm 1.150 m, axis-4 offset 0.041 m (below axis 3),
    forearm 1.200 m to the wrist centre, flange 0.215 m beyond it. Zero position as
    there: upper arm and forearm horizontal along +x (KUKA's mechanical zero has
    A2 = -90 deg, upper arm up). tool0 is KUKA's $FLANGE frame (z along the flange
    axis, outward), as in the source.
  - Payload class, reach and robot mass: KUKA's data sheet of the KR 210 R2700 extra
    (rated payload 210 kg, reach 2.70 m to the wrist centre, which the geometry
    above reproduces: 0.350 + 1.150 + 1.200 m; robot mass about 1.1 t, a figure
    recalled from the data sheet and not re-checked for this file).
  - Link masses: estimates (no published split) that share the arm's ~940 kg of that
    mass (the ~190 kg base frame is fixed): carousel with the A1/A2 drives 420 kg,
    rocker 230 kg, arm housing with the A4-A6 motors 160 kg, forearm 95 kg, wrist
    30 kg, flange 5 kg. The centres of mass are placed from the link shapes of the
    source's meshes (judged, not computed). The A2 counterbalance (a hydropneumatic
    spring on the real robot) is not modelled: the axis-2 gear carries all of gravity.
  - Inertias: solid-body approximations, each link a uniform box a x b x c about its
    centre of mass, I_xx = m (b^2 + c^2) / 12 etc., box sizes in the comments.
  - Tool (MODEL6.md): a 60 kg spindle, a solid cylinder of radius {SPINDLE_R} m and
    length {SPINDLE_L} m on the flange axis, its centre of mass {SPINDLE_COM} m out:
    I = m (3 r^2 + l^2) / 12 = {ixx_s:.4g} kg m^2 across, m r^2 / 2 = {izz_s:.4g} kg m^2
    about the axis. The tool centre point `tcp` is {TCP_OUT} m out along the flange axis,
    its axes those of tool0 (z along the flange axis, outward).
  The joint flexibility (gears, motors, friction) and the sensors are in
  six_axis.flex.toml.
-->
<robot name="six_axis">
  <link name="base_link"/>

"""
    body = ""
    body += joint("joint_a1", "0 0 0.675", "base_link", "link_1", ("0 0 -1", -185, 185, 123))
    body += inertial("link_1", box_comment("link_1", "carousel with the A1 and A2 drives"))
    body += "\n" + joint("joint_a2", "0.350 0 0", "link_1", "link_2", ("0 1 0", -140, -5, 115))
    body += inertial("link_2", box_comment("link_2", "rocker (upper arm)"))
    body += "\n" + joint("joint_a3", "1.150 0 0", "link_2", "link_3", ("0 1 0", -120, 155, 112))
    body += inertial("link_3", box_comment("link_3", "arm housing with the A4-A6 motors"))
    body += "\n" + joint("joint_a4", "0 0 -0.041", "link_3", "link_4", ("-1 0 0", -350, 350, 179))
    body += inertial("link_4", box_comment("link_4", "forearm"))
    body += "\n" + joint("joint_a5", "1.200 0 0", "link_4", "link_5", ("0 1 0", -125, 125, 172))
    body += inertial("link_5", box_comment("link_5", "wrist"))
    body += "\n" + joint("joint_a6", "0.215 0 0", "link_5", "link_6", ("-1 0 0", -350, 350, 219))
    body += inertial("link_6", box_comment("link_6", "flange disc"))
    body += "\n  <!-- KUKA's $FLANGE frame: z along the flange axis, outward -->\n"
    body += joint("joint_a6-tool0", "0 0 0", "link_6", "tool0", rpy="0 1.5707963267948966 0")
    body += '  <link name="tool0"/>\n\n'
    body += (
        "  <!-- the spindle, fixed to the flange (merged into link_6 by the loader):\n"
        f"       solid cylinder r = {SPINDLE_R} m, l = {SPINDLE_L} m along tool0 z -->\n"
    )
    body += joint("spindle_joint", "0 0 0", "tool0", "spindle")
    body += link("spindle", SPINDLE_MASS, (0.0, 0.0, SPINDLE_COM), (ixx_s, ixx_s, izz_s))
    body += "\n  <!-- the tool centre point (the tool frame of six_axis.flex.toml) -->\n"
    body += joint("tcp_joint", f"0 0 {TCP_OUT}", "spindle", "tcp")
    body += '  <link name="tcp"/>\n</robot>\n'
    return head + body


def flex_text(summary, with_gyro=True):
    lines = summary.rstrip("\n").split("\n") if summary else []
    comment = "\n".join(("# " + l).rstrip() for l in lines)
    out = f"""# Joint flexibility and sensors of the six-axis robot of MODEL6.md, for six_axis.urdf
# (a KUKA KR 210 R2700 extra with a 60 kg spindle). Generated by
# scripts/design_six_axis.py, which records how the numbers were chosen.
#
# All joint quantities are on the arm side of the gear (MODEL.md): the motor-angle
# state is the motor shaft angle divided by gear_ratio, the input the motor torque
# times gear_ratio; the motor seen from the arm side is motor_inertia * gear_ratio^2.
#
# How the numbers were chosen:
# - gear ratios and motor inertias of a robot of this size: large servo motors on the
#   main axes (1e-2, 8e-3, 6e-3 kg m^2 motor side through 1:240, 1:230, 1:200), smaller
#   ones on the wrist (2e-3, 2e-3, 1.2e-3 kg m^2 through 1:130, 1:120, 1:100). The
#   motors seen from the arm side, Jm r^2, are 0.5-0.9 of the arm's own inertia on
#   axes 1-3, which keeps the motor PD's sampled loop far from its limit (below);
# - k1 per axis is an effective joint stiffness (gear plus the structure it stands
#   for), of the order identified for robots of this class (1e6-1e7 Nm/rad on axes
#   1-3, 1e5-1e6 on the wrist; e.g. Dumas et al., Robotica 2011, KUKA KR 240-2),
#   axis 1 at the soft end so that it gives the lowest mode;
# - the k1 are set for the quasi-static tool deflection (0.5-5 mm under the path's
#   10 m/s^2, 0.5-3 mm static) and the elastic modes (7-15 Hz lowest, 25-60 Hz highest)
#   along the path; k3 = 1.7e5 * k1 (MODEL.md's stiffening ratio);
# - gear damping d for 5-7 % modal damping: d ~ 2 zeta sqrt(k1 J), J the arm-side
#   inertia of the axis (its mass-matrix diagonal) in series with the motor's Jm r^2;
# - motor friction of the size of the two-axis robot's (150/80 Nm s/rad, 40/25 Nm),
#   a little more on the heavier main axes, a fifth and less on the wrist.
# Axis 6 is soft (2.5e4 Nm/rad): the spindle's roll inertia is only 0.19 kg m^2, and
# the 60 Hz ceiling on the highest mode allows no more. It does not move the TCP,
# which lies on axis 6.
#
# Elastic modes are told from the rest by the gears' share of a mode's energy,
# sum k_i |dqa_i - dqm_i|^2 / (w^2 v^H blockdiag(Ma, Jm r^2) v): 1.00 for all six
# complex pairs Robot.modes reports; the other six modes (arm and motor together,
# against gravity and friction) are real, overdamped by the friction, and not listed.
#
{comment}

# The URDF link whose frame is the tool frame (the IMU is mounted in it).
tool_link = "tcp"
# Reported components of the tool position (world frame).
task_axes = ["x", "y", "z"]
# Encoder white noise, arm side (rad).
encoder_noise_std = 1e-6
# Gravitational acceleration along world -z (m/s^2).
gravity = 9.81

# The accelerometer at the TCP, its axes those of the tool frame.
[accelerometer]
offset = [0.0, 0.0, 0.0]  # position in the tool frame (m)
rpy = [0.0, 0.0, 0.0]     # sensor axes in the tool frame, R = Rz(yaw) Ry(pitch) Rx(roll) (rad)
bias = [0.0, 0.0, 0.0]    # in sensor axes (m/s^2)
axes = ["x", "y", "z"]    # measured sensor axes
noise_std = 0.05          # white noise per axis (m/s^2)
"""
    what = {
        "joint_a1": "Axis 1: the base rotation (carousel).",
        "joint_a2": "Axis 2: the shoulder (rocker); it carries all of gravity (no counterbalance).",
        "joint_a3": "Axis 3: the elbow (arm housing).",
        "joint_a4": "Axis 4: the forearm roll.",
        "joint_a5": "Axis 5: the wrist bend.",
        "joint_a6": "Axis 6: the flange roll.",
    }
    for name in JOINTS:
        r, jm, k1, d, fv, fc, al = GEAR[name]
        out += f"""
# {what[name]} Arm side motor inertia Jm r^2 = {jm * r * r:.4g} kg m^2.
[joints.{name}]
gear_ratio = {r:.1f}
motor_inertia = {jm:.2e}    # motor side (kg m^2)
k1 = {k1:.3e}             # linear gear stiffness (Nm/rad)
k3 = {K3_RATIO * k1:.3e}             # cubic gear stiffness (Nm/rad^3)
damping = {d:<10.4g}        # gear damping (Nm s/rad)
viscous_friction = {fv:<7.1f} # motor viscous friction (Nm s/rad)
coulomb_friction = {fc:<7.1f} # motor Coulomb friction (Nm)
coulomb_smoothing = {al:.1f} # tanh(alpha qm_dot) (s/rad)
"""
    if with_gyro:
        out += """
# The gyro in the tool frame, measuring the tool's angular velocity in sensor axes.
[gyro]
rpy = [0.0, 0.0, 0.0]     # sensor axes in the tool frame (rad)
bias = [0.0, 0.0, 0.0]    # in sensor axes (rad/s)
axes = ["x", "y", "z"]    # measured sensor axes
noise_std = 1e-3          # white noise per axis (rad/s)
"""
    return out


# ---------------------------------------------------------------------------------
# Kinematics (Pinocchio)


class Kin:
    def __init__(self, urdf_path):
        self.model = pin.buildModelFromUrdf(urdf_path)
        self.data = self.model.createData()
        self.fid = self.model.getFrameId("tcp")
        names = [self.model.names[i] for i in range(1, self.model.njoints)]
        assert names == JOINTS, names

    def pose(self, q):
        pin.framesForwardKinematics(self.model, self.data, q)
        f = self.data.oMf[self.fid]
        return f.translation.copy(), f.rotation.copy()

    def jacobian(self, q):
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        return pin.getFrameJacobian(self.model, self.data, self.fid, pin.LOCAL_WORLD_ALIGNED)

    def ik(self, p_target, r_target, q0, iters=200, lam=1e-3):
        q = q0.copy()
        for _ in range(iters):
            p, r = self.pose(q)
            e = np.concatenate([p_target - p, pin.log3(r_target @ r.T)])
            if np.linalg.norm(e) < 1e-11:
                break
            j = self.jacobian(q)
            dq = j.T @ np.linalg.solve(j @ j.T + lam**2 * np.eye(6), e)
            q = q + dq
        return wrap(q), np.linalg.norm(e)


def wrap(q):
    return np.pi - np.mod(np.pi - q, 2 * np.pi)  # into (-pi, pi]


def path_points(n_rect=48, n_circ=48):
    """Points, unit tangents and (on the circle) centripetal directions of the path:
    the rectangle's four edges from its corner (-u, -v), the circle about its centre."""
    corners = [(-1, -1), (1, -1), (1, 1), (-1, 1), (-1, -1)]
    pts, tans, kinds = [], [], []
    per_edge = n_rect // 4
    for (a, b), (c, d) in zip(corners[:-1], corners[1:]):
        p0 = CENTRE + a * HALF_U * U_AX + b * HALF_V * V_AX
        p1 = CENTRE + c * HALF_U * U_AX + d * HALF_V * V_AX
        t = (p1 - p0) / np.linalg.norm(p1 - p0)
        for s in np.linspace(0, 1, per_edge, endpoint=False):
            pts.append(p0 + s * (p1 - p0))
            tans.append(t)
            kinds.append("rect")
    for th in np.linspace(0, 2 * np.pi, n_circ, endpoint=False):
        radial = math.cos(th) * U_AX + math.sin(th) * V_AX
        pts.append(CENTRE + RADIUS * radial)
        tans.append(-math.sin(th) * U_AX + math.cos(th) * V_AX)
        kinds.append("circ")
    return np.array(pts), np.array(tans), kinds


def elbow_up(kin, q):
    """Elbow above the shoulder-wrist line (in the arm's vertical plane)."""
    pin.forwardKinematics(kin.model, kin.data, q)
    sh = kin.data.oMi[2].translation
    el = kin.data.oMi[3].translation
    wr = kin.data.oMi[5].translation
    d = wr - sh
    n = np.cross(d, np.array([0.0, 0.0, 1.0]))
    # height of the elbow above the line, measured perpendicular to it in the vertical plane
    up = np.cross(n, d)
    up /= np.linalg.norm(up)
    return float(np.dot(el - sh, up)) > 0


# ---------------------------------------------------------------------------------
# Modes, deflections, controller


def classify_modes(robot, qa, joints):
    """All complex eigenvalue pairs of the linearisation at the static equilibrium, each
    with its gear share: the spring energy of the gears at the mode's peak deflection,
    sum k_t,i |dqa_i - dqm_i|^2, over twice its peak kinetic energy, w^2 v^H M v with
    M = blockdiag(Ma, Jm r^2). About 1 for an elastic (gear) mode, near 0 for a
    rigid-body (gravity / friction) mode."""
    n = 6
    x, u = robot.static_equilibrium(qa)
    _, fx, _ = robot.dynamics_jacobians(x, u)
    lam, vec = np.linalg.eig(fx)
    ma = robot.mass_matrix(x[:n])
    mm = np.diag([j["motor_inertia"] * j["gear_ratio"] ** 2 for j in joints])
    delta = x[:n] - x[n:2 * n]
    kt = np.array([j["k1"] + 3 * j["k3"] * dd * dd for j, dd in zip(joints, delta)])
    out = []
    for l, v in zip(lam, vec.T):
        if l.imag <= 1e-9:
            continue
        qa_v, qm_v = v[:n], v[n:2 * n]
        w = abs(l)
        kin = w * w * (np.conj(qa_v) @ ma @ qa_v + np.conj(qm_v) @ mm @ qm_v).real
        spring = np.sum(kt * np.abs(qa_v - qm_v) ** 2)
        share = spring / kin
        ke_arm = (np.conj(qa_v) @ ma @ qa_v).real
        arm = ke_arm / (ke_arm + (np.conj(qm_v) @ mm @ qm_v).real)
        out.append(dict(f=w / 2 / np.pi, zeta=-l.real / w, share=share, arm=arm,
                        axis=int(np.argmax(kt * np.abs(qa_v - qm_v) ** 2)) + 1))
    out.sort(key=lambda m: m["f"])
    return out


def solve_cubic(k1, k3, tau):
    d = tau / k1
    for _ in range(60):
        d -= (k1 * d + k3 * d**3 - tau) / (k1 + 3 * k3 * d * d)
    return d


def quasi_static_deflection(robot, kin, q, v_lin, a_lin, joints):
    """|p(qa) - p(qm)| with qa - qm = delta, k1 delta + k3 delta^3 = -(M qdd + C qd + G),
    for a tool velocity v_lin and acceleration a_lin (orientation held)."""
    j = kin.jacobian(q)
    qd = np.linalg.solve(j, np.concatenate([v_lin, np.zeros(3)]))
    h = 1e-6
    jd_qd = (kin.jacobian(q + h * qd) - kin.jacobian(q - h * qd)) / (2 * h) @ qd
    qdd = np.linalg.solve(j, np.concatenate([a_lin, np.zeros(3)]) - jd_qd)
    tau = robot.inverse_dynamics(q, qd, qdd)
    delta = np.array([solve_cubic(jt["k1"], jt["k3"], -t) for jt, t in zip(joints, tau)])
    return float(np.linalg.norm(robot.tool_position(q) - robot.tool_position(q - delta)))


def sampled_loop_limit(robot, qa, bandwidth_hz=10.0, zeta=0.7, filter_hz=100.0, ts=TS):
    """The controller's check (crates/flexrobot/src/sim/controller.rs) in numpy:
    spectral radius of the sampled motor-PD loop with the default gains at
    `bandwidth_hz`, and the bandwidth up to which the default gains are stable."""
    n = 6
    joints = robot.params()["joints"]
    robot0 = robot.with_joints([dict(coulomb_friction=0.0) for _ in joints])
    x, u = robot0.static_equilibrium(qa)
    _, a, fw = robot0.dynamics_jacobians(x, u)
    b = fw[:, n:]
    nx = 4 * n
    m = np.zeros((nx + n, nx + n))
    m[:nx, :nx] = a * ts
    m[:nx, nx:] = b * ts
    e = scipy.linalg.expm(m)
    phi, gam = e[:nx, :nx], e[:nx, nx:]
    beta = 1 - math.exp(-2 * math.pi * filter_hz * ts)
    ma = robot0.mass_matrix(qa)
    inertia = np.array([jt["motor_inertia"] * jt["gear_ratio"] ** 2 + ma[i, i]
                        for i, jt in enumerate(joints)])

    def rho(bw):
        w = 2 * math.pi * bw
        kp, kd = inertia * w * w, 2 * zeta * w * inertia
        size = nx + 2 * n
        cp, cv = nx, nx + n
        g = beta / ts
        vrow = np.zeros((n, size))
        for i in range(n):
            vrow[i, n + i] = g
            vrow[i, cp + i] = -g
            vrow[i, cv + i] = 1 - beta
        urow = -kd[:, None] * vrow
        for i in range(n):
            urow[i, n + i] -= kp[i]
        acl = np.zeros((size, size))
        acl[:nx, :nx] = phi
        acl[:nx] += gam @ urow
        for i in range(n):
            acl[cp + i, n + i] = 1.0
        acl[cv:] = vrow
        return max(abs(np.linalg.eigvals(acl)))

    r10 = rho(bandwidth_hz)
    lo, hi = 0.1, 200.0
    if rho(hi) <= 1 + 1e-9:
        return r10, hi, inertia
    for _ in range(40):
        mid = math.sqrt(lo * hi)
        if rho(mid) <= 1 + 1e-9:
            lo = mid
        else:
            hi = mid
    return r10, lo, inertia


# ---------------------------------------------------------------------------------


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--no-write", action="store_true", help="write only temp files")
    args = ap.parse_args()

    tmp = tempfile.mkdtemp(prefix="six_axis_")
    urdf = urdf_text()
    urdf_path = os.path.join(tmp, "six_axis.urdf")
    flex_tmp = os.path.join(tmp, "six_axis.flex.toml")
    with open(urdf_path, "w") as f:
        f.write(urdf)
    with open(flex_tmp, "w") as f:
        f.write(flex_text("", with_gyro=False))
    robot = flexrobot.Robot.from_urdf(urdf_path, flex_tmp)
    joints = robot.params()["joints"]
    kin = Kin(urdf_path)
    rep = []

    def say(s=""):
        print(s)
        rep.append(s)

    # --- check flexrobot's tool position against Pinocchio's
    q_test = np.array([0.3, -1.0, 1.2, 0.4, 0.7, -0.5])
    assert np.allclose(robot.tool_position(q_test), kin.pose(q_test)[0], atol=1e-9)

    # --- inverse kinematics along the path
    pts, tans, kinds = path_points()
    q_seed = np.array([0.0, math.radians(-60), math.radians(60), 0.0, math.radians(60), 0.0])
    q_c, err_c = kin.ik(CENTRE, R_TOOL, q_seed)
    assert err_c < 1e-9 and elbow_up(kin, q_c)
    qs, smin = [], []
    q = q_c.copy()
    for p in pts:
        q, err = kin.ik(p, R_TOOL, q)
        assert err < 1e-9, err
        assert elbow_up(kin, q) and q[4] > 0.05  # elbow up, wrist not flipped (A5 > 0)
        qs.append(q.copy())
        smin.append(np.linalg.svd(kin.jacobian(q), compute_uv=False)[-1])
    qs = np.array(qs)
    # a wider check: the disc of radius 0.30 m about the centre (a circle "through the
    # centre" of radius 0.15 m reaches that far)
    smin_disc = []
    for th in np.linspace(0, 2 * np.pi, 24, endpoint=False):
        p = CENTRE + 0.30 * (math.cos(th) * U_AX + math.sin(th) * V_AX)
        qq, err = kin.ik(p, R_TOOL, q_c)
        assert err < 1e-9
        smin_disc.append(np.linalg.svd(kin.jacobian(qq), compute_uv=False)[-1])
    lim = np.array([[-185, 185], [-140, -5], [-120, 155], [-350, 350], [-125, 125], [-350, 350]])
    inside = np.all((np.degrees(qs) > lim[:, 0]) & (np.degrees(qs) < lim[:, 1]))
    say(f"IK: {len(pts)} path points (rectangle {sum(k == 'rect' for k in kinds)}, circle "
        f"{sum(k == 'circ' for k in kinds)}), elbow up, A5 > 0, all inside the joint limits: {inside}")
    say("IK at the rectangle's centre (deg): " + ", ".join(f"{v:.2f}" for v in np.degrees(q_c)))
    say(f"  (rad): " + ", ".join(f"{v:.4f}" for v in q_c))
    say(f"smallest singular value of the 6x6 tool Jacobian along the path: {min(smin):.4f} "
        f"(largest {max(smin):.4f}); on the disc r = 0.30 m: {min(smin_disc):.4f}")
    say("joint ranges along the path (deg): " + "; ".join(
        f"A{i + 1} {np.degrees(qs[:, i].min()):.1f}..{np.degrees(qs[:, i].max()):.1f}" for i in range(6)))

    # --- modes
    all_modes = []
    for q in qs[::2]:
        all_modes.append(classify_modes(robot, q, joints))
    mc = classify_modes(robot, q_c, joints)
    rm = robot.modes(q_c)
    assert len(rm) == len(mc)
    say("")
    say("modes at the rectangle's centre (Robot.modes; gear share, leading axis, arm share of kinetic energy):")
    for m in mc:
        say(f"  {m['f']:7.2f} Hz  zeta {100 * m['zeta']:5.2f} %  gear share {m['share']:.2f}  "
            f"axis {m['axis']}  arm {m['arm']:.2f}")
    el = [[m for m in ms if m["share"] > 0.5] for ms in all_modes]
    n_el = {len(e) for e in el}
    lo = [e[0]["f"] for e in el]
    hi = [e[-1]["f"] for e in el]
    z = [m["zeta"] for e in el for m in e]
    others = [m for ms in all_modes for m in ms if m["share"] <= 0.5]
    say(f"along the path ({len(all_modes)} poses): {sorted(n_el)} elastic pairs per pose; lowest elastic "
        f"{min(lo):.2f}..{max(lo):.2f} Hz, highest {min(hi):.2f}..{max(hi):.2f} Hz, damping "
        f"{100 * min(z):.2f}..{100 * max(z):.2f} %; non-elastic complex pairs: {len(others)}")
    if others:
        say("  non-elastic: " + ", ".join(f"{m['f']:.2f} Hz {100 * m['zeta']:.1f} %" for m in others[:8]))

    # --- deflections
    stat = []
    for q in qs:
        x, _ = robot.static_equilibrium(q)
        stat.append(np.linalg.norm(robot.tool_position(x[:6]) - robot.tool_position(x[6:12])))
    x, _ = robot.static_equilibrium(q_c)
    delta_c = x[:6] - x[6:12]
    say("")
    say(f"static deflection |p(qa) - p(qm)|: {1e3 * min(stat):.3f}..{1e3 * max(stat):.3f} mm along the "
        f"path, {1e3 * stat[0]:.3f} mm at the start; at the centre "
        f"{1e3 * np.linalg.norm(robot.tool_position(x[:6]) - robot.tool_position(x[6:12])):.3f} mm, "
        f"gear deflections (mrad) " + ", ".join(f"{1e3 * d:.3f}" for d in delta_c))
    peak = []
    for q, t, p, kind in zip(qs, tans, pts, kinds):
        cands = []
        if kind == "rect":
            for sa in (1, -1):
                for vv in (0.0, V_MAX):
                    cands.append((vv * t, sa * A_MAX * t))
        else:
            cen = (CENTRE - p) / np.linalg.norm(CENTRE - p)
            cands.append((V_MAX * t, V_MAX**2 / RADIUS * cen))
            for sa in (1, -1):  # entering / leaving the circle, slow
                cands.append((0.0 * t, sa * A_MAX * t))
        peak.append(max(quasi_static_deflection(robot, kin, q, v, a, joints) for v, a in cands))
    say(f"quasi-static peak deflection under 10 m/s^2 (incl. gravity, k3): max {1e3 * max(peak):.3f} mm "
        f"(min over the path {1e3 * min(peak):.3f} mm)")

    # --- controller
    r10, lim_hz, inertia = sampled_loop_limit(robot, qs[0])
    say("")
    say(f"motor PD, sampled loop at the path's start (default gains, zeta 0.7, 100 Hz rate filter, "
        f"Ts = 0.5 ms): spectral radius at 10 Hz {r10:.6f}; stable up to {lim_hz:.1f} Hz")
    say("per axis: Jm r^2, k1, sqrt(k1/(Jm r^2))/2pi, controller inertia J_i = Jm r^2 + Ma_ii, "
        "r_J = J_i/(Jm r^2), Jury limit 1/(2 pi zeta r_J Ts)")
    for i, (name, jt) in enumerate(zip(JOINTS, joints)):
        jm = jt["motor_inertia"] * jt["gear_ratio"] ** 2
        rj = inertia[i] / jm
        say(f"  {name}: Jm r^2 {jm:8.2f} kg m^2  k1 {jt['k1']:.2e}  motor-gear {math.sqrt(jt['k1'] / jm) / 2 / math.pi:6.2f} Hz  "
            f"J_i {inertia[i]:8.2f}  r_J {rj:6.2f}  Jury {1 / (2 * math.pi * 0.7 * rj * TS):7.1f} Hz")

    summary = "\n".join(rep)
    if not args.no_write:
        with open(URDF_PATH, "w") as f:
            f.write(urdf)
        with open(FLEX_PATH, "w") as f:
            f.write(flex_text("What they give (scripts/design_six_axis.py):\n" + summary, with_gyro=True))
        # the written files load (without the gyro table, for the installed package)
        with open(flex_tmp, "w") as f:
            f.write(flex_text("What they give:\n" + summary, with_gyro=False))
        r2 = flexrobot.Robot.from_urdf(URDF_PATH, flex_tmp)
        assert np.allclose(r2.tool_position(q_c), robot.tool_position(q_c))
        print(f"wrote {URDF_PATH} and {FLEX_PATH}")


if __name__ == "__main__":
    sys.exit(main())
