"""Identification from the robot's own logs, measured: what ``flexrobot.identify``
recovers on sim2 and sim3, what that does to the tool error, and what it costs.

    python benches/python/identification.py [--skip-speed]

- sim2: 22 parameters (k1, k3, d, fv, fc, Jm of both joints, the second link's mass,
  the accelerometer's bias, offset and rotation) from a separate excitation log (12
  random rest-to-rest moves, seed 11, simulated with seed 7; u and z only), then the
  reference path (seed 1) filtered by EKF-RK4 B(x) with the nominal, identified and
  true robots.
- sim3: the accelerometer's bias, offset and rotation from the same moves; the tool
  error after calibration against sim1's.
- Speed: ten parameters on logs of 2.5, 5 and 10 s (random moves of sim2), the time of
  one identification and of one likelihood evaluation (linear in the length?).

The tests in ``python/tests/test_identification.py`` assert the same scenarios; this
script prints the numbers. This is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexrobot

TS = 5e-4
BOX = ((1.15, 0.65), (1.5, 1.1))
JOINT_FIELDS = [("k1", "k1"), ("k3", "k3"), ("d", "damping"), ("fv", "viscous_friction"),
                ("fc", "coulomb_friction"), ("jm", "motor_inertia")]


def _rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector (axis × angle) of a rotation matrix."""
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    if angle < 1e-12:
        return np.zeros(3)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return angle / (2 * np.sin(angle)) * w


def _truth(scenario: flexrobot.Scenario) -> dict[str, float]:
    p = scenario.truth.params()
    out = {f"{k}[{i}]": j[f] for i, j in enumerate(p["joints"]) for k, f in JOINT_FIELDS}
    out["mass[1]"] = p["arm"]["m2"]
    acc = p["accelerometer"]
    rv = _rotation_vector(np.array(acc["rotation"]))
    for i in range(3):
        out[f"acc_bias[{i}]"], out[f"acc_offset[{i}]"], out[f"acc_rotation[{i}]"] = acc["bias"][i], acc["offset"][i], rv[i]
    return out


def _report(r: flexrobot.IdentifyResult, truth: dict[str, float]) -> None:
    print("| parameter | true | nominal | identified ± σ | error | error/σ |")
    print("|---|---|---|---|---|---|")
    for n, v0, v, s in zip(r.names, r.nominal, r.estimate, r.std_error):
        t = truth[n]
        rel = f"{100 * (v - t) / t:+.2f} %" if t else f"{v - t:+.3g}"
        sig = f"{abs(v - t) / s:.2f}" if s > 0 else "—"
        print(f"| {n} | {t:.5g} | {v0:.5g} | {v:.5g} ± {s:.3g} | {rel} | {sig} |")
    print("not identifiable:", ", ".join(r.not_identifiable) or "none")


def _tool_error(robot: flexrobot.Robot, data: flexrobot.DataSet) -> float:
    return float(flexrobot.Filter(robot, scheme="rk4", noise="torque").run(data).tool_error(data).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skip-speed", action="store_true", help="leave out the timing at three log lengths")
    args = ap.parse_args()
    nominal = flexrobot.Robot.nominal()
    moves = flexrobot.Trajectory.random_moves(nominal, *BOX, 12, seed=11, ts=TS)
    e1 = _tool_error(nominal, flexrobot.simulate("sim1", seed=1))
    print(f"sim1, EKF-RK4 B(x), nominal robot: mean tool error {e1 * 1e3:.4f} mm\n")

    s2 = flexrobot.scenario("sim2")
    log = flexrobot.simulate(s2, moves, seed=7)
    names = ["k1", "k3", "d", "fv", "fc", "jm", "mass[1]", "acc_bias", "acc_offset", "acc_rotation"]
    t = time.perf_counter()
    r = flexrobot.identify(log, names, robot=nominal)
    print(f"sim2: {len(r.names)} parameters from {len(log)} samples ({len(log) * TS:.1f} s) in "
          f"{time.perf_counter() - t:.1f} s, {r.evaluations} filter runs, stopped: {r.reason}")
    _report(r, _truth(s2))
    ref = flexrobot.simulate(s2, seed=1)
    for label, robot in [("nominal", nominal), ("identified", r.robot), ("true", s2.truth)]:
        e = _tool_error(robot, ref)
        print(f"  sim2 reference path, EKF-RK4 B(x), {label} robot: mean tool error {e * 1e3:.4f} mm ({e / e1:.2f}× sim1)")

    s3 = flexrobot.scenario("sim3")
    t = time.perf_counter()
    r = flexrobot.identify(flexrobot.simulate(s3, moves, seed=7), ["acc_bias", "acc_offset", "acc_rotation"], robot=nominal)
    print(f"\nsim3: the accelerometer in {time.perf_counter() - t:.1f} s, {r.evaluations} filter runs")
    _report(r, _truth(s3))
    ref = flexrobot.simulate(s3, seed=1)
    for label, robot in [("nominal", nominal), ("identified", r.robot)]:
        e = _tool_error(robot, ref)
        print(f"  sim3 reference path, EKF-RK4 B(x), {label} robot: mean tool error {e * 1e3:.4f} mm ({e / e1:.2f}× sim1)")

    if args.skip_speed:
        return
    long_moves = flexrobot.Trajectory.random_moves(nominal, *BOX, 40, seed=12, ts=TS)
    big = flexrobot.simulate(s2, long_moves, seed=8)
    print("\nspeed: k1, k3, d, fv, fc of both joints (10 parameters), sim2 random moves")
    for m in (5000, 10000, 20000):
        d = big.slice(0, m)
        t = time.perf_counter()
        r = flexrobot.identify(d, ["k1", "k3", "d", "fv", "fc"], robot=nominal)
        s = time.perf_counter() - t
        print(f"  {m * TS:4.1f} s of log: {s:5.1f} s, {r.evaluations} filter runs, {1e3 * s / r.evaluations:.0f} ms per run, {r.reason}")


if __name__ == "__main__":
    main()
