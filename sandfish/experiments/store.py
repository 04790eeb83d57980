"""The results store: one JSON record per finished point, and the assembled table + sidecar.

Layout of a store folder::

    points/<key>.json     one finished point (key, kind, params, seed, code, metrics, wall_s,
                          checksum), written atomically the moment the point finishes: a sweep
                          that is interrupted or whose worker is killed loses no finished point
    points/<key>.lock     while a sweep computes the point (:class:`sandfish.locking.FileLock`):
                          another sweep into the same store waits for it instead of computing
                          it too
    <sweep>.csv           the sweep's table (or .parquet), one row per point, assembled
                          atomically from the records
    <sweep>.json          the sidecar: config, package versions, seeds, keys, wall times

Points are addressed by content (:func:`sandfish.experiments.config.point_key`), so sweeps that
share points (several figures use the same RFT curve) share the records.

A record is reused only if it proves itself (:func:`sandfish.integrity.read_sealed`): its
checksum matches its content, its bytes are the ones sandfish writes, and it holds the key,
kind, parameters, seed and code fingerprint of the point asked for. A record that fails
(edited, truncated, empty, binary, copied from another point, from older code) raises
:class:`~sandfish.integrity.IntegrityError` naming the file and the reason; the runner computes
the point again and overwrites it.
"""

from __future__ import annotations

import csv
import importlib.metadata
import io
import os
import platform
from pathlib import Path

from sandfish.experiments.points import get_kind
from sandfish.integrity import read_sealed, write_sealed
from sandfish.io import atomic_path, write_text_atomic
from sandfish.locking import FileLock

__all__ = ["PointStore", "rows_from_records", "write_table", "read_table", "versions",
           "TABLE_FORMATS"]

TABLE_FORMATS = ("csv", "parquet")
_VERSIONED = ("sandfish", "numpy", "scipy", "mujoco", "dm-control", "numba", "dask",
              "distributed")


class PointStore:
    """Append-only store of finished points under ``root/points``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.points = self.root / "points"

    def path(self, key: str) -> Path:
        return self.points / f"{key}.json"

    def has(self, key: str) -> bool:
        """Whether a file (good or bad) exists for ``key``; :meth:`load` verifies it."""
        return os.path.lexists(self.path(key))

    def load(self, point) -> dict:
        """The verified record of ``point`` (a :class:`~sandfish.experiments.config.Point`).

        Raises :class:`~sandfish.integrity.IntegrityError` (file and reason) unless the file's
        checksum matches and it holds this point's key, kind, parameters, seed and code.
        """
        return read_sealed(self.path(point.key), expect={
            "key": point.key, "kind": point.kind, "params": point.params, "seed": point.seed,
            "code": point.code})

    def save(self, record: dict) -> None:
        """Write one point's record with its checksum, atomically (temporary name, rename)."""
        path = self.path(record["key"])
        if path.is_dir():
            raise ValueError(f"store {self.root}: {path} is a directory; remove it so that "
                             "the point can be saved")
        write_sealed(path, record)

    def lock(self, key: str) -> FileLock:
        """The (not yet taken) lock a sweep holds while it computes ``key``."""
        return FileLock(self.points / f"{key}.lock")

    def keys(self) -> set[str]:
        if not self.points.is_dir():
            return set()
        return {p.stem for p in self.points.glob("*.json")}


def rows_from_records(records: list[dict]) -> list[dict]:
    """Table rows: ``point``, ``kind``, ``seed``, every parameter, then every metric.

    Parameters come in the kind's order, metrics in name order, so a record read back from the
    store gives the same row as a fresh one. A metric equal to a parameter of the same name is
    dropped (the RFT echoes its inputs); one that differs is kept as ``result_<name>``. Wall
    times are not in the rows (they differ from run to run); they are in the sidecar.
    """
    rows = []
    for rec in records:
        row = {"point": rec["key"], "kind": rec["kind"], "seed": rec["seed"]}
        row.update((k, rec["params"][k]) for k in get_kind(rec["kind"]).params)
        for key, value in sorted(rec["metrics"].items()):
            if key in row:
                if row[key] != value:
                    row[f"result_{key}"] = value
            else:
                row[key] = value
        rows.append(row)
    return rows


def _columns(rows: list[dict]) -> list[str]:
    cols: dict[str, None] = {}
    for r in rows:
        cols.update(dict.fromkeys(r))
    return list(cols)


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back to the same double
    return str(value)


def write_table(rows: list[dict], path: str | Path, fmt: str = "csv") -> Path:
    """Write rows atomically as CSV (floats round-trip exactly) or Parquet (needs pyarrow)."""
    if fmt not in TABLE_FORMATS:
        raise ValueError(f"format must be one of {', '.join(TABLE_FORMATS)}, got {fmt!r}")
    cols = _columns(rows)
    if fmt == "parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise ValueError("format parquet needs pyarrow (pip install pyarrow); "
                             "use format csv") from None
        table = pa.table({c: [r.get(c) for r in rows] for c in cols})
        with atomic_path(path) as tmp:
            pq.write_table(table, tmp)
        return Path(path)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([_cell(r.get(c)) for c in cols])
    return write_text_atomic(path, buf.getvalue())


def _parse(text: str):
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def read_table(path: str | Path) -> list[dict]:
    """Read a CSV table written by :func:`write_table` back into rows (numbers parsed)."""
    with open(path, newline="") as fh:
        return [{k: _parse(v) for k, v in r.items()} for r in csv.DictReader(fh)]


def versions() -> dict[str, str]:
    """Installed versions of the packages that shape the numbers, and the Python version."""
    out = {"python": platform.python_version()}
    for name in _VERSIONED:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out
