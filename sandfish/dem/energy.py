"""Diagnostics of the DEM state (numba): elastic energy of the contacts and overlaps.

SI units, world frame. Uses the Hertz part of eq. 3.6 (:mod:`sandfish.dem.contact`): a contact
of overlap delta stores (2/5) k delta^(5/2) of elastic energy.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from sandfish.dem.intruders import closest_on_intruder
from sandfish.dem.neighbours import build_neighbor_list

__all__ = ["contact_energy_and_overlap"]


@nb.njit(cache=True)
def contact_energy_and_overlap(pos, rad, k, box, rod):
    """Elastic energy stored in the normal deformation of all contacts (J, (2/5) k
    delta^(5/2) each, k in N m^-3/2) and, per grain, the largest overlap with a grain, wall or
    the intruder (m). ``pos`` (N, 3) centres and ``rad`` (N,) radii, m; ``box``:
    :class:`sandfish.dem.state.Container`; ``rod``: :class:`sandfish.dem.intruders.RodMotion`
    (at its ``center``)."""
    box_lo, box_hi, walls = box.lo, box.hi, box.walls
    rod_on, shape, center, rot, half, bound = (rod.on, rod.shape, rod.center, rod.rotation,
                                               rod.half_extents, rod.bounding_radius)
    n = pos.shape[0]
    nstart, nidx = build_neighbor_list(pos, rad, box_lo, box_hi, 0.0)
    energy = 0.0
    worst = np.zeros(n)
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nidx[q]
            d = pos[i] - pos[j]
            delta = rad[i] + rad[j] - math.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
            if delta > 0.0:
                worst[i] = max(worst[i], delta)
                worst[j] = max(worst[j], delta)
                energy += 0.4 * k * delta ** 2.5
        for w in range(6):
            if not walls[w]:
                continue
            a = w // 2
            gap = pos[i, a] - box_lo[a] if w % 2 == 0 else box_hi[a] - pos[i, a]
            delta = rad[i] - gap
            if delta > 0.0:
                worst[i] = max(worst[i], delta)
                energy += 0.4 * k * delta ** 2.5
        if rod_on:
            d = pos[i] - center
            if d[0] ** 2 + d[1] ** 2 + d[2] ** 2 < (bound + rad[i]) ** 2:
                p = rot.T @ d
                qx, qy, qz, inside, _ = closest_on_intruder(shape, half, p[0], p[1], p[2])
                dist = math.sqrt((p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2)
                delta = rad[i] + dist if inside else rad[i] - dist
                if delta > 0.0:
                    worst[i] = max(worst[i], delta)
                    energy += 0.4 * k * delta ** 2.5
    return energy, worst
