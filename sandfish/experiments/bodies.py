"""Planar bodies and gaits of the sandfish and the robot for the inertia-free sweep kind.

The bodies are :func:`sandfish.models.body_spec` (the same geometry, masses and head drag as the
MuJoCo models) as :class:`~sandfish.inertia_free.PlanarBody` chains; the gaits are eq. 4.1
(sandfish) and eq. 4.2 with the beta_0 whose fitted body shape has the requested A/lambda
(:func:`sandfish.kinematics.robot_beta0_for`, robot).
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache

import numpy as np

from sandfish import kinematics, models
from sandfish.inertia_free import PlanarBody

__all__ = ["planar_body", "gait", "fitted_shape"]

# Phases per cycle at which the commanded shape is fitted with a sinusoid (wavelength, A/lambda).
_FIT_PHASES = 16
# Points along the body for a fit, at least (a 7-segment robot is fitted as the curve it is).
_FIT_POINTS = 200


def planar_body(body: str, shape: str, n_segments: int, head_drag: float | None) -> PlanarBody:
    """The segment chain of ``body`` ("sandfish" or "robot"), head first, in SI units.

    ``head_drag`` None keeps the model's own (1 flat head, 0.3 tapered sandfish).
    """
    spec = models.body_spec(body, n_segments=n_segments,
                            shape=shape if body == "sandfish" else None)
    planar = PlanarBody.from_spec(spec)
    if head_drag is not None:
        planar = dataclasses.replace(planar, head_drag=float(head_drag))
    return planar


@lru_cache(maxsize=64)
def _robot_beta0(a_over_lambda: float, xi: float, n_segments: int) -> float:
    return kinematics.robot_beta0_for(a_over_lambda, xi, n_segments)


def gait(body: str, a_over_lambda: float, frequency: float, xi: float, n_segments: int):
    """t (s) -> commanded joint angles (rad): eq. 4.1 (sandfish) or eq. 4.2 (robot)."""
    if body == "sandfish":
        return lambda t: kinematics.sandfish_joint_angles(t, a_over_lambda, frequency,
                                                          n_segments, xi)
    beta_0 = _robot_beta0(a_over_lambda, xi, n_segments)
    return lambda t: kinematics.robot_joint_angles(t, beta_0, xi, frequency, n_segments)


def fitted_shape(planar: PlanarBody, joint_angles, frequency: float) -> tuple[float, float]:
    """Cycle means of the fitted wavelength (m) and A/lambda of the commanded body shape.

    The midline is fitted with a sinusoid (as the paper did for the animal, section 2) at 16
    phases over one cycle.
    """
    times = np.arange(_FIT_PHASES) / (_FIT_PHASES * frequency)
    q = joint_angles(times)
    per = max(1, -(-_FIT_POINTS // planar.n_segments))
    lines = kinematics.midline(q, planar.lengths, points_per_segment=per)
    fits = [kinematics.fit_sinusoid(line) for line in lines]
    wavelength = float(np.mean([f.wavelength for f in fits]))
    a_l = float(np.mean([f.a_over_lambda for f in fits]))
    return wavelength, a_l
