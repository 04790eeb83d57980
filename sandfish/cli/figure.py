"""``sandfish figure NAME [--quick]``: run the sweeps a paper figure needs and draw it."""

from __future__ import annotations

import os

from sandfish.cli.paths import check_output_dir, check_output_file
from sandfish.cli.sweep import add_executor_args, check_store
from sandfish.experiments.figures import FIGURE_NAMES


def register(subparsers) -> None:
    p = subparsers.add_parser("figure", help="build one of the paper's figures (PNG + CSV)")
    p.add_argument("name", choices=FIGURE_NAMES, metavar="NAME",
                   help="one of " + ", ".join(FIGURE_NAMES))
    p.add_argument("--quick", action="store_true", help="the coarse grid (minutes)")
    p.add_argument("--out", default="docs/figures", help="folder for NAME.png and NAME.csv")
    add_executor_args(p)
    p.set_defaults(func=_figure)


def _figure(args) -> int:
    from sandfish.experiments.executors import open_executor
    from sandfish.experiments.figures import build_figure, figure_sweeps

    figure_sweeps(args.name, args.quick)  # every sweep validated before any work
    check_output_dir(args.out, "--out")
    for suffix in ("png", "csv"):
        check_output_file(os.path.join(args.out, f"{args.name}.{suffix}"), "--out",
                          create_folder=True)
    check_store(args)
    with open_executor(args.executor, workers=args.workers, scheduler=args.scheduler) as ex:
        res = build_figure(args.name, quick=args.quick, store=args.store, out=args.out,
                           executor=ex, progress=not args.no_progress)
    print(f"{res.name}: wrote {res.png} and {res.csv} ({res.computed} points computed, "
          f"{res.wall_s:.1f} s)")
    for sweep, reason in res.missing.items():
        print(f"  not drawn: {sweep}: {reason}")
    return 0
