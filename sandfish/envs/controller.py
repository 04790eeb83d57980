"""The gait controller: a travelling-wave joint controller with three parameters.

Each domain defines one :class:`Gait` (the sandfish: eq. 4.1 of the paper; the robot: eq. 4.2)
from its joint-angle wave ``angles(phase, params, n_segments)`` and that wave's time derivative.
The agent sets the three parameters (gait mode); :class:`~sandfish.envs.physics.SwimPhysics`
evaluates :meth:`Gait.targets` at every physics substep's wave phase ``phi`` (rad; the paper's
``2 pi f t``, integrated as ``2 pi f dt`` per substep).

Units: joint angles rad, their rates rad/s; the parameters' units are given by each gait.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

__all__ = ["Gait"]


@dataclasses.dataclass(frozen=True)
class Gait:
    """A travelling-wave joint controller with three parameters set by the agent.

    Attributes:
      equation: the paper's equation, e.g. "eq. 4.1".
      names: the three parameter names (amplitude, xi, frequency), the action's order.
      units: their units.
      low, high: bounds of each parameter (the action spec's minimum and maximum).
      angles: ``angles(phase, params, n_segments) -> (N-1,)`` joint angles, rad, at wave phase
        ``phase`` (rad; the paper's ``2 pi f t``).
      rates: ``rates(phase, params, n_segments) -> (N-1,)`` their time derivative, rad/s, with
        the parameters held.
    """

    equation: str
    names: tuple[str, str, str]
    units: tuple[str, str, str]
    low: tuple[float, float, float]
    high: tuple[float, float, float]
    angles: Callable[[float, np.ndarray, int], np.ndarray]
    rates: Callable[[float, np.ndarray, int], np.ndarray]

    def check(self, params) -> np.ndarray:
        """``params`` as a (3,) float array; ValueError naming the first one out of bounds."""
        p = np.asarray(params, dtype=float)
        if p.shape != (3,):
            raise ValueError(f"gait parameters must be ({', '.join(self.names)}), shape (3,), "
                             f"got shape {p.shape}")
        for name, unit, v, lo, hi in zip(self.names, self.units, p, self.low, self.high,
                                         strict=True):
            if not (math.isfinite(v) and lo <= v <= hi):
                suffix = f" {unit}" if unit else ""
                raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}]{suffix}, "
                                 f"got {float(v)!r}")
        return p

    def targets(self, phases: np.ndarray, params: np.ndarray, n_segments: int,
                lead: float) -> np.ndarray:
        """Servo targets ``beta + lead * beta'`` at each wave phase, rad.

        Args:
          phases: (K,) wave phases, rad. params: (3,) the gait parameters (held).
          n_segments: N. lead: the rate feed-forward time, s (``kv / kp`` of the servos, as
            :func:`sandfish.swim.simulate`).
        Returns:
          (K, N-1) joint targets, rad, one row per phase.
        """
        return (self.angles(phases, params, n_segments)
                + lead * self.rates(phases, params, n_segments))
