"""Data sets: what a simulation returns and what a robot log must look like.

A data set holds, one row per sample k (sample time ``ts``); M is ``n_samples``, N
``n_joints``, n_a ``n_acc``, the number of IMU rows (the accelerometer's axes, then the
gyro's where the robot has one), and n_task the tool coordinates:

========== ============ ======================================================
``t``      (M,)         time (s)
``u``      (M, N)       applied motor torques, arm side, without disturbances (Nm)
``z``      (M, N + n_a) measured motor angles (rad), then the IMU rows:
                        accelerations (m/s²) and, where the robot has a gyro,
                        angular rates (rad/s); NaN marks a value not measured
``x_true`` (M, 4N)      true state (qa, qm, qa_dot, qm_dot) (rad, rad/s) —
                        simulations only
``p_true`` (M, n_task)  true tool position (m) — simulations, or a laser tracker
``a_true`` (M, n_a)     the IMU rows of ``z`` without noise (m/s², rad/s) —
                        simulations only
``p_ref``  (M, n_task)  reference tool path (m) — optional
``w``      (M, 2N)      torque disturbances drawn (va, vm) (Nm) — simulations only
========== ============ ======================================================

The two-axis robot has N = 2, n_a = 2 (an accelerometer's x and z) and n_task = 2
(x, z); the six-axis robot N = 6, n_a = 6 (accelerometer and gyro, 3 axes each) and
n_task = 3 (x, y, z).

Only ``t``, ``u`` and ``z`` are required, so a real robot's log fits the same shape.
Files are NPZ (NumPy) or CSV with one header row naming the columns (``t``, ``u0``,
``u1``, ``z0``, …).

Examples
--------
>>> import numpy as np
>>> import flexrobot
>>> robot = flexrobot.Robot.nominal()
>>> x, u = robot.static_equilibrium([0.3, -0.2])
>>> m = 100                                   # 50 ms of a robot at rest
>>> log = flexrobot.DataSet(t=5e-4 * np.arange(m), u=np.tile(u, (m, 1)),
...                         z=np.tile(robot.measurement(x, u), (m, 1)), ts=5e-4)
>>> len(log), log.z.shape, log.has_truth
(100, (100, 4), False)
"""

from __future__ import annotations

import ast
import csv
import dataclasses
import math
import numbers
import os
import re
from typing import Optional, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from ._files import write_atomically
from .errors import DataError, ParameterError

__all__ = ["DataSet"]

REQUIRED = ("t", "u", "z")
OPTIONAL = ("x_true", "p_true", "a_true", "p_ref", "w")


def _real_array(name: str, v: object) -> NDArray[np.float64]:
    """Column `name` as float64; a DataError naming it if its values are not real numbers.

    NumPy would parse strings as numbers and drop the imaginary part of complex values
    with only a warning: neither is a column of real numbers.
    """
    try:
        a = np.asarray(v)
    except (TypeError, ValueError) as e:
        raise DataError(f"{name} is not a rectangular array: {e}") from None
    if a.dtype.kind not in "biufO":
        what = "complex values" if a.dtype.kind == "c" else f"dtype {a.dtype}"
        raise DataError(f"{name} has {what}; expected real numbers")
    try:
        return np.asarray(a, dtype=np.float64)
    except (TypeError, ValueError, OverflowError) as e:
        raise DataError(f"{name} holds values that are not real numbers ({e})") from None


_TS_RTOL = 1e-9
"""Two sample times within this of each other, relatively, are one: a filter's and its
log's, two logs', a given ts and its log's steps."""


def _common_ts(datasets: Sequence[DataSet]) -> float:
    """The one sample time (s) of the logs `datasets` (to ``_TS_RTOL``, as a filter
    compares its own with a log's), the first log's; a DataError if they differ."""
    ts = datasets[0].ts
    times = sorted({d.ts for d in datasets if abs(d.ts - ts) > _TS_RTOL * ts} | {ts})
    if len(times) > 1:
        raise DataError(f"the logs have different sample times {times} (s); give logs of one ts")
    return ts


