"""Contact forces on every grain from its neighbours and the box walls (numba).

SI units, world frame (z up): forces in N, torques in N m, the tangential displacements in m.
Each listed pair's force (:func:`sandfish.dem.contact.contact_force`, from the half list of
:mod:`sandfish.dem.neighbours`) is computed once and added to both grains. One thread scatters
directly; several threads compute the pair forces into a per-pair buffer and then gather them
per grain in the serial scatter's order, so the sums, and every bit of the result, do not depend
on the number of threads. The rigid box faces (x-, x+, y-, y+, z-, z+) push along their inward
normals; each grain keeps a tangential displacement per face.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from sandfish.dem.contact import contact_force

__all__ = ["ForceScratch", "new_scratch", "particle_forces"]


class ForceScratch(NamedTuple):
    """Reverse list and buffers of the multi-thread force path (N grains, M list entries).

    Attributes:
      rstart, rq: the reverse list of :func:`sandfish.dem.neighbours.reverse_list`.
      pf: (6, M) each pair's force (N) and ``c = n x F_t`` (N).
      hit_q: (M,) bool, where the pair touches.
      own: (6, N) each grain's sums over its own list entries.
      acc: (6, N) each grain's force and ``c`` sums over all its pairs.
    """

    rstart: np.ndarray
    rq: np.ndarray
    pf: np.ndarray
    hit_q: np.ndarray
    own: np.ndarray
    acc: np.ndarray


@nb.njit(cache=True)
def new_scratch(n, rstart, rq):
    """A :class:`ForceScratch` for ``n`` grains and the reverse list (``rstart``, ``rq``)."""
    m = rq.shape[0]
    return ForceScratch(rstart, rq, np.empty((6, m)), np.empty(m, np.bool_), np.empty((6, n)),
                        np.empty((6, n)))


@nb.njit(cache=True, inline="always")
def _pair_force(xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi, ri, pos, vel, omg, rad, j, law,
                history, dt, sx, sy, sz):
    """Contact force on grain i (state passed as scalars) from grain j, as :func:`contact_force`.

    ``c = n x F_t`` (n from j to i); the torques are -r_i c on i and -r_j c on j.
    """
    dx = xi - pos[j, 0]
    dy = yi - pos[j, 1]
    dz = zi - pos[j, 2]
    rj = rad[j]
    rs = ri + rj
    d2 = dx * dx + dy * dy + dz * dz
    if d2 >= rs * rs:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    inv = 1.0 / dist
    nx = dx * inv
    ny = dy * inv
    nz = dz * inv
    delta = rs - dist
    # relative velocity of i's contact point with respect to j's
    wx = ri * oxi + rj * omg[j, 0]
    wy = ri * oyi + rj * omg[j, 1]
    wz = ri * ozi + rj * omg[j, 2]
    vrx = vxi - vel[j, 0] - (wy * nz - wz * ny)
    vry = vyi - vel[j, 1] - (wz * nx - wx * nz)
    vrz = vzi - vel[j, 2] - (wx * ny - wy * nx)
    return contact_force(nx, ny, nz, delta, vrx, vry, vrz, law, history, dt, sx, sy, sz)


@nb.njit(cache=True)
def _pairs_serial(pos, vel, omg, rad, nstart, nidx, shear, law, history, dt, acc):
    """One thread: every pair once, its force added to both grains. ``acc`` (6 x N) gets the
    force (rows 0-2) and the sum of ``c`` (rows 3-5) of every grain.

    The pair loop repeats :func:`_pairs_compute`'s on purpose: sharing it through an inline
    helper, or writing the totals into the N x 3 ``frc`` here, made this loop 1.5-3x slower
    under numba (measured on the 19,661-grain benchmark bed)."""
    n = pos.shape[0]
    acc[:, :] = 0.0
    for i in range(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        oxi, oyi, ozi = omg[i, 0], omg[i, 1], omg[i, 2]
        ri = rad[i]
        for q in range(nstart[i], nstart[i + 1]):
            j = nidx[q]
            hit, gx, gy, gz, ex, ey, ez, sx, sy, sz = _pair_force(
                xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi, ri, pos, vel, omg, rad, j, law,
                history, dt, shear[0, q], shear[1, q], shear[2, q])
            if history:
                shear[0, q] = sx
                shear[1, q] = sy
                shear[2, q] = sz
            if hit:
                fx += gx
                fy += gy
                fz += gz
                cx += ex
                cy += ey
                cz += ez
                acc[0, j] -= gx
                acc[1, j] -= gy
                acc[2, j] -= gz
                acc[3, j] += ex
                acc[4, j] += ey
                acc[5, j] += ez
        acc[0, i] += fx
        acc[1, i] += fy
        acc[2, i] += fz
        acc[3, i] += cx
        acc[4, i] += cy
        acc[5, i] += cz


@nb.njit(cache=True, parallel=True)
def _pairs_compute(pos, vel, omg, rad, nstart, nidx, shear, law, history, dt, pf, hit_q, own):
    """Several threads, first pass: each pair's force into ``pf`` (6 x entries, ``hit_q`` set
    where the pair touches) and each grain's own-list sums into ``own`` (6 x N)."""
    n = pos.shape[0]
    for i in nb.prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        cx = 0.0
        cy = 0.0
        cz = 0.0
        xi, yi, zi = pos[i, 0], pos[i, 1], pos[i, 2]
        vxi, vyi, vzi = vel[i, 0], vel[i, 1], vel[i, 2]
        oxi, oyi, ozi = omg[i, 0], omg[i, 1], omg[i, 2]
        ri = rad[i]
        for q in range(nstart[i], nstart[i + 1]):
            j = nidx[q]
            hit, gx, gy, gz, ex, ey, ez, sx, sy, sz = _pair_force(
                xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi, ri, pos, vel, omg, rad, j, law,
                history, dt, shear[0, q], shear[1, q], shear[2, q])
            if history:
                shear[0, q] = sx
                shear[1, q] = sy
                shear[2, q] = sz
            hit_q[q] = hit
            if hit:
                fx += gx
                fy += gy
                fz += gz
                cx += ex
                cy += ey
                cz += ez
                pf[0, q] = gx
                pf[1, q] = gy
                pf[2, q] = gz
                pf[3, q] = ex
                pf[4, q] = ey
                pf[5, q] = ez
        own[0, i] = fx
        own[1, i] = fy
        own[2, i] = fz
        own[3, i] = cx
        own[4, i] = cy
        own[5, i] = cz


