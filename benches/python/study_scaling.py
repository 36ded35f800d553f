"""How a study scales on Dask: runs per second with 1 and 2 worker processes, and the
per-task overhead against the bare simulate + filter time.

    python benches/python/study_scaling.py [--runs 48]

The study: the two-axis robot on its reference path with a k1 error over `--runs`
one-at-a-time levels, the paper's filter and EKF-RK4 B(x) per run. The bare time is
what a run computes, with nothing of the study around it: the same simulations and
filter runs, one after another in this process, from scenarios built beforehand. The
overhead is everything else a task does — rebuilding its spec, robot and scenario,
Dask's scheduling and transfer, the Parquet rows. Each cluster is started before its
clock starts, so the figures are of the study, not of the cluster's start-up. Report
the ratios of one run: the machine is shared.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import distributed

import flexrobot
from flexrobot.study_engine import Design, Factor, StudySpec, runs, study
from flexrobot.study_engine.spec import ESTIMATORS
from flexrobot.study_engine.task import build_path, build_scenario, run_task


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=48)
    args = ap.parse_args()
    spec = StudySpec(
        "scaling",
        (Factor("k1", "parameter", "k1", (0.0, 0.2)),),
        (Design("oat", levels=args.runs),),
        seeds=(1,),
        estimators=("paper", "ekf_rk4_bx"),
    )
    all_runs = runs(spec)
    print(f"{len(all_runs)} runs; load average {os.getloadavg()[0]:.2f}")
    run_task(spec.to_dict(), all_runs[0].to_dict())  # warm the process (imports, first touch)
    work = []
    for r in all_runs:
        scenario = build_scenario(spec, r.values)
        filters = [flexrobot.Filter(scenario.nominal, **ESTIMATORS[e]) for e in spec.estimators]
        work.append((scenario, build_path(spec, r.values), r.seed, filters))
    t = time.perf_counter()
    for scenario, path, seed, filters in work:
        data = flexrobot.simulate(scenario, path, seed=seed)
        for f in filters:
            f.run(data).tool_error(data)
    bare = (time.perf_counter() - t) / len(all_runs)
    print(f"bare simulate + filters, in this process: {bare * 1e3:.1f} ms per run ({1 / bare:.2f} runs/s)")
    rates = {}
    for n in (1, 2):
        with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                      dashboard_address=":0", silence_logs=50) as cluster, \
                distributed.Client(cluster) as client, tempfile.TemporaryDirectory() as out:
            client.run(lambda: __import__("flexrobot").Robot.nominal() and None)  # import on every worker first
            t = time.perf_counter()
            res = study(spec, client=client, out=out, progress=False)
            wall = time.perf_counter() - t
            assert res.failed == 0 and res.ran == len(all_runs)
            rates[n] = len(all_runs) / wall
            per_run = wall * n / len(all_runs)
            print(f"{n} worker(s): {wall:.1f} s, {rates[n]:.2f} runs/s; per run and worker {per_run * 1e3:.1f} ms, "
                  f"overhead {100 * (per_run - bare) / bare:+.1f} % against bare")
    print(f"speed-up with 2 workers: {rates[2] / rates[1]:.2f}×; load average {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
