"""The ``sandfish`` command: one CLI, one subcommand module per job.

Each module in :data:`_COMMAND_MODULES` defines ``register(subparsers)``, which adds its
subcommand(s) and sets ``func`` (taking the parsed args, returning an exit code).

Exit status and stderr:

* 0: done. 1: a sweep's point failed or its kind cannot run here, ``export --check`` is stale.
* 2: bad input (an option's value, a missing, unreadable or malformed file, an output that
  cannot be written: checked before any work) or a run that failed in an expected way (the
  simulation went unstable, a singular solve, the native step cannot load): one line on stderr
  that names the option or file and says what to change.
* 130: Ctrl-C; 143: SIGTERM. Either way a sweep writes the table of the points it finished.

Any other exception is a bug and shows its traceback.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import threading

_COMMAND_MODULES = ("rft", "demo", "swim", "sweep", "export", "dem", "figure", "reproduce", "bench",
                    "plugin_path")


class _NumberLike:
    """Which arguments starting with "-" are values, not options: whatever ``float`` reads.

    argparse's own pattern knows only ``-1`` and ``-1.5``, so ``--frequency -inf`` or
    ``--depth -1e-3`` were read as an unknown option and the option as missing its value.
    """

    @staticmethod
    def match(text: str):
        if not text.startswith("-") or text.startswith("--"):
            return None
        try:
            float(text)
        except ValueError:
            return None
        return True

    fullmatch = match


class _OneLineParser(argparse.ArgumentParser):
    """Reports usage errors as one readable line (exit status 2) instead of the usage block;
    reads negative numbers in every form (-1e-3, -inf, -nan) as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NumberLike()  # argparse's hook for this decision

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


def _what_to_change(err: Exception) -> str | None:
    """For a run that failed in an expected way, what the user should change; None for a bug."""
    import numpy as np

    from sandfish.native.builder import BuildError
    from sandfish.native.loader import NativeUnavailable
    from sandfish.stepper import SimulationError

    if isinstance(err, (SimulationError, np.linalg.LinAlgError)):
        return "the simulation went unstable: lower --dt (time step) or --depth"
    if isinstance(err, (NativeUnavailable, BuildError)):
        return "the native step cannot run here: use --stepper python"
    from sandfish.dem.coupled import BedTooSmall

    if isinstance(err, BedTooSmall):
        return "pass a larger --mode or fewer --cycles"
    return None


def _one_line(err: BaseException) -> str:
    return " ".join(str(err).split()) or type(err).__name__


def _on_sigterm(signum, frame):
    from sandfish.experiments.executors import Terminated

    raise Terminated


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    name = f"sandfish {args.command}"
    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _on_sigterm) if in_main_thread else None
    previous = signal.SIG_DFL if previous is None else previous
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt as err:
        from sandfish.experiments.executors import Terminated

        terminated = isinstance(err, Terminated)
        print(f"{name}: {'terminated (SIGTERM)' if terminated else 'interrupted'}",
              file=sys.stderr)
        return 143 if terminated else 130
    except BrokenPipeError:
        # the reader of stdout went away (`sandfish ... | head`): stop quietly, as shell tools
        # do; stdout goes to devnull so the interpreter's final flush does not fail again
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE
    except Exception as err:
        hint = _what_to_change(err)  # before ValueError: LinAlgError is one
        if hint is not None:
            print(f"{name}: error: {type(err).__name__}: {_one_line(err)}; {hint}",
                  file=sys.stderr)
            return 2
        if isinstance(err, ValueError):
            print(f"{name}: error: {_one_line(err)}", file=sys.stderr)
            return 2
        if isinstance(err, OSError):
            where = f"{err.filename}: " if err.filename else ""
            print(f"{name}: error: {where}{err.strerror or _one_line(err)}", file=sys.stderr)
            return 2
        raise
    finally:
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