def _names(value: object, argument: str, example: str) -> list[str]:
    """`value` as a list of names: one str is ``[value]``, a list, tuple or 1-D array of
    str its items; anything else (a dict, a set, a generator, whose order is not the
    caller's) a ParameterError naming `argument`, with `example` of what it takes."""
    if isinstance(value, str):
        return [value]
    if isinstance(value, np.ndarray):
        items = list(value) if value.ndim == 1 else None
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        items = None
    if items is None or not all(isinstance(v, str) for v in items):
        raise ParameterError(f"{argument} is a parameter name or a list of them, such as {example}, got {value!r}")
    return [str(v) for v in items]


def _comment_line(path: str, line: str) -> tuple[Optional[float], str]:
    """(ts, description) from a CSV's first line as :meth:`DataSet.save` writes it,
    ``# ts=0.0005 description='…'`` (both Python literals); (None, "") from any other
    comment, as a logger may write one."""
    m = re.fullmatch(r"# ts=(\S*) description=(.*?)\r?\n?", line)
    if m is None:
        return None, ""
    try:
        ts = float(m.group(1))
        description = ast.literal_eval(m.group(2))
    except (ValueError, SyntaxError, MemoryError, RecursionError) as e:
        raise DataError(f"{path}: the first line is not '# ts=<float> description=<str>' ({e})") from None
    if not isinstance(description, str):
        raise DataError(f"{path}: the description on the first line is not a string")
    return ts, description


def _suffix(path: str) -> str:
    """``".csv"`` or ``".npz"`` if `path` ends in it, in any case; else ``""``."""
    low = path.lower()
    return next((s for s in (".csv", ".npz") if low.endswith(s)), "")


def _given_ts(ts: object) -> float:
    """`ts` as a float, or the DataError :class:`DataSet` raises for it."""
    if isinstance(ts, (bool, np.bool_)) or not isinstance(ts, (numbers.Real, np.integer, np.floating)):
        raise DataError(f"ts must be a number of seconds, got {ts!r}")
    ts = float(ts)
    if not (math.isfinite(ts) and ts > 0):
        raise DataError(f"ts must be finite and > 0, got {ts}")
    return ts


def _shortest_within(x: float, tol: float) -> float:
    """The decimal of the fewest significant digits within `tol` of `x` (`x` itself at worst)."""
    for digits in range(1, 18):
        r = float(f"{x:.{digits - 1}e}")
        if abs(r - x) <= tol:
            return r
    return x


def _sample_time(
    path: str, t_raw: object, dtype: np.dtype, ts: Optional[float], decimals: Optional[int] = None
) -> Optional[float]:
    """The sample time (s) of a file's time column `t_raw`, whose stamps were held as
    `dtype`: `ts` if given, checked against the column; else inferred from it (None
    from fewer than two samples). A column that :class:`DataSet` will refuse (not
    real, not 1-D, not finite) is left to it.

    A stamp is exact to an ulp of the largest |t| in its dtype (1.2e-7 s for float32
    stamps up to 2 s), and so is each step between two stamps. Inferred, ts is the
    median step; when every step is within two ulps of it (a log without gaps or
    jitter), the line through the first and last stamps, which is exact to an ulp over
    M - 1, rounded to the shortest decimal within that: float32 stamps of a 2 kHz log
    give 0.0005, not their median step 0.000500001, and stamps of 1/1024 s keep it.
    """
    placeholder = ts if ts is not None else 1.0  # for a column DataSet refuses, naming why
    try:
        t = _real_array("t", t_raw)
    except DataError:
        return placeholder
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        return placeholder
    if len(t) < 2:
        return ts
    with np.errstate(all="ignore"):
        steps = np.diff(t)
        if decimals is not None:  # stamps written in fixed point: a unit of their last digit
            ulp, held = 10.0**-decimals, f"stamps written to {decimals} decimals"
        else:
            ulp = float(np.spacing(np.asarray(np.max(np.abs(t)), dtype=dtype))) if dtype.kind == "f" else 0.0
            held = f"{dtype.name} stamps up to {float(np.max(np.abs(t))):.4g} s"
        if ts is not None:
            bad = np.flatnonzero(~(np.abs(steps - ts) <= 2 * ulp + _TS_RTOL * ts))
            if bad.size:
                k = int(bad[0])
                raise DataError(
                    f"{path}: ts={ts!r} s was given, but t steps by {float(steps[k])!r} s from sample {k} to "
                    f"{k + 1} ({held} are exact to {ulp:.2g} s): "
                    "give the ts the log was sampled at, or resample it"
                )
            return ts
        median = float(np.median(steps))
        if not np.all(np.abs(steps - median) <= 2 * ulp):
            return median
        line = float((t[-1] - t[0]) / (len(t) - 1))
        return _shortest_within(line, max(ulp / (len(t) - 1), 4 * np.finfo(np.float64).eps * abs(line)))


