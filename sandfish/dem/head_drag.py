"""The drag on the sandfish's head in the DEM swims, tapered against flat, and what the rod laws
say of a tapered head.

The paper puts the tapered head's drag at 30 per cent of the flat head's ("by comparing the
integrated drag force on the flat head to the tapered head in simulation", section 4.1;
``rft.head_drag_reduced`` in :mod:`sandfish.targets`), and its tapered swimmer outswims the
flat-headed one (0.57 against 0.45) "mainly owing to the reduction in head drag" (section 5).
Two estimates of the same ratio here:

* :func:`head_drag_ratio`: in two DEM swims of the same gait and bed, the tapered and the
  uniform sandfish (:mod:`sandfish.dem.coupled`'s segment records), the cycle-mean force along
  the swimming direction on the segments of the head's region, the tapered body's over the
  flat head's.
  Both regions have the same sides (height times length), so the ratio is that of their faces
  plus a common share of side friction: the quantity the paper's 30 per cent compares. The
  region (:data:`HEAD_REGION`) is the first fifth: the 50 segments are boxes of the taper's
  mean width over each, so the segment astride 1/6 and the one after it still carry steps.
* :func:`wedge_drag_ratio`: a rod law's prediction for the same comparison, moving straight
  ahead: the taper's two inclined faces (half angle :func:`taper_half_angle`, 21.8 deg) as
  sides of a rod at psi equal to that angle, against the flat head's face (the end-cap law at
  psi = 0) and its region's two sides (the sides' law at psi = 0). With the project's DEM rod
  law (:mod:`sandfish.dem.rod_drag`'s fitted medium) that is a smooth taper in the same grains;
  the segments' staircase of boxes (each shoulder a face across the body axis) is not.

Frames and units: MuJoCo's world frame of the coupled run (swimming along +x), SI; angles rad.
"""

from __future__ import annotations

import math

import numpy as np

from sandfish.media import Medium
from sandfish.models import constants as C
from sandfish.scenario import Scenario

__all__ = ["HEAD_REGION", "taper_half_angle", "region_force_x", "head_drag_ratio",
           "wedge_drag_ratio"]

#: Arc fraction from the snout of the head's region: every segment that begins before it. The
#: taper ends at 1/6 (section 4.1); of the 50 box segments (each the taper's mean width over
#: it) the one astride 1/6 and the next still have shoulders (the RFT's caps of the straight
#: body: tests/test_dem_head_drag.py), the one after does not.
HEAD_REGION = 0.2


def taper_half_angle() -> float:
    """Half angle (rad) of the sandfish's head taper, from the snout tip to full width at
    :data:`~sandfish.models.constants.TAPER_HEAD_END` of the length (section 4.1, table S1)."""
    half_width = 0.5 * (C.SANDFISH_MAX_WIDTH - C.TAPER_TIP_WIDTH)
    return math.atan2(half_width, C.TAPER_HEAD_END * C.SANDFISH_LENGTH)


def _segment_fronts(scenario: Scenario) -> np.ndarray:
    """Arc fraction from the snout of each segment's front end (its face towards the snout)."""
    ends = np.asarray(scenario.spec.segment_ends, dtype=float)
    return ends[:-1] / ends[-1]


def region_force_x(records: dict, scenario: Scenario, lo: float, hi: float,
                   t_from: float) -> float:
    """Mean over the records at times >= ``t_from`` (s) of the DEM's force along +x (N, world
    frame) summed over the segments whose front ends (their faces towards the snout) lie at arc
    fraction [``lo``, ``hi``) from the snout: for the head's taper, every segment with a
    shoulder. ``records``: a coupled run's segment records (``time`` (T,), ``force`` (T, M, 3));
    ``scenario``: the run's body (its segment lengths). Raises ValueError for a range outside
    [0, 1], records of another body, or no record in the window."""
    if not (0.0 <= lo < hi <= 1.0):
        raise ValueError(f"lo, hi must satisfy 0 <= lo < hi <= 1, got {lo!r}, {hi!r}")
    force = np.asarray(records["force"], dtype=float)
    time = np.asarray(records["time"], dtype=float)
    u = _segment_fronts(scenario)
    if force.ndim != 3 or force.shape[1] != u.size or force.shape[0] != time.size:
        raise ValueError(f"records['force'] of shape {force.shape} do not hold {u.size} "
                         f"segments at {time.size} times")
    window = time >= t_from - 1e-9
    if not np.any(window):
        raise ValueError(f"no record at t >= {t_from!r} s (the last is at {time.max()!r} s)")
    inside = (u >= lo) & (u < hi)
    return float(np.mean(force[window][:, inside, 0].sum(axis=1)))


