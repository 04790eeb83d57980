"""Contacts of the grains with a rigid intruder (the dragged rod) moved kinematically, and with
the M boxes and cylinders of a body's segments (:class:`BoxBodies`, :func:`bodies_forces`;
numba).

SI units. The intruder is a square rod (box) or a cylinder with its axis along the rod frame's
x; ``rotation`` has the rod-frame axes as columns (world = rotation @ local). A grain's contact
with it is the eq. 3.6 law of :mod:`sandfish.dem.contact` at the closest point of the
intruder's surface, the normal pointing from the surface to the grain centre; the grains' force
on each face is summed separately (face numbering: :data:`N_FACES`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb
import numpy as np

from sandfish.dem.contact import contact_force

__all__ = ["N_FACES", "SHAPE_BOX", "SHAPE_CYLINDER", "SHAPE_WEDGE", "RodMotion",
           "closest_on_intruder", "intruder_forces", "intruder_overlap_mask", "BODY_SLOTS",
           "BoxBodies", "no_bodies", "turned", "body_poses", "bodies_forces",
           "bodies_overlap_mask"]

# Faces of the rigid intruder, in the order the face-force accumulator stores them. For the
# square rod: the two end caps (+x, -x of the rod frame), then the four sides (+y, -y, +z, -z).
# For the cylinder: the caps, then its mantle split by the dominant direction of the contact
# normal in the same four quadrants.
N_FACES = 6
SHAPE_BOX = 0
SHAPE_CYLINDER = 1
# A box whose half width changes linearly along its x (a right prism on a trapezoid): half
# width half[1] + half[3] * x at local x in [-half[0], half[0]], half height half[2]. Faces as
# the box's, its sides the two inclined ones. The tapered sandfish's segments as the smooth
# taper of section 4.1 instead of a staircase of boxes (sandfish.dem.coupled).
SHAPE_WEDGE = 2


class RodMotion(NamedTuple):
    """The intruder and its motion.

    Attributes:
      on: False when there is no intruder (the other fields are then placeholders).
      shape: :data:`SHAPE_BOX` or :data:`SHAPE_CYLINDER`.
      center: (3,) centre, m, world frame, at the start of the step loop.
      rotation: (3, 3) rod-frame axes as columns (world = rotation @ local).
      half_extents: (3,) box: (hx, hy, hz); cylinder: (half length, radius, unused), m.
      bounding_radius: radius (m) of a sphere about the centre that contains the intruder.
      velocity: (3,) constant translational velocity, m/s, world frame.
    """

    on: bool
    shape: int
    center: np.ndarray
    rotation: np.ndarray
    half_extents: np.ndarray
    bounding_radius: float
    velocity: np.ndarray


@nb.njit(cache=True)
def closest_on_intruder(shape, half, px, py, pz):
    """Closest surface point of the intruder (rod frame) to p, and the face it lies on.
    ``half``: (hx, hy, hz), and for :data:`SHAPE_WEDGE` a fourth entry, its taper.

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
    if shape == SHAPE_WEDGE:
        return _closest_on_wedge(half, px, py, pz)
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
def _closest_on_segment(ax, ay, bx, by, px, py):
    """Closest point to (px, py) on the segment from (ax, ay) to (bx, by), and its squared
    distance."""
    ex = bx - ax
    ey = by - ay
    ll = ex * ex + ey * ey
    t = 0.0 if ll == 0.0 else min(max(((px - ax) * ex + (py - ay) * ey) / ll, 0.0), 1.0)
    qx = ax + t * ex
    qy = ay + t * ey
    return qx, qy, (px - qx) ** 2 + (py - qy) ** 2


