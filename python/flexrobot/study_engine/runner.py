"""Run a study on Dask: every run one task, the rows streamed into a Parquet data set.

Without a client or scheduler address, :func:`study` starts a
``distributed.LocalCluster`` of single-threaded worker processes on this machine and
closes it at the end; with ``scheduler="tcp://HOST:PORT"`` (or a ``client``) the same
study runs on an existing cluster. Each task receives the spec and its run as plain
data and returns one row (:func:`flexrobot.study_engine.task.run_task`).

**Results.** ``OUT/study.json`` holds the spec and its fingerprint; the rows go into
``OUT/rows/part-NNNNN.parquet``, a few seconds' worth of finished runs per file, each
file written to a temporary name and renamed, so a file is either whole or absent.
A study that stops — Ctrl-C, a lost worker, a killed client — resumes where it was:
the next call with the same spec and ``OUT`` runs only the runs whose ``run_id`` is not
yet in the files, and since each run's numbers depend only on the spec and its seed,
the resumed data set holds the same rows as an uninterrupted one. A lost worker's
tasks are rerun by Dask on the others. A run that fails records its error in its row.

**Before any run** the spec is checked, every design point's true robot is built and
every path is checked reachable, the results directory is checked to be new or this
study's, and the scheduler is reached: each failure is a :class:`StudyError` with
nothing written.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence, Union

import numpy as np

from .._files import write_atomically
from ..errors import FlexrobotError, StudyError
from .design import Run, runs
from .spec import StudySpec, load_study, spec_from_toml
from .task import build_path, build_truth, metric_columns, nominal_robot, run_task

__all__ = ["StudyResult", "study", "load_results", "validate_study"]

_FLUSH_ROWS = 50
_FLUSH_SECONDS = 2.0


@dataclass
class StudyResult:
    """What :func:`study` did.

    Attributes
    ----------
    spec : StudySpec
    out : Path
        The results directory.
    total : int
        Runs in the study.
    ran : int
        Runs this call ran (the others were in the results already).
    failed : int
        Rows (of all) whose run failed; their ``error`` column says why.
    seconds : float
        Wall time of this call.
    workers : int
        Dask workers at the start.
    """

    spec: StudySpec
    out: Path
    total: int
    ran: int
    failed: int
    seconds: float
    workers: int

    def table(self) -> Any:
        """The results, one row per run in ``run_id`` order.

        Returns
        -------
        pyarrow.Table
        """
        return load_results(self.out)


def _as_spec(spec: Union[StudySpec, str, PathLike[str], Mapping[str, Any]]) -> StudySpec:
    if isinstance(spec, StudySpec):
        return spec
    if isinstance(spec, Mapping):
        return spec_from_toml(spec)
    return load_study(spec)


def _schema(spec: StudySpec) -> Any:
    import pyarrow as pa

    key = [pa.field(n, t, nullable=False) for n, t in
           [("run_id", pa.int64()), ("part", pa.string()), ("point", pa.int64()), ("seed", pa.int64())]]
    fields = key + [pa.field(f.name, pa.float64()) for f in spec.factors]
    fields += [pa.field(c, pa.float64()) for c in metric_columns(spec)]
    fields += [pa.field("error", pa.string()), pa.field("seconds", pa.float64())]
    return pa.schema(fields, metadata={"study": spec.name, "fingerprint": spec.fingerprint()})


def validate_study(spec: StudySpec, all_runs: Optional[Sequence[Run]] = None) -> None:
    """Build every design point's true robot and path before anything runs.

    Parameters
    ----------
    spec : StudySpec
    all_runs : sequence of Run, optional
        Its runs (:func:`runs`), if already made.

    Raises
    ------
    StudyError
        Naming the first design point whose robot is unphysical or whose path the
        robot cannot reach.
    """
    all_runs = runs(spec) if all_runs is None else all_runs
    nominal = nominal_robot(spec)
    seen_truth: set[tuple[float, ...]] = set()
    seen_path: set[tuple[float, ...]] = set()
    truth_factors = [f.name for f in spec.factors if f.target in ("parameter", "individual")]
    path_factors = [f.name for f in spec.factors if f.target == "path"]
    for r in all_runs:
        key = tuple(r.values[n] for n in truth_factors)
        if key not in seen_truth:
            seen_truth.add(key)
            try:
                build_truth(spec, r.values)
            except FlexrobotError as e:
                raise StudyError(f"design {r.part!r} point {r.point}: the true robot is not physical: {e}") from None
        key = tuple(r.values[n] for n in path_factors)
        if key not in seen_path:
            seen_path.add(key)
            try:
                path = build_path(spec, r.values, nominal)
                check = getattr(path, "check_reachable", None)
                if check is not None:
                    check(nominal)
            except FlexrobotError as e:
                where = ", ".join(f"{n} = {r.values[n]:g}" for n in path_factors) or "the study's path"
                raise StudyError(f"design {r.part!r} point {r.point} ({where}): {e}") from None


def _prepare_out(spec: StudySpec, out: Path, resume: bool) -> set[int]:
    """Check `out` is new or holds this study; the run ids already done (nothing written)."""
    meta = out / "study.json"
    if out.exists() and not out.is_dir():
        raise StudyError(f"results directory {out} is a file")
    if meta.exists():
        try:
            held = json.loads(meta.read_text())
        except (OSError, ValueError) as e:
            raise StudyError(f"{meta} cannot be read ({e}); delete the directory or choose another") from None
        if held.get("fingerprint") != spec.fingerprint() or held.get("runs") not in (None, _runs_hash(spec)):
            raise StudyError(
                f"results directory {out} holds another study ({held.get('spec', {}).get('name')!r}, "
                f"fingerprint {held.get('fingerprint')}), or this one drawn by other library versions "
                f"({held.get('versions')}); choose another --out or delete it"
            )
        if not resume:
            raise StudyError(f"results directory {out} already holds this study; resume it or delete it")
        return set(int(i) for i in load_results(out).column("run_id").to_pylist())
    if out.exists() and any(out.iterdir()):
        raise StudyError(f"results directory {out} is not empty and holds no study; choose another")
    return set()


def load_results(out: Union[str, PathLike[str]]) -> Any:
    """The rows of a study's results directory, each run once.

    Parameters
    ----------
    out : str or path-like
        The results directory.

    Returns
    -------
    pyarrow.Table
        In ``run_id`` order.

    Raises
    ------
    StudyError
        If `out` holds no study.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    out = Path(out)
    meta = out / "study.json"
    if not meta.exists():
        raise StudyError(f"{out} holds no study (no study.json)")
    spec = StudySpec.from_dict(json.loads(meta.read_text())["spec"])
    schema = _schema(spec)
    parts = sorted((out / "rows").glob("part-*.parquet"))
    tables = [pq.read_table(p, schema=schema) for p in parts]
    table = pa.concat_tables(tables) if tables else schema.empty_table()
    if table.num_rows == 0:
        return table
    ids = np.asarray(table.column("run_id").to_numpy())
    order = np.argsort(ids, kind="stable")
    ids_sorted = ids[order]
    first = np.ones(len(ids_sorted), dtype=bool)
    first[1:] = ids_sorted[1:] != ids_sorted[:-1]
    return table.take(pa.array(order[first]))


