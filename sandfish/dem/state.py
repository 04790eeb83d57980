"""The named array structures the DEM kernels take: grain state, container, stepping numerics.

SI units, world frame (z up). These are plain :class:`typing.NamedTuple` s of numpy arrays and
scalars, which numba passes to compiled functions as structs; :class:`sandfish.dem.engine.DemSystem`
owns the arrays and validates them, the kernels trust it. The other structures live with their
kernels: :class:`sandfish.dem.neighbours.NeighbourList`, :class:`sandfish.dem.contact.ContactLaw`
and :class:`~sandfish.dem.contact.ContactLaws`, :class:`sandfish.dem.intruders.RodMotion`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["GrainArrays", "Container", "Stepping"]


class GrainArrays(NamedTuple):
    """Per-grain arrays (N grains, all float64, C order); the kernels update them in place.

    Attributes:
      pos: (N, 3) centres, m.
      vel: (N, 3) velocities, m/s.
      omg: (N, 3) angular velocities, rad/s.
      frc: (N, 3) contact forces, N.
      trq: (N, 3) contact torques, N m.
      rad: (N,) radii, m.
      inv_m: (N,) inverse masses, 1/kg (0 for a fixed grain).
      inv_i: (N,) inverse moments of inertia, 1/(kg m^2) (0 for a fixed grain).
      shear_wall: (N, 18) tangential displacement (m) on each of the six box faces.
      shear_rod: (N, 3) tangential displacement (m) on the intruder.
    """

    pos: np.ndarray
    vel: np.ndarray
    omg: np.ndarray
    frc: np.ndarray
    trq: np.ndarray
    rad: np.ndarray
    inv_m: np.ndarray
    inv_i: np.ndarray
    shear_wall: np.ndarray
    shear_rod: np.ndarray


class Container(NamedTuple):
    """The axis-aligned box [lo, hi] (m, (3,) arrays) and which of its faces are rigid walls
    (``walls``: (6,) bool, x-, x+, y-, y+, z-, z+)."""

    lo: np.ndarray
    hi: np.ndarray
    walls: np.ndarray


class Stepping(NamedTuple):
    """Numerics of the time integration.

    Attributes:
      dt: time step, s.
      gravity: (3,) acceleration, m/s^2 (world frame).
      skin: neighbour-list skin, m.
      viscous: global drag rate, 1/s (``-viscous m v``; > 0 only to quench beds).
      serial: True for the one-thread force path (see :func:`sandfish.dem.forces.particle_forces`).
    """

    dt: float
    gravity: np.ndarray
    skin: float
    viscous: float
    serial: bool