@nb.njit(cache=True, parallel=True)
def _pairs_gather(rstart, rq, pf, hit_q, own, acc):
    """Several threads, second pass: per grain, the reactions of the pairs it is the partner of
    (in the serial scatter's order), then its own sums: bit for bit :func:`_pairs_serial`."""
    n = own.shape[1]
    for j in nb.prange(n):
        a0 = 0.0
        a1 = 0.0
        a2 = 0.0
        a3 = 0.0
        a4 = 0.0
        a5 = 0.0
        for p in range(rstart[j], rstart[j + 1]):
            q = rq[p]
            if hit_q[q]:
                a0 -= pf[0, q]
                a1 -= pf[1, q]
                a2 -= pf[2, q]
                a3 += pf[3, q]
                a4 += pf[4, q]
                a5 += pf[5, q]
        acc[0, j] = a0 + own[0, j]
        acc[1, j] = a1 + own[1, j]
        acc[2, j] = a2 + own[2, j]
        acc[3, j] = a3 + own[3, j]
        acc[4, j] = a4 + own[4, j]
        acc[5, j] = a5 + own[5, j]


@nb.njit(cache=True, inline="always")
def _wall_force(pos, vel, omg, rad, i, w, box_lo, box_hi, law, history, dt, sx, sy, sz):
    """Contact force on grain i from box face w (x-, x+, y-, y+, z-, z+), as
    :func:`contact_force`."""
    ri = rad[i]
    a = w // 2
    if w % 2 == 0:
        gap = pos[i, a] - box_lo[a]
        sgn = 1.0
    else:
        gap = box_hi[a] - pos[i, a]
        sgn = -1.0
    delta = ri - gap
    if delta <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = sgn if a == 0 else 0.0
    ny = sgn if a == 1 else 0.0
    nz = sgn if a == 2 else 0.0
    wx = ri * omg[i, 0]
    wy = ri * omg[i, 1]
    wz = ri * omg[i, 2]
    vrx = vel[i, 0] - (wy * nz - wz * ny)
    vry = vel[i, 1] - (wz * nx - wx * nz)
    vrz = vel[i, 2] - (wx * ny - wy * nx)
    return contact_force(nx, ny, nz, delta, vrx, vry, vrz, law, history, dt, sx, sy, sz)


