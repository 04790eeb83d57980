"""Compiled (numba) kernels of the soft-sphere DEM: neighbour lists, contact forces, integration.

Everything here works on plain float64 arrays in SI units, world frame (z up). The Python side
(:mod:`sandfish.dem.engine`) owns the arrays and validates input; these functions trust it.

Contact law (paper eq. 3.6, table S1), for overlap ``delta > 0``::

    F_n = max(0, k delta^(3/2) - G_n v_n delta^(1/2))
    F_t = -min(mu F_n, G_t delta^(1/2) |v_t|) v_t / |v_t|

``v_n`` is the normal relative velocity (positive when the surfaces separate), ``v_t`` the
tangential slip velocity at the contact point (translation and rotation). The normal force is
clipped at zero so that the damping term never pulls grains together at the end of a collision.
The friction is Coulomb's law ``mu F_n`` against the slip, regularised at small slip speeds by a
viscous branch ``G_t delta^(1/2) |v_t|``: below the slip speed ``mu F_n / (G_t delta^(1/2))`` the
friction force is proportional to the slip. There is no tangential spring (no contact history);
this is LIGGGHTS's ``model hertz/stiffness tangential no_history`` with ``tangential_damping on``.

Neighbour lists are full (each pair is stored twice, once per particle) so that every particle
sums its own forces in a fixed order: results do not depend on the number of threads, bit for
bit. (A serial half-list kernel that scatters each pair's force to both grains was tried: with
half the pair evaluations it ran 1.6-3x slower here under numba, so it was dropped.)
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
def build_neighbor_list(pos, rad, lo, hi, skin, half=False):
    """Verlet list: j is a neighbour of i if |x_i - x_j| < r_i + r_j + skin (and, for a
    ``half`` list, j > i).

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
            for dz in range(-1, 2):
                z = cz + dz
                if z < 0 or z >= dims[2]:
                    continue
                for dy in range(-1, 2):
                    y = cy + dy
                    if y < 0 or y >= dims[1]:
                        continue
                    for dx in range(-1, 2):
                        x = cx + dx
                        if x < 0 or x >= dims[0]:
                            continue
                        cc = (z * dims[1] + y) * dims[0] + x
                        for q in range(cstart[cc], cstart[cc + 1]):
                            j = order[q]
                            if j == i or (half and j < i):
                                continue
                            ddx = pos[i, 0] - pos[j, 0]
                            ddy = pos[i, 1] - pos[j, 1]
                            ddz = pos[i, 2] - pos[j, 2]
                            cut = rad[i] + rad[j] + skin
                            if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                                if pass_ == 1:
                                    index[base + m] = j
                                m += 1
            if pass_ == 0:
                counts[i + 1] = m
    return counts, index


@nb.njit(cache=True, inline="always")
def _friction(mu, fn, gt, sd, vtx, vty, vtz):
    """Regularised Coulomb friction factor: returns -|F_t| / |v_t| (0 when there is no slip)."""
    vt = math.sqrt(vtx * vtx + vty * vty + vtz * vtz)
    if vt <= 0.0:
        return 0.0
    ft = min(mu * fn, gt * sd * vt)
    return -ft / vt


@nb.njit(cache=True, inline="always")
def _contact(nx, ny, nz, delta, vrx, vry, vrz, k, gn, gt, mu):
    """Eq. 3.6 at one contact of overlap ``delta`` > 0 along unit normal n (pointing at the grain
    the force acts on), with relative contact-point velocity v_r of that grain:
    (touching, F_x, F_y, F_z, c_x, c_y, c_z), ``c = n x F_t`` (torque on the grain: -r c)."""
    sd = math.sqrt(delta)
    vn = vrx * nx + vry * ny + vrz * nz
    fn = k * delta * sd - gn * vn * sd
    if fn <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    vtx = vrx - vn * nx
    vty = vry - vn * ny
    vtz = vrz - vn * nz
    s = _friction(mu, fn, gt, sd, vtx, vty, vtz)
    ftx = s * vtx
    fty = s * vty
    ftz = s * vtz
    return (True, fn * nx + ftx, fn * ny + fty, fn * nz + ftz, ny * ftz - nz * fty,
            nz * ftx - nx * ftz, nx * fty - ny * ftx)


