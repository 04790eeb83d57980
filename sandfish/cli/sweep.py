"""``sandfish sweep CONFIG.toml``: run a declarative sweep, resumable, on a pool or a cluster."""

from __future__ import annotations

import os
import sys

from sandfish.cli.paths import check_output_dir, check_output_file
from sandfish.experiments.executors import EXECUTORS

DEFAULT_STORE = "out/store"  # /out/ is git-ignored


def add_executor_args(p) -> None:
    """The options every sweep-running command shares."""
    p.add_argument("--executor", default="process", choices=EXECUTORS,
                   help="process pool (default, one worker per core), dask, or serial")
    p.add_argument("--workers", type=int, default=None,
                   help="process / local Dask workers (default: one per core)")
    p.add_argument("--scheduler", default=None,
                   help="Dask scheduler address (tcp://host:8786); without it, a local cluster")
    p.add_argument("--store", default=DEFAULT_STORE,
                   help=f"folder of finished points, reused on rerun (default {DEFAULT_STORE})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def check_store(args) -> None:
    """--store must be a folder this process can write (with a ``points`` folder in it)."""
    check_output_dir(args.store, "--store")
    check_output_dir(os.path.join(args.store, "points"), "--store")


def register(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="run a sweep config (TOML): grids of points")
    p.add_argument("config", help="sweep config, TOML ([base] kind = ..., [grid] ...)")
    p.add_argument("--out", default="out/sweeps", help="folder for the table and sidecar")
    p.add_argument("--format", default="csv", choices=("csv", "parquet"))
    add_executor_args(p)
    p.set_defaults(func=_sweep)


def _sweep(args) -> int:
    from sandfish.experiments.config import load_config
    from sandfish.experiments.executors import open_executor
    from sandfish.experiments.runner import KindUnavailable, run_sweep

    config = load_config(args.config)  # every error is found here, before any work
    check_output_dir(args.out, "--out")
    for suffix in (args.format, "json"):  # the table and the sidecar
        check_output_file(os.path.join(args.out, f"{config.name}.{suffix}"), "--out",
                          create_folder=True)
    check_store(args)
    with open_executor(args.executor, workers=args.workers, scheduler=args.scheduler) as ex:
        try:
            res = run_sweep(config, args.store, executor=ex, out=args.out, fmt=args.format,
                            progress=not args.no_progress)
        except (KindUnavailable, RuntimeError) as err:
            hint, cause = "", err.__cause__
            if type(cause).__name__ in ("SimulationError", "LinAlgError"):
                hint = "; the simulation went unstable: lower dt or depth in the config"
            print(f"sandfish sweep: error: {' '.join(str(err).split())}{hint}",
                  file=sys.stderr)
            return 1
    print(f"{config.name}: {len(res.rows)} points ({res.computed} computed, {res.reused} from "
          f"the store) in {res.wall_s:.1f} s; wrote {res.table} and {res.sidecar}")
    return 0