@nb.njit(cache=True)
def _closest_on_wedge(half, px, py, pz):
    """:func:`closest_on_intruder` for :data:`SHAPE_WEDGE`: the trapezoid's closest boundary
    point in x-y (by its symmetry in y, on the edges of its upper half), combined with the
    height's interval as for any right prism."""
    hx = half[0]
    hz = half[2]
    front = half[1] + half[3] * hx  # half width at x = +hx
    back = half[1] - half[3] * hx
    sy = 1.0 if py >= 0.0 else -1.0
    ay = abs(py)
    inside_xy = abs(px) <= hx and ay <= half[1] + half[3] * px
    qx, qy, d2 = _closest_on_segment(hx, 0.0, hx, front, px, ay)
    face = 0
    bx, by, e2 = _closest_on_segment(-hx, 0.0, -hx, back, px, ay)
    if e2 < d2:
        qx, qy, d2, face = bx, by, e2, 1
    bx, by, e2 = _closest_on_segment(-hx, back, hx, front, px, ay)
    if e2 < d2:
        qx, qy, d2, face = bx, by, e2, 2 if sy > 0.0 else 3
    d = math.sqrt(d2)
    face_z = 4 if pz >= 0.0 else 5
    if inside_xy:
        if abs(pz) < hz:
            if d <= hz - abs(pz):
                return qx, sy * qy, pz, True, face
            return px, py, math.copysign(hz, pz), True, face_z
        return px, py, math.copysign(hz, pz), False, face_z
    qz = min(max(pz, -hz), hz)
    if abs(pz) - hz > d:
        return qx, sy * qy, qz, False, face_z
    return qx, sy * qy, qz, False, face


@nb.njit(cache=True, inline="always")
def _box_contact(shape, half, rot, dx, dy, dz, ri):
    """Contact of a grain of radius ``ri`` at offset (dx, dy, dz) (m, world) from the centre of
    a box or cylinder (``shape``, ``half``; axes ``rot``, world = rot @ local): (touching,
    overlap delta (m), unit normal from the body to the grain (world), closest point q of the
    body's surface (local), the face of q: :func:`closest_on_intruder`)."""
    px = rot[0, 0] * dx + rot[1, 0] * dy + rot[2, 0] * dz
    py = rot[0, 1] * dx + rot[1, 1] * dy + rot[2, 1] * dz
    pz = rot[0, 2] * dx + rot[1, 2] * dy + rot[2, 2] * dz
    qx, qy, qz, inside, face = closest_on_intruder(shape, half, px, py, pz)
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
            return False, delta, 0.0, 0.0, 0.0, qx, qy, qz, face
        lx /= dist
        ly /= dist
        lz /= dist
    nx = rot[0, 0] * lx + rot[0, 1] * ly + rot[0, 2] * lz
    ny = rot[1, 0] * lx + rot[1, 1] * ly + rot[1, 2] * lz
    nz = rot[2, 0] * lx + rot[2, 1] * ly + rot[2, 2] * lz
    return True, delta, nx, ny, nz, qx, qy, qz, face


@nb.njit(cache=True)
def intruder_forces(grains, rod, center, law, history, dt, face_force):
    """Add the contact forces between the grains and a rigid, kinematically moving intruder.

    ``grains``: :class:`sandfish.dem.state.GrainArrays` (``frc``, ``trq`` get the forces, N, and
    torques, N m; ``shear_rod`` holds each grain's tangential displacement on the intruder, m);
    ``rod``: :class:`RodMotion`, its centre now at ``center`` (m, world); ``law``: a
    :class:`sandfish.dem.contact.ContactLaw`, ``history`` and ``dt`` (s of slip) as
    :func:`sandfish.dem.contact.contact_force`. ``face_force[f]`` gets the force (N, world
    frame) the grains exert on face ``f`` of the intruder. Serial, in particle order:
    deterministic.
    """
    pos, vel, omg, rad = grains.pos, grains.vel, grains.omg, grains.rad
    shear_rod, frc, trq = grains.shear_rod, grains.frc, grains.trq
    shape, rot, half, bound = rod.shape, rod.rotation, rod.half_extents, rod.bounding_radius
    v_rod = rod.velocity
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
        touching, delta, nx, ny, nz, qx, qy, qz, face = _box_contact(shape, half, rot, dx, dy,
                                                                     dz, ri)
        if not touching:
            shear_rod[i, 0] = 0.0
            shear_rod[i, 1] = 0.0
            shear_rod[i, 2] = 0.0
            continue
        wx = ri * omg[i, 0]
        wy = ri * omg[i, 1]
        wz = ri * omg[i, 2]
        vrx = vel[i, 0] - v_rod[0] - (wy * nz - wz * ny)
        vry = vel[i, 1] - v_rod[1] - (wz * nx - wx * nz)
        vrz = vel[i, 2] - v_rod[2] - (wx * ny - wy * nx)
        hit, fx, fy, fz, cx, cy, cz, sx, sy, sz = contact_force(
            nx, ny, nz, delta, vrx, vry, vrz, law, history, dt, shear_rod[i, 0],
            shear_rod[i, 1], shear_rod[i, 2])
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


