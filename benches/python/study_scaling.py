"""How a study scales on Dask: runs per second with 1 and 2 worker processes, and the
per-task overhead against the bare simulate + filter time.

    python benches/python/study_scaling.py [--runs 48]

The study: the two-axis robot on its reference path with a k1 error over `--runs`
one-at-a-time levels, the paper's filter and EKF-RK4 B(x) per run. The bare time is
what a run computes, with nothing of the study around it: the same simulations and
filter runs, one after another in this process, from scenarios built beforehand. The
overhead is everything else a task does — rebuilding its spec, robot and scenario,
Dask's scheduling and transfer, the Parquet rows. It is also measured against the
runs' own time inside the workers (the ``seconds`` column, timed from the rebuilding of
the scenario to the last metric), which leaves Dask's part and the rows, and does not
depend on how fast this process happened to be. Each cluster is started before its
clock starts, so the figures are of the study, not of the cluster's start-up. Report
the ratios of one run: the machine is shared.

The ceiling: the same bare loop in 1 and in 2 plain processes at once (no Dask), split
evenly. On a machine whose two cores are one physical core's hyper-threads, or one
whose other tenants are busy, that ceiling is below 2×, and the study's speed-up is
measured against it too.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import tempfile
import time

import distributed

import flexrobot
from flexrobot.study_engine import Design, Factor, StudySpec, runs, study
from flexrobot.study_engine.spec import ESTIMATORS
from flexrobot.study_engine.task import build_path, build_scenario, run_task


def _build_work(spec: StudySpec, chosen) -> list:
    work = []
    for r in chosen:
        scenario = build_scenario(spec, r.values)
        filters = [flexrobot.Filter(scenario.nominal, **ESTIMATORS[e]) for e in spec.estimators]
        work.append((scenario, build_path(spec, r.values), r.seed, filters))
    return work


def _bare_loop(work) -> None:
    for scenario, path, seed, filters in work:
        data = flexrobot.simulate(scenario, path, seed=seed)
        for f in filters:
            f.run(data).tool_error(data)


def _bare_process(spec_dict, run_indices, barrier) -> tuple[float, float]:
    """One plain process of the ceiling: build its share, wait for the others, time it."""
    spec = StudySpec.from_dict(spec_dict)
    all_runs = runs(spec)
    work = _build_work(spec, [all_runs[i] for i in run_indices])
    _bare_loop(work[:1])  # warm this process
    barrier.wait()
    t0 = time.time()
    _bare_loop(work)
    return t0, time.time()


def ceiling_rate(spec: StudySpec, n_runs: int, n_procs: int) -> float:
    """Runs per second of the bare loop in `n_procs` plain processes started together."""
    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager, ctx.Pool(n_procs) as pool:
        barrier = manager.Barrier(n_procs)
        shares = [list(range(i, n_runs, n_procs)) for i in range(n_procs)]
        spans = pool.starmap(_bare_process, [(spec.to_dict(), share, barrier) for share in shares])
    return n_runs / (max(e for _, e in spans) - min(s for s, _ in spans))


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
    work = _build_work(spec, all_runs)
    t = time.perf_counter()
    _bare_loop(work)
    bare = (time.perf_counter() - t) / len(all_runs)
    print(f"bare simulate + filters, in this process: {bare * 1e3:.1f} ms per run ({1 / bare:.2f} runs/s)")
    ceiling = {n: ceiling_rate(spec, len(all_runs), n) for n in (1, 2)}
    print(f"ceiling, the bare loop in plain processes: 1: {ceiling[1]:.2f} runs/s, 2: {ceiling[2]:.2f} runs/s "
          f"({ceiling[2] / ceiling[1]:.2f}×)")
    rates, in_tasks = {}, {}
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
            # the runs' own wall time, measured in the task around the simulation and the
            # filters: what is left of the workers' time is Dask's and the study's
            in_task = float(sum(res.table()["seconds"].to_pylist())) / len(all_runs)
            in_tasks[n] = in_task
            print(f"{n} worker(s): {wall:.1f} s, {rates[n]:.2f} runs/s; per run and worker {per_run * 1e3:.1f} ms, "
                  f"overhead {100 * (per_run - bare) / bare:+.1f} % against bare; the runs themselves "
                  f"{in_task * 1e3:.1f} ms, so {100 * (per_run - in_task) / in_task:+.1f} % is the study's")
    print(f"speed-up with 2 workers: {rates[2] / rates[1]:.2f}× (the machine's ceiling {ceiling[2] / ceiling[1]:.2f}×); "
          f"2 workers reach {100 * rates[2] / ceiling[2]:.0f} % of 2 plain processes' rate; "
          f"load average {os.getloadavg()[0]:.2f}")
    # two runs at once each take longer than one alone when the cores share a physical
    # core, caches or memory bandwidth, or the machine's other tenants: the speed-up
    # Dask's distribution itself gives is the measured one times that slowdown
    slowdown = in_tasks[2] / in_tasks[1]
    print(f"a run alone {in_tasks[1] * 1e3:.1f} ms, two at once {in_tasks[2] * 1e3:.1f} ms each ({slowdown:.2f}×): "
          f"the distribution's speed-up without the machine's slowdown {rates[2] / rates[1] * slowdown:.2f}×")


if __name__ == "__main__":
    main()