@nb.njit(cache=True, inline="always")
def _pair_force(xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi, ri, pos, vel, omg, rad, j, k, gn, gt,
                mu):
    """Contact force on grain i (state passed as scalars) from grain j:
    (touching, F_x, F_y, F_z, c_x, c_y, c_z).

    ``c = n x F_t`` (n from j to i); the torques are -r_i c on i and -r_j c on j. Grain i's
    state comes in as scalars so that stores into force arrays never force it to be reloaded.
    """
    dx = xi - pos[j, 0]
    dy = yi - pos[j, 1]
    dz = zi - pos[j, 2]
    rj = rad[j]
    rs = ri + rj
    d2 = dx * dx + dy * dy + dz * dz
    if d2 >= rs * rs:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    nx = dx / dist
    ny = dy / dist
    nz = dz / dist
    delta = rs - dist
    # relative velocity of i's contact point with respect to j's
    wx = ri * oxi + rj * omg[j, 0]
    wy = ri * oyi + rj * omg[j, 1]
    wz = ri * ozi + rj * omg[j, 2]
    vrx = vxi - vel[j, 0] - (wy * nz - wz * ny)
    vry = vyi - vel[j, 1] - (wz * nx - wx * nz)
    vrz = vzi - vel[j, 2] - (wx * ny - wy * nx)
    return _contact(nx, ny, nz, delta, vrx, vry, vrz, k, gn, gt, mu)


@nb.njit(cache=True, inline="always")
def _wall_force(pos, vel, omg, rad, i, w, box_lo, box_hi, k, gn, gt, mu):
    """Contact force on grain i from box face w (x-, x+, y-, y+, z-, z+), as _pair_force."""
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
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = sgn if a == 0 else 0.0
    ny = sgn if a == 1 else 0.0
    nz = sgn if a == 2 else 0.0
    wx = ri * omg[i, 0]
    wy = ri * omg[i, 1]
    wz = ri * omg[i, 2]
    vrx = vel[i, 0] - (wy * nz - wz * ny)
    vry = vel[i, 1] - (wz * nx - wx * nz)
    vrz = vel[i, 2] - (wx * ny - wy * nx)
    return _contact(nx, ny, nz, delta, vrx, vry, vrz, k, gn, gt, mu)


@nb.njit(cache=True, inline="always")
def _add_walls(pos, vel, omg, rad, i, k, gn, gt, mu_wall, box_lo, box_hi, walls, frc, trq):
    ri = rad[i]
    for w in range(6):
        if walls[w]:
            hit, fx, fy, fz, cx, cy, cz = _wall_force(pos, vel, omg, rad, i, w, box_lo, box_hi,
                                                      k, gn, gt, mu_wall)
            if hit:
                frc[i, 0] += fx
                frc[i, 1] += fy
                frc[i, 2] += fz
                trq[i, 0] -= ri * cx
                trq[i, 1] -= ri * cy
                trq[i, 2] -= ri * cz


@nb.njit(cache=True, parallel=True)
def particle_forces(pos, vel, omg, rad, nstart, nidx, k, gn, gt, mu_pp, mu_wall, box_lo,
                    box_hi, walls, frc, trq):
    """Contact forces (N) and torques (N m) on every particle from grains and box walls.

    Full neighbour list, parallel over particles (each sums its own contacts: the result does
    not depend on the thread count). ``walls``: six flags (x-, x+, y-, y+, z-, z+); a set flag
    makes that face of the box a rigid wall. Overwrites ``frc`` and ``trq``.
    """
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
            hit, gx, gy, gz, ex, ey, ez = _pair_force(xi, yi, zi, vxi, vyi, vzi, oxi, oyi, ozi,
                                                      ri, pos, vel, omg, rad, nidx[q], k, gn,
                                                      gt, mu_pp)
            if hit:
                fx += gx
                fy += gy
                fz += gz
                cx += ex
                cy += ey
                cz += ez
        frc[i, 0] = fx
        frc[i, 1] = fy
        frc[i, 2] = fz
        trq[i, 0] = -ri * cx
        trq[i, 1] = -ri * cy
        trq[i, 2] = -ri * cz
        _add_walls(pos, vel, omg, rad, i, k, gn, gt, mu_wall, box_lo, box_hi, walls, frc, trq)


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
def intruder_forces(pos, vel, omg, rad, shape, center, rot, half, bound, v_rod, k, gn, gt, mu_bp,
                    frc, trq, face_force):
    """Add the contact forces between the grains and a rigid, kinematically moving intruder.

    ``rot`` has the rod-frame axes as columns (world = rot @ local), ``half`` the half extents
    (box: hx, hy, hz; cylinder: half length, radius, unused), ``bound`` the radius of a sphere
    about ``center`` that contains the intruder. ``face_force[f]`` gets the force (N, world frame)
    the grains exert on face ``f`` of the intruder. Serial, in particle order: deterministic.
    """
    n = pos.shape[0]
    for i in range(n):
        ri = rad[i]
        dx = pos[i, 0] - center[0]
        dy = pos[i, 1] - center[1]
        dz = pos[i, 2] - center[2]
        lim = bound + ri
        if dx * dx + dy * dy + dz * dz >= lim * lim:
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
        hit, fx, fy, fz, cx, cy, cz = _contact(nx, ny, nz, delta, vrx, vry, vrz, k, gn, gt,
                                               mu_bp)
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
def _kick(vel, omg, frc, trq, inv_m, inv_i, g, half_dt):
    n = vel.shape[0]
    for i in nb.prange(n):
        im = inv_m[i]
        if im == 0.0:
            continue
        for a in range(3):
            vel[i, a] += half_dt * (frc[i, a] * im + g[a])
            omg[i, a] += half_dt * trq[i, a] * inv_i[i]