@nb.njit(cache=True)
def intruder_overlap_mask(pos, rad, rod):
    """True for every grain (centres ``pos``, m; radii ``rad``, m) that touches or penetrates
    the intruder ``rod`` (:class:`RodMotion`, at its ``center``)."""
    shape, center, rot, half, bound = (rod.shape, rod.center, rod.rotation, rod.half_extents,
                                       rod.bounding_radius)
    n = pos.shape[0]
    out = np.zeros(n, np.bool_)
    for i in range(n):
        d = pos[i] - center
        if d[0] ** 2 + d[1] ** 2 + d[2] ** 2 >= (bound + rad[i]) ** 2:
            continue
        p = rot.T @ d
        qx, qy, qz, inside, _ = closest_on_intruder(shape, half, p[0], p[1], p[2])
        dist = math.sqrt((p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2)
        out[i] = inside or dist < rad[i]
    return out


# --- many rigid boxes (the segments of a swimming body) ----------------------------------------

# Contact-history slots per grain for the boxes of a :class:`BoxBodies`: a grain touches at most
# the two or three segments meeting at a joint; a fourth simultaneous contact (never seen in the
# tiny runs of tests/test_dem_swim.py) is computed without tangential history.
BODY_SLOTS = 4


class BoxBodies(NamedTuple):
    """M rigid oriented boxes (or cylinders) moved kinematically during a DEM step loop (a
    body's segments and the knuckles that close the gaps at its joints).

    Over the loop each box translates at its constant ``velocity`` and turns at its constant
    ``omega`` about its centre; a grain in contact sees the surface velocity v + omega x r at
    the contact point (r from the box centre). With M = 0 there are no boxes.

    Attributes:
      center: (M, 3) box centres at the start of the loop, m, world frame.
      rotation: (M, 3, 3) box axes as columns (world = rotation @ local) at the start.
      half_extents: (M, 4) half sizes along the box axes (m), then the taper of a
        :data:`SHAPE_WEDGE` (the change of its half width per unit of local x; 0 otherwise).
      bounding_radius: (M,) radius of the sphere about the centre holding the box, m.
      velocity: (M, 3) translational velocity of the centre, m/s, world frame.
      omega: (M, 3) angular velocity, rad/s, world frame.
      shape: (M,) :data:`SHAPE_BOX`, :data:`SHAPE_CYLINDER` (axis along the local x, radius
        ``half_extents[:, 1]``) or :data:`SHAPE_WEDGE`, int64.
    """

    center: np.ndarray
    rotation: np.ndarray
    half_extents: np.ndarray
    bounding_radius: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    shape: np.ndarray


def no_bodies() -> BoxBodies:
    """The empty :class:`BoxBodies` (M = 0)."""
    return BoxBodies(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 4)), np.zeros(0),
                     np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64))


@nb.njit(cache=True)
def turned(rotation, omega, t, out):
    """``out`` = R(omega t) @ ``rotation`` (Rodrigues' formula; omega in rad/s, t in s)."""
    wx = omega[0] * t
    wy = omega[1] * t
    wz = omega[2] * t
    th = math.sqrt(wx * wx + wy * wy + wz * wz)
    if th == 0.0:
        out[:, :] = rotation
        return
    kx = wx / th
    ky = wy / th
    kz = wz / th
    c = math.cos(th)
    s = math.sin(th)
    v = 1.0 - c
    r = np.empty((3, 3))
    r[0, 0] = c + kx * kx * v
    r[0, 1] = kx * ky * v - kz * s
    r[0, 2] = kx * kz * v + ky * s
    r[1, 0] = ky * kx * v + kz * s
    r[1, 1] = c + ky * ky * v
    r[1, 2] = ky * kz * v - kx * s
    r[2, 0] = kz * kx * v - ky * s
    r[2, 1] = kz * ky * v + kx * s
    r[2, 2] = c + kz * kz * v
    for a in range(3):
        for b in range(3):
            out[a, b] = (r[a, 0] * rotation[0, b] + r[a, 1] * rotation[1, b]
                         + r[a, 2] * rotation[2, b])


