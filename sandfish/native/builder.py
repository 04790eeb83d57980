"""Compile the native granular plugin and find the installed library; never run at import.

The C sources are ``plugins/granular/`` in a checkout (the source of truth) and
``sandfish/native/csrc/`` in an installed wheel (``setup.py`` copies them there at build time);
:data:`SOURCE_DIR` is whichever this installation has. ``setup.py`` compiles them when the
package is installed (wheel or editable); :func:`build` (``python -m sandfish.native build``)
compiles them on demand. The library lives beside this module, in :data:`LIBRARY_DIR`, and its
file name carries the mujoco version it was linked against and a hash of the sources and flags,
``libsandfish_granular-mujoco<X.Y.Z>-<hash12>.so``, so that :func:`installed_library` can tell a
missing library from one built for another mujoco or from stale sources, and a stale one is never
loaded. A build writes a temporary file and renames it, so concurrent processes cannot load a
half-written library.

This module imports only the standard library (``setup.py`` loads it by path in the build
environment, where sandfish's dependencies are not installed) and finds mujoco without
importing it.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

__all__ = ["BuildError", "LibraryNotReady", "SOURCE_DIR", "LIBRARY_DIR", "FLAGS",
           "plugin_sources", "sources_hash", "mujoco_dirs", "library_name", "library_path",
           "installed_library", "build"]

LIBRARY_DIR = Path(__file__).resolve().parent
# plugins/granular of the checkout this module sits in (editable or PYTHONPATH use), else the
# copy the wheel carries (setup.py writes it).
_CHECKOUT_SOURCES = LIBRARY_DIR.parents[1] / "plugins" / "granular"
PACKAGED_SOURCES = LIBRARY_DIR / "csrc"
SOURCE_DIR = _CHECKOUT_SOURCES if (_CHECKOUT_SOURCES / "granular.c").is_file() \
    else PACKAGED_SOURCES
# -Werror is left out so that a user's newer gcc with new warnings still installs;
# tests/test_native.py compiles with -Werror to keep the sources warning-free.
FLAGS = ("-O3", "-std=c11", "-D_POSIX_C_SOURCE=200809L", "-fPIC", "-shared",
         "-fvisibility=hidden", "-Wall", "-Wextra", "-Wno-unused-parameter")
_PREFIX = "libsandfish_granular-"
_NAME = re.compile(r"libsandfish_granular-mujoco(?P<mujoco>.+)-(?P<hash>[0-9a-f]{12})\.so")
_FIX = ("reinstall sandfish (`pip install --force-reinstall` of the wheel, or `make install` / "
        "`pip install -e .` in a checkout) or run `python -m sandfish.native build`")


class BuildError(RuntimeError):
    """The native plugin could not be compiled (no compiler, no headers, or a compile error)."""


class LibraryNotReady(RuntimeError):
    """No library usable with the imported mujoco and the current sources (the message says
    why and what to run)."""


def plugin_sources(source_dir: str | Path | None = None) -> list[Path]:
    """The plugin's C sources and headers (``*.c``, ``*.h`` of :data:`SOURCE_DIR`), sorted.

    The same files in a checkout and in a wheel, so a fingerprint over them (name and bytes)
    is the same in both.
    """
    folder = Path(SOURCE_DIR if source_dir is None else source_dir)
    files = sorted(folder.glob("*.c")) + sorted(folder.glob("*.h"))
    if not any(f.suffix == ".c" for f in files):
        raise BuildError(f"no C sources in {folder}")
    return files


def sources_hash(source_dir: str | Path | None = None, flags: tuple[str, ...] = FLAGS) -> str:
    """12 hex digits of SHA-256 over the sources' names and bytes and the compiler flags."""
    h = hashlib.sha256()
    for f in plugin_sources(source_dir):
        h.update(f.name.encode())
        h.update(f.read_bytes())
    h.update(" ".join(flags).encode())
    return h.hexdigest()[:12]


def mujoco_dirs() -> tuple[Path, Path, str]:
    """(include dir, lib dir, version X.Y.Z) of the installed mujoco package (not imported).

    The version is that of the ``libmujoco.so.X.Y.Z`` the package ships (it has no
    unversioned ``libmujoco.so``: /work/shared/reference/mujoco-notes.md, "Native plugins").
    """
    spec = importlib.util.find_spec("mujoco")
    if spec is None or not spec.submodule_search_locations:
        raise BuildError("the mujoco package is not installed")
    pkg = Path(next(iter(spec.submodule_search_locations))).resolve()
    include = pkg / "include"
    if not (include / "mujoco" / "mjplugin.h").is_file():
        raise BuildError(f"mujoco's C headers not found under {include} (need the mujoco>=4 "
                         "wheel, which ships them)")
    libs = sorted(pkg.glob("libmujoco.so.*"))
    if not libs:
        raise BuildError(f"libmujoco.so.* not found in {pkg}")
    return include, pkg, libs[-1].name[len("libmujoco.so."):]


