"""``sandfish reproduce [--quick]``: every figure, then REPRODUCTION.md."""

from __future__ import annotations

import os

from sandfish.cli.paths import check_input_file, check_output_dir, check_output_file
from sandfish.cli.sweep import add_executor_args, check_store


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="build all figures and write REPRODUCTION.md")
    p.add_argument("--quick", action="store_true", help="the coarse grid (minutes on 2 cores)")
    p.add_argument("--figures", default="docs/figures", help="folder for the figures")
    p.add_argument("--out", default="REPRODUCTION.md", help="the report")
    p.add_argument("--dem-summary", default=None,
                   help="the DEM summary to report (default: docs/dem/summary.json beside the "
                        "report, i.e. in its repository)")
    p.add_argument("--no-speedup", action="store_true",
                   help="skip measuring the 1 -> 2 worker speed-up")
    add_executor_args(p)
    p.set_defaults(func=_reproduce)


def _reproduce(args) -> int:
    from sandfish.experiments.executors import open_executor
    from sandfish.experiments.figures import FIGURE_NAMES
    from sandfish.experiments.reproduce import TIMING_FILE, reproduce

    check_output_file(args.out, "--out", create_folder=True)
    check_output_dir(args.figures, "--figures")
    for name in (*(f"{n}.{s}" for n in FIGURE_NAMES for s in ("png", "csv")), TIMING_FILE):
        check_output_file(os.path.join(args.figures, name), "--figures", create_folder=True)
    if args.dem_summary is not None:
        check_input_file(args.dem_summary, "--dem-summary")
    check_store(args)
    with open_executor(args.executor, workers=args.workers, scheduler=args.scheduler) as ex:
        path = reproduce(quick=args.quick, store=args.store, figures_dir=args.figures,
                         out=args.out, executor=ex, progress=not args.no_progress,
                         speedup=not args.no_speedup, dem_summary=args.dem_summary)
    print(f"wrote {path} and the figures in {args.figures}")
    return 0