def head_drag_ratio(tapered: dict, uniform: dict, tapered_scenario: Scenario,
                    uniform_scenario: Scenario, t_from: float) -> dict:
    """The head's drag, tapered over flat, from two DEM swims' segment records
    (:func:`region_force_x` over the head's region, arc fraction [0, :data:`HEAD_REGION`)).

    Returns a dict: ``tapered_n`` and ``uniform_n`` (the regions' mean force along +x, N;
    negative is drag) and ``ratio``. Raises ValueError if the scenarios are not the tapered and
    the uniform sandfish, or if the flat head's region does not drag."""
    if (tapered_scenario.body, tapered_scenario.shape) != ("sandfish", "tapered") or (
            uniform_scenario.body, uniform_scenario.shape) != ("sandfish", "uniform"):
        raise ValueError("head_drag_ratio compares the tapered sandfish with the uniform one, "
                         f"got {tapered_scenario.shape!r} and {uniform_scenario.shape!r}")
    f_tapered = region_force_x(tapered, tapered_scenario, 0.0, HEAD_REGION, t_from)
    f_uniform = region_force_x(uniform, uniform_scenario, 0.0, HEAD_REGION, t_from)
    if not f_uniform < 0.0:
        raise ValueError(f"the flat head's region is pushed forward ({f_uniform!r} N): no "
                         "drag to compare with")
    return {"tapered_n": f_tapered, "uniform_n": f_uniform, "ratio": f_tapered / f_uniform}


def wedge_drag_ratio(medium: Medium, half_angle: float | None = None) -> dict:
    """A rod law's drag on the head's taper over the flat head's region, moving straight ahead
    (module docstring). Each lateral face, the taper's two inclined ones and the flat region's
    two sides, is a rod's side at its own psi (its stresses over its area, the 3D RFT's habit);
    the flat head's face is the end cap at psi = 0; top and bottom are not counted. Per unit
    height and length of the taper, with a the half angle (rad, default
    :func:`taper_half_angle`) and P the medium's stresses (:meth:`Medium.side_stresses`,
    :meth:`Medium.cap_stresses`):

        taper: 2 (P_perp(a) sin a + P_par(a) cos a) / cos a
        flat:  2 P_cap(0) tan a + 2 P_par(0)

    Returns a dict: ``ratio`` (taper over flat) and ``frictionless`` (the normal stresses only,
    P_perp(a) / P_cap(0): the inclined faces' drag per unit of frontal area against the flat
    face's). The depth factor is common and cancels."""
    a = taper_half_angle() if half_angle is None else half_angle
    if isinstance(a, bool) or not (isinstance(a, (int, float)) and 0.0 < a < 0.5 * math.pi):
        raise ValueError(f"half_angle must be a number in (0, pi/2) rad, got {a!r}")
    (p_perp, p_par), (_, p_par_0) = (
        (abs(float(x[0])) for x in medium.side_stresses(np.array([psi]))) for psi in (a, 0.0))
    p_cap = abs(float(medium.cap_stresses(np.array([0.0]))[0][0]))
    taper = 2.0 * (p_perp * math.sin(a) + p_par * math.cos(a)) / math.cos(a)
    flat = 2.0 * p_cap * math.tan(a) + 2.0 * p_par_0
    return {"ratio": taper / flat, "frictionless": p_perp / p_cap}
