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

from sandfish import native, scenario
from sandfish.granular import GranularForce
from sandfish.media import Medium
from sandfish.stepper import ImplicitStepper

__all__ = ["STEPPERS", "resolve_stepper", "make_stepper"]

# the environments take the implicit steps; "mj_step" (explicit force) is for scene checks
STEPPERS = tuple(name for name in scenario.STEPPERS if name != "mj_step")


def resolve_stepper(stepper: str = "auto") -> str:
    """"native" or "python": the implicit step an environment runs
    (:func:`sandfish.scenario.resolve_stepper`, the one place it is chosen, without mj_step)."""
    if stepper not in STEPPERS:
        raise ValueError(f"stepper must be one of {', '.join(STEPPERS)}, got {stepper!r}")
    return scenario.resolve_stepper(stepper)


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
