"""Checks of the CLI's file and folder options, run before any work starts.

Each raises ValueError naming the option and the path (``sandfish`` prints it as one line,
exit status 2), so that an hour of simulation is never lost to an output it cannot write.
Writability is ``os.access`` on the folder (or on its nearest existing ancestor, for a folder
the command will create).
"""

from __future__ import annotations

import os

__all__ = ["check_output_file", "check_output_dir", "check_input_file"]


def _nearest_existing(path: str) -> str:
    current = os.path.abspath(path)
    while not os.path.lexists(current):
        parent = os.path.dirname(current)
        if parent == current:
            break
        current = parent
    return current


def _check_creatable(folder: str, option: str, path: str) -> None:
    """``folder`` exists as a writable folder, or can be created (mkdir -p) in one."""
    existing = _nearest_existing(folder)
    if not os.path.isdir(existing):
        raise ValueError(f"{option} {path!r}: {existing!r} is a file, not a folder")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {path!r}: folder {existing!r} is not writable")


def check_output_file(path: str | os.PathLike, option: str, *, create_folder: bool = False
                      ) -> None:
    """ValueError naming ``option`` unless the file ``path`` can be written.

    ``create_folder``: the command creates missing folders above the file (else they must
    exist).
    """
    path = os.fspath(path)
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise ValueError(f"{option} {path!r} is a directory, not a file")
    if create_folder:
        _check_creatable(folder, option, path)
        return
    if not os.path.isdir(folder):
        raise ValueError(f"{option} {path!r}: folder {folder!r} does not exist")
    if not os.access(folder, os.W_OK):
        raise ValueError(f"{option} {path!r}: folder {folder!r} is not writable")
    if os.path.exists(path) and not os.access(path, os.W_OK):
        raise ValueError(f"{option} {path!r} is not writable")


def check_output_dir(path: str | os.PathLike, option: str) -> None:
    """ValueError naming ``option`` unless ``path`` is a writable folder or can be created."""
    path = os.fspath(path)
    if os.path.exists(path) and not os.path.isdir(path):
        raise ValueError(f"{option} {path!r} is a file, not a folder")
    _check_creatable(path, option, path)


def check_input_file(path: str | os.PathLike, option: str) -> None:
    """ValueError naming ``option`` unless ``path`` is an existing, readable file."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ValueError(f"{option} {path!r} is a directory, not a file")
    if not os.path.exists(path):
        raise ValueError(f"{option} {path!r} does not exist")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{option} {path!r} is not readable")
