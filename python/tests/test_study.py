"""The study engine on Dask: runs survive a killed worker exactly once, an interrupted
study resumes to the same rows, designs have their defining properties, the analysis
finds what physics says, and bad input stops before anything runs or is written."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np
import pytest

import flexrobot
from flexrobot import StudyError
from flexrobot.study_engine import Design, Factor, StudySpec, analyse, load_results, runs, shipped_study, study
from flexrobot.study_engine.analysis import doubling_magnitude
from flexrobot.study_engine.design import design_points

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=50
    )
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


def small_spec(name: str = "small", levels: int = 4, seeds: tuple[int, ...] = (1, 2)) -> StudySpec:
    return StudySpec(
        name,
        (
            Factor("k1", "parameter", "k1", (0.0, 0.1)),
            Factor("acc_rot_y", "parameter", "acc_rotation[1]", (0.0, 0.01), mode="absolute"),
        ),
        (Design("oat", levels=levels),),
        seeds=seeds,
        estimators=("ekf_rk4_bx",),
    )


def _rows(table) -> list[dict]:
    d = table.to_pydict()
    d.pop("seconds")
    return [dict(zip(d, vals)) for vals in zip(*d.values())]


def test_a_killed_worker_loses_no_run_and_repeats_none(client, tmp_path):
    spec = small_spec("killed", levels=4)
    pids = client.run(os.getpid)
    victim = sorted(pids.values())[0]
    killed = []

    def kill_once(done: int, total: int) -> None:
        if done == 3 and not killed:
            os.kill(victim, signal.SIGKILL)
            killed.append(done)

    res = study(spec, client=client, out=tmp_path / "r", progress=kill_once)
    table = res.table()
    assert killed, "the worker was not killed mid-study"
    ids = table.column("run_id").to_pylist()
    assert sorted(ids) == list(range(res.total)) == [r.run_id for r in runs(spec)]
    assert table.num_rows == res.total
    assert all(e is None for e in table.column("error").to_pylist())
    # the files hold each run exactly once, not only the deduplicated table
    import pyarrow.parquet as pq

    raw = [i for p in sorted((tmp_path / "r" / "rows").glob("*.parquet")) for i in pq.read_table(p).column("run_id").to_pylist()]
    assert sorted(raw) == list(range(res.total))


def test_an_interrupted_study_resumes_to_the_rows_of_an_uninterrupted_one(client, tmp_path):
    spec = small_spec("resumed", levels=3)
    whole = study(spec, client=client, out=tmp_path / "whole", progress=False).table()

    def stop(done: int, total: int) -> None:
        if done == 4:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        study(spec, client=client, out=tmp_path / "parts", progress=stop)
    partial = load_results(tmp_path / "parts")
    assert 4 <= partial.num_rows < whole.num_rows
    res = study(spec, client=client, out=tmp_path / "parts", progress=False)
    assert res.ran == whole.num_rows - partial.num_rows
    assert _rows(res.table()) == _rows(whole)


def test_an_unmeasured_sensor_axis_has_no_effect_and_stiffness_dominates(client, tmp_path):
    # the planar accelerometer measures x and z: a bias on its y axis cannot reach the
    # filter, so every level gives bit-identical errors and a zero total Sobol index,
    # while a stiffness error of up to 10 % moves the tool estimate by its deflection
    spec = StudySpec(
        "physics",
        (
            Factor("k1", "parameter", "k1", (0.0, 0.1)),
            Factor("acc_bias_y", "parameter", "acc_bias[1]", (0.0, 0.5), mode="absolute"),
        ),
        (Design("oat", levels=3), Design("sobol", samples=8)),
        seeds=(3,),
        estimators=("ekf_rk4_bx",),
    )
    study(spec, client=client, out=tmp_path / "p", progress=False)
    rep = analyse(tmp_path / "p")
    flat = rep.curves["ekf_rk4_bx"]["acc_bias_y"]["mean"]
    assert np.all(flat == flat[0])
    k1 = rep.curves["ekf_rk4_bx"]["k1"]["mean"]
    assert k1[-1] > 10 * k1[0]
    # Saltelli's blocks are (A, A with k1 of B, A with acc_bias_y of B, B): with only k1
    # mattering, the third row is A's error and the second B's, to the bit
    table = load_results(tmp_path / "p").to_pydict()
    y = [v for v, part in zip(table["ekf_rk4_bx.mean"], table["part"]) if part == "sobol"]
    blocks = np.array(y).reshape(8, 4)
    assert np.array_equal(blocks[:, 2], blocks[:, 0]) and np.array_equal(blocks[:, 1], blocks[:, 3])
    st = {r["factor"]: r["ST"] for r in rep.sobol["ekf_rk4_bx"]}
    assert st["acc_bias_y"] == 0.0
    assert st["k1"] > 0.5
    assert rep.report.exists() and "k1" in rep.report.read_text()
    assert all(p.exists() for p in rep.figures)


def test_the_designs_have_their_defining_properties():
    fs = tuple(Factor(n, "parameter", "k1", (0.0, 1.0)) for n in ("a", "b", "c"))
    lhs = design_points(StudySpec("l", fs, (Design("lhs", samples=10),)), 0)
    for name in ("a", "b", "c"):
        strata = sorted(int(p[name] * 10) for p in lhs)
        assert strata == list(range(10)), "each stratum of a Latin hypercube is used once"
    sob = design_points(StudySpec("s", fs, (Design("sobol", samples=16),)), 0)
    assert len(sob) == 16 * (3 + 2)
    grid = design_points(StudySpec("g", fs, (Design("grid", levels={"a": 2, "b": 3, "c": 1}),)), 0)
    assert len(grid) == 6 and len({(p["a"], p["b"]) for p in grid}) == 6
    oat = design_points(StudySpec("o", fs, (Design("oat", levels=5, factors=("b",)),)), 0)
    assert [p["b"] for p in oat] == [0.0, 0.25, 0.5, 0.75, 1.0] and all(p["a"] == 0.0 for p in oat)
    again = design_points(StudySpec("l", fs, (Design("lhs", samples=10),)), 0)
    assert again == lhs, "the same spec gives the same design"
    # a one-at-a-time curve stands on its base point even when no level hits it
    noise = Factor("acc", "noise", "accelerometer", (0.5, 3.0), mode="scale", base=1.0)
    assert [p["acc"] for p in design_points(StudySpec("n", (noise,), (Design("oat", levels=2),)), 0)] == [0.5, 1.0, 3.0]


def test_doubling_magnitude_interpolates_between_levels():
    x = np.array([-0.2, -0.1, 0.0, 0.1, 0.2])
    y = 1.0 + 40.0 * x**2  # 1.4 at ±0.1, 2.6 at ±0.2: twice the base between them
    assert abs(doubling_magnitude(x, y, 0.0)) == pytest.approx(0.15, rel=1e-12)
    assert doubling_magnitude(x, np.where(x < 0, 1.0, y), 0.0) == pytest.approx(0.15, rel=1e-12)
    assert np.isnan(doubling_magnitude(x, 1.0 + 0 * x, 0.0))


def test_the_shipped_studies_load_with_their_run_counts():
    sens = flexrobot.load_study(shipped_study("sensitivity"))
    assert len(sens.factors) == 12
    assert len(runs(sens)) == 12 * 7 * 3 + 64 * (12 + 2) * 1
    ind = flexrobot.load_study(shipped_study("individuals"))
    assert len(runs(ind)) == 200
    assert (Path(__file__).parents[2] / "studies" / "sensitivity.toml").resolve() == shipped_study("sensitivity").resolve()


@pytest.mark.parametrize(
    "factor, message",
    [
        (Factor("k9", "parameter", "k9", (0.0, 0.1)), "unknown quantity"),
        (Factor("k1", "parameter", "k1", (-2e6, 0.0), mode="absolute"), "not physical"),
        (Factor("gyro", "noise", "gyro", (0.0, 2.0), base=1.0), "no gyro"),
        (Factor("k1", "parameter", "k1", (-1.5, 0.0)), "zero or negative"),
    ],
)
def test_bad_factors_are_named_before_anything_is_written(tmp_path, factor, message):
    out = tmp_path / "never"
    with pytest.raises(StudyError, match=message):
        study(StudySpec("bad", (factor,), (Design("oat", levels=2),)), out=out, progress=False)
    assert not out.exists()


def test_an_unreachable_path_is_named_before_any_run(tmp_path):
    spec = StudySpec(
        "far", (Factor("center_x", "path", "center_x", (1.3, 4.0)),), (Design("oat", levels=2),),
        path={"kind": "circle", "center_z": 0.85, "radius": 0.05},
    )
    with pytest.raises(StudyError, match=r"center_x = 4"):
        study(spec, out=tmp_path / "never", progress=False)
    assert not (tmp_path / "never").exists()


def test_an_unreachable_scheduler_and_a_foreign_results_directory_are_errors(client, tmp_path):
    with pytest.raises(StudyError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9"):
        study(small_spec(), out=tmp_path / "never", scheduler="tcp://127.0.0.1:9", progress=False)
    assert not (tmp_path / "never").exists()
    study(small_spec("one", levels=2, seeds=(1,)), client=client, out=tmp_path / "r", progress=False)
    with pytest.raises(StudyError, match="holds another study"):
        study(small_spec("two", levels=2, seeds=(1,)), client=client, out=tmp_path / "r", progress=False)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "x.txt").write_text("mine")
    with pytest.raises(StudyError, match="not empty"):
        study(small_spec(), client=client, out=tmp_path / "junk", progress=False)


def test_specs_that_could_only_fail_later_are_refused_up_front():
    k1 = (Factor("k1", "parameter", "k1", (0.0, 0.1)),)
    with pytest.raises(StudyError, match="ukf cannot be tuned"):
        StudySpec("t", k1, (Design("oat"),), estimators=("ukf",), tune=True)
    with pytest.raises(StudyError, match="pcrb_ratio"):
        StudySpec("p", (Factor("acc", "noise", "accelerometer", (0.5, 2.0), mode="scale", base=1.0),),
                  (Design("oat"),), metrics=("pcrb_ratio",))
    with pytest.raises(StudyError, match="1/3"):
        StudySpec("i", (Factor("ind", "individual", 0.4, (0, 9), mode="absolute", integer=True),), (Design("grid"),))


def test_bad_study_files_name_the_key(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[study]\nname = "x"\nrobot = "three_axis"\n[[factor]]\nname = "k1"\nparameter = "k1"\nrange = [0, 0.1]\n[[design]]\nkind = "oat"\n')
    with pytest.raises(StudyError, match="three_axis"):
        flexrobot.load_study(f)
    f.write_text('[study]\nname = "x"\n[[factor]]\nname = "k1"\nparameter = "k1"\nrange = [0, 0.1]\nspeed = 3\n[[design]]\nkind = "oat"\n')
    with pytest.raises(StudyError, match="unknown key.*speed"):
        flexrobot.load_study(f)
    f.write_text("[study\n")
    with pytest.raises(StudyError, match="not valid TOML"):
        flexrobot.load_study(f)
    with pytest.raises(StudyError, match="cannot read"):
        flexrobot.load_study(tmp_path / "missing.toml")
    # a design name that is not a string (a TypeError escaped; found by the long fuzz run)
    f.write_text('[study]\nname = "x"\n[[factor]]\nname = "k1"\nparameter = "k1"\nrange = [0, 0.1]\n[[design]]\nname = 6\nkind = "oat"\n')
    with pytest.raises(StudyError, match="design 6: a name of letters"):
        flexrobot.load_study(f)
    # a design seed of inf or nan (OverflowError, ValueError) and seeds that are no list
    for key, bad, message in [("design_seed", "inf", "design_seed"), ("design_seed", "nan", "design_seed"),
                              ("seeds", "3", "seeds must be a list")]:
        f.write_text(f'[study]\nname = "x"\n{key} = {bad}\n[[factor]]\nname = "k1"\nparameter = "k1"\nrange = [0, 0.1]\n[[design]]\nkind = "oat"\n')
        with pytest.raises(StudyError, match=message):
            flexrobot.load_study(f)


def test_the_command_runs_a_study_file_and_writes_its_report(tmp_path, capsys):
    from flexrobot.cli import main

    f = tmp_path / "tiny.toml"
    f.write_text(
        '[study]\nname = "tiny"\nseeds = [1]\nestimators = ["paper"]\n'
        '[[factor]]\nname = "fv"\nparameter = "fv"\nrange = [0.0, 0.2]\n'
        '[[design]]\nkind = "oat"\nlevels = 2\n'
    )
    assert main(["study", str(f), "--out", str(tmp_path / "out"), "--workers", "1", "--quiet"]) == 0
    text = capsys.readouterr().out
    assert "study tiny: 2 runs" in text and (tmp_path / "out" / "report.md").exists()
    assert main(["study", str(tmp_path / "missing.toml")]) == 2


def test_a_run_reports_nees_and_the_bound_ratio_and_can_tune_first(client, tmp_path):
    # sim1's truth (no factor moves it at x = 0): EKF-RK4 B(x) is consistent there, its
    # RMS error at least the posterior Cramér–Rao bound and near it (1.07× on the whole
    # path in the report); a tuned run (λ on the run's own data) gives finite metrics too
    spec = StudySpec(
        "metrics",
        (Factor("fv", "parameter", "fv", (0.0, 0.0)),),
        (Design("grid", levels=1),),
        seeds=(1,),
        estimators=("ekf_rk4_bx", "paper"),
        metrics=("mean", "rms", "nees", "pcrb_ratio"),
    )
    row = study(spec, client=client, out=tmp_path / "m", progress=False).table().to_pylist()[0]
    assert row["error"] is None
    assert 1.0 <= row["ekf_rk4_bx.pcrb_ratio"] < 1.5
    assert row["paper.pcrb_ratio"] > row["ekf_rk4_bx.pcrb_ratio"]
    assert 4.0 < row["ekf_rk4_bx.nees"] < 16.0  # 8 states
    tuned = StudySpec(
        "tuned", spec.factors, spec.designs, seeds=(1,), estimators=("paper",), metrics=("mean",),
        tune=True, tune_budget=12,
    )
    trow = study(tuned, client=client, out=tmp_path / "t", progress=False).table().to_pylist()[0]
    assert trow["error"] is None and 0 < trow["paper.mean"] < 1.0
