"""Identification from the robot's own logs, measured: what ``flexrobot.identify``
recovers on sim2 and sim3, what that does to the tool error, and what it costs.

    python benches/python/identification.py [--skip-speed] [--six-axis]

- The report's section (:func:`flexrobot.reproduce_identification.run`, seed 1): sim2's
  22 parameters (k1, k3, d, fv, fc, Jm of both joints, the second link's mass, the
  accelerometer's bias, offset and rotation) from a separate excitation log (30 random
  rest-to-rest moves, about 10 s, seed 12, simulated with seed 8; u and z only), then
  the reference path (seed 1) filtered by EKF-RK4 B(x) with the nominal, identified
  and true robots; sim3's accelerometer from the same moves; the online friction step.
- Six-axis (``--six-axis``, many minutes): six3's accelerometer and gyro (15
  parameters) and six2's joints, spindle mass, centre of mass along the flange and moments
  of inertia (com_x[5], inertia_*[5]: the chain's last link merges the spindle and the
  tool, flange axis x) (41), from multisine excitations (6 s for six3, 21 s with the
  wrist at its rate limit for six2); the tool error on their reference paths before
  and after.
- Speed: ten parameters on logs of 2.5, 5 and 10 s (random moves of sim2), the time of
  one identification and of one likelihood evaluation (linear in the length?).

The tests in ``python/tests/test_identification.py`` assert the same scenarios; this
script prints the numbers. This is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import time

import flexrobot
from flexrobot import reproduce_identification

TS = 5e-4
BOX = reproduce_identification.BOX


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--skip-speed", action="store_true", help="leave out the timing at three log lengths")
    ap.add_argument("--out", default="identification-figures", help="directory of the section's figures")
    ap.add_argument("--six-axis", action="store_true", help="also six2 and six3 from multisine excitations (about 40 minutes)")
    args = ap.parse_args()
    nominal = flexrobot.Robot.nominal()
    s2 = flexrobot.scenario("sim2")
    sec = reproduce_identification.run(out=args.out, seed=1, progress=print)
    for name in ("sim2", "sim3"):
        r = sec.results[name]
        print(f"\n{name}: {len(r.names)} parameters from a {sec.log_seconds[name]:.1f} s log in {sec.seconds[name]:.1f} s, "
              f"{r.evaluations} filter runs, stopped: {r.reason}")
        print(sec.tables[name])
    print("\nmean tool error (mm), reference path seed 1, EKF-RK4 B(x)")
    print(sec.tables["tool"])
    print(f"sim1: {1e3 * sec.tool_errors['sim1']['nominal']:.4f} mm; online fv step tracked in {sec.tracking}")

    if args.six_axis:
        six_axis()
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


def six_axis() -> None:
    """six3 (sensor errors: 15 parameters of the accelerometer and the gyro) and six2
    (model errors: every joint's k1, k3, d, fv, fc, Jm and the spindle's mass and centre
    of mass along the flange axis, the chain link's x, and its moments of inertia, 41
    parameters) from multisine excitations (6 s; 21 s with the wrist at its rate limit for
    six2) (reproduce_identification.identify_six_axis, the report's six-axis part):
    what identify recovers, and the tool error on each scenario's reference path before
    and after, against six1's."""
    six = reproduce_identification.identify_six_axis(progress=print)
    e1 = six["errors"]["six1"]["nominal"]
    print(f"six1 reference path, EKF-RK4 B(x): mean tool error {e1 * 1e3:.4f} mm")
    for name, r in six["results"].items():
        print(f"{name}: {len(r.names)} parameters in {six['seconds'][name]:.1f} s, {r.evaluations} filter runs, stopped: {r.reason}")
        print(six["tables"][name])
        for label, err in six["errors"][name].items():
            print(f"  {name} reference path, EKF-RK4 B(x), {label} robot: mean tool error {err * 1e3:.4f} mm ({err / e1:.2f}× six1)")


if __name__ == "__main__":
    main()
