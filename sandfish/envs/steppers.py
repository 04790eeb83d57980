"""Which implicit step an environment runs: the one place the stepper is chosen.

The native (C) implicit step with the ``sandfish.granular`` engine plugin
(:mod:`sandfish.native`) where its library builds and loads, else the Python
:class:`~sandfish.stepper.ImplicitStepper`; the task argument ``stepper`` ("auto", "native",
"python") overrides it. Both take one stable implicit step of ``dt`` seconds with the granular
resistive force evaluated from *that substep's* state (the plugin inside each substep's
``mj_forward``; the Python step calling :class:`~sandfish.granular.GranularForce`).
"""

from __future__ import annotations

import mujoco as mj

from sandfish import native
from sandfish.granular import GranularForce
from sandfish.media import Medium
from sandfish.stepper import ImplicitStepper

__all__ = ["STEPPERS", "resolve_stepper", "make_stepper"]

STEPPERS = ("auto", "native", "python")


def resolve_stepper(stepper: str = "auto") -> str:
    """"native" or "python": the implicit step an environment runs (the one place it is chosen).

    "auto" takes the native step where its library builds and loads (else the Python one, with
    one warning); "native" requires it (raises ``sandfish.native.NativeUnavailable``).
    """
    if stepper not in STEPPERS:
        raise ValueError(f"stepper must be one of {', '.join(STEPPERS)}, got {stepper!r}")
    if stepper == "native":
        native.library()
        return "native"
    if stepper == "python":
        return "python"
    return "native" if native.load() is not None else "python"


def make_stepper(kind: str, model: mj.MjModel, data: mj.MjData, medium: Medium,
                 z_surface: float, v_eps: float, dt: float):
    """The stepper of ``kind`` ("native": the model carries the plugin; "python").

    Args:
      z_surface: height of the bed's free surface above the body's mid-plane ``z = 0``, world
        frame, m. v_eps: speed regularisation of the force, m/s. dt: step, s.
    """
    if kind == "native":
        return native.NativeImplicitStepper(model, data, dt=dt)
    granular = GranularForce(model, medium, z_surface=z_surface, v_eps=v_eps)
    return ImplicitStepper(model, data, granular, dt=dt)
