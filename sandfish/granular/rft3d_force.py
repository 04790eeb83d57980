"""`Rft3dForce`: 3D resistive force on every surface facet of the geoms of one geom group.

Built once per model: every geom of geom group ``group`` (any body, any number of bodies or
robots, any names; box, sphere, capsule, cylinder, ellipsoid or mesh) is cut into surface
facets (:func:`sandfish.granular.facets.geom_facets` at ``resolution``). Evaluated from
``MjData``'s kinematics, each facet below the free surface that leads (its outward normal along
its velocity) feels Li, Zhang & Goldman 2013's stress in Treers et al. 2021's 3D form
(:mod:`sandfish.granular.rft3d`), regularised for an implicit step with its analytic velocity
Jacobian (:mod:`sandfish.granular.rft3d_law`).

The static part (vertical support). A rate-independent law regularised in speed cannot hold a
load at rest: it carries a weight only while it creeps, at a speed of the order of ``v_eps``
(a box resting on the bed would keep sinking at ~mm/s). Granular beds instead carry a load
below their yield stress elastically, with a small elastic deflection, and flow plastically at
the yield stress. So every facet has an anchor in the bed (world point, the facet's state):
the slip ``s = p - anchor`` is kept at ``|s| <= stick`` (the anchor is dragged along when the
facet moves further: plastic flow), and the law sees the velocity ``v + s / tau`` with
``tau = stick / (10 v_eps)``. While the facet slides, ``s / tau`` is ``10 v_eps`` along its
motion, the law's regularisation factor is ``h >= 0.995`` and the force is the plastic (RFT)
stress; at rest the elastic slip holds any load up to that stress, and the facet stops
(velocity decays on the time ``tau``; no creep). ``stick`` (m) is the bed's elastic deflection
at yield, default :data:`DEFAULT_STICK` = 0.1 mm (1/30 of a 3 mm grain); ``stick = 0`` removes
the static part. The anchors are updated at each evaluation from the evaluated state, before the
force, so evaluating twice at one state gives the same force and anchors; a facet above the
surface has none (NaN, as after :meth:`Rft3dForce.reset`). ``tau`` is 5 ms at the default
``v_eps`` = 2 mm/s: the elastic part is a spring of stiffness ``D / tau`` (``D`` the law's
damping), stable when treated explicitly for ``dt`` up to a few ``tau`` with the damping
implicit (the implicit step) and, under plain ``mj_step``, when ``dt`` is small against the
damping time (plugin README).

Frames and units: world frame, z up; SI (N, m, m/s, N/m^3). The generalised force and its
stiffness have the same form as :class:`sandfish.granular.GranularForce`'s, so the implicit
steps (:class:`sandfish.stepper.ImplicitStepper`) take either.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import mujoco
import numpy as np

from sandfish.granular.facets import geom_facets, inside_geom, refined_facets
from sandfish.granular.force import (
    BACKENDS,
    DEFAULT_GROUP,
    DEFAULT_V_EPS,
    V_EPS_MIN,
    check_group,
    dof_mask,
)
from sandfish.granular.rft3d import Rft3dMedium, RftCoefficients
from sandfish.granular.rft3d_law import facet_law, lateral_coefficient
from sandfish.validation import check_in_range, check_surface

__all__ = [
    "exposed_fraction",
    "DEFAULT_RESOLUTION",
    "DEFAULT_STICK",
    "STICK_MAX",
    "V_EPS_MAX",
    "FacetState",
    "Rft3dForce",
]

#: Facet resolution by default (sandfish.granular.facets: a box 6 x 4^2 = 96 facets, a
#: capsule 96, a sphere 32).
DEFAULT_RESOLUTION = 4
#: Largest resolution accepted (the plugin's too): a capsule at 64 has 24,576 facets.
RESOLUTION_MAX = 64
#: Sub-facets per facet side judged for cover (:func:`exposed_fraction`).
COVER_REFINE = 4
#: Largest v_eps accepted (m/s; the plugin's too): 50 x the fastest segment (0.2 m/s), and far
#: below where x^2 + v_eps^2 overflows (a hypothesis search found NaN at v_eps = 1.3e154).
V_EPS_MAX = 10.0
#: Elastic deflection of the bed at yield (m), the static part's (module docstring).
DEFAULT_STICK = 1e-4
#: Largest stick accepted (m): beyond a centimetre the "elastic" part would be the motion.
STICK_MAX = 1e-2
# How many v_eps the static part's velocity reaches at |s| = stick (tau = stick / (10 v_eps)):
# the law's factor h = x / sqrt(x^2 + v_eps^2) is 0.995 there.
_STICK_SPEED = 10.0


@dataclasses.dataclass(frozen=True)
class FacetState:
    """World-frame state and load of every facet at one instant.

    ``point`` (F, 3) m, ``normal`` (F, 3), ``depth`` (F,) m below the surface, ``force``
    (F, 3) N, ``loaded`` (F,) bool (below the surface and leading), ``geom`` (F,) geom id of
    each facet; ``geom_force`` (G, 3) N and ``geom_torque`` (G, 3) N m about the geom centre,
    per geom of :attr:`Rft3dForce.geom_ids`.
    """

    point: np.ndarray
    normal: np.ndarray
    depth: np.ndarray
    force: np.ndarray
    loaded: np.ndarray
    geom: np.ndarray
    geom_force: np.ndarray
    geom_torque: np.ndarray


def exposed_fraction(model: mujoco.MjModel, geom_ids, resolution: int) -> np.ndarray:
    """The exposed fraction (0-1) of every facet of ``geom_ids`` at ``resolution`` (geom order,
    then facet order): the share of its area not covered by the body itself, that is not
    inside or on another of ``geom_ids`` of the same kinematic tree at the model's reference
    pose ``qpos0`` (:func:`~sandfish.granular.facets.inside_geom`).

    The faces between touching segments of a chain and the overlapping ends of a chain of
    capsules lie inside the body, not on its surface, and get no force; a tapered chain keeps
    the exposed rim of a wider segment's face (as the rod law's exposed face area
    ``(w_i - w_{i+1}) h``). Each facet is judged by its :data:`COVER_REFINE`^2 sub-facets
    (:func:`~sandfish.granular.facets.refined_facets`), so a rim narrower than a facet is
    counted by area, not all or nothing.
    """
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    geom_ids = np.asarray(geom_ids)
    tree = model.body_rootid[model.geom_bodyid[geom_ids]]
    out = []
    for j, gid in enumerate(geom_ids):
        # RESOLUTION_MAX x COVER_REFINE = 256, the facets' own limit
        fine, parent = refined_facets(model, int(gid), resolution, COVER_REFINE)
        rot = data.geom_xmat[gid].reshape(3, 3)
        world = data.geom_xpos[gid] + fine.centroid @ rot.T
        covered = np.zeros(fine.count, dtype=bool)
        for i, other in enumerate(geom_ids):
            if i != j and tree[i] == tree[j]:
                open_ = ~covered
                covered[open_] = inside_geom(model, data, int(other), world[open_])
        total = np.bincount(parent, weights=fine.area)
        exposed = np.bincount(parent, weights=fine.area * ~covered, minlength=total.size)
        out.append(exposed / total)
    return np.concatenate(out)


def _check_zeta(zeta) -> float:
    if (isinstance(zeta, bool) or not isinstance(zeta, numbers.Real)
            or not (math.isfinite(zeta) and zeta > 0.0)):
        raise ValueError(f"zeta must be a finite number > 0 (N/m^3), got {zeta!r}")
    return float(zeta)


class Rft3dForce:
    """3D RFT on the facets of every geom of geom group ``group`` of a compiled model.

    Args:
      model: compiled ``MjModel``.
      medium: an :class:`~sandfish.granular.rft3d.Rft3dMedium`, or ``zeta`` in N/m^3 (Li 2013's
        N/cm^3 x 1e6) with the generic coefficients.
      z_surface: height (m, world z) of the free surface; depth = z_surface - z.
      v_eps: regularisation of the leading-surface rule, m/s, in [1e-6, 10].
      stick: the static part's elastic deflection at yield, m, in [0, 1e-2] (0: none).
      resolution: facet resolution, integer in [2, 64] (sandfish.granular.facets).
      group: MuJoCo geom group (integer in [0, 5]) whose geoms get the force.
      backend: "numba" (compiled, default) or "numpy" (the reference).

    Raises:
      ValueError: an empty group, a geom type without facets (plane, hfield, sdf), a mesh
        that is not closed, or a parameter out of its range.
    """

    def __init__(self, model: mujoco.MjModel, medium: Rft3dMedium | float, z_surface: float,
                 v_eps: float = DEFAULT_V_EPS, stick: float = DEFAULT_STICK,
                 resolution: int = DEFAULT_RESOLUTION, group: int = DEFAULT_GROUP,
                 backend: str = "numba"):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        self.model = model
        if not isinstance(medium, Rft3dMedium):
            medium = Rft3dMedium(zeta=_check_zeta(medium))
        self.medium = medium
        self.zeta = medium.zeta
        self.coefficients: RftCoefficients = medium.coefficients
        self.z_surface = check_surface(z_surface)
        for name, value in (("v_eps", v_eps), ("stick", stick)):
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ValueError(f"{name} must be a number (m/s, m), got {value!r}")
        self.v_eps = float(check_in_range("v_eps", v_eps, V_EPS_MIN, V_EPS_MAX, unit="m/s"))
        self.stick = float(check_in_range("stick", stick, 0.0, STICK_MAX, unit="m"))
        if (isinstance(resolution, bool) or not isinstance(resolution, numbers.Integral)
                or not 2 <= int(resolution) <= RESOLUTION_MAX):
            raise ValueError(f"resolution must be an integer in [2, {RESOLUTION_MAX}], got "
                             f"{resolution!r}")
        self.resolution = int(resolution)
        self.group = check_group(group)
        self.geom_ids = np.flatnonzero(model.geom_group == self.group)
        if self.geom_ids.size == 0:
            raise ValueError(f"no geom in geom group {self.group}: the granular force acts on "
                             f"the geoms of one group (group=..., plugin attribute 'group')")
        parts = [geom_facets(model, int(g), self.resolution) for g in self.geom_ids]
        centroid = np.concatenate([p.centroid for p in parts])
        normal = np.concatenate([p.normal for p in parts])
        area = np.concatenate([p.area for p in parts])
        index = np.repeat(np.arange(self.geom_ids.size), [p.count for p in parts])
        fraction = exposed_fraction(model, self.geom_ids, self.resolution)
        kept = fraction > 0.0
        self.centroid, self.normal = centroid[kept], normal[kept]
        self.area = area[kept] * fraction[kept]
        self.facet_index = index[kept]
        self.facet_geom = self.geom_ids[self.facet_index]
        #: Facets wholly inside the body (dropped) and the covered area (m^2) of all.
        self.n_covered = int(np.count_nonzero(~kept))
        self.covered_area = float(np.sum(area * (1.0 - fraction)))
        self.facet_body = model.geom_bodyid[self.facet_geom].copy()
        self.facet_root = model.body_rootid[self.facet_body].copy()
        self.n_facets = int(self.area.size)
        self.anchor = np.full((self.n_facets, 3), np.nan)
        a, b, c, d = self.coefficients.arrays()
        self._tilt = np.stack([a, b, c, d])
        self._alpha_y = lateral_coefficient(self.coefficients)
        self._q = np.zeros(model.nv)
        self._k = np.zeros((model.nv, model.nv))
        self._wrench = np.zeros((model.nbody, 6))
        self._comp = np.zeros((model.nbody, 6, 6))
        self._facet_force = np.zeros((self.n_facets, 3))
        self._dof_mask = dof_mask(model)  # (nbody, nv)

    def reset(self) -> None:
        """Forget the static part's anchors (as after construction): every facet unstuck."""
        self.anchor[:] = np.nan

    # --- evaluation ------------------------------------------------------------------------
    def _world(self, data):
        rot = data.geom_xmat[self.facet_geom].reshape(-1, 3, 3)
        point = data.geom_xpos[self.facet_geom] + np.einsum("fij,fj->fi", rot, self.centroid)
        normal = np.einsum("fij,fj->fi", rot, self.normal)
        return point, normal

    def _update_anchors(self, point, depth):
        """The static part's anchors from the facet points (module docstring); returns s."""
        above = depth <= 0.0
        reset = ~above & (np.isnan(self.anchor[:, 0]) | (self.stick == 0.0))
        self.anchor[reset] = point[reset]
        self.anchor[above] = np.nan
        slip = point - self.anchor
        slip[above] = 0.0
        length = np.linalg.norm(slip, axis=1)
        far = length > self.stick
        slip[far] *= (self.stick / length[far])[:, None]
        self.anchor[far] = point[far] - slip[far]
        return slip

    def _numpy(self, data, stiffness):
        point, normal = self._world(data)
        depth = self.z_surface - point[:, 2]
        slip = self._update_anchors(point, depth)
        tau_inv = _STICK_SPEED * self.v_eps / self.stick if self.stick > 0.0 else 0.0
        off = point - data.subtree_com[self.facet_root]
        cvel = data.cvel[self.facet_body]
        velocity = cvel[:, 3:] + np.cross(cvel[:, :3], off) + slip * tau_inv
        force, dmat = facet_law(normal, velocity, depth, self.area, self.zeta, self.v_eps,
                                self.coefficients, jacobian=stiffness)
        cdof = data.cdof
        # (F, nv, 3): velocity of each facet point per unit velocity of each dof
        jac = cdof[None, :, 3:] + np.cross(cdof[None, :, :3], off[:, None, :])
        jac *= self._dof_mask[self.facet_body][:, :, None]
        q = np.einsum("fdk,fk->d", jac, force)
        k = None
        if stiffness:
            jd = np.matmul(jac, dmat)  # (F, nv, 3)
            nv = self.model.nv
            k = jd.transpose(1, 0, 2).reshape(nv, -1) @ jac.transpose(1, 0, 2).reshape(nv, -1).T
        self._facet_force[:] = force
        return q, k

    def _numba(self, data, stiffness):
        from sandfish.granular.rft3d_kernel import rft3d_kernel

        m = self.model
        rft3d_kernel(self.facet_geom, self.facet_body, self.facet_root, self.centroid,
                     self.normal, self.area, self.anchor, data.geom_xpos, data.geom_xmat,
                     data.cvel, data.subtree_com, data.cdof, m.dof_bodyid, m.dof_parentid,
                     m.body_parentid, self.z_surface, self.zeta, self.v_eps, self.stick,
                     self._tilt, self._alpha_y, stiffness, self._q, self._k, self._wrench,
                     self._comp, self._facet_force)
        return self._q, (self._k if stiffness else None)

    def generalized(self, data: mujoco.MjData, stiffness: bool = True):
        """Generalised force Q (nv,) and, if ``stiffness``, K = -dQ/dqvel (nv, nv).

        ``data`` must hold the current state's kinematics (after ``mj_forward``, or inside a
        passive callback). Updates the static part's anchors from this state. With the numba
        backend the arrays are reused buffers (copy them to keep them).
        """
        if self.backend == "numba":
            return self._numba(data, stiffness)
        return self._numpy(data, stiffness)

    def facet_state(self, data: mujoco.MjData) -> FacetState:
        """Facet points, normals, depths and forces of the latest :meth:`generalized` call's
        state (``data`` must still hold that state's kinematics), with per-geom sums."""
        point, normal = self._world(data)
        depth = self.z_surface - point[:, 2]
        force = self._facet_force.copy()
        loaded = np.any(force != 0.0, axis=1)
        count = self.geom_ids.size
        geom_force = np.zeros((count, 3))
        geom_torque = np.zeros((count, 3))
        np.add.at(geom_force, self.facet_index, force)
        arm = point - data.geom_xpos[self.facet_geom]
        np.add.at(geom_torque, self.facet_index, np.cross(arm, force))
        return FacetState(point=point, normal=normal, depth=depth, force=force, loaded=loaded,
                          geom=self.facet_geom.copy(), geom_force=geom_force,
                          geom_torque=geom_torque)

    def apply(self, data: mujoco.MjData) -> FacetState:
        """Evaluate at ``data``'s state and write each geom's body wrench into
        ``data.xfrc_applied`` (force, then torque about the body's CoM; world frame, N, N m),
        replacing the rows of bodies that carry facets, for a user's own ``mj_step`` loop.

        Recomputes kinematics from qpos, qvel first (``mj_kinematics``, ``mj_comPos``,
        ``mj_comVel``); call it before every ``mj_step``. MuJoCo then applies the wrench
        explicitly: see the plugin README for the timestep that keeps that stable.
        """
        m = self.model
        mujoco.mj_kinematics(m, data)
        mujoco.mj_comPos(m, data)
        mujoco.mj_comVel(m, data)
        self.generalized(data, stiffness=False)
        state = self.facet_state(data)
        bodies = np.unique(self.facet_body)
        data.xfrc_applied[bodies] = 0.0
        arm = state.point - data.xipos[self.facet_body]
        np.add.at(data.xfrc_applied[:, :3], self.facet_body, state.force)
        torque = np.cross(arm, state.force)
        np.add.at(data.xfrc_applied[:, 3:], self.facet_body, torque)
        return state