class _Writer:
    """Rows into ``rows/part-NNNNN.parquet``, each file whole or absent."""

    def __init__(self, spec: StudySpec, out: Path) -> None:
        self.schema = _schema(spec)
        self.dir = out / "rows"
        self.dir.mkdir(parents=True, exist_ok=True)
        existing = sorted(self.dir.glob("part-*.parquet"))
        self.next = 1 + max((int(p.stem.split("-")[1]) for p in existing), default=-1)
        self.buffer: list[dict[str, Any]] = []
        self.last = time.monotonic()

    def add(self, row: dict[str, Any]) -> None:
        self.buffer.append(row)
        if len(self.buffer) >= _FLUSH_ROWS or time.monotonic() - self.last >= _FLUSH_SECONDS:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        self.last = time.monotonic()
        if not self.buffer:
            return
        table = pa.Table.from_pylist(self.buffer, schema=self.schema)
        final = self.dir / f"part-{self.next:05d}.parquet"
        write_atomically(str(final), "wb", lambda f: pq.write_table(table, f))
        self.next += 1
        self.buffer = []


def _runs_hash(spec: StudySpec) -> str:
    """A hash of every run's id, seed and factor values."""
    import hashlib

    text = json.dumps([(r.run_id, r.seed, sorted(r.values.items())) for r in runs(spec)], default=float)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _versions() -> dict[str, str]:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("flexrobot", "SALib", "numpy", "distributed", "pyarrow"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "unknown"
    return out


def _failed_row(spec: StudySpec, run: Run, exc: BaseException) -> dict[str, Any]:
    row: dict[str, Any] = {"run_id": run.run_id, "part": run.part, "point": run.point, "seed": run.seed}
    row.update({f.name: float(run.values[f.name]) for f in spec.factors})
    row.update({c: float("nan") for c in metric_columns(spec)})
    row["error"] = f"{type(exc).__name__}: {exc}"
    row["seconds"] = float("nan")
    return row


def _connect(client: Any, scheduler: Optional[str], workers: Optional[int]) -> tuple[Any, Any, bool]:
    """(client, cluster or None, whether this call owns them)."""
    from distributed import Client, LocalCluster

    if client is not None:
        return client, None, False
    if scheduler is not None:
        try:
            return Client(scheduler, timeout="10s"), None, True
        except (OSError, TimeoutError) as e:
            raise StudyError(f"cannot reach the Dask scheduler at {scheduler}: {e}") from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=40
    )
    return Client(cluster), cluster, True