@nb.njit(cache=True)
def body_poses(bodies, t, centers, rotations):
    """Centres (M, 3) and rotations (M, 3, 3) of the boxes ``t`` s after the loop start."""
    for b in range(bodies.center.shape[0]):
        for a in range(3):
            centers[b, a] = bodies.center[b, a] + bodies.velocity[b, a] * t
        turned(bodies.rotation[b], bodies.omega[b], t, rotations[b])


@nb.njit(cache=True)
def _clear_slots(slot_body, shear_body, i):
    for k in range(slot_body.shape[1]):
        if slot_body[i, k] >= 0:
            slot_body[i, k] = -1
            shear_body[i, k, 0] = 0.0
            shear_body[i, k, 1] = 0.0
            shear_body[i, k, 2] = 0.0


# Contacts recorded per grain within one bodies_forces call (a grain touches at most the boxes
# meeting at a joint: 2-3 segments and a knuckle; more raises, see bodies_forces).
CONTACTS_PER_GRAIN = 8


# The body's boxes are binned on a grid in x-y over their reach (each box in every cell its
# bounding sphere, widened by the largest grain radius, overlaps), cells of this size (m):
# a grain then tests only the boxes of its cell. Of the order of the sandfish's segment
# widths and a 3 mm grain; a cell's boxes are few on both bodies.
BOX_GRID_CELL = 0.01


@nb.njit(cache=True)
def _box_grid(centers, bound, lo, hi, reach):
    """Boxes per x-y cell over [lo, hi] (m): (cell count along x and y, cell start, the box
    indices of each cell in increasing order). ``reach``: the largest grain radius (m)."""
    m = centers.shape[0]
    nx = max(1, int(math.ceil((hi[0] - lo[0]) / BOX_GRID_CELL)))
    ny = max(1, int(math.ceil((hi[1] - lo[1]) / BOX_GRID_CELL)))
    start = np.zeros(nx * ny + 1, np.int64)
    for pass_ in range(2):
        if pass_ == 1:
            for c in range(nx * ny):
                start[c + 1] += start[c]
            boxes = np.empty(start[nx * ny], np.int64)
            fill = start[:-1].copy()
        for b in range(m):
            r = bound[b] + reach
            x0 = max(0, int((centers[b, 0] - r - lo[0]) / BOX_GRID_CELL))
            x1 = min(nx - 1, int((centers[b, 0] + r - lo[0]) / BOX_GRID_CELL))
            y0 = max(0, int((centers[b, 1] - r - lo[1]) / BOX_GRID_CELL))
            y1 = min(ny - 1, int((centers[b, 1] + r - lo[1]) / BOX_GRID_CELL))
            for y in range(y0, y1 + 1):
                for x in range(x0, x1 + 1):
                    c = y * nx + x
                    if pass_ == 0:
                        start[c + 1] += 1
                    else:
                        boxes[fill[c]] = b
                        fill[c] += 1
    return nx, ny, start, boxes