@nb.njit(cache=True, parallel=True)
def _drift(pos, vel, ref, dt):
    """x += dt v; returns the largest displacement since the neighbour list was built."""
    n = pos.shape[0]
    disp2 = np.zeros(n)
    for i in nb.prange(n):
        d = 0.0
        for a in range(3):
            pos[i, a] += dt * vel[i, a]
            e = pos[i, a] - ref[i, a]
            d += e * e
        disp2[i] = d
    m = 0.0
    for i in range(n):
        m = max(m, disp2[i])
    return math.sqrt(m)


@nb.njit(cache=True)
def run(pos, vel, omg, frc, trq, rad, inv_m, inv_i, g, dt, nsteps, k, gn, gt, mu_pp, mu_wall,
        box_lo, box_hi, walls, skin, rod_on, shape, rod_c0, rot, half, bound, v_rod, mu_bp,
        face_sum, viscous):
    """Advance ``nsteps`` velocity-Verlet steps (LIGGGHTS's ``fix nve/sphere`` splitting).

    ``frc``/``trq`` must hold the forces at the current state on entry; they hold those at the
    final state on exit. With ``rod_on`` the intruder starts at ``rod_c0`` and moves at
    ``v_rod``; ``face_sum`` (6 x 3) accumulates the per-face intruder forces summed over the
    steps (divide by ``nsteps`` for the time average). ``viscous`` > 0 adds a global drag
    ``-viscous m v`` (1/s), used only to quench beds during preparation.
    Returns the number of neighbour-list builds.
    """
    n = pos.shape[0]
    half_dt = 0.5 * dt
    nstart, nidx = build_neighbor_list(pos, rad, box_lo, box_hi, skin)
    ref = pos.copy()
    builds = 1
    center = np.empty(3)
    face_step = np.zeros((N_FACES, 3))
    for step in range(nsteps):
        _kick(vel, omg, frc, trq, inv_m, inv_i, g, half_dt)
        if viscous > 0.0:
            damp = math.exp(-viscous * dt)
            for i in range(n):
                for a in range(3):
                    vel[i, a] *= damp
                    omg[i, a] *= damp
        moved = _drift(pos, vel, ref, dt)
        if moved > 0.5 * skin:
            nstart, nidx = build_neighbor_list(pos, rad, box_lo, box_hi, skin)
            ref[:, :] = pos
            builds += 1
        particle_forces(pos, vel, omg, rad, nstart, nidx, k, gn, gt, mu_pp, mu_wall, box_lo,
                        box_hi, walls, frc, trq)
        if rod_on:
            for a in range(3):
                center[a] = rod_c0[a] + v_rod[a] * (step + 1) * dt
            face_step[:, :] = 0.0
            intruder_forces(pos, vel, omg, rad, shape, center, rot, half, bound, v_rod, k, gn,
                            gt, mu_bp, frc, trq, face_step)
            face_sum += face_step
        _kick(vel, omg, frc, trq, inv_m, inv_i, g, half_dt)
    return builds


@nb.njit(cache=True)
def contact_energy_and_overlap(pos, rad, k, box_lo, box_hi, walls, rod_on, shape, center, rot,
                               half, bound):
    """Elastic energy stored in all contacts (J, (2/5) k delta^(5/2) each) and, per particle,
    the largest overlap with a grain, wall or the intruder (m)."""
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
                if j > i:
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

