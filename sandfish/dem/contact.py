"""The contact law of the DEM at one contact (paper eq. 3.6, table S1), as inline numba helpers.

SI units, world frame (z up). For overlap ``delta > 0`` (m)::

    F_n = max(0, k delta^(3/2) - G_n v_n delta^(1/2))
    |F_t| <= mu F_n, against the slip

``v_n`` is the normal relative velocity (m/s, positive when the surfaces separate), ``v_t`` the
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
  ``tangential no_history``, the law of the speed comparison with LIGGGHTS in
  :mod:`sandfish.bench.dem`; it creeps under static load.

The time step is not part of the law: :func:`contact_force` takes the slip time ``dt`` (s) that
advances the spring separately (0 to evaluate forces without advancing it).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numba as nb

__all__ = ["CONTACT_VERSION", "ContactLaw", "ContactLaws", "contact_force"]

# Written into every rod-drag table and bed checkpoint and compared on reuse: bump it when the
# contact law changes, so that results of another law are never mixed in.
CONTACT_VERSION = "eq3.6+tangential-spring-v2"


class ContactLaw(NamedTuple):
    """Constants of eq. 3.6 for one kind of contact (all floats; numba passes them as a
    homogeneous tuple of five doubles, by value).

    Attributes:
      stiffness: k, N m^-3/2 (table S1 hardness).
      normal_damping: G_n, kg m^-1/2 s^-1 (table S1).
      tangential_damping: G_t, kg m^-1/2 s^-1 (:class:`sandfish.dem.presets.DemPreset`).
      tangential_stiffness: K_t, N m^-3/2, the spring of ``history`` (0 without it).
      friction: mu, Coulomb coefficient.
    """

    stiffness: float
    normal_damping: float
    tangential_damping: float
    tangential_stiffness: float
    friction: float


class ContactLaws(NamedTuple):
    """The laws of the three kinds of contact and the tangential regularisation.

    Attributes:
      pair: grain-grain :class:`ContactLaw`.
      wall: grain-wall law.
      rod: grain-intruder law.
      history: True for the tangential spring, False for the viscous ``no_history`` law.
    """

    pair: ContactLaw
    wall: ContactLaw
    rod: ContactLaw
    history: bool


@nb.njit(cache=True, inline="always")
def contact_force(nx, ny, nz, delta, vrx, vry, vrz, law, history, dt, sx, sy, sz):
    """Eq. 3.6 at one contact of overlap ``delta`` > 0 (m) along the unit normal n (world frame,
    pointing at the grain the force acts on), with relative contact-point velocity v_r (m/s) of
    that grain and tangential displacement s (m; ignored unless ``history``), advanced by ``dt``
    (s) of slip.

    ``law``: a :class:`ContactLaw`. Returns (touching, F_x, F_y, F_z, c_x, c_y, c_z, s_x, s_y,
    s_z): force on the grain (N), ``c = n x F_t`` (N; the torque on the grain is -r c), and the
    updated displacement (m; zero once the contact carries no force).
    """
    k = law.stiffness
    gn = law.normal_damping
    gt = law.tangential_damping
    kt = law.tangential_stiffness
    mu = law.friction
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
