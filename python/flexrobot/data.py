"""Data sets: what a simulation returns and what a robot log must look like.

A data set holds, one row per sample k (sample time ``ts``):

========== ============ ====================================================
``t``      (M,)         time (s)
``u``      (M, N)       applied motor torques, arm side (without disturbances)
``z``      (M, N + n_a) measured motor angles and accelerations (NaN: not measured)
``x_true`` (M, 4N)      true state (qa, qm, qa_dot, qm_dot) — simulations only
``p_true`` (M, n_task)  true tool position — simulations, or a laser tracker
``a_true`` (M, n_a)     accelerometer signal without noise — simulations only
``p_ref``  (M, 2)       reference tool path — optional
``w``      (M, 2N)      torque disturbances drawn — simulations only
========== ============ ====================================================

Only ``t``, ``u`` and ``z`` are required, so a real robot's log fits the same shape.
Files are NPZ (NumPy) or CSV with one header row naming the columns (``u0``, ``u1``,
``z0``, …).
"""

from __future__ import annotations

import csv
import dataclasses
import os
import re
from typing import Optional

import numpy as np

from .errors import DataError

__all__ = ["DataSet"]

REQUIRED = ("t", "u", "z")
OPTIONAL = ("x_true", "p_true", "a_true", "p_ref", "w")


@dataclasses.dataclass(frozen=True)
class DataSet:
    """A simulated or logged experiment (see the module docstring for the shapes)."""

    t: np.ndarray
    u: np.ndarray
    z: np.ndarray
    ts: float
    x_true: Optional[np.ndarray] = None
    p_true: Optional[np.ndarray] = None
    a_true: Optional[np.ndarray] = None
    p_ref: Optional[np.ndarray] = None
    w: Optional[np.ndarray] = None
    description: str = ""

    def __post_init__(self) -> None:
        m = None
        for name in REQUIRED + OPTIONAL:
            v = getattr(self, name)
            if v is None:
                if name in REQUIRED:
                    raise DataError(f"data set has no column {name!r}")
                continue
            v = np.asarray(v, dtype=np.float64)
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
        if not (np.isfinite(self.ts) and self.ts > 0):
            raise DataError(f"ts must be finite and > 0, got {self.ts}")

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def has_truth(self) -> bool:
        """Whether the true state is known (a simulation)."""
        return self.x_true is not None

    def slice(self, start: int = 0, stop: Optional[int] = None) -> "DataSet":
        """Samples start..stop of this data set."""
        kw = {n: (None if getattr(self, n) is None else getattr(self, n)[start:stop]) for n in REQUIRED + OPTIONAL}
        return DataSet(ts=self.ts, description=self.description, **kw)

    # -- files ---------------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write an NPZ file (or CSV when the name ends in .csv)."""
        path = os.fspath(path)
        if path.endswith(".csv"):
            return self._save_csv(path)
        arrays = {n: getattr(self, n) for n in REQUIRED + OPTIONAL if getattr(self, n) is not None}
        np.savez(path, ts=np.float64(self.ts), description=np.str_(self.description), **arrays)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> "DataSet":
        """Read an NPZ or CSV file written by :meth:`save` or by the user's logger."""
        path = os.fspath(path)
        if not os.path.exists(path):
            raise DataError(f"{path}: no such file")
        if path.endswith(".csv"):
            return cls._load_csv(path)
        try:
            with np.load(path, allow_pickle=False) as f:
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

    def _save_csv(self, path: str) -> None:
        cols, names = [self.t[:, None]], ["t"]
        for n in REQUIRED[1:] + OPTIONAL:
            v = getattr(self, n)
            if v is not None:
                cols.append(v)
                names += [f"{n}{i}" for i in range(v.shape[1])]
        with open(path, "w", newline="") as f:
            f.write(f"# ts={self.ts!r} description={self.description!r}\n")
            w = csv.writer(f)
            w.writerow(names)
            w.writerows(np.hstack(cols).tolist())

    @classmethod
    def _load_csv(cls, path: str) -> "DataSet":
        ts, description = None, ""
        with open(path, newline="") as f:
            first = f.readline()
            if first.startswith("#"):
                m = re.search(r"ts=([0-9.eE+-]+)", first)
                ts = float(m.group(1)) if m else None
                d = re.search(r"description='(.*)'", first)
                description = d.group(1) if d else ""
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
