"""Running a sweep: skip finished points, submit the rest, record each one as it finishes.

:func:`run_sweep` validates the config (all of it, before any work), looks up which points the
store already holds, submits the others to an Executor, writes each finished point's record
atomically as soon as it arrives, and assembles the table and sidecar at the end. On Ctrl-C or a
failed worker, pending points are cancelled, the table of the points finished so far is written
(sidecar ``complete: false``) and the error is raised again: a rerun computes only what is
missing. Rows are in grid order whatever order points finish in, so the table is the same bit
for bit whatever the executor.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import importlib.util
import time
from pathlib import Path

from tqdm import tqdm

from sandfish.experiments.config import Point, SweepConfig, expand
from sandfish.experiments.executors import open_executor
from sandfish.experiments.points import evaluate, get_kind, kind_available
from sandfish.experiments.store import (
    TABLE_FORMATS,
    PointStore,
    rows_from_records,
    versions,
    write_table,
)
from sandfish.io import write_json_atomic

__all__ = ["SweepResult", "run_sweep", "KindUnavailable"]


class KindUnavailable(RuntimeError):
    """The sweep's kind cannot run here (``simulate`` before ``sandfish.swim`` exists)."""


@dataclasses.dataclass
class SweepResult:
    """What a sweep produced.

    Attributes:
      config: the sweep. rows: one dict per point in grid order (finished points only when
      ``complete`` is false). computed / reused: point counts. wall_s: this run's wall time (s).
      table, sidecar: the written files (None when no ``out`` was given).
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
    records = {p.key: store.load(p.key) for p in points if store.has(p.key)}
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

    def harvest(futures, done):
        nonlocal computed
        for fut in done:
            point = futures.pop(fut)
            err = fut.exception()
            if err is not None:
                failures.append((point, err))
            else:
                rec = _record(point, fut.result())
                store.save(rec)
                records[point.key] = rec
                computed += 1
            bar.update(1)

    try:
        if todo:
            with (open_executor("process") if executor is None
                  else _borrowed(executor)) as ex:
                futures: dict[cf.Future, Point] = {}
                try:
                    for p in todo:
                        futures[ex.submit(evaluate, p.kind, p.params, p.seed)] = p
                        harvest(futures, [f for f in futures if f.done()])
                    while futures:
                        done, _ = cf.wait(futures, return_when=cf.FIRST_COMPLETED)
                        harvest(futures, done)
                except BaseException:
                    for fut in futures:
                        fut.cancel()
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
                       [(p.params, f"{type(e).__name__}: {e}") for p, e in failures])


class _borrowed:
    """Context manager around a caller's executor: used, not shut down."""

    def __init__(self, executor):
        self.executor = executor

    def __enter__(self):
        return self.executor

    def __exit__(self, *exc):
        return False
