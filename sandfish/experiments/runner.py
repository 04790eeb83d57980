"""Running a sweep: skip finished points, submit the rest, record each one as it finishes.

:func:`run_sweep` validates the config (all of it, before any work), looks up which points the
store already holds, submits the others to an Executor, writes each finished point's record
atomically as soon as it arrives, and assembles the table and sidecar at the end. On Ctrl-C or a
failed worker, pending points are cancelled, the table of the points finished so far is written
(sidecar ``complete: false``) and the error is raised again: a rerun computes only what is
missing. Rows are in grid order whatever order points finish in, so the table is the same bit
for bit whatever the executor.

A stored record is reused only if it verifies (:meth:`PointStore.load`); one that does not is
named in a warning (logger ``sandfish.experiments.runner``, file and reason) and computed again.
Each point in flight holds its lock (:meth:`PointStore.lock`), so two sweeps into one store at
once compute every point once: a sweep that finds a point locked does the others first, then
takes the lock when it is free and reuses the other sweep's record (or computes the point if
the other sweep failed or was killed).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import importlib.util
import logging
import time
from pathlib import Path

from tqdm import tqdm

from sandfish.experiments.config import Point, SweepConfig, expand
from sandfish.experiments.executors import executor_workers, open_executor
from sandfish.experiments.points import evaluate, get_kind, kind_available
from sandfish.experiments.store import (
    TABLE_FORMATS,
    PointStore,
    rows_from_records,
    versions,
    write_table,
)
from sandfish.integrity import IntegrityError
from sandfish.io import write_json_atomic
from sandfish.locking import FileLock

__all__ = ["SweepResult", "run_sweep", "KindUnavailable"]

_LOG = logging.getLogger(__name__)
_POLL_S = 0.2  # how often a sweep looks again at points another sweep is computing, s
_DEFAULT_WINDOW = 64  # points in flight on an executor of unknown size (Dask)


class KindUnavailable(RuntimeError):
    """The sweep's kind cannot run here (``simulate`` before ``sandfish.swim`` exists)."""


@dataclasses.dataclass
class SweepResult:
    """What a sweep produced.

    Attributes:
      config: the sweep. rows: one dict per point in grid order (finished points only when
      ``complete`` is false). computed / reused: point counts. wall_s: this run's wall time (s).
      table, sidecar: the written files (None when no ``out`` was given).
      failures: (params, error) of points whose model raised. rejected: (file, reason) of
      stored records that did not verify and were computed again.
    """

    config: SweepConfig
    rows: list[dict]
    computed: int
    reused: int
    wall_s: float
    complete: bool
    table: Path | None = None
    sidecar: Path | None = None
    failures: list[tuple[dict, str]] = dataclasses.field(default_factory=list)
    rejected: list[tuple[str, str]] = dataclasses.field(default_factory=list)


def _record(point: Point, result: dict) -> dict:
    return {"key": point.key, "kind": point.kind, "params": point.params, "seed": point.seed,
            "code": point.code, "metrics": result["metrics"], "wall_s": result["wall_s"]}


def _write_outputs(config, points, records, store, out, fmt, wall_s, complete, computed):
    rows = rows_from_records([records[p.key] for p in points if p.key in records])
    if out is None:
        return rows, None, None
    out = Path(out)
    table = write_table(rows, out / f"{config.name}.{fmt}", fmt)
    sidecar = {
        "sweep": config.name,
        "config": config.as_dict(),
        "complete": complete,
        "points": len(points),
        "finished": len(rows),
        "computed_this_run": computed,
        "wall_s_this_run": wall_s,
        "point_wall_s_total": sum(records[p.key]["wall_s"] for p in points if p.key in records),
        "versions": versions(),
        "store": str(store.root),
        "seeds": {p.key: p.seed for p in points},
        "code_fingerprint": points[0].code if points else "",
        "table": table.name,
    }
    side = write_json_atomic(out / f"{config.name}.json", sidecar)
    return rows, table, side


