"""Online parameter tracking, measured: how fast ``Filter(estimate=["fv"])`` follows a
step of the viscous motor friction, what it does to the tool error, and what it costs.

    python benches/python/online_parameters.py

- Step: sim1's robot whose viscous friction steps up by 20 % on both joints 0.8 s into
  the reference path (``Scenario.with_change``), seeds 1–5. EKF-RK4 and UKF-RK4 with the
  torque noise B(x), ``estimate=["fv"]``, for three random-walk settings. The tracking
  time is from the step until the estimate is within 20 % of the step of the new value
  for good; the tool error is compared with the same filter that keeps the nominal
  friction, and with the unchanged sim1.
- Six-axis: six1 with every joint's fv +20 % from 1 s on, EKF-RK4 ``estimate=["fv"]``.
- Cost: wall time per sample of a whole-log run in Python (one call into Rust), with and
  without the parameter states. The per-step cost without Python is the criterion bench
  ``cargo bench --bench filters -- estimate``.

The tests in ``python/tests/test_online_parameters.py`` assert the step; this script
prints the numbers. This is a benchmark script, not a test.
"""

from __future__ import annotations

import time

import numpy as np

import flexrobot
from flexrobot.reproduce_identification import tracking_time

STEP_AT = 0.8


def two_axis() -> None:
    nominal = flexrobot.Robot.nominal()
    fv = [j["viscous_friction"] for j in nominal.params()["joints"]]
    hot = nominal.with_joints([{"viscous_friction": 1.2 * v} for v in fv])
    sc = flexrobot.scenario("sim1").with_change(STEP_AT, hot)
    print(f"two-axis: fv {fv} Nm s/rad → ×1.2 at t = {STEP_AT} s; tracking time to within 20 % of the step")
    for kind in ["ekf", "ukf"]:
        for walk in [0.02, 0.05, 0.1]:
            times, errs, fixed_errs, plain_errs = [], [], [], []
            for seed in range(1, 6):
                data = flexrobot.simulate(sc, seed=seed)
                f = flexrobot.Filter(kind=kind, scheme="rk4", noise="torque", estimate=["fv"], parameter_walk=walk)
                est = f.run(data)
                for i, (name, (value, _)) in enumerate(f.parameter_estimates(est).items()):
                    times.append(tracking_time(data.t, value, 1.2 * fv[i], 0.2 * fv[i], STEP_AT))
                errs.append(est.tool_error(data).mean())
                fixed = flexrobot.Filter(kind=kind, scheme="rk4", noise="torque")
                fixed_errs.append(fixed.run(data).tool_error(data).mean())
                plain = flexrobot.simulate("sim1", seed=seed)
                plain_errs.append(fixed.run(plain).tool_error(plain).mean())
            print(
                f"  {kind} walk {walk:4.2f}/√s: tracked in {np.median(times):.3f} s median, {max(times):.3f} s worst "
                f"(of {len(times)}); tool error {1e3 * np.mean(errs):.4f} mm vs {1e3 * np.mean(fixed_errs):.4f} mm "
                f"keeping the nominal fv, {1e3 * np.mean(plain_errs):.4f} mm on unchanged sim1"
            )


def six_axis() -> None:
    nominal = flexrobot.Robot.six_axis()
    fv = [j["viscous_friction"] for j in nominal.params()["joints"]]
    hot = nominal.with_joints([{"viscous_friction": 1.2 * v} for v in fv])
    sc = flexrobot.scenario("six1").with_change(1.0, hot)
    data = flexrobot.simulate(sc, seed=1)
    f = flexrobot.Filter(nominal, scheme="rk4", noise="torque", estimate=["fv"])
    t0 = time.perf_counter()
    est = f.run(data)
    wall = time.perf_counter() - t0
    times = [tracking_time(data.t, v, 1.2 * fv[i], 0.2 * fv[i], 1.0) for i, (v, _) in enumerate(f.parameter_estimates(est).values())]
    fixed = flexrobot.Filter(nominal, scheme="rk4", noise="torque").run(data)
    print(
        f"six-axis six1, every fv ×1.2 at 1 s ({data.t[-1]:.1f} s log): tracking times per joint {np.round(times, 3).tolist()} s; "
        f"tool error {1e3 * est.tool_error(data).mean():.4f} mm vs {1e3 * fixed.tool_error(data).mean():.4f} mm fixed; "
        f"{1e6 * wall / len(data):.1f} µs/sample"
    )


def cost() -> None:
    data = flexrobot.simulate("sim1", seed=1)
    rows = []
    for kind in ["ekf", "ukf"]:
        for est in [None, ["fv"], ["k1", "k3", "d", "fv", "fc", "jm"]]:
            f = flexrobot.Filter(kind=kind, scheme="rk4", noise="torque", estimate=est)
            best = min(_timed(f, data) for _ in range(5))
            rows.append((kind, "none" if est is None else ",".join(est), 1e6 * best / len(data)))
    base = {k: v for k, e, v in rows if e == "none"}
    print("cost per sample (whole-log run, best of 5, one run of this script):")
    for kind, est, us in rows:
        print(f"  {kind} estimating {est:18s} {us:7.2f} µs  ({us / base[kind]:.2f}× none)")


def _timed(f: flexrobot.Filter, data: flexrobot.DataSet) -> float:
    t0 = time.perf_counter()
    f.run(data)
    return time.perf_counter() - t0


if __name__ == "__main__":
    two_axis()
    six_axis()
    cost()
