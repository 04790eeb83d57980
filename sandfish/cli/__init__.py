"""The ``sandfish`` command: one CLI, one subcommand module per job.

Each module in :data:`_COMMAND_MODULES` defines ``register(subparsers)``, which adds its
subcommand(s) and sets ``func`` (taking the parsed args, returning an exit code). Bad input is
reported as one readable line on stderr with exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys

_COMMAND_MODULES = ("rft", "demo", "swim", "sweep", "export", "dem", "figure", "reproduce", "bench",
                    "plugin_path")


class _OneLineParser(argparse.ArgumentParser):
    """Reports usage errors as one readable line (exit status 2) instead of the usage block."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _OneLineParser(
        prog="sandfish",
        description="Sand-swimming of the sandfish lizard and robot in granular media.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _COMMAND_MODULES:
        importlib.import_module(f"sandfish.cli.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as err:
        print(f"sandfish {args.command}: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"sandfish {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
