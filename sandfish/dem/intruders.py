"""Contacts of the grains with a rigid intruder (the dragged rod) moved kinematically (numba).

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

__all__ = ["N_FACES", "SHAPE_BOX", "SHAPE_CYLINDER", "RodMotion", "closest_on_intruder",
           "intruder_forces", "intruder_overlap_mask"]

# Faces of the rigid intruder, in the order the face-force accumulator stores them. For the
# square rod: the two end caps (+x, -x of the rod frame), then the four sides (+y, -y, +z, -z).
# For the cylinder: the caps, then its mantle split by the dominant direction of the contact
# normal in the same four quadrants.
N_FACES = 6
SHAPE_BOX = 0
SHAPE_CYLINDER = 1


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