def run_sweep(config: SweepConfig, store: str | Path | PointStore, *,
              executor: cf.Executor | None = None, out: str | Path | None = None,
              fmt: str = "csv", progress: bool = True,
              allow_failures: bool = False) -> SweepResult:
    """Run ``config``, reusing the points ``store`` holds; write ``out/<name>.<fmt>`` + ``.json``.

    Args:
      config: a validated sweep (:func:`~sandfish.experiments.config.load_config`).
      store: the store folder (or a :class:`PointStore`); finished points are kept there.
      executor: any ``concurrent.futures.Executor``; default a local process pool with one
        worker per core (started only if there is something to compute).
      out: folder for the table and sidecar; None writes none.
      fmt: "csv" or "parquet".
      progress: show a progress bar with ETA (stderr).
      allow_failures: a point whose model raised is reported in ``failures`` (and computed
        again next time) instead of raising RuntimeError after the others finish.
    Raises:
      KindUnavailable: the kind's model cannot be imported and points are missing.
    """
    if fmt not in TABLE_FORMATS:
        raise ValueError(f"format must be one of {', '.join(TABLE_FORMATS)}, got {fmt!r}")
    if fmt == "parquet" and out is not None and importlib.util.find_spec("pyarrow") is None:
        raise ValueError("format parquet needs pyarrow (pip install pyarrow); use format csv")
    points = expand(config)
    store = store if isinstance(store, PointStore) else PointStore(store)
    t0 = time.perf_counter()
    records, rejected = {}, []
    for p in points:
        if store.path(p.key).is_dir():  # cannot be overwritten: say so before any work
            raise ValueError(f"store {store.root}: {store.path(p.key)} is a directory; remove "
                             "it so that the point can be saved")
        if store.has(p.key):
            record = _load_verified(store, p, rejected, config.name)
            if record is not None:
                records[p.key] = record
    todo = [p for p in points if p.key not in records]
    reused = len(records)
    if todo and not kind_available(config.kind):
        raise KindUnavailable(f"sweep {config.name}: kind {config.kind!r} needs "
                              f"{get_kind(config.kind).module}, which cannot be imported here; "
                              f"{len(todo)} of {len(points)} points are not in the store")
    kind = get_kind(config.kind)
    if kind.precheck is not None:
        for p in todo:
            kind.precheck(p.params)  # ValueError before any work
    computed, complete, failures = 0, False, []
    bar = tqdm(total=len(points), initial=reused, desc=config.name, unit="pt",
               disable=not progress or not todo, dynamic_ncols=True)
    running: dict[cf.Future, tuple[Point, FileLock]] = {}

    def harvest(done):
        nonlocal computed
        for fut in done:
            point, lock = running.pop(fut)
            try:
                err = fut.exception()
                if err is not None:
                    failures.append((point, err))
                else:
                    rec = _record(point, fut.result())
                    store.save(rec)
                    records[point.key] = rec
                    computed += 1
            finally:
                lock.release()
            bar.update(1)

    broken: list[BaseException] = []

    def start(point, ex) -> bool:
        """Take ``point``'s lock, then reuse what another sweep finished or submit it. False:
        another sweep holds the lock (it is computing the point now)."""
        nonlocal reused
        lock = store.lock(point.key)
        if not lock.acquire():
            return False
        if store.has(point.key):  # finished by another sweep while it held the lock
            reported = any(err.path == store.path(point.key) for err in rejected)
            record = _load_verified(store, point, [] if reported else rejected, config.name,
                                    quiet=reported)
            if record is not None:
                lock.release()
                records[point.key] = record
                reused += 1
                bar.update(1)
                return True
        try:
            fut = ex.submit(evaluate, point.kind, point.params, point.seed)
        except Exception as err:  # noqa: BLE001 - the executor refuses work (a broken pool)
            lock.release()
            failures.append((point, err))
            broken.append(err)
            return True
        except BaseException:
            lock.release()
            raise
        running[fut] = (point, lock)
        harvest([f for f in running if f.done()])
        return True

    try:
        if todo:
            with (open_executor("process") if executor is None
                  else _borrowed(executor)) as ex:
                window = _window(ex)
                pending, waiting = list(reversed(todo)), []
                try:
                    while pending or waiting or running:
                        while pending and len(running) < window and not broken:
                            point = pending.pop()
                            if not start(point, ex):  # another sweep computes it now
                                waiting.append(point)
                        for point in list(waiting):
                            if len(running) < window and not broken and start(point, ex):
                                waiting.remove(point)
                        if broken:  # nothing more can run: the rest fail with the same error
                            failures.extend((p, broken[0]) for p in [*pending, *waiting])
                            pending.clear()
                            waiting.clear()
                        if running:
                            done, _ = cf.wait(running, timeout=_POLL_S if waiting else None,
                                              return_when=cf.FIRST_COMPLETED)
                            harvest(done)
                        elif waiting:
                            time.sleep(_POLL_S)
                except BaseException:
                    for fut, (_, lock) in running.items():
                        fut.cancel()
                        lock.release()
                    raise
        complete = not failures
    finally:
        bar.close()
        wall = time.perf_counter() - t0
        rows, table, side = _write_outputs(config, points, records, store, out, fmt, wall,
                                           complete, computed)
    if failures and not allow_failures:
        point, err = failures[0]
        raise RuntimeError(f"sweep {config.name}: {len(failures)} point(s) failed; first "
                           f"{point.params}: {type(err).__name__}: {err}") from err
    return SweepResult(config, rows, computed, reused, wall, complete, table, side,
                       [(p.params, f"{type(e).__name__}: {e}") for p, e in failures],
                       [(str(e.path), e.reason) for e in rejected])


def _load_verified(store: PointStore, point: Point, rejected: list, sweep: str,
                   quiet: bool = False) -> dict | None:
    """The point's stored record if it verifies; else None, with a warning naming the file
    (``quiet``: the file was named already)."""
    try:
        return store.load(point)
    except IntegrityError as err:
        rejected.append(err)
        if not quiet:
                _LOG.warning("sweep %s: store point %s not reused: %s; computing it again",
                         sweep, err.path, err.reason)
        return None


def _window(executor) -> int:
    """Points in flight at once: enough to keep every worker busy, few enough that another
    sweep into the same store finds the rest unclaimed (each point in flight holds its lock)."""
    workers = executor_workers(executor)
    return _DEFAULT_WINDOW if workers is None else 2 * workers


class _borrowed:
    """Context manager around a caller's executor: used, not shut down."""

    def __init__(self, executor):
        self.executor = executor

    def __enter__(self):
        return self.executor

    def __exit__(self, *exc):
        return False
