"""Time integration of the DEM (numba): velocity Verlet and the step loop.

SI units, world frame (z up). Each step is LIGGGHTS's ``fix nve/sphere`` splitting: half kick
of the velocities and angular velocities (v += dt/2 a, omega += dt/2 alpha), drift (x += dt v),
forces at the new positions, closing half kick. The closing half kick of one step shares a pass
over the grains with the opening half kick and the drift of the next (same operations, same
order). The half list (:mod:`sandfish.dem.neighbours`) is rebuilt when a grain has moved more
than half the skin since the last build; forces come from :mod:`sandfish.dem.forces` (grains,
walls) and :mod:`sandfish.dem.intruders` (the rod; the boxes of a swimming body).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from sandfish.dem.forces import ForceScratch, new_scratch, particle_forces
from sandfish.dem.intruders import N_FACES, bodies_forces, body_poses, intruder_forces
from sandfish.dem.neighbours import rebuild_list, reverse_list

__all__ = ["forces_now", "run"]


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
def forces_now(grains, nlist, box, rod, laws, skin, serial, bodies, slot_body, shear_body,
               body_load, reaction):
    """Forces at the current state with a fresh list: ``grains.frc``/``grains.trq`` from the
    grains, walls, (if ``rod.on``) the intruder at ``rod.center`` and the boxes of ``bodies``
    at their start poses (their load into ``body_load``, M x 6, the grains' share into
    ``reaction``, 3); tangential displacements
    carried over, not advanced. Structures as :func:`run`. Returns the new
    :class:`sandfish.dem.neighbours.NeighbourList`.
    """
    history = laws.history
    current, rstart, rq = rebuild_list(grains.pos, grains.rad, box.lo, box.hi, skin, nlist,
                                       history)
    particle_forces(grains, current, new_scratch(grains.pos.shape[0], rstart, rq), box, laws,
                    0.0, skin, serial)
    if rod.on:
        intruder_forces(grains, rod, rod.center, laws.rod, history, 0.0,
                        np.zeros((N_FACES, 3)))
    if bodies.center.shape[0] > 0:
        body_load[:, :] = 0.0
        reaction[:] = 0.0
        bodies_forces(grains, bodies, bodies.center, bodies.rotation, slot_body, shear_body,
                      laws.rod, history, 0.0, body_load, reaction)
    return current


@nb.njit(cache=True)
def run(grains, nlist, box, rod, laws, stepping, nsteps, face_sum, bodies, slot_body,
        shear_body, body_sum, reaction_sum, list_ref, keep_list):
    """Advance ``nsteps`` velocity-Verlet steps.

    ``grains``: :class:`sandfish.dem.state.GrainArrays`, updated in place; ``grains.frc`` and
    ``grains.trq`` must hold the forces at the current state on entry (:func:`forces_now`);
    they hold those at the final state on exit. ``nlist``: the
    :class:`sandfish.dem.neighbours.NeighbourList` on entry (rebuilt here first, its
    tangential displacements carried over). ``box``: :class:`sandfish.dem.state.Container`.
    ``rod``: :class:`sandfish.dem.intruders.RodMotion`; with ``rod.on`` the intruder starts at
    ``rod.center`` and moves at ``rod.velocity``; ``face_sum`` (6 x 3, N) accumulates the
    per-face intruder forces summed over the steps (divide by ``nsteps`` for the time
    average). ``laws``: :class:`sandfish.dem.contact.ContactLaws`. ``stepping``:
    :class:`sandfish.dem.state.Stepping` (dt, gravity, skin, the quench drag ``viscous``,
    ``serial`` for one thread, see :func:`sandfish.dem.forces.particle_forces`).
    ``bodies``: :class:`sandfish.dem.intruders.BoxBodies` (M boxes, M = 0 for none) moved
    kinematically from their start poses; ``slot_body``/``shear_body`` their contact history
    (:func:`sandfish.dem.intruders.bodies_forces`); ``body_sum`` (M x 6) accumulates each box's
    force (N) and torque about its centre (N m) summed over the steps, ``reaction_sum`` (3) the
    force the boxes put on the grains, summed likewise.
    ``list_ref`` (N, 3): the positions at which ``nlist`` was built; with ``keep_list`` the
    list is kept on entry (rebuilt, as within the loop, once a grain has moved more than half
    the skin since then), else rebuilt on entry. Keeping it makes a run of many short calls
    (the coupled body's exchanges of a few steps) cost what one long call does (measured: 40
    calls of 10 steps rebuilding on entry cost 1.7-1.8x one call of 400 on the tiny rod-drag
    bed); the pairs are then summed in the order of the older build.
    Returns (neighbour-list builds, the NeighbourList, the positions it was built at) for the
    next call.
    """
    pos, vel, omg, frc, trq = grains.pos, grains.vel, grains.omg, grains.frc, grains.trq
    rad, inv_m, inv_i = grains.rad, grains.inv_m, grains.inv_i
    dt, g, skin, viscous, serial = (stepping.dt, stepping.gravity, stepping.skin,
                                    stepping.viscous, stepping.serial)
    history = laws.history
    n = pos.shape[0]
    half_dt = 0.5 * dt
    if keep_list and list_ref.shape[0] == n:
        current = nlist
        rstart, rq = reverse_list(n, nlist.start, nlist.index)
        ref = list_ref.copy()
        builds = 0
    else:
        current, rstart, rq = rebuild_list(pos, rad, box.lo, box.hi, skin, nlist, history)
        ref = pos.copy()
        builds = 1
    scratch = new_scratch(n, rstart, rq)
    disp2 = np.empty(n)
    center = np.empty(3)
    face_step = np.zeros((N_FACES, 3))
    damp = math.exp(-viscous * dt) if viscous > 0.0 else 1.0
    n_bodies = bodies.center.shape[0]
    body_centers = bodies.center.copy()
    body_rotations = bodies.rotation.copy()
    body_step = np.zeros((n_bodies, 6))
    for step in range(nsteps):
        moved = _kick_drift(pos, vel, omg, frc, trq, inv_m, inv_i, g, half_dt,
                            1 if step == 0 else 2, damp, dt, ref, disp2)
        if moved > 0.5 * skin:
            current, rstart, rq = rebuild_list(pos, rad, box.lo, box.hi, skin, current,
                                               history)
            m = rq.shape[0]
            scratch = ForceScratch(rstart, rq, np.empty((6, m)), np.empty(m, np.bool_),
                                   scratch.own, scratch.acc)
            ref[:, :] = pos
            builds += 1
        particle_forces(grains, current, scratch, box, laws, dt, skin, serial)
        if rod.on:
            for a in range(3):
                center[a] = rod.center[a] + rod.velocity[a] * (step + 1) * dt
            face_step[:, :] = 0.0
            intruder_forces(grains, rod, center, laws.rod, history, dt, face_step)
            face_sum += face_step
        if n_bodies > 0:
            body_poses(bodies, (step + 1) * dt, body_centers, body_rotations)
            body_step[:, :] = 0.0
            bodies_forces(grains, bodies, body_centers, body_rotations, slot_body, shear_body,
                          laws.rod, history, dt, body_step, reaction_sum)
            body_sum += body_step
    if nsteps > 0:
        _kick(vel, omg, frc, trq, inv_m, inv_i, g, half_dt)
    return builds, current, ref
