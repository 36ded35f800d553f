"""Data sets: what a simulation returns and what a robot log must look like.

A data set holds, one row per sample k (sample time ``ts``); M is ``n_samples``, N
``n_joints`` and n_a ``n_acc``, the number of accelerometer axes:

========== ============ ======================================================
``t``      (M,)         time (s)
``u``      (M, N)       applied motor torques, arm side, without disturbances (Nm)
``z``      (M, N + n_a) measured motor angles (rad) and accelerations (m/s²);
                        NaN marks a value not measured
``x_true`` (M, 4N)      true state (qa, qm, qa_dot, qm_dot) (rad, rad/s) —
                        simulations only
``p_true`` (M, n_task)  true tool position (m) — simulations, or a laser tracker
``a_true`` (M, n_a)     accelerometer signal without noise (m/s²) — simulations only
``p_ref``  (M, 2)       reference tool path (m) — optional
``w``      (M, 2N)      torque disturbances drawn (va, vm) (Nm) — simulations only
========== ============ ======================================================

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
import os
import re
from typing import Optional, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from ._files import write_atomically
from .errors import DataError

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


def _common_ts(datasets: Sequence[DataSet]) -> float:
    """The one sample time (s) of the logs `datasets` (to a relative 1e-9, as a filter
    compares its own with a log's), the first log's; a DataError if they differ."""
    ts = datasets[0].ts
    times = sorted({d.ts for d in datasets if abs(d.ts - ts) > 1e-9 * ts} | {ts})
    if len(times) > 1:
        raise DataError(f"the logs have different sample times {times} (s); give logs of one ts")
    return ts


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
            The file to write (overwritten). ``.npz`` is appended to a name that ends
            in neither ``.npz`` nor ``.csv``. The write is atomic: the data go to a
            temporary file beside it, flushed to disk and renamed over ``path``, so a
            crash or an error part-way leaves the old file (or none) in place, never a
            torn one.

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
        if path.endswith(".csv"):
            return write_atomically(path, "w", self._write_csv)
        if not path.endswith(".npz"):
            path += ".npz"  # as np.savez names the file it is given by name
        arrays = {n: getattr(self, n) for n in REQUIRED + OPTIONAL if getattr(self, n) is not None}
        write_atomically(
            path,
            "wb",
            lambda f: np.savez(f, ts=np.float64(self.ts), description=np.str_(self.description), **arrays),
        )

    @classmethod
    def load(cls, path: Union[str, os.PathLike[str]]) -> DataSet:
        """Read a data set from an NPZ or CSV file, written by :meth:`save` or a logger.

        Without a stored ``ts`` (an NPZ without the entry, a CSV without the comment
        line) the sample time is the median spacing of ``t``.

        Parameters
        ----------
        path : str or os.PathLike
            An ``.npz`` file with arrays named as the fields, or a ``.csv`` file with a
            header row naming the columns (``t``, ``u0``, ``u1``, ``z0``, …).

        Returns
        -------
        DataSet

        Raises
        ------
        DataError
            If the file does not exist, cannot be parsed, lacks ``t``, ``u`` or ``z``,
            or its arrays fail the checks of :class:`DataSet`; the message names the
            file.
        """
        path = os.fspath(path)
        if not os.path.exists(path):
            raise DataError(f"{path}: no such file")
        if path.endswith(".csv"):
            return cls._load_csv(path)
        try:
            # our own handle, closed whatever np.load makes of the file
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:
                files = set(f.files)
                missing = [n for n in REQUIRED if n not in files]
                if missing:
                    raise DataError(f"{path}: missing column(s) {', '.join(missing)}")
                kw = {n: f[n] for n in REQUIRED + OPTIONAL if n in files}
                ts = float(f["ts"]) if "ts" in files else float(np.median(np.diff(kw["t"])))
                description = str(f["description"]) if "description" in files else ""
        except DataError:
            raise
        except Exception as e:  # a file that is not an NPZ
            raise DataError(f"{path}: not a readable NPZ data set ({e})") from None
        try:
            return cls(ts=ts, description=description, **kw)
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
    def _load_csv(cls, path: str) -> DataSet:
        ts, description = None, ""
        try:
            with open(path, newline="", encoding="utf-8") as f:
                first = f.readline()
                if first.startswith("#"):
                    ts, description = _comment_line(path, first)
                else:
                    f.seek(0)
                reader = csv.reader(f)
                try:
                    header = next(reader)
                except StopIteration:
                    raise DataError(f"{path}: empty file") from None
                try:
                    rows = [[float(v) for v in r] for r in reader if r]
                except ValueError as e:
                    raise DataError(f"{path}: {e}") from None
        except (UnicodeDecodeError, csv.Error) as e:
            raise DataError(f"{path}: not a readable CSV data set ({e})") from None
        if any(len(r) != len(header) for r in rows):
            k = next(i for i, r in enumerate(rows) if len(r) != len(header))
            raise DataError(f"{path}: row {k + 1} has {len(rows[k])} values, the header {len(header)}")
        data = np.array(rows, dtype=np.float64).reshape(len(rows), len(header))
        kw = {}
        for n in REQUIRED + OPTIONAL:
            idx = [i for i, h in enumerate(header) if h == n or re.fullmatch(rf"{n}\d+", h)]
            if n == "t":
                idx = [i for i, h in enumerate(header) if h == "t"]
            if not idx:
                if n in REQUIRED:
                    raise DataError(f"{path}: missing column(s) {n}" + ("" if n == "t" else f" ({n}0, {n}1, …)"))
                continue
            kw[n] = data[:, idx[0]] if n == "t" else data[:, idx]
        if ts is None:
            ts = float(np.median(np.diff(kw["t"]))) if len(kw["t"]) > 1 else 1.0
        try:
            return cls(ts=ts, description=description, **kw)
        except DataError as e:
            raise DataError(f"{path}: {e}") from None

