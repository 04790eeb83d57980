"""The inertia-free swimmer: rigid motion from zero net granular force and torque at every instant.

Granular resistive forces dwarf inertia for sand-swimmers (the 16 g sandfish carries ~0.1 N per
segment against ~1e-4 N of inertial force per segment), so for a commanded body shape the
body's rigid motion in the plane (forward, lateral, yaw) is the one for which the resistive
forces on all segments sum to zero force and zero torque at every instant. This module solves
that for the same discretised body and force law as the MuJoCo simulation, integrates the pose
and reports the same metrics: an independent cross-check of :func:`sandfish.swim.simulate`, and
a way to see what recoil does to eta (``recoil=False`` holds yaw and lateral motion, which is
what the paper's RFT assumes).

Frames: the *shape frame* has its origin at the body's centre of mass and its x axis along the
length-weighted mean segment direction; the commanded shape is expressed there. The world frame
starts aligned with the shape frame at t = 0; the swimmer moves toward +x (head first).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
from scipy import optimize

from sandfish.granular.law import cap_law, side_law
from sandfish.media import Medium, get_medium
from sandfish.validation import check_in_range, check_positive

__all__ = ["PlanarBody", "InertiaFreeResult", "planar_shape", "point_forces", "swim"]


@dataclasses.dataclass(frozen=True)
class PlanarBody:
    """A chain of rigid box segments, head first. Arrays of length N, SI units.

    Attributes:
      lengths, widths, heights: segment box dimensions (m).
      masses: segment masses (kg); only the centre of mass uses them.
      head_drag: factor on the cap law of leading faces (1 flat, 0.3 tapered; see media).
    """

    lengths: np.ndarray
    widths: np.ndarray
    heights: np.ndarray
    masses: np.ndarray
    head_drag: float = 1.0

    @property
    def n_segments(self) -> int:
        return len(self.lengths)

    @property
    def length(self) -> float:
        return float(np.sum(self.lengths))

    def face_areas(self) -> tuple[np.ndarray, np.ndarray]:
        """Exposed front and back face areas (m^2): steps of width between neighbours."""
        w = np.asarray(self.widths)
        front = np.maximum(w - np.concatenate([[0.0], w[:-1]]), 0.0) * self.heights
        back = np.maximum(w - np.concatenate([w[1:], [0.0]]), 0.0) * self.heights
        return front, back

    @classmethod
    def from_spec(cls, spec) -> PlanarBody:
        """From a :class:`sandfish.models.BodySpec` (duck-typed: arrays of segment dims)."""
        return cls(np.asarray(spec.segment_lengths, float), np.asarray(spec.segment_widths, float),
                   np.asarray(spec.segment_heights, float), np.asarray(spec.segment_masses, float),
                   float(spec.head_drag))


def planar_shape(body: PlanarBody, joint_angles: np.ndarray):
    """Segment centres, axis angles and face points in the shape frame.

    Args:
      joint_angles: (N-1,) hinge angles (rad); positive turns the tail-side segment CCW.
    Returns:
      centres (N, 2), angles (N,), fronts (N, 2), backs (N, 2): positions in m, angles in rad.
    """
    angles = np.concatenate([[0.0], np.cumsum(joint_angles)])
    tangents = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    half = 0.5 * body.lengths[:, None] * tangents
    # c_{i+1} = c_i - half_i - half_{i+1}, with c_0 = 0
    steps = -(half[:-1] + half[1:])
    centres = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    com = np.sum(body.masses[:, None] * centres, axis=0) / np.sum(body.masses)
    mean_angle = np.sum(body.lengths * angles) / body.length
    c, s = math.cos(-mean_angle), math.sin(-mean_angle)
    rot = np.array([[c, -s], [s, c]])
    centres = (centres - com) @ rot.T
    angles = angles - mean_angle
    tangents = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    half = 0.5 * body.lengths[:, None] * tangents
    return centres, angles, centres + half, centres - half


def point_forces(velocities, angles, side_k, cap_k_front, cap_k_back, medium: Medium,
                 v_eps: float):
    """Planar resistive forces (N): side law at segment centres, cap law on exposed faces.

    The per-surface law is :mod:`sandfish.granular.law`'s (the MuJoCo force's own), so the two
    swimmers differ only in dynamics. As there, a face's force depends on its segment's centre
    velocity and acts at the face centre; a front face leads when the centre moves forward along
    the axis, a back face when it moves backward.

    Args:
      velocities: (N, 2) segment-centre velocities (m/s).
      angles: (N,) axis angles (rad).
      side_k: (N,) side-law factors (segment side area / rod side area x depth factor).
      cap_k_front, cap_k_back: (N,) cap-law factors of the exposed faces (area / rod cap area x
        head drag x depth factor).
    Returns:
      (side (N, 2), front (N, 2), back (N, 2)) forces in the frame of the velocities.
    """
    e = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    v = np.asarray(velocities, dtype=float)
    u = np.sum(v * e, axis=-1)
    w = v - u[:, None] * e
    m = np.linalg.norm(w, axis=-1)
    speed = np.hypot(u, m)
    q = 1.0 / np.sqrt(speed * speed + v_eps * v_eps)

    def force(law, k):
        return -k[:, None] * (law.alpha[:, None] * e + law.beta[:, None] * w)

    side = force(side_law(u, m, speed, q, medium.side), side_k)
    cap = cap_law(u, m, speed, q, medium.cap)
    front = force(cap, cap_k_front * (u > 0))
    back = force(cap, cap_k_back * (u < 0))
    return side, front, back


@dataclasses.dataclass
class InertiaFreeResult:
    """Trajectory and metrics of an inertia-free swim.

    Attributes:
      time: (T,) s. com: (T, 2) world CoM (m). heading: (T,) yaw of the shape frame (rad).
      body_velocity: (T, 3) shape-frame (u_x, u_y, omega) in m/s, m/s, rad/s.
      v_x: mean forward speed (m/s) over whole cycles. eta: v_x / (f lambda).
      wavelength: lambda (m) of the commanded shape (from :mod:`sandfish.kinematics`' fit when
        given, else the caller's). speed_per_cycle: v_x / (f L) in bl/cycle.
      yaw_amplitude_deg: half peak-to-peak heading over the averaged cycles.
      lateral_amplitude: half peak-to-peak lateral CoM excursion (m).
    """

    time: np.ndarray
    com: np.ndarray
    heading: np.ndarray
    body_velocity: np.ndarray
    v_x: float
    eta: float
    wavelength: float
    speed_per_cycle: float
    yaw_amplitude_deg: float
    lateral_amplitude: float
    recoil: bool


def _centre_velocities(u, centres, dcentres):
    """Shape-frame velocities of the segment centres for body velocity u = (u_x, u_y, omega)."""
    ux, uy, om = u
    return np.stack([ux - om * centres[:, 1], uy + om * centres[:, 0]], axis=-1) + dcentres


def _net_wrench(forces, points):
    total = np.zeros(3)
    for f, p in zip(forces, points, strict=True):
        total[:2] += f.sum(axis=0)
        total[2] += np.sum(p[:, 0] * f[:, 1] - p[:, 1] * f[:, 0])
    return total


def swim(body: PlanarBody, joint_angles: Callable[[float], np.ndarray], frequency: float,
         wavelength: float, medium: str | Medium = "glass-3mm-lp", *, cycles: float = 2.0,
         steps_per_cycle: int = 400, depth: float | None = None, v_eps: float = 2e-3,
         recoil: bool = True) -> InertiaFreeResult:
    """Integrate the inertia-free swimmer.

    Args:
      body: the segment chain.
      joint_angles: t (s) -> (N-1,) commanded hinge angles (rad).
      frequency: wave frequency f (Hz).
      wavelength: lambda (m) used for eta = v_x / (f lambda).
      medium: preset name or Medium. depth: depth of the body's centre (m; default the medium's
        reference depth). It scales every force alike, so it cannot change the zero-force
        solution; it is kept so that the forces themselves are those of the MuJoCo run.
      cycles: whole cycles to average over (the inertia-free swimmer has no start-up transient).
      v_eps: speed regularisation (m/s), the same as the MuJoCo force's.
      recoil: False holds yaw and lateral motion (only forward speed is solved for).
    """
    med = get_medium(medium)
    check_positive("frequency", frequency, unit="Hz")
    check_positive("wavelength", wavelength, unit="m")
    check_in_range("cycles", cycles, 0.0, 1e4, lo_open=True)
    check_positive("v_eps", v_eps, unit="m/s")
    if steps_per_cycle < 8:
        raise ValueError(f"steps_per_cycle must be >= 8, got {steps_per_cycle}")
    depth = med.reference_depth if depth is None else check_positive("depth", depth, unit="m")
    factor = float(med.depth_factor(depth))
    side_k = body.lengths * body.heights / med.rod.side_area * factor
    front_a, back_a = body.face_areas()
    cap_scale = body.head_drag / med.rod.cap_area * factor
    period = 1.0 / frequency
    n_steps = int(round(cycles * steps_per_cycle))
    dt = period / steps_per_cycle
    h = dt * 1e-3  # central difference step for the shape velocity

    def body_velocity(t, guess):
        pts = planar_shape(body, joint_angles(t))
        plus = planar_shape(body, joint_angles(t + h))
        minus = planar_shape(body, joint_angles(t - h))
        centres, angles, fronts, backs = pts
        dcentres = (plus[0] - minus[0]) / (2 * h)
        points = (centres, fronts, backs)

        def residual(x):
            u = x if recoil else np.array([x[0], 0.0, 0.0])
            vel = _centre_velocities(u, centres, dcentres)
            f = point_forces(vel, angles, side_k, front_a * cap_scale, back_a * cap_scale, med,
                             v_eps)
            w = _net_wrench(f, points)
            return w if recoil else w[:1]

        if not recoil:
            # forward force falls monotonically with forward speed: bracket and bisect (Brent)
            bound = 4.0 * wavelength * frequency
            u_x = optimize.brentq(lambda ux: residual(np.array([ux]))[0], -bound, bound,
                                  xtol=1e-14, rtol=1e-12)
            return np.array([u_x, 0.0, 0.0])
        sol = optimize.root(residual, guess, method="hybr", options={"xtol": 1e-12})
        if not sol.success:
            raise RuntimeError(f"zero-force solve failed at t = {t:.4g} s: {sol.message}")
        return sol.x

    times = np.arange(n_steps + 1) * dt
    vel = np.zeros((n_steps + 1, 3))
    guess = np.array([0.5 * wavelength * frequency, 0.0, 0.0])
    for k, t in enumerate(times):
        vel[k] = guess = body_velocity(t, guess)
    # Pose: heading' = omega, com' = R(heading) (u_x, u_y); trapezoid in time (the velocities
    # are smooth periodic functions sampled finely, so this is second-order accurate).
    heading = np.concatenate([[0.0], np.cumsum(0.5 * dt * (vel[1:, 2] + vel[:-1, 2]))])
    cos_h, sin_h = np.cos(heading), np.sin(heading)
    world_v = np.stack([cos_h * vel[:, 0] - sin_h * vel[:, 1],
                        sin_h * vel[:, 0] + cos_h * vel[:, 1]], axis=-1)
    com = np.concatenate([np.zeros((1, 2)),
                          np.cumsum(0.5 * dt * (world_v[1:] + world_v[:-1]), axis=0)])
    duration = times[-1]
    # forward = the mean heading (as sandfish.swim measures it); lateral = across it, drift removed
    mean_heading = float(np.mean(heading))
    forward = np.array([math.cos(mean_heading), math.sin(mean_heading)])
    v_x = float(com[-1] @ forward / duration)
    across = com @ np.array([-forward[1], forward[0]])
    across = across - np.polyval(np.polyfit(times, across, 1), times)
    eta = v_x / (frequency * wavelength)
    return InertiaFreeResult(
        time=times, com=com, heading=heading, body_velocity=vel, v_x=v_x, eta=eta,
        wavelength=wavelength, speed_per_cycle=v_x / (frequency * body.length),
        yaw_amplitude_deg=float(np.degrees(0.5 * np.ptp(heading))),
        lateral_amplitude=float(0.5 * np.ptp(across)), recoil=recoil)