def _written_decimals(cells: Sequence[str]) -> Optional[int]:
    """The decimals every cell is written with, where all are written in fixed point
    with the same number (``%.6f``): the stamps are then exact to a unit of that digit,
    not to a float's ulp. None for cells of varied decimals (the shortest form that
    reads back, which is exact) or in exponent notation."""
    if any("e" in c.lower() for c in cells):
        return None
    counts = {len(c.strip().partition(".")[2]) for c in cells}
    return counts.pop() if len(counts) == 1 else None


def _csv_time_dtype(t: NDArray[np.float64]) -> np.dtype:
    """float32 if every stamp of a CSV's time column is a float32 value (a float32 log
    written in full), else float64: the precision the stamps were held at."""
    with np.errstate(all="ignore"):
        fits = bool(np.all(np.isfinite(t)) and np.all(np.abs(t) < 3e38) and np.array_equal(t.astype(np.float32), t))
    return np.dtype(np.float32 if fits else np.float64)


def _csv_columns(path: str, header: list[str]) -> dict[str, list[int]]:
    """Field -> the header positions of its columns, ordered by their number (``u0``,
    ``u1``, …); a DataError naming the columns if one is given twice or one is left out."""
    out: dict[str, list[int]] = {}
    for n in REQUIRED + OPTIONAL:
        bare = [i for i, h in enumerate(header) if h == n]
        numbered: dict[int, list[int]] = {}
        if n != "t":
            for i, h in enumerate(header):
                m = re.fullmatch(rf"{n}([0-9]+)", h)
                if m:
                    numbered.setdefault(int(m.group(1)), []).append(i)
        twice = [f"{n} appears {len(bare)} times"] if len(bare) > 1 else []
        for j, pos in sorted(numbered.items()):
            spelt = sorted({header[i] for i in pos})
            if len(spelt) > 1:
                twice.append(f"{' and '.join(spelt)} are {'both' if len(spelt) == 2 else 'all'} {n}{j}")
            elif len(pos) > 1:
                twice.append(f"{spelt[0]} appears {len(pos)} times")
        if twice:
            raise DataError(f"{path}: {'; '.join(twice)}: give each column once")
        if bare and numbered:
            raise DataError(f"{path}: columns {n} and {n}{min(numbered)}: name the {n} columns {n}0, {n}1, … only")
        if numbered:
            have = sorted(numbered)
            gap = next(j for j in range(len(have) + 1) if j not in numbered)
            if gap < len(have):
                names = ", ".join(header[numbered[j][0]] for j in have)
                raise DataError(f"{path}: columns {names} but no {n}{gap}: number the {n} columns from 0 without gaps")
            out[n] = [numbered[j][0] for j in have]
        elif bare:
            out[n] = bare
    return out


