"""Granular resistive force on the segments of a MuJoCo body: the Python reference.

Every physics step each segment geom ``segment_i`` (a box of class ``granular``, see
docs/architecture.md) gets the rod-drag force of the medium from its own current state:

* side law: ``psi`` = angle between the velocity at the geom centre and the geom's local x
  axis, ``F_par(psi)`` along ``-sign(v.x) x``, ``F_perp(psi)`` against the velocity component
  normal to the axis; both from :meth:`Medium.side_forces` times ``(2 hx * 2 hz) / rod.side_area``;
* leading faces: the exposed front face ``(w_i - w_{i-1}) h`` (``w_{-1} = 0``) leads when
  ``v.x > 0``, the exposed back face ``(w_i - w_{i+1}) h`` (``w_N = 0``) when ``v.x < 0``. A
  leading face gets :meth:`Medium.cap_forces` (normal part along ``-sign(v.x) x``, shear part
  against the lateral velocity) times ``area / rod.cap_area`` times the model's
  ``sandfish_head_drag``, applied at the face centre (``+-hx`` along x from the geom centre);
* depth: every force times the mean, over the geom's vertical extent, of
  ``max(z_surface - z, 0) / medium.reference_depth`` (zero above the free surface);
* regularisation: magnitudes times ``|v| / sqrt(|v|^2 + v_eps^2)``, so forces go smoothly to
  zero at rest (speed independent for ``|v| >> v_eps``).

Written without angles, the law is smooth away from ``v = 0`` and ``v.x = 0`` (where the
leading face switches). With ``u = v.x``, ``w = v - u x``, ``m = |w|``, ``s = |v|``,
``q = (s^2 + v_eps^2)^(-1/2)`` and the medium's eq. 20 constants, each surface's force is
``F = -k (alpha x + beta w)``:

  side: ``alpha = q (C_F u + C_L u|u| / (s + m))``,
        ``beta = q C_S gamma s / sqrt(s^2 + gamma^2 m^2)``;
  cap:  ``alpha = q C_S gamma u s / sqrt(s^2 + gamma^2 u^2)``,
        ``beta = q (C_F + C_L m / (s + |u|))``,

(the cap's ``F_perp(pi/2 - psi)`` and ``F_par(pi/2 - psi)`` of :meth:`Medium.cap_forces`), and
its velocity Jacobian ``D = -dF/dv`` is analytic (:meth:`GranularForce.evaluate`). The stable
step (:mod:`sandfish.stepper`) uses ``D`` to treat the force implicitly.

Frames and units: world frame (z up), SI (N, m, m/s). All quantities read from ``MjData``
must describe the current state: the stepper calls ``mj_forward`` first; :meth:`forces`
refreshes kinematics itself.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from sandfish.media import ForceFit, Medium, get_medium

__all__ = [
    "DEFAULT_V_EPS",
    "HEAD_DRAG_NUMERIC",
    "GranularForce",
    "SegmentForces",
    "SurfaceLaw",
    "forces",
]

# Velocity regularisation (m/s). Segment speeds while swimming are ~0.05-0.3 m/s (wave speed
# f * lambda at 0.5-4 Hz), so 2 mm/s leaves the speed-independent law untouched except within a
# few mm/s of rest; tests/test_stepper.py shows halving it changes the displacement < 1 %.
DEFAULT_V_EPS = 2e-3

# Name of the MJCF <custom><numeric> carrying the cap-law factor of leading faces.
HEAD_DRAG_NUMERIC = "sandfish_head_drag"

_SEGMENT = "segment_{}"


@dataclasses.dataclass(frozen=True)
class SurfaceLaw:
    """One surface's regularised law ``F = -k (alpha x + beta w)`` and its partials.

    All arrays have one entry per force point. ``alpha_u``, ``alpha_m`` are the partials of
    alpha by ``u`` and ``m``; ``m_beta_u``, ``m_beta_m`` are ``m`` times those of beta (finite
    as ``m -> 0``).
    """

    alpha: np.ndarray
    beta: np.ndarray
    alpha_u: np.ndarray
    alpha_m: np.ndarray
    m_beta_u: np.ndarray
    m_beta_m: np.ndarray


def _safe_div(num, den):
    """num / den, with 0 where den == 0 (the limits used at exactly zero speed)."""
    out = np.zeros(np.broadcast(num, den).shape)
    np.divide(num, den, out=out, where=den != 0)
    return out


def side_law(u, m, s, q, fit: ForceFit) -> SurfaceLaw:
    """Regularised side law (eq. 20 on the rod's length) at axial ``u`` and lateral ``m`` speeds.

    ``s = sqrt(u^2 + m^2)`` and ``q = 1 / sqrt(s^2 + v_eps^2)`` are passed in (m/s, s/m).
    At ``s = 0`` the perpendicular coefficient takes its sideways (psi = pi/2) limit.
    """
    c_s, c_f, c_l, g = fit.c_s, fit.c_f, fit.c_l, fit.gamma
    q3 = q**3
    au = np.abs(u)
    sm = s + m
    p = c_f * u + c_l * u * au * _safe_div(1.0, sm)
    p_u = c_f + c_l * au * (2.0 * _safe_div(1.0, sm) - u * u * _safe_div(1.0, s * sm * sm))
    p_m = -c_l * u * au * _safe_div(1.0, s * sm)
    alpha = q * p
    alpha_u = -q3 * u * p + q * p_u
    alpha_m = -q3 * m * p + q * p_m
    r = np.sqrt(s * s + g * g * m * m)
    b = np.where(s > 0, _safe_div(s, r), 1.0 / math.sqrt(1.0 + g * g))
    sr3 = s * r**3
    b_u = g * g * u * m * m * _safe_div(1.0, sr3)
    m_b_m = -g * g * m * m * u * u * _safe_div(1.0, sr3)
    k = c_s * g
    beta = k * q * b
    m_beta_u = k * m * (-q3 * u * b + q * b_u)
    m_beta_m = k * (-q3 * m * m * b + q * m_b_m)
    return SurfaceLaw(alpha, beta, alpha_u, alpha_m, m_beta_u, m_beta_m)


def cap_law(u, m, s, q, fit: ForceFit) -> SurfaceLaw:
    """Regularised end-cap law (eq. 20 at pi/2 - psi) for a face normal to the axis."""
    c_s, c_f, c_l, g = fit.c_s, fit.c_f, fit.c_l, fit.gamma
    q3 = q**3
    au = np.abs(u)
    r = np.sqrt(s * s + g * g * u * u)
    b = np.where(s > 0, _safe_div(s, r), 1.0 / math.sqrt(1.0 + g * g))
    sr3 = s * r**3
    b_u = -g * g * u * m * m * _safe_div(1.0, sr3)
    b_m = g * g * m * u * u * _safe_div(1.0, sr3)
    k = c_s * g
    alpha = k * q * u * b
    alpha_u = k * (-q3 * u * u * b + q * b + q * u * b_u)
    alpha_m = k * (-q3 * m * u * b + q * u * b_m)
    su = s + au
    inv_su = _safe_div(1.0, su)
    big_q = c_f + c_l * m * inv_su
    q_u = -c_l * m * np.sign(u) * _safe_div(1.0, s * su)
    q_m = c_l * (inv_su - m * m * _safe_div(1.0, s * su * su))
    beta = q * big_q
    m_beta_u = m * (-q3 * u * big_q + q * q_u)
    m_beta_m = m * (-q3 * m * big_q + q * q_m)
    return SurfaceLaw(alpha, beta, alpha_u, alpha_m, m_beta_u, m_beta_m)


def _force_and_jacobian(law: SurfaceLaw, k, e, w, w_hat):
    """World force -k (alpha e + beta w) and D = -dF/dv (3x3 per point) from a SurfaceLaw."""
    kk = k[:, None]
    force = -kk * (law.alpha[:, None] * e + law.beta[:, None] * w)
    ee = e[:, :, None] * e[:, None, :]
    d = (law.alpha_u[:, None, None] * ee
         + law.alpha_m[:, None, None] * (e[:, :, None] * w_hat[:, None, :])
         + law.beta[:, None, None] * (np.eye(3) - ee)
         + law.m_beta_u[:, None, None] * (w_hat[:, :, None] * e[:, None, :])
         + law.m_beta_m[:, None, None] * (w_hat[:, :, None] * w_hat[:, None, :]))
    return force, kk[:, :, None] * d


@dataclasses.dataclass(frozen=True)
class SegmentForces:
    """Granular force on each segment at one instant (world frame, SI). Index i = segment_i.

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


def _check_positive(name, value, allowed="> 0"):
    v = float(value)
    if not (math.isfinite(v) and v > 0):
        raise ValueError(f"{name} must be finite and {allowed}, got {value!r}")
    return v


class GranularForce:
    """The granular force on one compiled model's segments, built once per model.

    Args:
      model: compiled ``MjModel`` following docs/architecture.md (box geoms ``segment_0 ..
        segment_{N-1}``, head first).
      medium: a :class:`~sandfish.media.Medium` or preset name.
      z_surface: height (m, world z) of the bed's free surface; depth = z_surface - z.
      v_eps: velocity regularisation, m/s (> 0).
      head_drag: cap-law factor of leading faces; ``None`` reads the model's
        ``<custom><numeric name="sandfish_head_drag">``, or 1 (flat head) if it has none.

    Raises:
      ValueError: no segment geoms, a segment geom that is not a box, or bad parameters.
    """

    def __init__(self, model: mujoco.MjModel, medium: Medium | str, z_surface: float,
                 v_eps: float = DEFAULT_V_EPS, head_drag: float | None = None):
        self.model = model
        self.medium = get_medium(medium)
        z = float(z_surface)
        if not math.isfinite(z):
            raise ValueError(f"z_surface must be a finite height in m, got {z_surface!r}")
        self.z_surface = z
        self.v_eps = _check_positive("v_eps", v_eps, "> 0 m/s")
        self.head_drag = self._head_drag(model, head_drag)

        self.geom_ids = self._segment_geoms(model)
        self.body_ids = model.geom_bodyid[self.geom_ids].copy()
        self.n = len(self.geom_ids)
        half = model.geom_size[self.geom_ids].copy()
        self.half_sizes = half
        width, height = 2 * half[:, 1], 2 * half[:, 2]
        rod = self.medium.rod
        self.side_scale = (2 * half[:, 0]) * height / rod.side_area
        w_prev = np.concatenate([[0.0], width[:-1]])
        w_next = np.concatenate([width[1:], [0.0]])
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
        ancestors = np.zeros((model.nbody, model.nbody), dtype=bool)
        for b in range(model.nbody):
            a = b
            while a > 0:
                ancestors[b, a] = True
                a = model.body_parentid[a]
        self.dof_mask = ancestors[self.body_ids][:, model.dof_bodyid].astype(float)
        self.root_ids = model.body_rootid[self.body_ids].copy()

    # --- construction helpers --------------------------------------------------------------
    @staticmethod
    def _segment_geoms(model) -> np.ndarray:
        ids = []
        while True:
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, _SEGMENT.format(len(ids)))
            if gid < 0:
                break
            ids.append(gid)
        if not ids:
            raise ValueError("model has no geom named segment_0: see docs/architecture.md")
        ids = np.array(ids)
        bad = ids[model.geom_type[ids] != mujoco.mjtGeom.mjGEOM_BOX]
        if bad.size:
            name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(bad[0]))
            raise ValueError(f"granular geom {name!r} must be a box, got geom type "
                             f"{int(model.geom_type[bad[0]])}")
        return ids

    @staticmethod
    def _head_drag(model, head_drag) -> float:
        if head_drag is None:
            nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, HEAD_DRAG_NUMERIC)
            if nid < 0:
                return 1.0
            head_drag = float(model.numeric_data[model.numeric_adr[nid]])
        v = float(head_drag)
        if not (math.isfinite(v) and 0.0 <= v <= 1.0):
            raise ValueError(f"head_drag must lie in [0, 1] (1 = flat head), got {head_drag!r}")
        return v

    # --- evaluation ------------------------------------------------------------------------
    def _depth_factor(self, centres, rot):
        """Mean over the geom's vertical extent of max(z_surface - z, 0) / reference depth."""
        ez = np.einsum("nj,nj->n", np.abs(rot[:, 2, :]), self.half_sizes)  # vertical half-extent
        top = self.z_surface - (centres[:, 2] + ez)  # depth of the highest point
        bottom = self.z_surface - (centres[:, 2] - ez)  # depth of the lowest point
        partial = _safe_div(np.maximum(bottom, 0.0) ** 2, 2.0 * (bottom - top))
        mean = np.where(top >= 0, 0.5 * (top + bottom), np.where(bottom <= 0, 0.0, partial))
        return mean / self.medium.reference_depth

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
        w_hat = w * _safe_div(1.0, m)[:, None]
        q = 1.0 / np.sqrt(s * s + self.v_eps**2)
        psi = np.arctan2(m, np.abs(u))
        depth = self._depth_factor(centres, rot)

        side = side_law(u, m, s, q, self.medium.side)
        side_force, side_d = _force_and_jacobian(side, self.side_scale * depth, e, w, w_hat)

        f = self.face_segment
        leading = np.sign(u[f]) == self.face_sign
        cap = cap_law(u[f], m[f], s[f], q[f], self.medium.cap)
        k_face = self.face_scale * depth[f] * leading
        face_force, face_d = _force_and_jacobian(cap, k_face, e[f], w[f], w_hat[f])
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
        """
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


def forces(model: mujoco.MjModel, data: mujoco.MjData, medium: Medium | str, z_surface: float,
           v_eps: float = DEFAULT_V_EPS, direction=(1.0, 0.0, 0.0)) -> SegmentForces:
    """Per-segment granular forces of ``data``'s current state (see :class:`SegmentForces`)."""
    return GranularForce(model, medium, z_surface, v_eps).forces(data, direction=direction)
