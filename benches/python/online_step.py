"""What one online ``Filter.step`` from Python costs against the native step.

    python benches/python/online_step.py [--repeat 20 --samples 2000]

For each filter, on one simulated log (sim1 two-axis, six1 six-axis), per sample:

- native: ``Filter.step_batch(z, u)`` over the whole log — one call into Rust, then
  ``OnlineFilter::step`` per sample natively (update, divergence check, predict), as a
  Rust caller of the online filter gets it;
- Python: ``Filter.reset`` then ``Filter.step(z[k], u[k])`` in a Python loop over the same
  samples: the same native step plus one crossing per sample;
- for reference, ``Filter.run(data)``: the batch filter, which also computes the tool
  position, its covariance and the NEES per sample.

Each figure is the best of ``--repeat`` interleaved rounds over the log's first
``--samples`` samples, all in one run (the machine is shared).
The overhead is Python − native: the crossing (argument conversion and checks, the
mutex, the new NumPy array of the result); the native step allocates nothing
(``tests/real_time_path_allocates_nothing.rs``). This is a benchmark script, not a test.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import flexrobot


def measure(name: str, f: flexrobot.Filter, data: flexrobot.DataSet, repeat: int, samples: int) -> None:
    n = min(samples, len(data))
    x0, P0 = f.prior(data)
    z, u = np.ascontiguousarray(data.z[:n]), np.ascontiguousarray(data.u[:n])
    part = data.slice(0, n)

    def online() -> None:
        f.reset(x0, P0)
        step = f.step
        for k in range(n):
            step(z[k], u[k])

    def batch() -> None:
        f.reset(x0, P0)
        f.step_batch(z, u)

    def run() -> None:
        f.run(part)

    # interleaved rounds, the best of each kept: the machine's slow phases hit all three
    best = {fun: np.inf for fun in (run, batch, online)}
    for _ in range(repeat):
        for fun in best:
            t0 = time.perf_counter()
            fun()
            best[fun] = min(best[fun], time.perf_counter() - t0)
    t_run, t_native, t_python = (best[fun] / n for fun in (run, batch, online))
    # the same numbers either way (Filter.step's documented promise)
    f.reset(x0, P0)
    xs, _ = f.step_batch(z, u)
    f.reset(x0, P0)
    last = [f.step(z[k], u[k])[0] for k in range(n)][-1]
    assert np.array_equal(last, xs[-1]), name
    print(
        f"{name:<28}{n:>7}{t_run * 1e6:>10.2f}{t_native * 1e6:>10.2f}{t_python * 1e6:>10.2f}"
        f"{(t_python - t_native) * 1e6:>12.2f}{t_python / t_native:>9.2f}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=20, help="interleaved rounds; the best of each is kept")
    ap.add_argument("--samples", type=int, default=2000, help="samples of the log per round")
    args = ap.parse_args()
    sim1 = flexrobot.simulate("sim1", seed=1)
    six1 = flexrobot.simulate("six1", seed=1)
    six = flexrobot.Robot.six_axis()
    print("time per sample, µs: run = the batch filter; native = step_batch; Python = step per call")
    print(f"{'filter':<28}{'samples':>7}{'run':>10}{'native':>10}{'Python':>10}{'overhead':>12}{'ratio':>9}")
    measure("two-axis EKF-Euler additive", flexrobot.Filter(scheme="euler", noise="additive"), sim1, args.repeat, args.samples)
    measure("two-axis EKF-RK4 B(x)", flexrobot.Filter(scheme="rk4", noise="torque"), sim1, args.repeat, args.samples)
    measure("two-axis UKF-RK4", flexrobot.Filter(kind="ukf", scheme="rk4", noise="torque"), sim1, args.repeat, args.samples)
    measure("six-axis EKF-RK4 B(x)", flexrobot.Filter(six, scheme="rk4", noise="torque"), six1, args.repeat, args.samples)


if __name__ == "__main__":
    main()