@nb.njit(cache=True, parallel=True)
def _bodies_contacts(grains, bodies, centers, rotations, slot_body, shear_body, law, history,
                     dt, candidates, lo, grid, hit_body, hit_load, hit_count):
    """Per candidate grain ``candidates[c]`` (in parallel, each grain's own rows only): its
    contacts with the boxes of its grid cell (``grid``: :func:`_box_grid` over the boxes'
    reach from ``lo``) in box order; the grain's force and torque added, its history slots
    updated, and each contact's box index and load (force on the box, torque about its
    centre: 6) recorded in ``hit_body[c, k]``, ``hit_load[c, k]`` for the ordered reduction.
    ``hit_count[c]``: the contacts, or -1 if more than fit (the caller raises)."""
    pos, vel, omg, rad = grains.pos, grains.vel, grains.omg, grains.rad
    frc, trq = grains.frc, grains.trq
    half, bound = bodies.half_extents, bodies.bounding_radius
    v_b, w_b = bodies.velocity, bodies.omega
    n_slots = slot_body.shape[1]
    capacity = hit_body.shape[1]
    cells_x, cells_y, cell_start, cell_boxes = grid
    for c in nb.prange(candidates.shape[0]):
        i = candidates[c]
        hit_count[c] = 0
        ri = rad[i]
        gx = min(cells_x - 1, max(0, int((pos[i, 0] - lo[0]) / BOX_GRID_CELL)))
        gy = min(cells_y - 1, max(0, int((pos[i, 1] - lo[1]) / BOX_GRID_CELL)))
        cell = gy * cells_x + gx
        seen = 0
        count = 0
        for e in range(cell_start[cell], cell_start[cell + 1]):
            b = cell_boxes[e]
            dx = pos[i, 0] - centers[b, 0]
            dy = pos[i, 1] - centers[b, 1]
            dz = pos[i, 2] - centers[b, 2]
            lim = bound[b] + ri
            if dx * dx + dy * dy + dz * dz >= lim * lim:
                continue
            rot = rotations[b]
            touching, delta, nx, ny, nz, qx, qy, qz, _ = _box_contact(
                bodies.shape[b], half[b], rot, dx, dy, dz, ri)
            if not touching:
                continue
            # contact point on the box surface, from the box centre (world)
            rx = rot[0, 0] * qx + rot[0, 1] * qy + rot[0, 2] * qz
            ry = rot[1, 0] * qx + rot[1, 1] * qy + rot[1, 2] * qz
            rz = rot[2, 0] * qx + rot[2, 1] * qy + rot[2, 2] * qz
            usx = v_b[b, 0] + w_b[b, 1] * rz - w_b[b, 2] * ry
            usy = v_b[b, 1] + w_b[b, 2] * rx - w_b[b, 0] * rz
            usz = v_b[b, 2] + w_b[b, 0] * ry - w_b[b, 1] * rx
            k_slot = -1
            for k in range(n_slots):
                if slot_body[i, k] == b:
                    k_slot = k
                    break
            if k_slot < 0:
                for k in range(n_slots):
                    if slot_body[i, k] < 0 and not (seen >> k) & 1:
                        k_slot = k
                        break
            sx0 = 0.0
            sy0 = 0.0
            sz0 = 0.0
            if k_slot >= 0:
                sx0 = shear_body[i, k_slot, 0]
                sy0 = shear_body[i, k_slot, 1]
                sz0 = shear_body[i, k_slot, 2]
            wx = ri * omg[i, 0]
            wy = ri * omg[i, 1]
            wz = ri * omg[i, 2]
            vrx = vel[i, 0] - usx - (wy * nz - wz * ny)
            vry = vel[i, 1] - usy - (wz * nx - wx * nz)
            vrz = vel[i, 2] - usz - (wx * ny - wy * nx)
            hit, fx, fy, fz, cx, cy, cz, sx, sy, sz = contact_force(
                nx, ny, nz, delta, vrx, vry, vrz, law, history, dt, sx0, sy0, sz0)
            if k_slot >= 0:
                if hit:
                    slot_body[i, k_slot] = b
                    shear_body[i, k_slot, 0] = sx
                    shear_body[i, k_slot, 1] = sy
                    shear_body[i, k_slot, 2] = sz
                    seen |= 1 << k_slot
            if not hit:
                continue
            frc[i, 0] += fx
            frc[i, 1] += fy
            frc[i, 2] += fz
            trq[i, 0] -= ri * cx
            trq[i, 1] -= ri * cy
            trq[i, 2] -= ri * cz
            if count >= capacity:
                count = -1
                break
            hit_body[c, count] = b
            hit_load[c, count, 0] = fx
            hit_load[c, count, 1] = fy
            hit_load[c, count, 2] = fz
            hit_load[c, count, 3] = ry * fz - rz * fy
            hit_load[c, count, 4] = rz * fx - rx * fz
            hit_load[c, count, 5] = rx * fy - ry * fx
            count += 1
        hit_count[c] = count
        if count < 0:
            continue
        for k in range(n_slots):
            if not (seen >> k) & 1 and slot_body[i, k] >= 0:
                slot_body[i, k] = -1
                shear_body[i, k, 0] = 0.0
                shear_body[i, k, 1] = 0.0
                shear_body[i, k, 2] = 0.0


