"""Compiled (numba) kernels of the soft-sphere DEM: neighbour lists, contact forces, integration.

Everything here works on plain float64 arrays in SI units, world frame (z up). The Python side
(:mod:`sandfish.dem.engine`) owns the arrays and validates input; these functions trust it.

Contact law (paper eq. 3.6, table S1), for overlap ``delta > 0``::

    F_n = max(0, k delta^(3/2) - G_n v_n delta^(1/2))
    |F_t| <= mu F_n, against the slip

``v_n`` is the normal relative velocity (positive when the surfaces separate), ``v_t`` the
tangential slip velocity at the contact point (translation and rotation). The normal force is
clipped at zero so that the damping term never pulls grains together at the end of a collision.
Coulomb's law needs a regularisation where the slip vanishes; two are offered (``history``):

* ``history=True`` (the default of :class:`sandfish.dem.engine.DemSystem`): a tangential spring
  (Cundall and Strack 1979). Each contact keeps its elastic tangential displacement ``s``,
  advanced by ``v_t dt`` and kept in the tangent plane; ``F_t = -K_t delta^(1/2) s -
  G_t delta^(1/2) v_t`` while that stays within ``mu F_n``; beyond, the contact slides with
  ``|F_t| = mu F_n`` (spring and damping together, as LAMMPS's ``gran/hooke/history``) and ``s``
  keeps the part of it the damping leaves. Static friction holds without a slip-speed scale.
  LIGGGHTS's ``tangential history`` caps the spring alone and adds the damping uncapped while
  sticking (|F_t| up to ~1.6 mu F_n at bed overlaps and cm/s slip); with the presets' G_t = 0
  the two are the same law.
* ``history=False``: no tangential state; ``|F_t| = min(mu F_n, G_t delta^(1/2) |v_t|)``: a
  viscous branch below the slip speed ``mu F_n / (G_t delta^(1/2))``. This is LIGGGHTS's
  ``tangential no_history`` (the issue's benchmark law); it creeps under static load.

Neighbour lists are half lists (each pair once, j > i). Each pair's force is computed once and
added to both grains. One thread scatters directly; several threads compute the pair forces into
a per-pair buffer and then gather them per grain in the serial scatter's order, so the sums, and
every bit of the result, do not depend on the number of threads. Tangential displacements live
in arrays parallel to the neighbour list and are carried over when the list is rebuilt.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# Faces of the rigid intruder, in the order the face-force accumulator stores them. For the
# square rod: the two end caps (+x, -x of the rod frame), then the four sides (+y, -y, +z, -z).
# For the cylinder: the caps, then its mantle split by the dominant direction of the contact
# normal in the same four quadrants.
N_FACES = 6
SHAPE_BOX = 0
SHAPE_CYLINDER = 1


@nb.njit(cache=True)
def _cell_coords(x, lo, inv_cs, ncell):
    c = int((x - lo) * inv_cs)
    if c < 0:
        return 0
    if c >= ncell:
        return ncell - 1
    return c


@nb.njit(cache=True)
def _sort_into_cells(pos, lo, hi, cell_size):
    """Counting sort of particles into a uniform grid. Returns (dims, cell_start, order)."""
    n = pos.shape[0]
    dims = np.empty(3, np.int64)
    inv = np.empty(3)
    for a in range(3):
        dims[a] = max(1, int((hi[a] - lo[a]) / cell_size))
        inv[a] = dims[a] / (hi[a] - lo[a])
    ncells = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(n, np.int64)
    count = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        cx = _cell_coords(pos[i, 0], lo[0], inv[0], dims[0])
        cy = _cell_coords(pos[i, 1], lo[1], inv[1], dims[1])
        cz = _cell_coords(pos[i, 2], lo[2], inv[2], dims[2])
        c = (cz * dims[1] + cy) * dims[0] + cx
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(ncells):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return dims, count, order, cell_of


@nb.njit(cache=True, parallel=True)
def build_neighbor_list(pos, rad, lo, hi, skin):
    """Half Verlet list: j (> i) is a neighbour of i if |x_i - x_j| < r_i + r_j + skin.

    Returns (start, index): the neighbours of i are index[start[i]:start[i+1]], in the order of
    the cell sort (deterministic). Memory is linear in the number of particles.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, rad[i])
    cell_size = 2.0 * rmax + skin
    dims, cstart, order, cell_of = _sort_into_cells(pos, lo, hi, cell_size)
    counts = np.zeros(n + 1, np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for i in range(n):
                counts[i + 1] += counts[i]
            index = np.empty(counts[n], np.int64)
        else:
            index = np.empty(0, np.int64)
        for i in nb.prange(n):
            c = cell_of[i]
            cx = c % dims[0]
            cy = (c // dims[0]) % dims[1]
            cz = c // (dims[0] * dims[1])
            m = 0
            base = counts[i]
            xi, yi, zi, ri = pos[i, 0], pos[i, 1], pos[i, 2], rad[i]
            for z in range(max(cz - 1, 0), min(cz + 2, dims[2])):
                for y in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                    for x in range(max(cx - 1, 0), min(cx + 2, dims[0])):
                        cc = (z * dims[1] + y) * dims[0] + x
                        for q in range(cstart[cc], cstart[cc + 1]):
                            j = order[q]
                            if j <= i:
                                continue
                            ddx = xi - pos[j, 0]
                            ddy = yi - pos[j, 1]
                            ddz = zi - pos[j, 2]
                            cut = ri + rad[j] + skin
                            if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                                if pass_ == 1:
                                    index[base + m] = j
                                m += 1
            if pass_ == 0:
                counts[i + 1] = m
    return counts, index


@nb.njit(cache=True)
def reverse_list(n, nstart, nidx):
    """For every grain j, the list entries q with nidx[q] == j, in increasing q (= increasing i):
    (rstart, rq), rq[rstart[j]:rstart[j+1]]. The order is that of the serial scatter."""
    m = nidx.shape[0]
    rstart = np.zeros(n + 1, np.int64)
    for q in range(m):
        rstart[nidx[q] + 1] += 1
    for j in range(n):
        rstart[j + 1] += rstart[j]
    fill = rstart[:-1].copy()
    rq = np.empty(m, np.int64)
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nidx[q]
            rq[fill[j]] = q
            fill[j] += 1
    return rstart, rq


@nb.njit(cache=True, parallel=True)
def carry_shear(old_start, old_idx, old_shear, new_start, new_idx):
    """Tangential displacements (3 x entries) of a rebuilt list, taken from the old one for the
    pairs present in both (a touching pair always is); zero for new pairs."""
    n = new_start.shape[0] - 1
    out = np.zeros((3, new_idx.shape[0]))
    if old_idx.shape[0] == 0 or old_start.shape[0] != n + 1:
        return out
    for i in nb.prange(n):
        a = old_start[i]
        b = old_start[i + 1]
        for q in range(new_start[i], new_start[i + 1]):
            j = new_idx[q]
            for p in range(a, b):
                if old_idx[p] == j:
                    out[0, q] = old_shear[0, p]
                    out[1, q] = old_shear[1, p]
                    out[2, q] = old_shear[2, p]
                    break
    return out


@nb.njit(cache=True, inline="always")
def _contact(nx, ny, nz, delta, vrx, vry, vrz, law, history, sx, sy, sz):
    """Eq. 3.6 at one contact of overlap ``delta`` > 0 along the unit normal n (pointing at the
    grain the force acts on), with relative contact-point velocity v_r of that grain and
    tangential displacement s (ignored unless ``history``).

    ``law`` = (k, G_n, G_t, K_t, mu, dt_shear). Returns (touching, F_x, F_y, F_z, c_x, c_y,
    c_z, s_x, s_y, s_z): force on the grain, ``c = n x F_t`` (torque on it: -r c), and the
    updated displacement (zero once the contact carries no force).
    """
    k, gn, gt, kt, mu, dt = law[0], law[1], law[2], law[3], law[4], law[5]
    sd = math.sqrt(delta)
    vn = vrx * nx + vry * ny + vrz * nz
    fn = k * delta * sd - gn * vn * sd
    if fn <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz
    if history:
        sx += vtx * dt
        sy += vty * dt
        sz += vtz * dt
        sn = sx * nx + sy * ny + sz * nz
        sx -= sn * nx
        sy -= sn * ny
        sz -= sn * nz
        kts = kt * sd
        gts = gt * sd
        ftx = -kts * sx - gts * vtx
        fty = -kts * sy - gts * vty
        ftz = -kts * sz - gts * vtz
        f_trial = math.sqrt(ftx * ftx + fty * fty + ftz * ftz)
        f_max = mu * fn
        if f_trial > f_max:
            # slide: the whole tangential force (spring and damping) at mu F_n; the spring
            # keeps what the damping leaves of it
            ratio = f_max / f_trial
            ftx *= ratio
            fty *= ratio
            ftz *= ratio
            if kts > 0.0:
                sx = -(ftx + gts * vtx) / kts
                sy = -(fty + gts * vty) / kts
                sz = -(ftz + gts * vtz) / kts
    else:
        vt = math.sqrt(vtx * vtx + vty * vty + vtz * vtz)
        s = 0.0
        if vt > 0.0:
            s = -min(mu * fn, gt * sd * vt) / vt
        ftx = s * vtx
        fty = s * vty
        ftz = s * vtz
    return (True, fn * nx + ftx, fn * ny + fty, fn * nz + ftz, ny * ftz - nz * fty,
            nz * ftx - nx * ftz, nx * fty - ny * ftx, sx, sy, sz)


@nb.njit(cache=True, inline="always")
def _pair_force(xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi, ri, pos, vel, omg, rad, j, law,
                history, sx, sy, sz):
    """Contact force on grain i (state passed as scalars) from grain j, as :func:`_contact`.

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
    return _contact(nx, ny, nz, delta, vrx, vry, vrz, law, history, sx, sy, sz)


@nb.njit(cache=True)
def _pairs_serial(pos, vel, omg, rad, nstart, nidx, shear, law, history, acc):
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
                history, shear[0, q], shear[1, q], shear[2, q])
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
def _pairs_compute(pos, vel, omg, rad, nstart, nidx, shear, law, history, pf, hit_q, own):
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
                history, shear[0, q], shear[1, q], shear[2, q])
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
def _wall_force(pos, vel, omg, rad, i, w, box_lo, box_hi, law, history, sx, sy, sz):
    """Contact force on grain i from box face w (x-, x+, y-, y+, z-, z+), as _contact."""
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
    return _contact(nx, ny, nz, delta, vrx, vry, vrz, law, history, sx, sy, sz)


@nb.njit(cache=True, inline="always")
def _add_walls(pos, vel, omg, rad, i, fx, fy, fz, tx, ty, tz, shear_wall, law_wall, history,
               box_lo, box_hi, walls, margin):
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
            pos, vel, omg, rad, i, w, box_lo, box_hi, law_wall, history, shear_wall[i, b],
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
def _finish_with_walls(pos, vel, omg, rad, acc, shear_wall, law_wall, history, box_lo, box_hi,
                       walls, margin, frc, trq):
    """frc, trq (N x 3) from the pair sums ``acc``, plus the rigid walls' contacts."""
    n = pos.shape[0]
    for i in nb.prange(n):
        ri = rad[i]
        fx, fy, fz, tx, ty, tz = _add_walls(
            pos, vel, omg, rad, i, acc[0, i], acc[1, i], acc[2, i], -ri * acc[3, i],
            -ri * acc[4, i], -ri * acc[5, i], shear_wall, law_wall, history, box_lo, box_hi,
            walls, margin)
        frc[i, 0] = fx
        frc[i, 1] = fy
        frc[i, 2] = fz
        trq[i, 0] = tx
        trq[i, 1] = ty
        trq[i, 2] = tz


@nb.njit(cache=True)
def particle_forces(pos, vel, omg, rad, nstart, nidx, shear, rstart, rq, pf, hit_q, own, acc,
                    law_pp, law_wall, history, box_lo, box_hi, walls, skin, shear_wall, frc,
                    trq, serial):
    """Contact forces (N) and torques (N m) on every particle from grains and box walls.

    Half neighbour list; ``serial`` (one thread) scatters, otherwise compute and gather
    (``rstart``, ``rq`` from :func:`reverse_list`; ``pf`` 6 x entries, ``hit_q``, ``own`` 6 x N:
    scratch): the same bits either way. ``walls``: six flags (x-, x+, y-, y+, z-, z+).
    Overwrites ``frc`` and ``trq``; advances the tangential displacements by ``law[5]`` s of
    slip.
    """
    if serial:
        _pairs_serial(pos, vel, omg, rad, nstart, nidx, shear, law_pp, history, acc)
    else:
        _pairs_compute(pos, vel, omg, rad, nstart, nidx, shear, law_pp, history, pf, hit_q, own)
        _pairs_gather(rstart, rq, pf, hit_q, own, acc)
    _finish_with_walls(pos, vel, omg, rad, acc, shear_wall, law_wall, history, box_lo, box_hi,
                       walls, skin, frc, trq)


@nb.njit(cache=True)
def _closest_on_intruder(shape, half, px, py, pz):
    """Closest surface point of the intruder (rod frame) to p, and the face it lies on.

    Returns (qx, qy, qz, inside, face). ``inside`` is True when p is inside the solid; q is then
    the nearest point on the surface. Face numbering: see N_FACES.
    """
    hx = half[0]
    if shape == SHAPE_BOX:
        hy = half[1]
        hz = half[2]
        qx = min(max(px, -hx), hx)
        qy = min(max(py, -hy), hy)
        qz = min(max(pz, -hz), hz)
        inside = abs(px) < hx and abs(py) < hy and abs(pz) < hz
        if inside:
            ex = hx - abs(px)
            ey = hy - abs(py)
            ez = hz - abs(pz)
            if ex <= ey and ex <= ez:
                qx = math.copysign(hx, px)
            elif ey <= ez:
                qy = math.copysign(hy, py)
            else:
                qz = math.copysign(hz, pz)
        ax = abs(px - qx) if not inside else (hx - abs(px))
        ay = abs(py - qy) if not inside else (hy - abs(py))
        az = abs(pz - qz) if not inside else (hz - abs(pz))
        if inside:
            # the face reached first on the way out
            if ax <= ay and ax <= az:
                return qx, qy, qz, True, 0 if px >= 0 else 1
            if ay <= az:
                return qx, qy, qz, True, 2 if py >= 0 else 3
            return qx, qy, qz, True, 4 if pz >= 0 else 5
        if ax >= ay and ax >= az:
            return qx, qy, qz, False, 0 if px >= 0 else 1
        if ay >= az:
            return qx, qy, qz, False, 2 if py >= 0 else 3
        return qx, qy, qz, False, 4 if pz >= 0 else 5
    # cylinder: axis along x, radius half[1], half length hx
    rc = half[1]
    rho = math.sqrt(py * py + pz * pz)
    inside = abs(px) < hx and rho < rc
    if rho > 0.0:
        uy = py / rho
        uz = pz / rho
    else:
        uy = 1.0
        uz = 0.0
    side = 2 if abs(uy) >= abs(uz) else 4
    if uy * (side == 2) + uz * (side == 4) < 0.0:
        side += 1
    if inside:
        if hx - abs(px) <= rc - rho:
            return math.copysign(hx, px), py, pz, True, 0 if px >= 0 else 1
        return px, rc * uy, rc * uz, True, side
    qx = min(max(px, -hx), hx)
    rq = min(rho, rc)
    qy = rq * uy
    qz = rq * uz
    if abs(px - qx) >= rho - rq:
        return qx, qy, qz, False, 0 if px >= 0 else 1
    return qx, qy, qz, False, side


@nb.njit(cache=True)
def intruder_forces(pos, vel, omg, rad, shape, center, rot, half, bound, v_rod, law, history,
                    shear_rod, frc, trq, face_force):
    """Add the contact forces between the grains and a rigid, kinematically moving intruder.

    ``rot`` has the rod-frame axes as columns (world = rot @ local), ``half`` the half extents
    (box: hx, hy, hz; cylinder: half length, radius, unused), ``bound`` the radius of a sphere
    about ``center`` that contains the intruder. ``shear_rod`` (N x 3): each grain's tangential
    displacement on the intruder. ``face_force[f]`` gets the force (N, world frame) the grains
    exert on face ``f`` of the intruder. Serial, in particle order: deterministic.
    """
    n = pos.shape[0]
    for i in range(n):
        ri = rad[i]
        dx = pos[i, 0] - center[0]
        dy = pos[i, 1] - center[1]
        dz = pos[i, 2] - center[2]
        lim = bound + ri
        if dx * dx + dy * dy + dz * dz >= lim * lim:
            shear_rod[i, 0] = 0.0
            shear_rod[i, 1] = 0.0
            shear_rod[i, 2] = 0.0
            continue
        px = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
        py = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
        pz = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
        qx, qy, qz, inside, face = _closest_on_intruder(shape, half, px, py, pz)
        lx = px - qx
        ly = py - qy
        lz = pz - qz
        dist = math.sqrt(lx * lx + ly * ly + lz * lz)
        if inside:
            delta = ri + dist
            if dist > 0.0:
                lx = -lx / dist
                ly = -ly / dist
                lz = -lz / dist
            else:
                lx = 1.0
                ly = 0.0
                lz = 0.0
        else:
            delta = ri - dist
            if delta <= 0.0:
                shear_rod[i, 0] = 0.0
                shear_rod[i, 1] = 0.0
                shear_rod[i, 2] = 0.0
                continue
            lx /= dist
            ly /= dist
            lz /= dist
        # normal (from intruder to grain) back to the world frame
        nx = rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
        ny = rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
        nz = rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
        wx = ri * omg[i, 0]
        wy = ri * omg[i, 1]
        wz = ri * omg[i, 2]
        vrx = vel[i, 0] - v_rod[0] - (wy * nz - wz * ny)
        vry = vel[i, 1] - v_rod[1] - (wz * nx - wx * nz)
        vrz = vel[i, 2] - v_rod[2] - (wx * ny - wy * nx)
        hit, fx, fy, fz, cx, cy, cz, sx, sy, sz = _contact(
            nx, ny, nz, delta, vrx, vry, vrz, law, history, shear_rod[i, 0], shear_rod[i, 1],
            shear_rod[i, 2])
        shear_rod[i, 0] = sx
        shear_rod[i, 1] = sy
        shear_rod[i, 2] = sz
        if not hit:
            continue
        frc[i, 0] += fx
        frc[i, 1] += fy
        frc[i, 2] += fz
        trq[i, 0] -= ri * cx
        trq[i, 1] -= ri * cy
        trq[i, 2] -= ri * cz
        face_force[face, 0] -= fx
        face_force[face, 1] -= fy
        face_force[face, 2] -= fz


@nb.njit(cache=True, parallel=True)
def _kick(vel, omg, frc, trq, inv_m, inv_i, g, h):
    """v += h a, omega += h alpha (fixed grains stay at rest)."""
    n = vel.shape[0]
    for i in nb.prange(n):
        im = inv_m[i]
        if im == 0.0:
            continue
        for a in range(3):
            vel[i, a] += h * (frc[i, a] * im + g[a])
            omg[i, a] += h * trq[i, a] * inv_i[i]


@nb.njit(cache=True, parallel=True)
def _kick_drift(pos, vel, omg, frc, trq, inv_m, inv_i, g, h, kicks, damp, dt, ref, disp2):
    """``kicks`` times v += h a (1 or 2: the closing half kick of the previous step and the
    opening one of this step, done one after the other as two passes would), v *= ``damp``,
    then x += dt v. Returns the largest displacement since the neighbour list was built."""
    n = pos.shape[0]
    for i in nb.prange(n):
        im = inv_m[i]
        d = 0.0
        for a in range(3):
            if im != 0.0:
                dv = h * (frc[i, a] * im + g[a])
                dw = h * trq[i, a] * inv_i[i]
                v = vel[i, a] + dv
                w = omg[i, a] + dw
                if kicks == 2:
                    v += dv
                    w += dw
                vel[i, a] = v * damp
                omg[i, a] = w * damp
            pos[i, a] += dt * vel[i, a]
            e = pos[i, a] - ref[i, a]
            d += e * e
        disp2[i] = d
    m = 0.0
    for i in range(n):
        m = max(m, disp2[i])
    return math.sqrt(m)


@nb.njit(cache=True)
def _new_list(pos, rad, box_lo, box_hi, skin, nstart, nidx, shear, history):
    """Rebuild the half list; carry the tangential displacements over; reverse list and the
    per-pair scratch of the multi-thread path."""
    new_start, new_idx = build_neighbor_list(pos, rad, box_lo, box_hi, skin)
    if history:
        new_shear = carry_shear(nstart, nidx, shear, new_start, new_idx)
    else:
        new_shear = np.zeros((3, new_idx.shape[0]))
    rstart, rq = reverse_list(pos.shape[0], new_start, new_idx)
    return new_start, new_idx, new_shear, rstart, rq


@nb.njit(cache=True)
def forces_now(pos, vel, omg, rad, nstart, nidx, shear, law_pp, law_wall, history, box_lo,
               box_hi, walls, shear_wall, skin, frc, trq, serial):
    """Forces at the current state with a fresh list (tangential displacements carried over,
    not advanced: pass laws with dt_shear = 0). Returns the new (nstart, nidx, shear)."""
    n = pos.shape[0]
    nstart, nidx, shear, rstart, rq = _new_list(pos, rad, box_lo, box_hi, skin, nstart, nidx,
                                                shear, history)
    m = nidx.shape[0]
    particle_forces(pos, vel, omg, rad, nstart, nidx, shear, rstart, rq, np.empty((6, m)),
                    np.empty(m, np.bool_), np.empty((6, n)), np.empty((6, n)), law_pp, law_wall,
                    history, box_lo, box_hi, walls, skin, shear_wall, frc, trq, serial)
    return nstart, nidx, shear


@nb.njit(cache=True)
def run(pos, vel, omg, frc, trq, rad, inv_m, inv_i, g, dt, nsteps, law_pp, law_wall, law_bp,
        history, box_lo, box_hi, walls, skin, nstart, nidx, shear, shear_wall, shear_rod, rod_on,
        shape, rod_c0, rot, half, bound, v_rod, face_sum, viscous, serial):
    """Advance ``nsteps`` velocity-Verlet steps (LIGGGHTS's ``fix nve/sphere`` splitting).

    ``frc``/``trq`` must hold the forces at the current state on entry; they hold those at the
    final state on exit. ``law_*`` = (k, G_n, G_t, K_t, mu, dt) of grain pairs, walls and the
    intruder; (``nstart``, ``nidx``, ``shear``) the half list and its tangential displacements
    on entry (rebuilt here first). With ``rod_on`` the intruder starts at ``rod_c0`` and moves
    at ``v_rod``; ``face_sum`` (6 x 3) accumulates the per-face intruder forces summed over the
    steps (divide by ``nsteps`` for the time average). ``viscous`` > 0 adds a global drag
    ``-viscous m v`` (1/s), used only to quench beds during preparation. ``serial``: one
    thread (see :func:`particle_forces`).
    Returns (neighbour-list builds, nstart, nidx, shear) for the next call.
    """
    n = pos.shape[0]
    half_dt = 0.5 * dt
    nstart, nidx, shear, rstart, rq = _new_list(pos, rad, box_lo, box_hi, skin, nstart, nidx,
                                                shear, history)
    m = nidx.shape[0]
    pf = np.empty((6, m))
    hit_q = np.empty(m, np.bool_)
    own = np.empty((6, n))
    acc = np.empty((6, n))
    disp2 = np.empty(n)
    ref = pos.copy()
    builds = 1
    center = np.empty(3)
    face_step = np.zeros((N_FACES, 3))
    # velocity Verlet; the closing half kick of one step shares a pass over the grains with
    # the opening half kick and the drift of the next (same operations, same order)
    damp = math.exp(-viscous * dt) if viscous > 0.0 else 1.0
    for step in range(nsteps):
        moved = _kick_drift(pos, vel, omg, frc, trq, inv_m, inv_i, g, half_dt,
                            1 if step == 0 else 2, damp, dt, ref, disp2)
        if moved > 0.5 * skin:
            nstart, nidx, shear, rstart, rq = _new_list(pos, rad, box_lo, box_hi, skin, nstart,
                                                        nidx, shear, history)
            m = nidx.shape[0]
            pf = np.empty((6, m))
            hit_q = np.empty(m, np.bool_)
            ref[:, :] = pos
            builds += 1
        particle_forces(pos, vel, omg, rad, nstart, nidx, shear, rstart, rq, pf, hit_q, own,
                        acc, law_pp, law_wall, history, box_lo, box_hi, walls, skin, shear_wall,
                        frc, trq, serial)
        if rod_on:
            for a in range(3):
                center[a] = rod_c0[a] + v_rod[a] * (step + 1) * dt
            face_step[:, :] = 0.0
            intruder_forces(pos, vel, omg, rad, shape, center, rot, half, bound, v_rod, law_bp,
                            history, shear_rod, frc, trq, face_step)
            face_sum += face_step
    if nsteps > 0:
        _kick(vel, omg, frc, trq, inv_m, inv_i, g, half_dt)
    return builds, nstart, nidx, shear


@nb.njit(cache=True)
def contact_energy_and_overlap(pos, rad, k, box_lo, box_hi, walls, rod_on, shape, center, rot,
                               half, bound):
    """Elastic energy stored in the normal deformation of all contacts (J, (2/5) k
    delta^(5/2) each) and, per particle, the largest overlap with a grain, wall or the
    intruder (m)."""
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
                qx, qy, qz, inside, _ = _closest_on_intruder(shape, half, p[0], p[1], p[2])
                dist = math.sqrt((p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2)
                delta = rad[i] + dist if inside else rad[i] - dist
                if delta > 0.0:
                    worst[i] = max(worst[i], delta)
                    energy += 0.4 * k * delta ** 2.5
    return energy, worst


@nb.njit(cache=True)
def intruder_overlap_mask(pos, rad, shape, center, rot, half, bound):
    """True for every particle that touches or penetrates the intruder."""
    n = pos.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        d = pos[i] - center
        if d[0] ** 2 + d[1] ** 2 + d[2] ** 2 >= (bound + rad[i]) ** 2:
            continue
        p = rot.T @ d
        qx, qy, qz, inside, _ = _closest_on_intruder(shape, half, p[0], p[1], p[2])
        dist = math.sqrt((p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2)
        out[i] = inside or dist < rad[i]
    return out

