"""Native speed: the ``sandfish.granular`` MuJoCo engine plugin and the compiled implicit step.

The C sources live in ``plugins/granular/`` (README there: attributes, units, defaults, how to
open an exported scene in MuJoCo's viewer). This package compiles them against the installed
mujoco wheel (:mod:`~sandfish.native.builder`, run by ``make install`` and, if the library is
missing or stale, on first use), registers the plugin (:mod:`~sandfish.native.loader`), writes
MJCF that carries it (:mod:`~sandfish.native.scene`), steps it implicitly in C
(:mod:`~sandfish.native.stepper`) and runs many rollouts on threads
(:mod:`~sandfish.native.batch`). Where gcc or the headers are missing, :func:`load` warns once
and returns None, and :func:`sandfish.swim.simulate` uses the Python path.
"""

from sandfish.native.builder import BuildError, build, library_path
from sandfish.native.loader import (
    DISABLE_ENV,
    PLUGIN_NAME,
    NativeUnavailable,
    available,
    library,
    load,
    load_for_mujoco,
)

# Loaded on first use, so ``import sandfish.native`` (and MuJoCo's plugin entry point) stays
# light: name -> submodule.
_LAZY = {
    "rollout_batch": "batch",
    "INSTANCE_NAME": "scene", "add_plugin": "scene", "granular_model": "scene",
    "granular_xml": "scene", "plugin_attributes": "scene",
    "SOLVERS": "stepper", "NativeImplicitStepper": "stepper", "granular_generalized": "stepper",
}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"sandfish.native.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'sandfish.native' has no attribute {name!r}")


__all__ = [
    "DISABLE_ENV",
    "INSTANCE_NAME",
    "PLUGIN_NAME",
    "SOLVERS",
    "BuildError",
    "NativeImplicitStepper",
    "NativeUnavailable",
    "add_plugin",
    "available",
    "build",
    "granular_generalized",
    "granular_model",
    "granular_xml",
    "library",
    "library_path",
    "load",
    "load_for_mujoco",
    "plugin_attributes",
    "rollout_batch",
]
