"""`GranularForce`: the granular force on one model's segments, per physics step.

Built once per model (finds the box geoms of one MuJoCo geom group, orders them into chains
along the body tree, their side and exposed face areas, the head-drag factor, the dof ancestry
for Jacobians); evaluated from ``MjData``'s current kinematics. :meth:`GranularForce.generalized`
gives the generalised force and its stiffness for the implicit step (numba kernel, or the numpy
reference); :meth:`forces` gives per-segment vectors for plots and tests. World frame, SI units.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import mujoco
import numpy as np

from sandfish.granular.law import (
    cap_law,
    force_and_jacobian,
    rate_factor,
    safe_div,
    scale_normal,
    side_law,
)
from sandfish.media import Medium, get_medium
from sandfish.models.mjcf import GRANULAR_GEOM_GROUP
from sandfish.validation import check_in_range, check_surface

__all__ = [
    "DEFAULT_V_EPS",
    "V_EPS_MIN",
    "HEAD_DRAG_NUMERIC",
    "GranularForce",
    "SegmentForces",
    "BACKENDS",
    "DEFAULT_GROUP",
    "check_group",
    "dof_mask",
    "forces",
    "segment_chains",
]

# Velocity regularisation (m/s). Segment speeds while swimming are ~0.05-0.3 m/s (wave speed
# f * lambda at 0.5-4 Hz), so 2 mm/s leaves the speed-independent law untouched except within a
# few mm/s of rest; tests/test_stepper.py shows halving it changes the displacement < 1 %.
DEFAULT_V_EPS = 2e-3
# Smallest regularisation accepted (m/s), here, in the native plugin (SF_V_EPS_MIN in
# plugins/granular/granular_law.h) and in sandfish.scenario. Near rest the force acts as a damper
# of F_max / v_eps: at 1 um/s that is ~3e5 N s/m on a 0.3 g sandfish segment (3 mm LP), already
# a 1e9 1/s rate, and as v_eps^2 nears underflow the force at rest becomes 0/0 = NaN.
V_EPS_MIN = 1e-6

# Name of the MJCF <custom><numeric> carrying the cap-law factor of leading faces.
HEAD_DRAG_NUMERIC = "sandfish_head_drag"

# Geom group whose box geoms get the force unless told otherwise: the one the exported models
# put their segments in (sandfish/models/mjcf.py; the plugin default: plugins/granular/granular.c)
DEFAULT_GROUP = GRANULAR_GEOM_GROUP

# "numba": compiled kernel (sandfish.granular.kernel); "numpy": the vectorised reference.
BACKENDS = ("numba", "numpy")


@dataclasses.dataclass(frozen=True)
class SegmentForces:
    """Granular force on each segment at one instant (world frame, SI).

    Index i = ``GranularForce.geom_ids[i]`` (``segment_i`` for the exported models).

    Attributes:
      force: (N, 3) total force on each segment, N.
      side: (N, 3) side-law part (acts at the geom centre), N.
      cap: (N, 3) leading-face part (acts at the face centre), N.
      torque: (N, 3) torque of the cap part about the geom centre, N m.
      psi: (N,) angle between the centre velocity and the segment axis, rad in [0, pi/2].
      velocity: (N, 3) velocity of the geom centre, m/s.
      depth_factor: (N,) mean max(depth, 0) / reference depth over the geom's height.
      front_leading, back_leading: (N,) whether the exposed front / back face leads (and has
        non-zero area).
      thrust: (N,) force has a positive component along ``direction``.
      drag: (N,) force has a negative component along ``direction``.
      direction: (3,) unit swimming direction used for the thrust/drag split.
    """

    force: np.ndarray
    side: np.ndarray
    cap: np.ndarray
    torque: np.ndarray
    psi: np.ndarray
    velocity: np.ndarray
    depth_factor: np.ndarray
    front_leading: np.ndarray
    back_leading: np.ndarray
    thrust: np.ndarray
    drag: np.ndarray
    direction: np.ndarray


@dataclasses.dataclass
class _Evaluation:
    """Everything one evaluation computes; internal."""

    velocity: np.ndarray
    psi: np.ndarray
    depth_factor: np.ndarray
    side_force: np.ndarray
    side_d: np.ndarray
    face_force: np.ndarray
    face_d: np.ndarray
    face_leading: np.ndarray
    face_points: np.ndarray
    centres: np.ndarray


def _geom_label(model, gid: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(gid))
    return repr(name) if name else f"{int(gid)} (unnamed)"


def _body_label(model, bid: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(bid))
    return repr(name) if name else f"{int(bid)} (unnamed)"


def dof_mask(model: mujoco.MjModel) -> np.ndarray:
    """(nbody, nv) 1.0 where the dof moves the body (its joint is on the body or an ancestor),
    else 0.0: the mask of the point Jacobians built from ``cdof``."""
    ancestors = np.zeros((model.nbody, model.nbody), dtype=bool)
    for body in range(model.nbody):
        up = body
        while up > 0:
            ancestors[body, up] = True
            up = model.body_parentid[up]
    return ancestors[:, model.dof_bodyid].astype(float)


def check_group(group) -> int:
    """``group`` as an int after checking it is a MuJoCo geom group, 0 .. mjNGROUP - 1 = 5."""
    if (isinstance(group, bool) or not isinstance(group, numbers.Integral)
            or not 0 <= int(group) < mujoco.mjNGROUP):
        raise ValueError(f"group must be a MuJoCo geom group, an integer in [0, "
                         f"{mujoco.mjNGROUP - 1}], got {group!r}")
    return int(group)


def segment_chains(model: mujoco.MjModel, group: int = DEFAULT_GROUP):
    """The segments of ``model``: every box geom of geom group ``group``, ordered into chains.

    A chain is the selected geoms of one kinematic tree (same ``body_rootid``), ordered along
    its parent -> child path of bodies, head (nearest the root) first; chains follow the order
    of their root bodies. The rod law's end caps need each segment's neighbours in its chain
    (exposed front face ``(w_i - w_{i-1}) h``, back face ``(w_i - w_{i+1}) h``, ``w = 0``
    beyond a chain's ends; :class:`GranularForce`), so a tree's selected geoms must lie on one
    path of bodies, one geom per body. For the exported models (sandfish/models/mjcf.py:
    ``segment_i`` in body ``segment_i``, nested head to tail) this is ``segment_0 ..
    segment_{N-1}``, one chain.

    Returns:
      (geom ids (N,), chain index of each (N,), 0, 1, ... in order).
    Raises:
      ValueError: ``group`` not in [0, 5]; a geom of the group that is not a box; no geom in
        the group; two of its geoms on one body; a tree whose selected bodies branch.
    """
    group = check_group(group)
    ids = np.flatnonzero(model.geom_group == group)
    if ids.size == 0:
        raise ValueError(f"no geom in geom group {group}: the granular force acts on the box "
                         f"geoms of one group (GranularForce(group=...), plugin attribute "
                         f"'group'; the exported models use group {DEFAULT_GROUP})")
    for gid in ids:
        if model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_BOX:
            kind = mujoco.mjtGeom(int(model.geom_type[gid])).name.removeprefix("mjGEOM_")
            raise ValueError(f"geom {_geom_label(model, gid)} in geom group {group} is a "
                             f"{kind.lower()}: the rod law acts on boxes (put other geoms in "
                             "another group)")
    body = model.geom_bodyid[ids]
    root = model.body_rootid[body]
    # Parent ids are smaller than their children's (MuJoCo orders bodies parent first), so
    # sorting by (root, body) puts each tree's bodies in path order if they form a path.
    order = np.lexsort((body, root))
    ids, body, root = ids[order], body[order], root[order]
    chain = np.zeros(ids.size, dtype=int)
    for i in range(1, ids.size):
        if root[i] != root[i - 1]:
            chain[i] = chain[i - 1] + 1
            continue
        chain[i] = chain[i - 1]
        if body[i] == body[i - 1]:
            raise ValueError(f"geoms {_geom_label(model, ids[i - 1])} and "
                             f"{_geom_label(model, ids[i])} of geom group {group} share body "
                             f"{_body_label(model, body[i])}: the rod law's end caps need a "
                             "chain of segments, one geom per body")
        parent = model.body_parentid[body[i]]
        while parent > body[i - 1]:
            parent = model.body_parentid[parent]
        if parent != body[i - 1]:
            raise ValueError(f"the bodies of geom group {group} branch: body "
                             f"{_body_label(model, body[i - 1])} (geom "
                             f"{_geom_label(model, ids[i - 1])}) is not an ancestor of body "
                             f"{_body_label(model, body[i])} (geom {_geom_label(model, ids[i])}):"
                             " the rod law's end caps need a chain of segments (one parent -> "
                             "child path per tree)")
    return ids, chain


class GranularForce:
    """The granular force on one compiled model's segments, built once per model.

    The segments are every box geom of geom group ``group`` (:func:`segment_chains`: one chain
    per kinematic tree, head first, whatever the geoms' names); index i of the per-segment
    arrays is ``geom_ids[i]``.

    Args:
      model: compiled ``MjModel`` (the exported models, docs/architecture.md, have box geoms
        ``segment_0 .. segment_{N-1}`` in group ``DEFAULT_GROUP`` = 2, head first).
      medium: a :class:`~sandfish.media.Medium` or preset name.
      z_surface: height (m, world z) of the bed's free surface; depth = z_surface - z.
      v_eps: velocity regularisation, m/s (>= V_EPS_MIN = 1e-6).
      head_drag: cap-law factor of leading faces; ``None`` reads the model's
        ``<custom><numeric name="sandfish_head_drag">``, or 1 (flat head) if it has none.
      backend: "numba" (compiled kernel, default) or "numpy" (the reference) for
        :meth:`generalized`; both give the same numbers to round-off.
      group: MuJoCo geom group (integer in [0, 5]) whose box geoms get the force.

    Raises:
      ValueError: no geom in ``group``, a geom of ``group`` that is not a box, geoms of
        ``group`` that do not form chains along the body tree, or bad parameters.
    """

    def __init__(self, model: mujoco.MjModel, medium: Medium | str, z_surface: float,
                 v_eps: float = DEFAULT_V_EPS, head_drag: float | None = None,
                 backend: str = "numba", group: int = DEFAULT_GROUP):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        self.backend = backend
        self.model = model
        self.medium = get_medium(medium)
        self.z_surface = check_surface(z_surface)
        self.v_eps = float(check_in_range("v_eps", v_eps, V_EPS_MIN, math.inf, unit="m/s"))
        self.head_drag = self._head_drag(model, head_drag)

        self.group = check_group(group)
        self.geom_ids, self.chain_ids = segment_chains(model, self.group)
        self.body_ids = model.geom_bodyid[self.geom_ids].copy()
        self.n = len(self.geom_ids)
        half = model.geom_size[self.geom_ids].copy()
        self.half_sizes = half
        width, height = 2 * half[:, 1], 2 * half[:, 2]
        rod = self.medium.rod
        self.side_scale = (2 * half[:, 0]) * height / rod.side_area
        # neighbours in the chain; w = 0 beyond a chain's head and tail
        head = np.concatenate([[True], self.chain_ids[1:] != self.chain_ids[:-1]])
        tail = np.concatenate([self.chain_ids[1:] != self.chain_ids[:-1], [True]])
        w_prev = np.where(head, 0.0, np.roll(width, 1))
        w_next = np.where(tail, 0.0, np.roll(width, -1))
        self.front_area = np.clip(width - w_prev, 0.0, None) * height
        self.back_area = np.clip(width - w_next, 0.0, None) * height
        # Force points of the faces with non-zero exposed area: (segment, +1 front / -1 back).
        seg = np.concatenate([np.flatnonzero(self.front_area > 0),
                              np.flatnonzero(self.back_area > 0)])
        sign = np.concatenate([np.ones(np.count_nonzero(self.front_area > 0)),
                               -np.ones(np.count_nonzero(self.back_area > 0))])
        area = np.where(sign > 0, self.front_area[seg], self.back_area[seg])
        self.face_segment = seg
        self.face_sign = sign
        self.face_scale = area / rod.cap_area * self.head_drag

        # Which dofs move each segment body (ancestor-or-self), for Jacobians through cdof.
        self.dof_mask = dof_mask(model)[self.body_ids]
        self.root_ids = model.body_rootid[self.body_ids].copy()
        self._side_fit = np.array(self.medium.side.as_tuple())
        self._cap_fit = np.array(self.medium.cap.as_tuple())
        self._rate = np.array([self.medium.rate.linear, self.medium.rate.quadratic])
        self._q = np.zeros(model.nv)
        self._k = np.zeros((model.nv, model.nv))
        rows = 3 * (self.n + len(self.face_segment))
        self._work = (np.zeros((rows, model.nv)), np.zeros((rows, model.nv)),
                      np.zeros((self.n, 3, model.nv)))

    # --- construction helpers --------------------------------------------------------------
    @staticmethod
    def _head_drag(model, head_drag) -> float:
        if head_drag is None:
            nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, HEAD_DRAG_NUMERIC)
            if nid < 0:
                return 1.0
            head_drag = float(model.numeric_data[model.numeric_adr[nid]])
        v = float(head_drag)
        if not (math.isfinite(v) and 0.0 <= v <= 10.0):
            # above 1: a head stressed more than a flat one (the paper's 1.5 x in a dive); the
            # plugin accepts the same range
            raise ValueError(f"head_drag must lie in [0, 10] (1 = flat head), got {head_drag!r}")
        return v

    # --- evaluation ------------------------------------------------------------------------
    def _depth_factor(self, centres, rot):
        """(mean over the geom's vertical extent of max(z_surface - z, 0) / reference depth,
        submerged fraction of that extent)."""
        ez = np.einsum("nj,nj->n", np.abs(rot[:, 2, :]), self.half_sizes)  # vertical half-extent
        top = self.z_surface - (centres[:, 2] + ez)  # depth of the highest point
        bottom = self.z_surface - (centres[:, 2] - ez)  # depth of the lowest point
        partial = safe_div(np.maximum(bottom, 0.0) ** 2, 2.0 * (bottom - top))
        mean = np.where(top >= 0, 0.5 * (top + bottom), np.where(bottom <= 0, 0.0, partial))
        frac = np.where(top >= 0, 1.0, np.where(bottom <= 0, 0.0,
                                                safe_div(np.maximum(bottom, 0.0), bottom - top)))
        return mean / self.medium.reference_depth, frac

    def evaluate(self, data: mujoco.MjData) -> _Evaluation:
        """Forces and D = -dF/dv of every force point from ``data``'s kinematics.

        ``data`` must already hold the current state's ``geom_xpos``, ``geom_xmat``, ``cvel``
        and ``subtree_com`` (after ``mj_forward``, or inside a passive callback).
        """
        gid = self.geom_ids
        centres = data.geom_xpos[gid]
        rot = data.geom_xmat[gid].reshape(-1, 3, 3)
        e = rot[:, :, 0]
        cvel = data.cvel[self.body_ids]
        offset = centres - data.subtree_com[self.root_ids]
        v = cvel[:, 3:] + np.cross(cvel[:, :3], offset)
        u = np.einsum("ni,ni->n", v, e)
        w = v - u[:, None] * e
        m = np.sqrt(np.einsum("ni,ni->n", w, w))
        s = np.sqrt(u * u + m * m)
        w_hat = w * safe_div(1.0, m)[:, None]
        q = 1.0 / np.sqrt(s * s + self.v_eps**2)
        psi = np.arctan2(m, np.abs(u))
        depth, submerged = self._depth_factor(centres, rot)
        depth_m = depth * self.medium.reference_depth
        r, r_n = rate_factor(m, depth_m, submerged, self.medium.rate)
        side = scale_normal(side_law(u, m, s, q, self.medium.side), r, r_n, u, m, cap=False)
        side_force, side_d = force_and_jacobian(side, self.side_scale * depth, e, w, w_hat)

        f = self.face_segment
        leading = np.sign(u[f]) == self.face_sign
        r, r_n = rate_factor(np.abs(u[f]), depth_m[f], submerged[f], self.medium.rate)
        cap = scale_normal(cap_law(u[f], m[f], s[f], q[f], self.medium.cap), r, r_n, u[f], m[f],
                           cap=True)
        k_face = self.face_scale * depth[f] * leading
        face_force, face_d = force_and_jacobian(cap, k_face, e[f], w[f], w_hat[f])
        face_points = centres[f] + (self.face_sign * self.half_sizes[f, 0])[:, None] * e[f]
        return _Evaluation(v, psi, depth, side_force, side_d, face_force, face_d, leading,
                           face_points, centres)

    def point_jacobians(self, data: mujoco.MjData, points: np.ndarray,
                        segments: np.ndarray) -> np.ndarray:
        """Translational Jacobians (P, nv, 3) of world ``points`` fixed to ``segments``' bodies.

        Row d of point p is the velocity of the point per unit velocity of dof d, built from
        ``data.cdof`` (vectorised; equals ``mj_jac``'s ``jacp`` transposed).
        """
        cdof = data.cdof
        r = points - data.subtree_com[self.root_ids[segments]]
        jac = cdof[None, :, 3:] + np.cross(cdof[None, :, :3], r[:, None, :])
        return jac * self.dof_mask[segments][:, :, None]

    def generalized(self, data: mujoco.MjData, stiffness: bool = True):
        """Generalised granular force Q (nv,) and, if ``stiffness``, K = -dQ/dqvel (nv, nv).

        ``K = sum_i J_i^T D_i J_i`` over segment centres plus ``sum_f J_f^T D_f J_c(f)`` over
        faces (a cap force depends on its segment's centre velocity, acts at the face centre).
        ``data`` must hold the current state's kinematics (after ``mj_forward`` or inside a
        passive callback). With the numba backend the returned arrays are reused buffers:
        copy them to keep them past the next call.
        """
        if self.backend == "numba":
            return self._generalized_numba(data, stiffness)
        return self._generalized_numpy(data, stiffness)

    def _generalized_numba(self, data, stiffness):
        from sandfish.granular.kernel import generalized_kernel

        generalized_kernel(
            self.geom_ids, self.body_ids, self.root_ids, data.geom_xpos, data.geom_xmat,
            data.cvel, data.subtree_com, data.cdof, self.dof_mask, self.half_sizes,
            self.side_scale, self.face_segment, self.face_sign, self.face_scale,
            self.z_surface, self.medium.reference_depth, self.v_eps, self._side_fit,
            self._cap_fit, self._rate, stiffness, self._q, self._k, *self._work)
        return self._q, (self._k if stiffness else None)

    def _generalized_numpy(self, data, stiffness):
        ev = self.evaluate(data)
        seg = np.arange(self.n)
        jc = self.point_jacobians(data, ev.centres, seg)
        jf = self.point_jacobians(data, ev.face_points, self.face_segment)
        q = np.einsum("pdk,pk->d", jc, ev.side_force) + np.einsum("pdk,pk->d", jf, ev.face_force)
        if not stiffness:
            return q, None
        nv = self.model.nv
        jd = np.matmul(jc, ev.side_d)  # (N, nv, 3)
        k = jd.transpose(1, 0, 2).reshape(nv, -1) @ jc.transpose(1, 0, 2).reshape(nv, -1).T
        if len(self.face_segment):
            jfd = np.matmul(jf, ev.face_d)
            jcf = jc[self.face_segment]
            k += (jfd.transpose(1, 0, 2).reshape(nv, -1)
                  @ jcf.transpose(1, 0, 2).reshape(nv, -1).T)
        return q, k

    def forces(self, data: mujoco.MjData, direction=(1.0, 0.0, 0.0),
               refresh: bool = True) -> SegmentForces:
        """Per-segment granular forces of ``data``'s current state, for plots and tests.

        Args:
          data: the model's data.
          direction: swimming direction (world) for the thrust/drag split; normalised.
          refresh: first recompute positions and velocities of bodies from qpos, qvel
            (``mj_kinematics``, ``mj_comPos``, ``mj_comVel``) so a fresh or just-stepped
            ``MjData`` gives the current state's forces. State is not changed.
        """
        dvec = np.asarray(direction, dtype=float)
        norm = float(np.linalg.norm(dvec)) if dvec.shape == (3,) else 0.0
        if not (math.isfinite(norm) and norm > 0):
            raise ValueError(f"direction must be a non-zero 3-vector, got {direction!r}")
        dvec = dvec / norm
        if refresh:
            mujoco.mj_kinematics(self.model, data)
            mujoco.mj_comPos(self.model, data)
            mujoco.mj_comVel(self.model, data)
        ev = self.evaluate(data)
        cap = np.zeros((self.n, 3))
        torque = np.zeros((self.n, 3))
        np.add.at(cap, self.face_segment, ev.face_force)
        np.add.at(torque, self.face_segment,
                  np.cross(ev.face_points - ev.centres[self.face_segment], ev.face_force))
        total = ev.side_force + cap
        along = total @ dvec
        front = np.zeros(self.n, dtype=bool)
        back = np.zeros(self.n, dtype=bool)
        front[self.face_segment[(self.face_sign > 0) & ev.face_leading]] = True
        back[self.face_segment[(self.face_sign < 0) & ev.face_leading]] = True
        return SegmentForces(force=total, side=ev.side_force.copy(), cap=cap, torque=torque,
                             psi=ev.psi, velocity=ev.velocity, depth_factor=ev.depth_factor,
                             front_leading=front, back_leading=back, thrust=along > 0,
                             drag=along < 0, direction=dvec)


    def apply(self, data: mujoco.MjData, refresh: bool = True) -> SegmentForces:
        """Write the granular wrench of every segment's body into ``data.xfrc_applied``.

        For a user's own ``mj_step`` loop: each segment body's row (force, then torque about the
        body's centre of mass, world frame, N and N m) is replaced by the granular wrench of
        ``data``'s current state (side law at the geom centre, leading caps at their faces);
        other rows are left alone. MuJoCo then applies it as it applies any ``xfrc_applied``,
        explicitly: the near-rest granular damping needs a small timestep there (the sandfish
        2e-5 s, the robot 1e-4 s: plugins/granular/README.md, "The exported scenes' timestep"),
        as with :func:`sandfish.stepper.granular_callback`, which adds the same force to
        ``qfrc_passive`` instead. Call it before every ``mj_step``. Returns the forces written.

        Args:
          data: the model's data. refresh: first recompute positions and velocities from
            qpos, qvel (as :meth:`forces`).
        """
        sf = self.forces(data, refresh=refresh)
        centres = data.geom_xpos[self.geom_ids]
        arm = centres - data.xipos[self.body_ids]
        data.xfrc_applied[self.body_ids, :3] = sf.force
        data.xfrc_applied[self.body_ids, 3:] = np.cross(arm, sf.force) + sf.torque
        return sf


def forces(model: mujoco.MjModel, data: mujoco.MjData, medium: Medium | str, z_surface: float,
           v_eps: float = DEFAULT_V_EPS, direction=(1.0, 0.0, 0.0)) -> SegmentForces:
    """Per-segment granular forces of ``data``'s current state (see :class:`SegmentForces`)."""
    return GranularForce(model, medium, z_surface, v_eps).forces(data, direction=direction)
