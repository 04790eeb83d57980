"""Compile the native granular plugin (``plugins/granular/*.c``) with gcc, once per source state.

The library is built against the installed ``mujoco`` wheel's C headers and its
``libmujoco.so.<version>`` into ``build/native/`` beside the package (gitignored). Its file name
carries a hash of the sources, the mujoco version and the flags, so a changed source or a new
mujoco gives a new library and a stale one is never loaded. The build writes a temporary file
and renames it, so concurrent processes cannot load a half-written library.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["BuildError", "SOURCE_DIR", "BUILD_DIR", "library_path", "build", "mujoco_dirs"]

_ROOT = Path(__file__).resolve().parents[2]
SOURCE_DIR = _ROOT / "plugins" / "granular"
BUILD_DIR = _ROOT / "build" / "native"
_FLAGS = ("-O3", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-fPIC", "-shared",
          "-fvisibility=hidden", "-Wall", "-Wextra", "-Wno-unused-parameter", "-Werror")


class BuildError(RuntimeError):
    """The native plugin could not be compiled (no compiler, no headers, or a compile error)."""


def mujoco_dirs() -> tuple[Path, Path, str]:
    """(include dir, lib dir, lib file name) of the installed mujoco wheel."""
    import mujoco

    pkg = Path(mujoco.__file__).resolve().parent
    include = pkg / "include"
    libs = sorted(pkg.glob("libmujoco.so.*"))
    if not (include / "mujoco" / "mjplugin.h").is_file():
        raise BuildError(f"mujoco's C headers not found under {include} (need the mujoco>=4 "
                         "wheel, which ships them)")
    if not libs:
        raise BuildError(f"libmujoco.so.* not found in {pkg}")
    return include, pkg, libs[-1].name


def _sources() -> list[Path]:
    files = sorted(SOURCE_DIR.glob("*.c")) + sorted(SOURCE_DIR.glob("*.h"))
    if not any(f.suffix == ".c" for f in files):
        raise BuildError(f"no C sources in {SOURCE_DIR}")
    return files


def library_path() -> Path:
    """Where the library for the current sources and mujoco version lives (built or not)."""
    import mujoco

    h = hashlib.sha256()
    for f in _sources():
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(mujoco.__version__.encode())
    h.update(" ".join(_FLAGS).encode())
    return BUILD_DIR / f"libsandfish_granular-{h.hexdigest()[:12]}.so"


def build(force: bool = False, compiler: str | None = None) -> Path:
    """Compile the plugin if its library is missing (or ``force``); return the library path.

    Raises:
      BuildError: no C compiler, no mujoco headers, or the compiler failed (its output is in
        the message).
    """
    out = library_path()
    if out.is_file() and not force:
        return out
    cc = compiler or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found (install gcc, or set CC)")
    include, libdir, libname = mujoco_dirs()
    BUILD_DIR.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so", dir=BUILD_DIR)
    os.close(fd)
    cmd = [cc, *_FLAGS, f"-I{include}", *[str(f) for f in _sources() if f.suffix == ".c"],
           f"-L{libdir}", f"-l:{libname}", f"-Wl,-rpath,{libdir}", "-lpthread", "-lm",
           "-o", tmp]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        if proc.returncode != 0:
            raise BuildError(f"compiling the native plugin failed:\n{' '.join(cmd)}\n"
                             f"{proc.stderr.strip()}")
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    for old in BUILD_DIR.glob("libsandfish_granular-*.so"):
        if old != out:
            old.unlink(missing_ok=True)
    return out
