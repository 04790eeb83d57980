"""``sandfish bench [--json] [--full]``: the native path's cost beside the Python path, in one run.

Prints ``native_over_bare`` and ``python_over_bare`` (per-step cost of the implicit step with
the granular force over a bare ``mj_step`` of the same planar tapered sandfish at dt = 1e-4 s),
the explicit plugin step's ratio, and ``realtime_factor`` (simulated seconds per wall second of
the native path on the gait at the default dt). Quick by default (well under a minute);
``make bench`` writes the full table to BENCHMARKS.md.
"""

from __future__ import annotations

from sandfish.cli.strict_json import dumps


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "bench", help="native vs Python granular step: cost ratios and real-time factor")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--full", action="store_true", help="more steps and repeats (slower)")
    p.set_defaults(func=_bench)


def _bench(args) -> int:
    from sandfish import native
    from sandfish.bench.native import summary

    native.library()  # a clear error (NativeUnavailable) where it cannot be built
    out = summary(quick=not args.full)
    if args.json:
        print(dumps(out, "bench", indent=2))
        return 0
    for key, value in out.items():
        print(f"{key:28s} {value:.4g}")
    return 0
