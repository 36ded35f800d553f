"""Inputs as a researcher gives them: a single name for a list of names, a scalar limit
for every joint, NumPy values where a tuple is documented, a CSV with its columns in
another order or cells left empty, a float32 time column, a file name without its
suffix. Each is either taken for what it plainly means or refused by name."""

from __future__ import annotations

import ast
import pathlib
import re

import numpy as np
import pytest

import flexrobot
from flexrobot import DataError, DataSet, ParameterError

TS = 5e-4


@pytest.fixture(scope="module")
def sim1_short() -> DataSet:
    return flexrobot.simulate("sim1", seed=1).slice(0, 400)


def write_csv(path: pathlib.Path, header: list[str], rows: list[list[str]]) -> pathlib.Path:
    path.write_text(",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows), encoding="utf-8")
    return path


# -- 1. a single parameter name is a list of one ---------------------------------------


def test_a_single_parameter_name_means_that_one_name(sim1_short):
    both_joints = ["k1[0]", "k1[1]"]  # "k1" is every joint's stiffness, two joints here
    r = flexrobot.identify(sim1_short, "k1", budget=3, check_discretisation=False)
    assert r.names == both_joints
    assert flexrobot.excitation_information(sim1_short, "k1").names == both_joints
    assert flexrobot.excitation_information(sim1_short, np.array(["k1", "fv"])).names == both_joints + ["fv[0]", "fv[1]"]
    assert flexrobot.plan_excitation("k1", moves=2, candidates=1).names == both_joints
    with pytest.raises(ParameterError, match=r"params .* got \[3\]"):
        flexrobot.excitation_information(sim1_short, [3])


# -- 2. tune's noise form is checked as the filter's is --------------------------------


@pytest.mark.parametrize("noise", ["Torque", "bx"])
def test_tune_refuses_an_unknown_noise_form_as_the_filter_does(sim1_short, noise):
    with pytest.raises(ParameterError) as by_filter:
        flexrobot.Filter(noise=noise)
    with pytest.raises(ParameterError) as by_tune:
        flexrobot.tune(sim1_short.slice(0, 50), noise=noise, budget=10, n_samples=2, n_starts=1)
    assert str(by_tune.value) == str(by_filter.value)
    assert repr(noise).strip("'") in str(by_tune.value)


# -- 3. CSV columns are ordered by their number ----------------------------------------


def test_csv_columns_are_taken_by_their_number_not_their_place(tmp_path):
    header = ["t", "u1", "u0", "z0", "z3", "z1", "z2"]
    rows = [[f"{k * TS!r}", f"{100 + k}", f"{200 + k}", f"{k}", f"{30 + k}", f"{10 + k}", f"{20 + k}"] for k in range(4)]
    d = DataSet.load(write_csv(tmp_path / "shuffled.csv", header, rows))
    k = np.arange(4.0)
    np.testing.assert_array_equal(d.u, np.column_stack([200 + k, 100 + k]))
    np.testing.assert_array_equal(d.z, np.column_stack([k, 10 + k, 20 + k, 30 + k]))


@pytest.mark.parametrize(
    "header, match",
    [
        (["t", "u0", "u0", "z0", "z1", "z2", "z3"], r"dup\.csv: .*u0 appears 2 times"),
        (["t", "u0", "u2", "z0", "z1", "z2", "z3"], r"gap\.csv: .*u0, u2.*no u1"),
        (["t", "u0", "u1", "z1", "z2", "z3", "z4"], r"gap\.csv: .*no z0"),
        (["t", "t", "u0", "u1", "z0", "z1", "z2"], r"dup\.csv: .*t appears 2 times"),
    ],
)
def test_csv_columns_given_twice_or_left_out_are_refused_by_name(tmp_path, header, match):
    name = "dup.csv" if "appears" in match else "gap.csv"
    path = write_csv(tmp_path / name, header, [["0.0"] * len(header), [repr(TS)] * len(header)])
    with pytest.raises(DataError, match=match):
        DataSet.load(path)


# -- 4. empty cells: a missing measurement in z, refused elsewhere ---------------------


HEADER = ["t", "u0", "u1", "z0", "z1", "z2", "z3"]


def rows_with(cell: tuple[int, int, str]) -> list[list[str]]:
    rows = [[repr(k * TS), "1.5", "-2.5", "0.1", "0.2", "0.3", "0.4"] for k in range(5)]
    k, c, v = cell
    rows[k][c] = v
    return rows


def test_an_empty_z_cell_is_a_missing_measurement(tmp_path):
    d = DataSet.load(write_csv(tmp_path / "gaps.csv", HEADER, rows_with((2, 5, ""))))
    expected = np.tile([0.1, 0.2, 0.3, 0.4], (5, 1))
    expected[2, 2] = np.nan  # data row 2, column z2
    np.testing.assert_array_equal(d.z, expected)
    np.testing.assert_array_equal(d.u, np.tile([1.5, -2.5], (5, 1)))


@pytest.mark.parametrize(
    "cell, match",
    [
        # data row 3 is the file's line 5 (after the header); the columns by name
        ((3, 2, ""), r"empty\.csv: line 5, column 'u1' is empty.*t and u must be complete"),
        ((0, 0, ""), r"empty\.csv: line 2, column 't' is empty"),
        ((1, 4, "abc"), r"bad\.csv: line 3, column 'z1': 'abc' is not a number"),
        ((4, 1, "1,5"), r"bad\.csv: line 6 has 8 values, the header 7"),
    ],
)
def test_other_bad_cells_are_named_by_file_line_and_column(tmp_path, cell, match):
    name = "empty.csv" if "empty" in match else "bad.csv"
    rows = rows_with(cell)
    with pytest.raises(DataError, match=match):
        DataSet.load(write_csv(tmp_path / name, HEADER, [",".join(r).split(",") for r in rows]))


def test_a_comment_line_moves_the_line_numbers(tmp_path):
    path = tmp_path / "commented.csv"
    write_csv(path, HEADER, rows_with((1, 3, "x")))
    path.write_text("# ts=0.0005 description='a log'\n" + path.read_text())
    with pytest.raises(DataError, match=r"line 4, column 'z0': 'x'"):
        DataSet.load(path)


# -- 5. a scalar limit holds for every joint -------------------------------------------


def test_a_scalar_velocity_or_torque_limit_holds_for_every_joint():
    for kw, per_joint in [
        (dict(torque_limits=3000.0), dict(torque_limits=[3000.0, 3000.0])),
        (dict(velocity_limits=np.float64(0.3)), dict(velocity_limits=[0.3, 0.3])),
        (dict(velocity_limits=1), dict(velocity_limits=[1.0, 1.0])),
    ]:
        e = flexrobot.multisine_excitation(amplitude=0.3, **kw)
        ref = flexrobot.multisine_excitation(amplitude=0.3, **per_joint)
        assert e.scale == ref.scale and np.array_equal(e.q, ref.q), kw
    slow = flexrobot.multisine_excitation(amplitude=0.3, velocity_limits=0.3)
    assert slow.scale < 1.0 and max(slow.peak_velocity) <= 0.3 * (1 + 1e-12)


# -- 6. als takes one log --------------------------------------------------------------


def test_als_given_a_list_says_it_takes_one_data_set(sim1_short):
    with pytest.raises(DataError, match=r"als takes one DataSet, got a list of 1"):
        flexrobot.als([sim1_short])
    with pytest.raises(DataError, match=r"als takes one DataSet, got dict"):
        flexrobot.als({"u": sim1_short.u})


# -- 7. the sample time of a float32 time column ---------------------------------------


@pytest.fixture()
def float32_log(tmp_path, sim1_short):
    path = tmp_path / "f32.npz"
    t32 = (np.arange(4000) * TS).astype(np.float32)  # 2 s: float32 stamps precise to 1.2e-7 s
    np.savez(path, t=t32, u=np.tile(sim1_short.u[:1], (4000, 1)), z=np.tile(sim1_short.z[:1], (4000, 1)))
    return path


def test_a_float32_time_column_gives_the_sample_time_it_was_logged_at(float32_log):
    d = DataSet.load(float32_log)
    assert d.ts == TS  # not the 0.000500001 of the float32 steps' median
    flexrobot.Filter(ts=TS).run(d.slice(0, 50))


def test_an_explicit_ts_is_kept_and_checked_against_the_time_column(float32_log, tmp_path, sim1_short):
    d = DataSet.load(float32_log, ts=5e-4)
    assert d.ts == 5e-4
    with pytest.raises(DataError, match=r"f32\.npz: ts=0\.001 .*t steps by 0\.0005"):
        DataSet.load(float32_log, ts=1e-3)
    with pytest.raises(DataError, match="ts must be a number of seconds, got '5e-4'"):
        DataSet.load(float32_log, ts="5e-4")
    with pytest.raises(DataError, match=r"ts must be finite and > 0, got -0.0005"):
        DataSet.load(float32_log, ts=-5e-4)
    # a stored ts is overridden: the time column decides
    sim1_short.save(tmp_path / "stored.csv")
    assert DataSet.load(tmp_path / "stored.csv", ts=TS).ts == TS
    # a float64 time column is held to float64's precision: a 1e-9 s jitter is refused
    t = np.arange(100) * TS
    t[50] += 1e-9
    np.savez(tmp_path / "jitter.npz", t=t, u=np.zeros((100, 2)), z=np.zeros((100, 4)))
    with pytest.raises(DataError, match=r"jitter\.npz: .*from sample 49 to 50"):
        DataSet.load(tmp_path / "jitter.npz", ts=TS)


def test_an_inferred_ts_is_not_rounded_beyond_what_the_stamps_show(tmp_path):
    # 1/1024 s is exact in float32: it must not become a shorter decimal such as 0.000977
    t = (np.arange(3000) / 1024).astype(np.float32)
    np.savez(tmp_path / "k1024.npz", t=t, u=np.zeros((3000, 2)), z=np.zeros((3000, 4)))
    assert DataSet.load(tmp_path / "k1024.npz").ts == 1 / 1024
    # a log with a dropped sample keeps the median step
    t = np.delete(np.arange(100) * 1e-3, 40)
    np.savez(tmp_path / "dropped.npz", t=t, u=np.zeros((99, 2)), z=np.zeros((99, 4)))
    assert DataSet.load(tmp_path / "dropped.npz").ts == pytest.approx(1e-3, rel=1e-12)


# -- 8. file names as save writes them --------------------------------------------------


def test_load_finds_the_file_save_wrote_for_a_name_without_suffix(tmp_path, sim1_short):
    sim1_short.save(tmp_path / "log")
    back = DataSet.load(tmp_path / "log")
    np.testing.assert_array_equal(back.z, sim1_short.z)
    with pytest.raises(DataError, match=r"absent: no such file \(nor absent\.npz\)"):
        DataSet.load(tmp_path / "absent")


@pytest.mark.parametrize("name", ["x.CSV", "x.Csv"])
def test_a_csv_suffix_in_capitals_is_still_csv(tmp_path, sim1_short, name):
    sim1_short.slice(0, 3).save(tmp_path / name)
    assert [p.name for p in tmp_path.iterdir()] == [name]
    assert (tmp_path / name).read_text().startswith("# ts=")
    np.testing.assert_array_equal(DataSet.load(tmp_path / name).u, sim1_short.u[:3])


def test_an_npz_suffix_in_capitals_gets_no_second_suffix(tmp_path, sim1_short):
    sim1_short.slice(0, 3).save(tmp_path / "x.NPZ")
    assert [p.name for p in tmp_path.iterdir()] == ["x.NPZ"]
    assert len(DataSet.load(tmp_path / "x.NPZ")) == 3


# -- 9. NumPy values where a tuple or list is documented -------------------------------


def test_divergence_and_estimate_take_numpy_values(sim1_short):
    data = sim1_short.slice(0, 50)
    for divergence in [np.array([1e4, 100]), [1e4, np.float64(100.0)], (1e4, 100.0), (1e4, np.int32(100))]:
        flexrobot.Filter(divergence=divergence)
        flexrobot.Filter().run(data, divergence=divergence)
    with pytest.raises(ParameterError, match="divergence's samples is a whole number, got 100.5"):
        flexrobot.Filter().run(data, divergence=(1e4, 100.5))
    with pytest.raises(ParameterError, match="divergence is None or a pair"):
        flexrobot.Filter(divergence=np.array([[1e4, 100]]))
    with pytest.raises(ParameterError, match="divergence is None or a pair"):
        flexrobot.Filter(divergence="ab")
    f = flexrobot.Filter(estimate=np.array(["fv"]))
    assert f.parameters == ["fv[0]", "fv[1]"]
    assert flexrobot.Filter(estimate=("fv[0]",)).parameters == ["fv[0]"]
    with pytest.raises(ParameterError, match=r"estimate is a parameter name or a list of them"):
        flexrobot.Filter(estimate=np.array([1.0]))


# -- 10. the docs give the sizes of both robots ----------------------------------------


def table_shapes() -> dict[str, str]:
    """Field -> shape expression of the table at the top of flexrobot.data's docstring."""
    doc = flexrobot.data.__doc__
    return {m.group(1): m.group(2) for m in re.finditer(r"^``(\w+)``\s+(\([^)]*\))", doc, re.M)}


@pytest.mark.parametrize("scenario", ["sim1", "six1"])
def test_the_data_table_gives_the_shapes_of_either_robot(scenario, six1_seed1):
    d = six1_seed1 if scenario == "six1" else flexrobot.simulate("sim1", seed=1)
    robot = flexrobot.Robot.six_axis() if scenario == "six1" else flexrobot.Robot.nominal()
    sizes = dict(M=len(d), N=robot.n_joints, n_a=robot.n_measurement - robot.n_joints, n_task=robot.n_task)
    shapes = table_shapes()
    assert set(shapes) == {"t", "u", "z", "x_true", "p_true", "a_true", "p_ref", "w"}
    for field, expr in shapes.items():
        expected = eval(re.sub(r"(\d)\s*([A-Za-z])", r"\1*\2", expr), {}, dict(sizes))
        expected = expected if isinstance(expected, tuple) else (expected,)
        assert getattr(d, field).shape == expected, (field, expr)


def test_the_tuners_guess_is_at_theta_one_in_the_stub():
    stub = pathlib.Path(flexrobot.__file__).parent / "_core.pyi"
    tree = ast.parse(stub.read_text(encoding="utf-8"))
    doc = next(ast.get_docstring(n) for n in tree.body if isinstance(n, ast.FunctionDef) and n.name == "tune_raw")
    flat = " ".join(doc.split())
    assert "θ = 1" in flat and "θ = 0" not in flat, flat
    assert "θ = 1" in " ".join(flexrobot.tune.__doc__.split())  # tune documents the same guess


# -- found by the review of this change ------------------------------------------------


@pytest.mark.parametrize(
    "cell, match",
    [
        ((2, 1, "inf"), r"line 4, column 'u0' is 'inf': u must be finite"),
        ((1, 0, "nan"), r"line 3, column 't' is 'nan': t must be finite"),
        ((3, 6, "-inf"), r"line 5, column 'z3' is '-inf': a measurement that was not taken is NaN or empty"),
    ],
)
def test_cells_that_parse_but_are_not_values_are_named_by_line_and_column(tmp_path, cell, match):
    with pytest.raises(DataError, match=match):
        DataSet.load(write_csv(tmp_path / "odd.csv", HEADER, rows_with(cell)))


def test_stamps_written_to_fixed_decimals_are_exact_to_their_last_digit(tmp_path):
    # a 3 kHz log written with %.6f: its steps are 0.000333 or 0.000334 s, each within a
    # unit of the sixth decimal of 1/3000 s, so ts = 1/3000 is accepted and is what the
    # stamps give, to the precision the last digit allows over the whole log
    m = 3000
    rows = [[f"{k / 3000:.6f}", "1.5", "-2.5", "0.1", "0.2", "0.3", "0.4"] for k in range(m)]
    path = write_csv(tmp_path / "fixed.csv", HEADER, rows)
    assert DataSet.load(path, ts=1 / 3000).ts == 1 / 3000
    inferred = DataSet.load(path).ts
    assert abs(inferred - 1 / 3000) <= 1e-6 / (m - 1), inferred
    # a ts two units of the last digit away from every step is refused, naming the digits
    with pytest.raises(DataError, match=r"stamps written to 6 decimals are exact to 1e-06 s"):
        DataSet.load(path, ts=1 / 3000 + 3e-6)


def test_one_sample_without_a_ts_is_refused_in_either_format(tmp_path, sim1_short):
    one = sim1_short.slice(0, 1)
    csv = write_csv(tmp_path / "one.csv", HEADER, rows_with((0, 0, "0.0"))[:1])
    with pytest.raises(DataError, match=r"one\.csv: fewer than two samples and no stored ts"):
        DataSet.load(csv)
    assert DataSet.load(csv, ts=one.ts).ts == one.ts
    np.savez(tmp_path / "one.npz", t=one.t, u=one.u, z=one.z)
    with pytest.raises(DataError, match=r"one\.npz: fewer than two samples and no stored ts"):
        DataSet.load(tmp_path / "one.npz")


@pytest.mark.parametrize("names", [{"k1": 1}, {"k1", "fv"}, (n for n in ["k1"])])
def test_parameter_names_in_no_order_of_the_callers_are_refused(sim1_short, names):
    with pytest.raises(ParameterError, match=r"params is a parameter name or a list of them"):
        flexrobot.excitation_information(sim1_short, names)
    with pytest.raises(ParameterError, match=r"estimate is a parameter name or a list of them"):
        flexrobot.Filter(estimate=names)