@dataclasses.dataclass(frozen=True)
class DataSet:
    """A simulated or logged experiment: inputs, measurements and, if known, the truth.

    Every array is converted to float64 and checked on construction; the data set is
    immutable afterwards.

    Parameters
    ----------
    t : array_like, shape (n_samples,)
        Time of each sample (s).
    u : array_like, shape (n_samples, n_joints)
        Applied motor torques, arm side, without disturbances (Nm).
    z : array_like, shape (n_samples, n_joints + n_acc)
        Measured motor angles (rad), then the IMU rows: accelerometer axes (m/s²) and,
        where the robot has a gyro, its axes (rad/s); NaN marks a value not measured in
        that sample.
    ts : float
        Sample time (s), > 0.
    x_true : array_like, shape (n_samples, 4 * n_joints), optional
        True state (qa, qm, qa_dot, qm_dot) (rad, rad/s).
    p_true : array_like, shape (n_samples, n_task), optional
        True tool position (m).
    a_true : array_like, shape (n_samples, n_acc), optional
        The IMU rows of `z` without noise: accelerometer axes (m/s²), then any gyro axes
        (rad/s).
    p_ref : array_like, shape (n_samples, n_task), optional
        Reference tool path (m): (x, z) for the planar robot, (x, y, z) in space.
    w : array_like, shape (n_samples, 2 * n_joints), optional
        Torque disturbances (va, vm) that were drawn (Nm).
    description : str, default ""
        Free text: where the data came from.

    Raises
    ------
    DataError
        If a required array is missing, is not an array of real numbers, has the wrong
        number of dimensions, the arrays disagree in length, an array other than `z` is
        not finite, `z` has infinite entries, or `ts` is not a finite positive number.

    See Also
    --------
    flexrobot.simulate : A simulated data set with the truth.

    Examples
    --------
    >>> import numpy as np
    >>> import flexrobot
    >>> t = 5e-4 * np.arange(3)
    >>> d = flexrobot.DataSet(t=t, u=np.zeros((3, 2)), z=np.zeros((3, 4)), ts=5e-4)
    >>> d.u.dtype, d.has_truth
    (dtype('float64'), False)
    >>> flexrobot.DataSet(t=t, u=np.zeros((2, 2)), z=np.zeros((3, 4)), ts=5e-4)
    Traceback (most recent call last):
    ...
    flexrobot.errors.DataError: u has 2 rows but t has 3: the lengths disagree
    """

    t: NDArray[np.float64]
    u: NDArray[np.float64]
    z: NDArray[np.float64]
    ts: float
    x_true: Optional[NDArray[np.float64]] = None
    p_true: Optional[NDArray[np.float64]] = None
    a_true: Optional[NDArray[np.float64]] = None
    p_ref: Optional[NDArray[np.float64]] = None
    w: Optional[NDArray[np.float64]] = None
    description: str = ""

    def __post_init__(self) -> None:
        m = None
        for name in REQUIRED + OPTIONAL:
            v = getattr(self, name)
            if v is None:
                if name in REQUIRED:
                    raise DataError(f"data set has no column {name!r}")
                continue
            v = _real_array(name, v)
            if name == "t":
                if v.ndim != 1:
                    raise DataError(f"t has shape {v.shape}, expected (M,)")
            elif v.ndim != 2:
                raise DataError(f"{name} has shape {v.shape}, expected (M, columns)")
            if m is None:
                m = v.shape[0]
            elif v.shape[0] != m:
                raise DataError(f"{name} has {v.shape[0]} rows but t has {m}: the lengths disagree")
            if name != "z" and not np.all(np.isfinite(v)):
                k = int(np.argwhere(~np.isfinite(v))[0][0])
                raise DataError(f"{name} is not finite at row {k}")
            if name == "z" and np.any(np.isinf(v)):
                raise DataError("z has ±inf entries (NaN marks a missing measurement)")
            object.__setattr__(self, name, v)
        if isinstance(self.ts, (bool, np.bool_)) or not isinstance(self.ts, (int, float, np.integer, np.floating)):
            raise DataError(f"ts must be a number of seconds, got {self.ts!r}")
        if not (np.isfinite(self.ts) and self.ts > 0):
            raise DataError(f"ts must be finite and > 0, got {self.ts}")
        if not isinstance(self.description, str):
            raise DataError(f"description must be a str, got {type(self.description).__name__}")
        if "\x00" in self.description:
            # NumPy's strings drop trailing NULs, so an NPZ file could not keep it
            raise DataError(f"description {self.description!r} contains a NUL character (\\x00)")

    def __len__(self) -> int:
        """The number of samples, ``n_samples``."""
        return int(self.t.shape[0])

    @property
    def has_truth(self) -> bool:
        """Whether the true state ``x_true`` is known (a simulation)."""
        return self.x_true is not None

    def slice(self, start: int = 0, stop: Optional[int] = None) -> DataSet:
        """The samples ``start:stop`` of this data set, every array cut alike.

        Parameters
        ----------
        start : int, default 0
            First sample (Python slice semantics: negative counts from the end).
        stop : int, optional
            One past the last sample; the end if None.

        Returns
        -------
        DataSet
            The same ts and description, the arrays sliced along their first axis.

        Examples
        --------
        >>> import flexrobot
        >>> data = flexrobot.simulate("sim1", seed=1)
        >>> part = data.slice(100, 300)
        >>> len(part), float(part.t[0]) == float(data.t[100])
        (200, True)
        """
        kw = {n: (None if getattr(self, n) is None else getattr(self, n)[start:stop]) for n in REQUIRED + OPTIONAL}
        return DataSet(ts=self.ts, description=self.description, **kw)

    # -- files ---------------------------------------------------------------------------

    def save(self, path: Union[str, os.PathLike[str]]) -> None:
        """Write the data set to a file: NPZ, or CSV when the name ends in ``.csv``.

        NPZ keeps ``ts`` and ``description`` as entries; CSV keeps them in a first
        comment line ``# ts=... description=...`` and names the columns ``t``, ``u0``,
        ``u1``, …, ``z0``, …. Either reads back with :meth:`load`.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write (overwritten). The suffix is read in any case (``.CSV``
            is CSV); ``.npz`` is appended to a name that ends in neither ``.npz`` nor
            ``.csv``, and :meth:`load` finds the file by the name without it. The
            write is atomic: the data go to a temporary file beside it, flushed to disk
            and renamed over ``path``, so a crash or an error part-way leaves the old
            file (or none) in place, never a torn one.

        Raises
        ------
        OSError
            If the file cannot be written.

        Examples
        --------
        >>> import os, tempfile
        >>> import numpy as np
        >>> import flexrobot
        >>> d = flexrobot.DataSet(t=[0.0, 5e-4], u=np.ones((2, 2)), z=np.zeros((2, 4)), ts=5e-4)
        >>> path = os.path.join(tempfile.mkdtemp(), "log.csv")
        >>> d.save(path)
        >>> back = flexrobot.DataSet.load(path)
        >>> back.ts, bool(np.array_equal(back.u, d.u))
        (0.0005, True)
        """
        path = os.fspath(path)
        if _suffix(path) == ".csv":
            return write_atomically(path, "w", self._write_csv)
        if not _suffix(path):
            path += ".npz"  # as np.savez names the file it is given by name
        arrays = {n: getattr(self, n) for n in REQUIRED + OPTIONAL if getattr(self, n) is not None}
        write_atomically(
            path,
            "wb",
            lambda f: np.savez(f, ts=np.float64(self.ts), description=np.str_(self.description), **arrays),
        )

    @classmethod
    def load(cls, path: Union[str, os.PathLike[str]], ts: Optional[float] = None) -> DataSet:
        """Read a data set from an NPZ or CSV file, written by :meth:`save` or a logger.

        Parameters
        ----------
        path : str or os.PathLike
            An ``.npz`` file with arrays named as the fields, or a ``.csv`` file (the
            suffix in any case) with a header row naming the columns (``t``, ``u0``,
            ``u1``, ``z0``, …, in any order: ``u1`` is the second column of ``u``
            wherever it stands); columns of other names are ignored. An empty CSV cell
            in a ``z`` column is a measurement not taken (NaN); ``t``, ``u`` and the
            other columns must be complete. A name without a suffix that is not a file
            is read as the ``.npz`` file :meth:`save` writes for it.
        ts : float, optional
            The sample time (s), in place of any the file stores; every step of ``t``
            must agree with it to the precision of ``t``'s own stamps (an ulp of its
            largest value in its dtype: 1.2e-7 s for float32 stamps up to 2 s).
            Without it, the file's stored ``ts`` (an NPZ entry, the CSV comment line
            :meth:`save` writes), else the sample time of ``t``: its median step, or,
            when every step is within two ulps of that, the line through the first and
            last stamps rounded to the shortest decimal within that line's precision
            (float32 stamps of a 2 kHz log give 0.0005, not the 0.000500001 of their
            steps).

        Returns
        -------
        DataSet

        Raises
        ------
        DataError
            If the file does not exist, cannot be parsed (the message names the line
            and column of a bad CSV cell), lacks ``t``, ``u`` or ``z``, gives a column
            twice or leaves one out (``u0``, ``u2`` without ``u1``), its time column
            disagrees with `ts`, or its arrays fail the checks of :class:`DataSet`; the
            message names the file. Also if `ts` is not a finite positive number.

        Examples
        --------
        A logger's CSV with its columns in another order and a measurement not taken:

        >>> import os, tempfile
        >>> import flexrobot
        >>> path = os.path.join(tempfile.mkdtemp(), "robot.csv")
        >>> with open(path, "w") as f:
        ...     _ = f.write("t,u1,u0,z0,z1,z2,z3\\n0.0,2,1,0.1,0.2,,9.8\\n0.001,2,1,0.1,0.2,0.0,9.8\\n")
        >>> d = flexrobot.DataSet.load(path, ts=1e-3)
        >>> d.u[0].tolist(), d.z[0].tolist(), d.ts
        ([1.0, 2.0], [0.1, 0.2, nan, 9.8], 0.001)
        """
        if ts is not None:
            ts = _given_ts(ts)
        path = os.fspath(path)
        if not os.path.exists(path):
            if not _suffix(path) and os.path.isfile(path + ".npz"):
                path += ".npz"  # the file save() wrote for this name
            else:
                also = "" if _suffix(path) else f" (nor {os.path.basename(path)}.npz)"
                raise DataError(f"{path}: no such file{also}")
        if _suffix(path) == ".csv":
            return cls._load_csv(path, ts)
        try:
            # our own handle, closed whatever np.load makes of the file
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:
                files = set(f.files)
                missing = [n for n in REQUIRED if n not in files]
                if missing:
                    raise DataError(f"{path}: missing column(s) {', '.join(missing)}")
                kw = {n: f[n] for n in REQUIRED + OPTIONAL if n in files}
                stored = float(f["ts"]) if "ts" in files and ts is None else None
                description = str(f["description"]) if "description" in files else ""
        except DataError:
            raise
        except Exception as e:  # a file that is not an NPZ
            raise DataError(f"{path}: not a readable NPZ data set ({e})") from None
        t = kw["t"]
        dtype = t.dtype if isinstance(t, np.ndarray) and t.dtype.kind in "biuf" else np.dtype(np.float64)
        if stored is None:
            stored = _sample_time(path, t, dtype, ts)
            if stored is None:
                raise DataError(f"{path}: fewer than two samples and no stored ts: give load(path, ts=...)")
        try:
            return cls(ts=stored, description=description, **kw)
        except DataError as e:
            raise DataError(f"{path}: {e}") from None

    def _write_csv(self, f) -> None:
        cols, names = [self.t[:, None]], ["t"]
        for n in REQUIRED[1:] + OPTIONAL:
            v = getattr(self, n)
            if v is not None:
                cols.append(v)
                names += [f"{n}{i}" for i in range(v.shape[1])]
        f.write(f"# ts={self.ts!r} description={self.description!r}\n")
        w = csv.writer(f)
        w.writerow(names)
        w.writerows(np.hstack(cols).tolist())

    @classmethod
    def _load_csv(cls, path: str, ts: Optional[float] = None) -> DataSet:
        stored, description = None, ""
        try:
            with open(path, newline="", encoding="utf-8") as f:
                first = f.readline()
                if first.startswith("#"):
                    stored, description = _comment_line(path, first)
                    line0 = 1
                else:
                    f.seek(0)
                    line0 = 0
                reader = csv.reader(f)
                try:
                    header = [h.strip() for h in next(reader)]
                except StopIteration:
                    raise DataError(f"{path}: empty file") from None
                # (line of the file, cells) of each data row
                rows = [(line0 + reader.line_num, r) for r in reader if r]
        except (UnicodeDecodeError, csv.Error) as e:
            raise DataError(f"{path}: not a readable CSV data set ({e})") from None
        for line, r in rows:
            if len(r) != len(header):
                raise DataError(f"{path}: line {line} has {len(r)} values, the header {len(header)}")
        columns = _csv_columns(path, header)
        missing = [n for n in REQUIRED if n not in columns]
        if missing:
            n = missing[0]
            raise DataError(f"{path}: missing column(s) {n}" + ("" if n == "t" else f" ({n}0, {n}1, …)"))
        used = [(n, i) for n in REQUIRED + OPTIONAL for i in columns.get(n, [])]
        pos = [i for _, i in used]
        data = np.empty((len(rows), len(used)))
        for k, (line, r) in enumerate(rows):
            try:
                data[k] = [float(r[i]) for i in pos]
            except ValueError:
                data[k] = [_csv_cell(path, line, header[i], r[i], n) for n, i in used]
        # a value that parsed but is no measurement: ±inf anywhere, NaN outside z
        bad = np.isinf(data) | (np.isnan(data) & np.array([n != "z" for n, _ in used]))
        if bad.any():
            k, j = (int(v) for v in np.argwhere(bad)[0])
            line, r = rows[k]
            n, i = used[j]
            where = "a measurement that was not taken is NaN or empty" if n == "z" else f"{n} must be finite"
            raise DataError(f"{path}: line {line}, column {header[i]!r} is {r[i].strip()!r}: {where}")
        kw, c = {}, 0
        for n in REQUIRED + OPTIONAL:
            if n in columns:
                w = len(columns[n])
                kw[n] = data[:, c] if n == "t" else data[:, c : c + w]
                c += w
        if ts is not None or stored is None:
            decimals = _written_decimals([r[columns["t"][0]] for _, r in rows])
            stored = _sample_time(path, kw["t"], _csv_time_dtype(kw["t"]), ts, decimals)
            if stored is None:
                raise DataError(f"{path}: fewer than two samples and no stored ts: give load(path, ts=...)")
        try:
            return cls(ts=stored, description=description, **kw)
        except DataError as e:
            raise DataError(f"{path}: {e}") from None


def _csv_cell(path: str, line: int, column: str, cell: str, field: str) -> float:
    """A CSV cell of `field` as a number: an empty one is NaN in ``z`` (a measurement
    not taken), a DataError naming the file, line and column elsewhere or if the cell is
    not a number."""
    if not cell.strip():
        if field == "z":
            return math.nan
        complete = "t and u" if field in ("t", "u") else f"t, u and {field}"
        raise DataError(
            f"{path}: line {line}, column {column!r} is empty: {complete} must be complete "
            "(only a z cell may be empty: a measurement not taken)"
        )
    try:
        return float(cell)
    except ValueError:
        raise DataError(f"{path}: line {line}, column {column!r}: {cell!r} is not a number") from None
