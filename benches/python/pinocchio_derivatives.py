"""Time of the six-axis dynamics with exact derivatives: flexrobot's f(x, u) with ∂f/∂x
and ∂f/∂w against Pinocchio's ``computeABADerivatives`` on the same URDF, in one run.

    pip install pin               # once, into the environment with flexrobot
    python benches/python/pinocchio_derivatives.py [--samples 20000] [--repeat 7]

Both get the same random states of the six-axis default (``Robot.six_axis()``; its
URDF is what Pinocchio loads). Pinocchio's forward dynamics derivatives (∂q̈/∂q, ∂q̈/∂v
and M⁻¹ of the rigid arm, Carpentier & Mansard's analytic algorithm) are called once per
state from Python, as a Pinocchio user would; flexrobot evaluates the flexible-joint f,
its 24 × 24 ∂f/∂x and 24 × 12 ∂f/∂w for the whole batch of states in one call, which is
how its binding is meant to be used. Pinocchio's per-call cost from Python includes its
binding's overhead, which the script estimates with the same call on a one-joint model
and prints, so that the ratio can be read both ways. The medians of `--repeat` runs are
reported. This is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import flexrobot


def _median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _states(robot, m: int, rng: np.random.Generator) -> np.ndarray:
    n = robot.n_joints
    # around the start of MODEL6.md's path (elbow up)
    qa = np.array([0.0, -1.3402, 1.4562, 0.0, 1.4548, 0.0])
    x = np.empty((m, 4 * n))
    x[:, :n] = qa + rng.uniform(-0.5, 0.5, (m, n))
    x[:, n : 2 * n] = x[:, :n] + rng.uniform(-1e-3, 1e-3, (m, n))
    x[:, 2 * n : 3 * n] = rng.uniform(-1.0, 1.0, (m, n))
    x[:, 3 * n :] = x[:, 2 * n : 3 * n] + rng.uniform(-0.05, 0.05, (m, n))
    return x


def main() -> None:
    import pinocchio as pin

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    m = args.samples

    robot = flexrobot.Robot.six_axis()
    urdf, _ = flexrobot.Robot.six_axis_description()
    model = pin.buildModelFromXML(urdf)
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    data = model.createData()
    n = robot.n_joints
    rng = np.random.default_rng(1)
    x = _states(robot, m, rng)
    u = rng.uniform(-50.0, 50.0, (m, n))
    q, v = x[:, :n].copy(), x[:, 2 * n : 3 * n].copy()
    tau = rng.uniform(-500.0, 500.0, (m, n))

    # both compute one thing: the flexible model's q̈a = M⁻¹(τ − b) with the gear torque
    # τ = −A(x), so ∂q̈a/∂qa + ∂q̈a/∂qm and ∂q̈a/∂q̇a + ∂q̈a/∂q̇m (the gear terms cancel)
    # are Pinocchio's ∂q̈/∂q and ∂q̈/∂v at that τ = rnea(q, v, q̈a)
    xdot, fx, _ = robot.dynamics_jacobians(x[:50], u[:50])
    err = 0.0
    for k in range(50):
        qdd = xdot[k, 2 * n : 3 * n]
        pin.computeABADerivatives(model, data, q[k], v[k], pin.rnea(model, data, q[k], v[k], qdd))
        arm = fx[k, 2 * n : 3 * n]
        for ours, theirs in ((arm[:, :n] + arm[:, n : 2 * n], data.ddq_dq), (arm[:, 2 * n : 3 * n] + arm[:, 3 * n :], data.ddq_dv)):
            err = max(err, np.abs(ours - theirs).max() / np.abs(theirs).max())

    def pinocchio_all():
        for i in range(m):
            pin.computeABADerivatives(model, data, q[i], v[i], tau[i])

    one = pin.Model()
    jid = one.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "j")
    one.appendBodyToJoint(jid, pin.Inertia.Random(), pin.SE3.Identity())
    one_data = one.createData()
    q1, v1, t1 = np.zeros(1), np.zeros(1), np.zeros(1)

    def pinocchio_overhead():
        for _ in range(m):
            pin.computeABADerivatives(one, one_data, q1, v1, t1)

    def flexrobot_all():
        robot.dynamics_jacobians(x, u)

    t_pin = _median_time(pinocchio_all, args.repeat) / m
    t_over = _median_time(pinocchio_overhead, args.repeat) / m
    t_fr = _median_time(flexrobot_all, args.repeat) / m
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"six-axis default, {m} random states, median of {args.repeat} runs; load average {load:.2f}")
    print(f"check: flexrobot ∂q̈a/∂(q, q̇) vs Pinocchio ∂q̈/∂(q, v), 50 states: max rel. difference {err:.1e}")
    print(f"Pinocchio computeABADerivatives, per call from Python: {t_pin * 1e6:8.2f} µs")
    print(f"  of which its binding's overhead (one-joint model):   {t_over * 1e6:8.2f} µs")
    print(f"flexrobot f + ∂f/∂x + ∂f/∂w, per state of one batch:  {t_fr * 1e6:8.2f} µs")
    print(f"ratio flexrobot / Pinocchio: {t_fr / t_pin:.2f} (against Pinocchio without its overhead: {t_fr / max(t_pin - t_over, 1e-12):.2f})")


if __name__ == "__main__":
    main()
