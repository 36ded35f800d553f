"""The ``flexrobot`` command line.

Commands (``flexrobot COMMAND --help`` lists each one's options):

- ``reproduce``: the paper's study (Table 3.1, Figures 3.1–3.2) and what goes beyond
  it, and the six-axis robot with its IMU (MODEL6.md), into a Markdown report with
  figures (:func:`flexrobot.reproduce.run`; `--no-six-axis` leaves the last out,
  `--identification` adds the robot identified from its logs and tracked online).
- ``simulate``: simulate sim1–sim3 (two-axis) or six1–six3 (six-axis, MODEL6.md) on
  the robot's reference path and write the data set.
- ``filter``: run an EKF or UKF over a data set file and write the estimates.
- ``tune``: tune the EKF's covariances on data set files with a true tool position.
- ``identify``: identify the robot's physical parameters (gear stiffness, damping,
  friction, motor inertia, link mass, accelerometer mounting and bias) from data set
  files — u and z only — and write the flexibility file of the identified robot
  (:func:`flexrobot.identify`).
- ``study``: a sensitivity or robustness study (a TOML file, or a shipped one by name:
  ``sensitivity``, ``individuals``) on Dask — a local cluster of worker processes, or
  ``--scheduler tcp://HOST:PORT`` — into a Parquet data set that resumes where it
  stopped, and its Markdown report with figures (:func:`flexrobot.study`).
- ``demo``: the robot's flexible modes and the discretisation study (one-sample error
  against a fine RK4 reference, and stability, of Euler, RK4 and sub-steps).

Bad input ends the command with one line on stderr and exit status 2, not a traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any, Callable, Optional, Sequence

from . import _core
from .errors import FlexrobotError, ParameterError

__all__ = ["main"]


def _demo(args: argparse.Namespace) -> int:
    if args.urdf:
        if not args.flex:
            raise FlexrobotError("--urdf needs --flex (the joint flexibility file)")
        robot = _core.Robot.from_urdf(args.urdf, args.flex)
    else:
        robot = _core.Robot.nominal()
    # the arm angles at the reference path's first corner, for this robot's own geometry
    qa = [float(v) for v in _core.inverse_kinematics_xz(robot, [1.20, 1.05])]
    print(f"robot: {robot!r}")
    print(f"flexible modes linearised at qa = ({qa[0]:.4f}, {qa[1]:.4f}) rad (path corner (1.20, 1.05) m):")
    for m in robot.modes(qa):
        print(f"  {m['frequency_hz']:7.2f} Hz   damping {100 * m['damping_ratio']:5.2f} %")
    ts = [float(t) * 1e-3 for t in args.ts.split(",")]
    t0 = time.perf_counter()
    rows = _core.discretisation_study(robot, ts, None, args.seed)
    elapsed = time.perf_counter() - t0
    print()
    print("one-sample error against RK4 with h = 1 µs, and stability of the discrete map at rest:")
    print(f"  {'scheme':<7}{'n':>3}{'Ts ms':>7}{'f evals':>9}{'tool err µm':>14}{'state err':>11}{'ρ(∂F/∂x)':>11}  stable")
    for r in rows:
        print(
            f"  {r['scheme']:<7}{r['substeps']:>3}{1e3 * r['ts']:>7.2f}{r['evaluations']:>9}"
            f"{1e6 * r['tool_error']:>14.4g}{r['state_error']:>11.3g}{r['spectral_radius']:>11.6f}  "
            f"{'yes' if r['stable'] else 'NO'}"
        )
    print(f"\n(study took {elapsed:.2f} s)")
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from .plots import plot_deflection, plot_path
    from .simulation import simulate, tool_deflection

    data = simulate(args.scenario, None, args.seed)
    data.save(args.out)
    robot = _core.Scenario.by_name(args.scenario).nominal
    defl = tool_deflection(robot, data)
    print(f"{args.scenario}: {len(data)} samples ({data.t[-1]:.3f} s) written to {args.out}")
    n_acc = len(robot.params()["accelerometer"]["axes"])
    print(f"  peak tool deflection {1e3 * defl.max():.3f} mm, peak |accelerometer| {abs(data.a_true[:, :n_acc]).max():.2f} m/s²")
    if args.plot:
        import os

        os.makedirs(args.plot, exist_ok=True)
        if robot.n_joints == 2:
            plot_path(_core.Trajectory.reference_path(data.ts), os.path.join(args.plot, "reference_path.png"))
        plot_deflection(data.t, defl, os.path.join(args.plot, "tool_deflection.png"), title=f"Tool deflection along the reference path ({args.scenario})")
        print(f"  figures in {args.plot}/")
    return 0


def _filter(args: argparse.Namespace) -> int:
    import numpy as np

    from .data import DataSet
    from .estimation import Filter

    from .tuning import robot_of

    data = DataSet.load(args.data)
    if args.robot is None:
        robot = robot_of(data)  # the embedded robot of the data's sizes
    else:
        robot = _core.Robot.six_axis() if args.robot == "six_axis" else _core.Robot.nominal()
    f = Filter(robot, kind=args.kind, scheme=args.scheme, substeps=args.substeps, noise=args.noise, ts=data.ts, bias=args.bias)
    est = f.run(data)
    out = args.out if args.out.endswith(".npz") else args.out + ".npz"  # as np.savez names it
    np.savez(out, x=est.x, p_diag=est.p_diag, tool=est.tool, tool_cov=est.tool_cov, innovation=est.innovation, nis=est.nis)
    print(f"{f!r} on {args.data}: {len(data)} samples, estimates written to {out}")
    if data.p_true is not None:
        e = 1e3 * est.tool_error(data)
        print(f"  tool error: max {e.max():.4f} mm, mean {e.mean():.4f} mm")
    print(f"  average NIS {np.mean(est.nis):.2f} (measurement rows {int(np.max(est.n_active))})")
    return 0


def _every_50_evaluations(best: str) -> Callable[[dict[str, Any]], None]:
    """A progress callback for a search that prints a line to stderr every 50
    evaluations, the best value so far formatted by `best`."""
    last = [0]

    def progress(p: dict[str, Any]) -> None:
        if p["evaluations"] - last[0] >= 50:
            last[0] = p["evaluations"]
            print(f"  {p['evaluations']} evaluations, " + best.format(p["best"]), file=sys.stderr, flush=True)

    return progress


def _tune(args: argparse.Namespace) -> int:
    import json

    from .data import DataSet
    from .tuning import tune

    data = [DataSet.load(p) for p in args.data]
    progress = _every_50_evaluations("best objective {:.5f} mm")
    r = tune(data, scheme=args.scheme, noise=args.noise, metric=args.metric, budget=args.budget, seed=args.seed, progress=progress)
    print(f"tuned {', '.join(r.names)} on {len(data)} data set(s): {r.evaluations} evaluations, stopped: {r.reason}")
    print("  " + ", ".join(f"{n} = {v:.4g}" for n, v in zip(r.names, r.params)))
    print(f"  objective {r.initial_objective:.5f} → {r.objective:.5f} mm ({args.metric}); {len(r.minima)} local minima")
    with open(args.out, "w") as f:
        json.dump({"names": r.names, "params": r.params, "noise": r.noise, "Q": r.Q.tolist(), "R": r.R.tolist(),
                   "objective": r.objective, "reason": r.reason, "minima": r.minima, "settings": r.settings}, f, indent=1)
    print(f"  written to {args.out}")
    return 0


def _identify(args: argparse.Namespace) -> int:
    from .data import DataSet
    from .identification import identify

    if bool(args.urdf) != bool(args.flex):
        raise ValueError("--urdf and --flex go together")
    from .tuning import robot_of

    data = [DataSet.load(p) for p in args.data]
    six = args.robot == "six_axis"
    if args.robot is None and not args.urdf:
        # the embedded robot of the logs' sizes
        of_logs = robot_of(data)
        six = of_logs.n_joints == 6
        if six and of_logs.n_measurement != _core.Robot.six_axis().n_measurement:
            raise ParameterError(
                "the command line identifies the six-axis robot from logs with its gyro (12 measurement rows); "
                "for logs without it call flexrobot.identify(..., robot=Robot.six_axis().with_gyro(None))"
            )
    if args.urdf:
        robot = _core.Robot.from_urdf(args.urdf, args.flex)
        with open(args.flex) as f:
            flex = f.read()
    elif six:
        robot, flex = _core.Robot.six_axis(), _core.Robot.six_axis_description()[1]
    else:
        # the embedded two-axis robot as its URDF chain, so that it has a file to write
        robot, flex = _core.Robot.two_axis_from_urdf(), _core.Robot.two_axis_description()[1]
    progress = _every_50_evaluations("-log-likelihood per sample {:.4f}")
    params = [p.strip() for p in args.params.split(",") if p.strip()]
    r = identify(data, params, robot=robot, budget=args.budget, seed=args.seed, progress=progress)
    print(f"identified {len(r.names)} parameters from {len(data)} log(s): {r.evaluations} evaluations, stopped: {r.reason}")
    print(f"  log-likelihood {r.initial_log_likelihood:.1f} → {r.log_likelihood:.1f}")
    print(r.table())
    with open(args.out, "w") as f:
        f.write(_core.updated_flexibility_toml(flex, r.robot))
    print(f"  the identified joints and sensors written to {args.out}")
    if any(n.startswith("mass") for n in r.names):
        print("  (link masses live in the URDF and are not written to the flexibility file)")
    return 0


def _study(args: argparse.Namespace) -> int:
    from pathlib import Path

    from .study_engine import analyse, load_study, shipped_study, study

    path = Path(args.spec)
    spec = load_study(path if path.suffix == ".toml" or path.exists() else shipped_study(args.spec))
    out = Path(args.out) if args.out else Path("study-results") / spec.name
    if not args.report_only:
        try:
            res = study(spec, out=out, scheduler=args.scheduler, workers=args.workers, progress=not args.quiet)
        except KeyboardInterrupt:
            print(f"\nflexrobot study: stopped; the finished runs are in {out} (run the same command to resume)",
                  file=sys.stderr)
            return 130
        rate = res.ran / res.seconds if res.seconds > 0 else float("nan")
        print(f"study {spec.name}: {res.total} runs ({res.ran} this time, {res.failed} failed) on {res.workers} "
              f"worker(s) in {res.seconds:.1f} s ({rate:.2f} runs/s); rows in {out / 'rows'}")
    rep = analyse(out, metric=args.metric)
    for est, rows in rep.findings.items():
        if rows:
            top = rows[0]
            print(f"  {est}: base {args.metric} error {top['base']:.4g}; moved most by {top['factor']} "
                  f"({top['swing']:+.3g} at {top['at']:.3g})")
    for est, rows in rep.sobol.items():
        print(f"  {est}: largest total Sobol index {rows[0]['factor']} (ST {rows[0]['ST']:.2f})")
    for est, st in rep.individuals.items():
        print(f"  {est}: over {st['n']} individuals median {st['median']:.4g}, p95 {st['p95']:.4g}, max {st['max']:.4g}")
    print(f"report: {rep.report}")
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import SCENARIOS, Progress, run
    from .reproduce_six import SIX_SCENARIOS

    scenarios = tuple(args.scenarios.split(",")) if args.scenarios else SCENARIOS
    for s in scenarios:
        if s not in SCENARIOS:
            raise ParameterError(f"unknown scenario {s!r}; known: {', '.join(SCENARIOS)}")
    six = tuple(args.six_scenarios.split(",")) if args.six_scenarios else SIX_SCENARIOS
    for s in six:
        if s not in SIX_SCENARIOS:
            raise ParameterError(f"unknown six-axis scenario {s!r}; known: {', '.join(SIX_SCENARIOS)}")
    res = run(out=args.out, seed=args.seed, quick=args.quick, scenarios=scenarios, beyond=not args.paper_only,
              progress=Progress(quiet=args.quiet), tune_budget=args.budget,
              filters=tuple(args.filters.split(",")) if args.filters else None,
              six_axis=not args.no_six_axis, six_scenarios=six, six_tune_budget=args.six_budget,
              identification=args.identification or args.identification_six_axis,
              identification_six_axis=args.identification_six_axis)
    print("Table 3.1: max and mean tool error (mm), the paper's filter; bold/italic = best of the row\n")
    print(res["table_3_1"])
    if res["table_3_1_rk4"]:
        print("\nTable 3.1 with EKF-RK4 and B(x) torque noise (4.2), tuned\n")
        print(res["table_3_1_rk4"])
    if res["beyond"]:
        print("\nBeyond the paper: max and mean tool error (mm)\n")
        print(res["beyond"])
    if res["six_axis_table"]:
        print("\nThe six-axis robot (MODEL6.md): tool position (mm) and orientation (mrad) errors, IMU vs accelerometer only\n")
        print(res["six_axis_table"])
        print("\n" + res["six_axis"].summary)
    if res["identification"] is not None:
        ident = res["identification"]
        print("\nIdentification: mean tool error (mm) on the reference path before and after\n")
        print(ident.tables["tool"])
    print(f"\nreport: {res['report']} ({res['elapsed']:.1f} s)")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the ``flexrobot`` command line.

    Parameters
    ----------
    argv : sequence of str, optional
        The arguments after the program name; ``sys.argv[1:]`` if None.

    Returns
    -------
    int
        The exit status: 0 on success, 2 when the command failed on bad input (a
        :class:`FlexrobotError`, ``ValueError`` or ``OSError``, reported as one line on
        stderr).

    Raises
    ------
    SystemExit
        From argparse, for unknown commands or options and for ``--help``.

    Examples
    --------
    >>> from flexrobot.cli import main
    >>> main(["filter", "no-such-log.npz"])   # the error goes to stderr
    2
    """
    parser = argparse.ArgumentParser(prog="flexrobot", description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="the paper's study and what goes beyond it (the main job)")
    rep.add_argument("--out", default="flexrobot-report", help="directory of the report and figures")
    rep.add_argument("--seed", type=int, default=0)
    rep.add_argument("--quick", action="store_true", help="a shortened path and small budgets (a smoke test)")
    rep.add_argument("--scenarios", help="comma-separated subset of sim1,sim2,sim3")
    rep.add_argument("--paper-only", action="store_true", help="only Table 3.1 and its figures")
    rep.add_argument("--filters", help="comma-separated rows of the table beyond the paper: "
                     "euler,euler4,rk4,bx,ukf,bias,smoother,bound,als,heldout,tuned-rk4 (default all)")
    rep.add_argument("--budget", type=int, help="objective evaluations per tuning")
    rep.add_argument("--no-six-axis", action="store_true", help="leave out the six-axis section (MODEL6.md)")
    rep.add_argument("--six-scenarios", help="comma-separated subset of six1,six2,six3 (default all)")
    rep.add_argument("--six-budget", type=int, help="objective evaluations of the six-axis λ tuning (0: none)")
    rep.add_argument("--identification", action="store_true",
                     help="also identify sim2 and sim3 from excitation logs and track a friction step online (about a minute more)")
    rep.add_argument("--identification-six-axis", action="store_true",
                     help="the identification section with six2 and six3 too (about 40 minutes more)")
    rep.add_argument("--quiet", action="store_true", help="no progress lines")
    rep.set_defaults(run=_reproduce)
    tun = sub.add_parser("tune", help="tune the EKF's covariances on data set files with a true tool position")
    tun.add_argument("data", nargs="+", help="data set files (.npz or .csv) with p_true")
    tun.add_argument("--scheme", default="euler", choices=["euler", "rk4"])
    tun.add_argument("--noise", default="additive", choices=["additive", "torque"])
    tun.add_argument("--metric", default="norm2", choices=["norm2", "mean", "max"])
    tun.add_argument("--budget", type=int, default=600)
    tun.add_argument("--seed", type=int, default=0)
    tun.add_argument("--out", default="tuned.json")
    tun.set_defaults(run=_tune)
    idn = sub.add_parser("identify", help="identify the robot's physical parameters from data set files (u and z only)")
    idn.add_argument("data", nargs="+", help="data set files (.npz or .csv) of the robot")
    idn.add_argument("--params", required=True, help="comma-separated: k1, k3, d, fv, fc, jm, mass, com_x, com_y, com_z, inertia_xx, inertia_yy, inertia_zz, acc_bias, acc_offset, acc_rotation, gyro_bias, gyro_rotation, or one of a joint as k1[0]")
    idn.add_argument("--robot", choices=["two_axis", "six_axis"],
                     help="the embedded robot to start from (default: the one with the logs' number of joints)")
    idn.add_argument("--urdf", help="a URDF file to start from instead")
    idn.add_argument("--flex", help="the joint flexibility file (TOML) for --urdf")
    idn.add_argument("--budget", type=int, default=400)
    idn.add_argument("--seed", type=int, default=0)
    idn.add_argument("--out", default="identified.flex.toml", help="the flexibility file to write, for Robot.from_urdf")
    idn.set_defaults(run=_identify)
    stu = sub.add_parser("study", help="run a sensitivity or robustness study on Dask and write its report")
    stu.add_argument("spec", help="a study file (.toml), or a shipped study: sensitivity, individuals")
    stu.add_argument("--out", help="results directory (default study-results/NAME); resumed if it holds the study")
    stu.add_argument("--scheduler", help="address of an existing Dask scheduler, tcp://HOST:PORT (default: a local cluster)")
    stu.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    stu.add_argument("--metric", default="mean", help="the metric the report analyses (default mean)")
    stu.add_argument("--report-only", action="store_true", help="only analyse the results already in --out")
    stu.add_argument("--quiet", action="store_true", help="no progress bar")
    stu.set_defaults(run=_study)
    demo = sub.add_parser("demo", help="print the robot's modes and the discretisation study")
    demo.add_argument("--ts", default="0.25,0.5,1,2", help="sample times in ms, comma separated")
    demo.add_argument("--seed", type=int, default=0, help="seed of the test states")
    demo.add_argument("--urdf", help="a URDF file instead of the embedded robot")
    demo.add_argument("--flex", help="the joint flexibility file (TOML) for --urdf")
    demo.set_defaults(run=_demo)
    sim = sub.add_parser("simulate", help="simulate a scenario on the reference path and write the data set")
    sim.add_argument("--scenario", default="sim1", choices=["sim1", "sim2", "sim3", "six1", "six2", "six3"])
    sim.add_argument("--seed", type=int, default=0)
    sim.add_argument("--out", default="data.npz", help="data set file (.npz or .csv)")
    sim.add_argument("--plot", metavar="DIR",
                     help="also write figures to DIR: the tool deflection and, for sim1–sim3, the reference path")
    sim.set_defaults(run=_simulate)
    flt = sub.add_parser("filter", help="run a filter on a data set file and write the estimates")
    flt.add_argument("data", help="data set file (.npz or .csv): t, u, z and optionally the truth")
    flt.add_argument("--kind", default="ekf", choices=["ekf", "ukf"])
    flt.add_argument("--scheme", default="rk4", choices=["euler", "rk4"])
    flt.add_argument("--substeps", type=int, default=1)
    flt.add_argument("--noise", default="torque", choices=["additive", "torque"])
    flt.add_argument("--bias", action="store_true", help="estimate the IMU (accelerometer and gyro) biases")
    flt.add_argument("--robot", choices=["two_axis", "six_axis"],
                     help="the embedded robot the data set is of (default: the one of its sizes; six-axis without "
                     "its gyro for 9 measurement rows)")
    flt.add_argument("--out", default="estimates.npz", help="the estimates' file (.npz is added if missing)")
    flt.set_defaults(run=_filter)
    args = parser.parse_args(None if argv is None else list(argv))
    try:
        return args.run(args)
    except (FlexrobotError, ValueError, OSError) as e:
        print(f"flexrobot {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