@nb.njit(cache=True, inline="always")
def _add_walls(pos, vel, omg, rad, i, fx, fy, fz, tx, ty, tz, shear_wall, law_wall, history,
               dt, box_lo, box_hi, walls, margin):
    """Grain i's force and torque sums plus its contacts with the rigid box walls."""
    ri = rad[i]
    # Far from every wall (by more than ``margin``, the list skin): nothing to add, and the
    # tangential displacements are already zero, having been reset while the grain crossed
    # the margin (a grain would need 15 m/s to cross 0.3 mm in one 2e-5 s step).
    reach = ri + margin
    if (pos[i, 0] - box_lo[0] >= reach and box_hi[0] - pos[i, 0] >= reach
            and pos[i, 1] - box_lo[1] >= reach and box_hi[1] - pos[i, 1] >= reach
            and pos[i, 2] - box_lo[2] >= reach and box_hi[2] - pos[i, 2] >= reach):
        return fx, fy, fz, tx, ty, tz
    for w in range(6):
        if not walls[w]:
            continue
        b = 3 * w
        hit, gx, gy, gz, cx, cy, cz, sx, sy, sz = _wall_force(
            pos, vel, omg, rad, i, w, box_lo, box_hi, law_wall, history, dt, shear_wall[i, b],
            shear_wall[i, b + 1], shear_wall[i, b + 2])
        if history:
            shear_wall[i, b] = sx
            shear_wall[i, b + 1] = sy
            shear_wall[i, b + 2] = sz
        if hit:
            fx += gx
            fy += gy
            fz += gz
            tx -= ri * cx
            ty -= ri * cy
            tz -= ri * cz
    return fx, fy, fz, tx, ty, tz


@nb.njit(cache=True, parallel=True)
def _finish_with_walls(pos, vel, omg, rad, acc, shear_wall, law_wall, history, dt, box_lo,
                       box_hi, walls, margin, frc, trq):
    """frc, trq (N x 3) from the pair sums ``acc``, plus the rigid walls' contacts."""
    n = pos.shape[0]
    for i in nb.prange(n):
        ri = rad[i]
        fx, fy, fz, tx, ty, tz = _add_walls(
            pos, vel, omg, rad, i, acc[0, i], acc[1, i], acc[2, i], -ri * acc[3, i],
            -ri * acc[4, i], -ri * acc[5, i], shear_wall, law_wall, history, dt, box_lo,
            box_hi, walls, margin)
        frc[i, 0] = fx
        frc[i, 1] = fy
        frc[i, 2] = fz
        trq[i, 0] = tx
        trq[i, 1] = ty
        trq[i, 2] = tz


@nb.njit(cache=True)
def particle_forces(grains, nlist, scratch, box, laws, dt, skin, serial):
    """Contact forces (N) and torques (N m) on every grain from grains and box walls.

    ``grains``: :class:`sandfish.dem.state.GrainArrays`; ``nlist``:
    :class:`sandfish.dem.neighbours.NeighbourList`; ``scratch``: :class:`ForceScratch` of that
    list; ``box``: :class:`sandfish.dem.state.Container`; ``laws``:
    :class:`sandfish.dem.contact.ContactLaws`. ``serial`` (one thread) scatters, otherwise
    compute and gather: the same bits either way. Grains farther than ``skin`` (m) from every
    wall skip the wall contacts. Overwrites ``grains.frc`` and ``grains.trq``; advances the
    tangential displacements by ``dt`` s of slip (0: evaluate only).
    """
    pos, vel, omg, rad = grains.pos, grains.vel, grains.omg, grains.rad
    history = laws.history
    acc = scratch.acc
    if serial:
        _pairs_serial(pos, vel, omg, rad, nlist.start, nlist.index, nlist.shear, laws.pair,
                      history, dt, acc)
    else:
        _pairs_compute(pos, vel, omg, rad, nlist.start, nlist.index, nlist.shear, laws.pair,
                       history, dt, scratch.pf, scratch.hit_q, scratch.own)
        _pairs_gather(scratch.rstart, scratch.rq, scratch.pf, scratch.hit_q, scratch.own, acc)
    _finish_with_walls(pos, vel, omg, rad, acc, grains.shear_wall, laws.wall, history, dt,
                       box.lo, box.hi, box.walls, skin, grains.frc, grains.trq)
