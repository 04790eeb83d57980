"""``python -m sandfish.native [build] [--force] [--scenes DIR]``: compile the plugin for the
installed mujoco if it is missing or stale (a no-op otherwise), load it and print its path;
``--scenes`` also writes the plugin-carrying scenes (``sandfish.native.export``)."""

from __future__ import annotations

import argparse
import sys

from sandfish.native.builder import BuildError, build
from sandfish.native.loader import NativeUnavailable, library


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sandfish.native",
                                     description="build and load the native granular plugin")
    parser.add_argument("command", nargs="?", choices=["build"], default="build",
                        help="build (the default and only command)")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    parser.add_argument("--scenes", metavar="DIR", default=None,
                        help="write <body>/scene*.xml with the plugin (and the model files they "
                        "include) under DIR")
    args = parser.parse_args(argv)
    try:
        path = build(force=args.force)
    except BuildError as err:
        print(f"sandfish.native: {err}", file=sys.stderr)
        return 1
    try:
        library()
    except NativeUnavailable as err:
        print(f"sandfish.native: built {path} but cannot load it: {err}", file=sys.stderr)
        return 1
    print(path)
    if args.scenes:
        from sandfish.native.export import export_granular_scenes

        for p in export_granular_scenes(args.scenes, with_models=True):
            print(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