@nb.njit(cache=True)
def bodies_forces(grains, bodies, centers, rotations, slot_body, shear_body, law, history, dt,
                  load, reaction):
    """Add the contact forces between the grains and M rigid boxes at ``centers`` (M, 3, m) and
    ``rotations`` (M, 3, 3), moving as ``bodies`` (:class:`BoxBodies`) says.

    Each contact is the eq. 3.6 law (``law``, ``history``, ``dt`` as
    :func:`sandfish.dem.contact.contact_force`) at the closest point q of the box surface, with
    the box surface velocity v + omega x (q - c). ``slot_body`` (N, K) holds the box index of
    each of a grain's K history slots (-1: free) and ``shear_body`` (N, K, 3) their tangential
    displacements (m). ``load[b]`` gets the force (N, world, ``load[b, :3]``) and the torque
    about the box centre (N m, ``load[b, 3:]``) the grains exert on box ``b``; the grains get
    exactly minus that force (their torque from the tangential part, as on the rod), summed
    into ``reaction`` (3,) as well, so that ``load[:, :3].sum(0) + reaction`` is the momentum
    balance to round-off. Only the grains within the boxes' common bounding box are tried,
    each against the boxes of its cell of an x-y grid (:data:`BOX_GRID_CELL`), in box order;
    their contacts are found in parallel (each grain writes only its own rows) and summed into
    ``load`` and ``reaction`` serially in grain then box order: deterministic, the same bits
    on any number of threads, and as testing every grain against every box.
    Raises ValueError if a grain touches more than :data:`CONTACTS_PER_GRAIN` boxes.
    """
    m = centers.shape[0]
    n = grains.pos.shape[0]
    if m == 0:
        return
    bound = bodies.bounding_radius
    # one box around every box's bounding sphere: grains outside touch none
    lo = np.empty(3)
    hi = np.empty(3)
    for a in range(3):
        lo[a] = np.inf
        hi[a] = -np.inf
        for b in range(m):
            lo[a] = min(lo[a], centers[b, a] - bound[b])
            hi[a] = max(hi[a], centers[b, a] + bound[b])
    # the grains that reach into it, in grain order (the others lose their body history)
    pos, rad = grains.pos, grains.rad
    reach = 0.0
    inside = np.zeros(n, np.bool_)
    for i in range(n):
        ri = rad[i]
        reach = max(reach, ri)
        if (pos[i, 0] + ri < lo[0] or pos[i, 0] - ri > hi[0] or pos[i, 1] + ri < lo[1]
                or pos[i, 1] - ri > hi[1] or pos[i, 2] + ri < lo[2] or pos[i, 2] - ri > hi[2]):
            _clear_slots(slot_body, shear_body, i)
        else:
            inside[i] = True
    candidates = np.nonzero(inside)[0]
    grid = _box_grid(centers, bound, lo, hi, reach)
    count = candidates.shape[0]
    capacity = CONTACTS_PER_GRAIN
    hit_body = np.empty((count, capacity), np.int64)
    hit_load = np.empty((count, capacity, 6))
    hit_count = np.empty(count, np.int64)
    _bodies_contacts(grains, bodies, centers, rotations, slot_body, shear_body, law, history,
                     dt, candidates, lo, grid, hit_body, hit_load, hit_count)
    for c in range(count):
        hits = hit_count[c]
        if hits < 0:
            raise ValueError("a grain touches more boxes of the body than "
                             "CONTACTS_PER_GRAIN allows")
        for k in range(hits):
            b = hit_body[c, k]
            fx = hit_load[c, k, 0]
            fy = hit_load[c, k, 1]
            fz = hit_load[c, k, 2]
            reaction[0] += fx
            reaction[1] += fy
            reaction[2] += fz
            load[b, 0] -= fx
            load[b, 1] -= fy
            load[b, 2] -= fz
            load[b, 3] -= hit_load[c, k, 3]
            load[b, 4] -= hit_load[c, k, 4]
            load[b, 5] -= hit_load[c, k, 5]


@nb.njit(cache=True)
def bodies_overlap_mask(pos, rad, bodies):
    """True for every grain (centres ``pos``, radii ``rad``, m) touching or inside any box of
    ``bodies`` (:class:`BoxBodies`, at their ``center`` and ``rotation``)."""
    n = pos.shape[0]
    out = np.zeros(n, np.bool_)
    for b in range(bodies.center.shape[0]):
        rot = bodies.rotation[b]
        for i in range(n):
            if out[i]:
                continue
            d = pos[i] - bodies.center[b]
            if d[0] ** 2 + d[1] ** 2 + d[2] ** 2 >= (bodies.bounding_radius[b] + rad[i]) ** 2:
                continue
            p = rot.T @ d
            qx, qy, qz, inside, _ = closest_on_intruder(bodies.shape[b], bodies.half_extents[b],
                                                        p[0], p[1], p[2])
            dist = math.sqrt((p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2)
            out[i] = inside or dist < rad[i]
    return out
