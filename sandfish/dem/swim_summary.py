"""Collect finished DEM-swimming runs into ``docs/dem/swim-summary.json``.

Each run folder is one ``sandfish dem swim --out DIR`` (its ``result.json``); the summary is a
list of records with ``body``, ``shape``, ``medium``, ``n_segments``, ``a_over_lambda``,
``frequency``, ``mode``, ``eta``, ``rft_eta``, ``grains``, ``wall_time_s`` (and the run's
``depth``, ``samples``, ``momentum_residual``, and ``smooth_taper``: whether the tapered
sandfish's segments were wedges of a smooth taper in the DEM, false for results written before
it was recorded), sorted by body, shape, medium, N, frequency, mode and smooth taper. Only
complete runs are taken (``complete`` true in their result)::

    python -m sandfish.dem.swim_summary RUN_DIR [RUN_DIR ...] --out docs/dem/swim-summary.json
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from sandfish.io import write_json_atomic

__all__ = ["SUMMARY_KEYS", "record", "collect", "main"]

SUMMARY_KEYS = ("body", "shape", "medium", "n_segments", "a_over_lambda", "frequency", "mode",
                "eta", "rft_eta", "grains", "wall_time_s", "depth", "samples",
                "momentum_residual")


def record(run_dir: str | os.PathLike) -> dict:
    """The summary record of one finished run folder.

    Raises ValueError: no ``result.json``, a result without a key of :data:`SUMMARY_KEYS`, or a
    run that is not complete.
    """
    path = Path(run_dir) / "result.json"
    try:
        result = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise ValueError(f"{path}: not a DEM-swim result ({err})") from None
    if not result.get("complete"):
        raise ValueError(f"{path}: the run is not complete ({result.get('samples')} samples): "
                         "resume it first")
    if "shape" not in result and result.get("body") == "robot":
        result["shape"] = "box"  # results written before `shape` was recorded: the robot's one
    missing = [k for k in SUMMARY_KEYS if k not in result]
    if missing:
        raise ValueError(f"{path}: result lacks {', '.join(missing)}")
    return {**{k: result[k] for k in SUMMARY_KEYS},
            "smooth_taper": bool(result.get("smooth_taper", False))}


def collect(run_dirs: Sequence[str | os.PathLike]) -> list[dict]:
    """The records of ``run_dirs``, sorted (module docstring)."""
    records = [record(d) for d in run_dirs]
    return sorted(records, key=lambda r: (r["body"], str(r["shape"]), r["medium"],
                                          r["n_segments"], r["frequency"], r["mode"],
                                          r["smooth_taper"]))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sandfish.dem.swim_summary")
    parser.add_argument("runs", nargs="+", help="run folders of `sandfish dem swim --out`")
    parser.add_argument("--out", required=True, help="the summary JSON to write")
    args = parser.parse_args(argv)
    try:
        records = collect(args.runs)
    except ValueError as err:
        print(f"swim_summary: error: {err}", file=sys.stderr)
        return 2
    write_json_atomic(args.out, records)
    print(f"{len(records)} runs -> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