def study(
    spec: Union[StudySpec, str, PathLike[str], Mapping[str, Any]],
    client: Any = None,
    out: Union[str, PathLike[str], None] = None,
    scheduler: Optional[str] = None,
    workers: Optional[int] = None,
    progress: Union[bool, Callable[[int, int], None]] = True,
    resume: bool = True,
) -> StudyResult:
    """Run a study on Dask and stream its rows into a Parquet data set.

    Parameters
    ----------
    spec : StudySpec, path of a study TOML file, or its parsed mapping
        The study (:mod:`flexrobot.study_engine.spec`).
    client : distributed.Client, optional
        Run on this client's cluster (left open).
    out : str or path-like, optional
        The results directory; ``study-results/<name>`` by default. Resumed if it holds
        this study.
    scheduler : str, optional
        A Dask scheduler address (``tcp://HOST:PORT``) to run on, if no `client`.
    workers : int, optional
        Worker processes of the local cluster started without `client` or `scheduler`
        (the machine's cores by default).
    progress : bool or callable, default True
        Show a progress bar (runs done / total, ETA); a callable is called as
        ``progress(done, total)`` after each finished run instead.
    resume : bool, default True
        Whether an `out` holding this study is resumed (else it is an error).

    Returns
    -------
    StudyResult
        With ``table()`` the rows.

    Raises
    ------
    StudyError
        Before any run, for a bad spec, an unphysical true robot, an unreachable path,
        a results directory of another study, or an unreachable scheduler; nothing is
        written then.
    KeyboardInterrupt
        After Ctrl-C, with every finished run saved (the study resumes from there).

    Examples
    --------
    >>> import flexrobot, tempfile
    >>> from flexrobot.study_engine import Design, Factor, StudySpec
    >>> spec = StudySpec("demo", (Factor("k1", "parameter", "k1", (0.0, 0.2)),),
    ...                  (Design("oat", levels=2),), estimators=("ekf_rk4_bx",))
    >>> with tempfile.TemporaryDirectory() as out:  # doctest: +SKIP
    ...     result = flexrobot.study(spec, out=out, workers=1, progress=False)
    ...     result.table().num_rows
    2
    """
    t0 = time.perf_counter()
    spec = _as_spec(spec)
    out_path = Path(out) if out is not None else Path("study-results") / spec.name
    all_runs = runs(spec)
    validate_study(spec, all_runs)
    done = _prepare_out(spec, out_path, resume)
    todo = [r for r in all_runs if r.run_id not in done]
    cl, cluster, owned = _connect(client, scheduler, workers)
    n_workers = len(cl.scheduler_info().get("workers", {}))
    try:
        out_path.mkdir(parents=True, exist_ok=True)
        meta = out_path / "study.json"
        if not meta.exists():
            meta_doc = {
                "fingerprint": spec.fingerprint(),
                # the design's values themselves: another SALib or flexrobot could draw
                # other points for the same spec, and a resume must not mix them
                "runs": _runs_hash(spec),
                "versions": _versions(),
                "spec": spec.to_dict(),
            }
            write_atomically(str(meta), "w", lambda f: f.write(json.dumps(meta_doc, indent=1)))
        writer = _Writer(spec, out_path)
        _run_all(spec, cl, todo, writer, len(all_runs), len(done), progress)
    finally:
        if owned:
            cl.close()
            if cluster is not None:
                cluster.close()
    table = load_results(out_path)
    errors = table.column("error").to_pylist()
    return StudyResult(
        spec=spec,
        out=out_path,
        total=len(all_runs),
        ran=len(todo),
        failed=sum(e is not None for e in errors),
        seconds=time.perf_counter() - t0,
        workers=n_workers,
    )


def _run_all(
    spec: StudySpec, client: Any, todo: Sequence[Run], writer: _Writer, total: int, done: int,
    progress: Union[bool, Callable[[int, int], None]],
) -> None:
    """Submit `todo`, one task per run, and write each row as it finishes."""
    from distributed import as_completed

    if not todo:
        return
    spec_dict = spec.to_dict()
    # a fresh key per call: a resumed study's runs must not meet the cancelled futures of
    # the interrupted call on the same scheduler
    tag = f"{spec.name}-{spec.fingerprint()}-{uuid.uuid4().hex[:8]}"
    by_key = {f"{tag}-run-{r.run_id}": r for r in todo}
    futures = client.map(
        run_task, [spec_dict] * len(todo), [r.to_dict() for r in todo], key=list(by_key), retries=2
    )
    bar = None
    if progress is True:
        from tqdm.auto import tqdm

        bar = tqdm(total=total, initial=done, unit="run", desc=f"study {spec.name}", smoothing=0.05)
    count = done
    try:
        for fut in as_completed(futures):
            run = by_key[fut.key]
            if fut.status == "finished":
                row = fut.result()
            else:
                # the task itself failed (not the run, which run_task records): a Rust
                # panic, or a point that killed every worker it was given (KilledWorker)
                row = _failed_row(spec, run, fut.exception())
            writer.add(row)
            fut.release()
            count += 1
            if bar is not None:
                bar.update(1)
            elif callable(progress):
                progress(count, total)
    except BaseException:
        # Ctrl-C, or a progress callback that stops the study: keep what finished
        client.cancel(futures)
        raise
    finally:
        writer.flush()
        if bar is not None:
            bar.close()
