"""Planar bodies and gaits of the sandfish and the robot for the inertia-free sweep kind.

The inertia-free swimmer (:mod:`sandfish.inertia_free`) needs a segment chain and a gait; these
are built here from the paper's numbers so that the sweeps can use it before the MuJoCo models
exist. Dimensions (SI):

* sandfish: 12 cm, 16 g, maximum width = height = 1.6 cm (table S1, simulation column),
  N equal segments (50 in the paper, section 4.1); tapered: width linear from the snout tip to
  1/6 bl and from 3/5 bl to the tail tip (section 4.1), uniform: the square tube. Gait eq. 4.1.
* robot: segments 4 x 3 x 3.7 cm (section 4.2; length x width x height, our reading), 7 of
  them (28 cm); for other N the total length is kept (figure 5b). Gait eq. 4.2 with the beta_0
  whose fitted body shape has the requested A/lambda (:func:`sandfish.kinematics.robot_beta0_for`).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from sandfish import kinematics
from sandfish.inertia_free import PlanarBody

__all__ = ["SANDFISH", "ROBOT", "planar_body", "gait", "fitted_shape"]

# Ref: table S1 (sandfish, simulation column): 12 cm, 16 g, 1.6 cm maximum width; height = b.
SANDFISH = {"length": 0.12, "mass": 0.016, "width": 0.016, "height": 0.016}
# Ref: section 4.1: width linear from the snout tip to 1/6 bl and from 3/5 bl to the tail tip.
TAPER_HEAD_END, TAPER_TAIL_START = 1.0 / 6.0, 3.0 / 5.0
# Ref: section 4.2: 6 servos 4 x 3 x 3.7 cm + a passive head of the same form: 7 segments.
# The mass only places the centre of mass (equal segments); 0.1 kg each is assumed.
ROBOT = {"segment_length": 0.04, "width": 0.03, "height": 0.037, "n_segments": 7,
         "segment_mass": 0.1}
# Phases per cycle at which the commanded shape is fitted with a sinusoid (wavelength, A/lambda).
_FIT_PHASES = 16


def _sandfish_widths(n: int, shape: str) -> np.ndarray:
    s = (np.arange(n) + 0.5) / n  # segment centres, body lengths from the snout tip
    if shape == "uniform":
        return np.full(n, SANDFISH["width"])
    frac = np.minimum(1.0, np.minimum(s / TAPER_HEAD_END, (1.0 - s) / (1.0 - TAPER_TAIL_START)))
    return SANDFISH["width"] * frac


def planar_body(body: str, shape: str, n_segments: int, head_drag: float) -> PlanarBody:
    """The segment chain of ``body`` ("sandfish" or "robot"), head first, in SI units."""
    if body == "sandfish":
        n = n_segments
        lengths = np.full(n, SANDFISH["length"] / n)
        widths = _sandfish_widths(n, shape)
        heights = np.full(n, SANDFISH["height"])
        vol = lengths * widths * heights
        masses = SANDFISH["mass"] * vol / vol.sum()
    else:
        n = n_segments
        lengths = np.full(n, ROBOT["segment_length"] * ROBOT["n_segments"] / n)
        widths = np.full(n, ROBOT["width"])
        heights = np.full(n, ROBOT["height"])
        masses = np.full(n, ROBOT["segment_mass"] * ROBOT["n_segments"] / n)
    return PlanarBody(lengths, widths, heights, masses, head_drag)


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
    per = max(1, -(-200 // planar.n_segments))
    lines = kinematics.midline(q, planar.lengths, points_per_segment=per)
    fits = [kinematics.fit_sinusoid(line) for line in lines]
    wavelength = float(np.mean([f.wavelength for f in fits]))
    a_l = float(np.mean([f.a_over_lambda for f in fits]))
    return wavelength, a_l