def library_name(mujoco_version: str, source_hash: str) -> str:
    """``libsandfish_granular-mujoco<version>-<hash>.so``."""
    return f"{_PREFIX}mujoco{mujoco_version}-{source_hash}.so"


def library_path(directory: str | Path | None = None) -> Path:
    """Where the library for the current sources and installed mujoco lives (built or not)."""
    folder = Path(LIBRARY_DIR if directory is None else directory)
    return folder / library_name(mujoco_dirs()[2], sources_hash())


def installed_library() -> Path:
    """The library built from the current sources for the installed mujoco.

    Raises:
      LibraryNotReady: none built, one built for another mujoco version, or one built from
        other sources (an edited checkout); the message says which and what to run.
    """
    try:
        expected = library_path()
    except BuildError as err:
        raise LibraryNotReady(f"native granular plugin unusable: {err}") from err
    if expected.is_file():
        return expected
    version = _NAME.fullmatch(expected.name)["mujoco"]
    found = sorted(LIBRARY_DIR.glob(f"{_PREFIX}*.so"), key=lambda p: p.stat().st_mtime)
    parsed = [m for m in (_NAME.fullmatch(p.name) for p in found) if m]
    if not parsed:
        raise LibraryNotReady(f"native granular plugin not built (no {_PREFIX}*.so in "
                              f"{LIBRARY_DIR}): {_FIX}")
    newest = parsed[-1]
    if newest["mujoco"] != version:
        raise LibraryNotReady(f"native granular plugin {newest.string} was built for mujoco "
                              f"{newest['mujoco']}, but mujoco {version} is installed: {_FIX}")
    raise LibraryNotReady(f"native granular plugin {newest.string} is stale: the C sources in "
                          f"{SOURCE_DIR} changed since it was built: run `python -m "
                          "sandfish.native build` (or `make install` in a checkout)")


def build(force: bool = False, compiler: str | None = None, out_dir: str | Path | None = None,
          source_dir: str | Path | None = None, extra_flags: tuple[str, ...] = (),
          absolute_rpath: bool = True) -> Path:
    """Compile the plugin if its library is missing (or ``force``); return the library path.

    Args:
      force: compile even if the library exists.
      compiler: C compiler command (default ``$CC``, else ``gcc``).
      out_dir: folder of the library (default :data:`LIBRARY_DIR`); other
        ``libsandfish_granular-*.so`` there are removed after a build.
      source_dir: folder of the sources (default :data:`SOURCE_DIR`).
      extra_flags: more compiler flags (e.g. ``("-Werror",)``); not part of the file name.
      absolute_rpath: also put mujoco's folder in the rpath, beside ``$ORIGIN/../../mujoco``
        (the wheel layout, site-packages/sandfish/native -> site-packages/mujoco). False where
        the build's mujoco is a temporary build environment (setup.py). Either way the loader
        imports mujoco first, so ``libmujoco.so.X.Y.Z`` is already loaded by its soname.
    Raises:
      BuildError: no C compiler, no mujoco headers, or the compiler failed (its output is in
        the message).
    """
    include, libdir, version = mujoco_dirs()
    folder = Path(LIBRARY_DIR if out_dir is None else out_dir)
    sources = plugin_sources(source_dir)
    out = folder / library_name(version, sources_hash(source_dir))
    if out.is_file() and not force:
        return out
    cc = compiler or os.environ.get("CC") or "gcc"
    if shutil.which(cc) is None:
        raise BuildError(f"C compiler {cc!r} not found (install gcc, or set CC)")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".so.tmp", dir=folder)
    os.close(fd)
    rpaths = ["-Wl,-rpath,$ORIGIN/../../mujoco"] + ([f"-Wl,-rpath,{libdir}"]
                                                    if absolute_rpath else [])
    cmd = [cc, *FLAGS, *extra_flags, f"-I{include}",
           *[str(f) for f in sources if f.suffix == ".c"],
           f"-L{libdir}", f"-l:libmujoco.so.{version}", *rpaths, "-lpthread", "-lm", "-o", tmp]
    try:
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
        if proc.returncode != 0:
            raise BuildError(f"compiling the native plugin failed:\n{' '.join(cmd)}\n"
                             f"{proc.stderr.strip()}")
        os.chmod(tmp, 0o755)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    for old in folder.glob(f"{_PREFIX}*.so"):
        if old != out:
            old.unlink(missing_ok=True)
    return out
