"""Load the native plugin once per process: MuJoCo's plugin registry and the ctypes entry points.

:func:`load` builds the library if needed (:mod:`sandfish.native.builder`), registers the
``sandfish.granular`` plugin with ``mujoco.mj_loadPluginLibrary`` and binds the exported C
functions. Where it cannot (no gcc, a compile error), :func:`load` warns once and returns None,
and callers use the Python path; :func:`library` raises :class:`NativeUnavailable` instead.
"""

from __future__ import annotations

import ctypes
import os
import threading
import warnings

from sandfish.native.builder import BuildError, build

__all__ = ["NativeUnavailable", "PLUGIN_NAME", "load", "library", "available", "DISABLE_ENV",
           "load_for_mujoco"]

PLUGIN_NAME = "sandfish.granular"
# Set to 1 to skip the native path entirely (the Python reference is then used everywhere).
DISABLE_ENV = "SANDFISH_NO_NATIVE"

_lock = threading.RLock()
_state: dict = {}


class NativeUnavailable(RuntimeError):
    """The native plugin is not available in this process (the message says why)."""


def _bind(path) -> ctypes.CDLL:
    lib = ctypes.CDLL(str(path))
    vp, i, d = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    dp, ip = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_int)
    lib.sandfish_granular_instance.argtypes = [vp]
    lib.sandfish_granular_instance.restype = i
    lib.sandfish_granular_generalized.argtypes = [vp, vp, dp, dp, dp, dp]
    lib.sandfish_granular_generalized.restype = i
    lib.sandfish_implicit_run.argtypes = [vp, vp, i, d, dp, dp, i, ip]
    lib.sandfish_implicit_run.restype = i
    lib.sandfish_implicit_batch.argtypes = [i, ctypes.POINTER(vp), ctypes.POINTER(vp), i, d,
                                            ctypes.POINTER(dp), i, i, ip, ip]
    lib.sandfish_implicit_batch.restype = i
    return lib


def _load() -> ctypes.CDLL:
    import mujoco

    if os.environ.get(DISABLE_ENV, "") not in ("", "0"):
        raise NativeUnavailable(f"disabled by {DISABLE_ENV}")
    try:
        path = build()
    except BuildError as err:
        raise NativeUnavailable(str(err)) from err
    mujoco.mj_loadPluginLibrary(str(path))
    lib = _bind(path)
    lib.path = path
    return lib


def library() -> ctypes.CDLL:
    """The loaded native library (building it first if needed).

    Raises:
      NativeUnavailable: it cannot be built or loaded here; the message says why.
    """
    # mujoco is imported before the lock: its first import runs MuJoCo's plugin entry points,
    # ours among them (load_for_mujoco), which come back here.
    import mujoco  # noqa: F401

    with _lock:
        if "lib" not in _state and "error" not in _state:
            try:
                _state["lib"] = _load()
            except (NativeUnavailable, OSError) as err:
                _state["error"] = NativeUnavailable(f"native granular plugin unavailable: {err}")
        if "error" in _state:
            raise _state["error"]
        return _state["lib"]


def load(warn: bool = True) -> ctypes.CDLL | None:
    """:func:`library`, or None (with one warning per process) where it is unavailable."""
    try:
        return library()
    except NativeUnavailable as err:
        if warn and not _state.get("warned"):
            _state["warned"] = True
            warnings.warn(f"{err}; using the Python granular force instead", RuntimeWarning,
                          stacklevel=2)
        return None


def available() -> bool:
    """Whether the native plugin is loaded (or loads now) in this process; never warns."""
    return load(warn=False) is not None


def load_for_mujoco() -> None:
    """MuJoCo's ``mujoco.plugins`` entry point: register the plugin when ``import mujoco`` runs.

    With it declared in the package metadata, any process that imports mujoco (its viewer, a
    script loading an exported scene) has ``sandfish.granular`` registered. Silent where the
    plugin is unavailable (the first sandfish use says why).
    """
    load(warn=False)
