"""The swimming run of :func:`sandfish.swim.simulate` through MuJoCo's own loop (plain ``mj_step``).

What an exported scene does in MuJoCo's viewer: the plugin's force explicit, the servos as
MuJoCo integrates them (``implicitfast``), stepped in C by ``mujoco.rollout`` one sample
interval at a time. It is ``simulate`` with ``stepper="mj_step"`` (same start, gait, samples and
measurement), so the timestep / regularisation trade-off of the exported scenes can be put beside
the implicit path's numbers.
"""

from __future__ import annotations

from sandfish.swim import SwimResult, simulate

__all__ = ["explicit_swim", "EXPLICIT_DT"]

EXPLICIT_DT = 2e-5  # s: the exported sandfish scenes' timestep (plugins/granular/README.md)


def explicit_swim(*args, dt: float = EXPLICIT_DT, **kwargs) -> SwimResult:
    """:func:`~sandfish.swim.simulate` (same arguments) with plain ``mj_step`` at ``dt`` s.

    Raises:
      SimulationError: NaN/Inf state or a MuJoCo warning (an unstable timestep).
    """
    return simulate(*args, dt=dt, stepper="mj_step", **kwargs)
