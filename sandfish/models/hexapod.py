"""MJCF text of a small RHex-like hexapod with C-shaped legs, for the 3D granular force.

The robot (world frame z up, SI; deterministic text, byte for byte, for a given set of
arguments): a box torso ``torso`` on a free joint ``root``, six legs ``leg_0`` .. ``leg_5``,
each on a hip hinge ``hip_{i}`` about the torso's y axis (lateral), driven by a position servo
``hip_servo_{i}`` whose target is the leg angle (rad, unbounded: the legs turn round and round
as RHex's do). Leg ``i`` sits at ``x = (-1, 0, 1)[i // 2] * pitch``, on the left (``+y``) for
even ``i``, the right for odd ``i``. Tripod A = legs 0, 3, 4 (front left, middle right, rear
left), tripod B = 1, 2, 5 (:data:`TRIPOD_A`, :data:`TRIPOD_B`).

Each leg is a circular arc from the hip to the toe, ``leg_length`` apart, subtending
``arc_angle`` (rad in [-pi, pi]: pi a half circle, the C of RHex; 0 a straight leg; negative
a reversed C), made of ``arc_capsules`` capsules (``leg_{i}_{k}``, radius ``capsule_radius``)
between points on the arc. At hip angle 0 the leg points down (toe ``leg_length`` below the
hip) with its convex side toward ``-x`` for ``arc_angle > 0``; a positive hip angle turns the
toe backward under the body (the bottom of the leg pushes the bed toward ``-x``, the robot goes
``+x``), so a C-leg meets the bed with its convex side first and rolls on it, as RHex's do.
The middle legs stand further out than the front and rear ones so that neighbours on one side,
whose swept discs overlap, never pass through each other (no contacts are modelled).

Every torso and leg geom is in geom group 2 (the granular force's default,
sandfish/models/mjcf.py ``GRANULAR_GEOM_GROUP``), with ``contype = conaffinity = 0`` (no
rigid contacts: the bed is a force field). The home pose (keyframe ``home``) holds the torso
with the lowest point of the down-pointing legs (tripod A) on the surface ``z_surface``; its
qpos puts tripod B at pi (pointing up).
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from sandfish.models.mjcf import GRANULAR_GEOM_GROUP
from sandfish.validation import check_surface

__all__ = ["hexapod_xml", "TRIPOD_A", "TRIPOD_B", "HEXAPOD_DEFAULTS", "home_torso_height",
           "leg_arc", "buehler_angle", "tripod_offsets", "SWEEP", "DUTY"]

TRIPOD_A = (0, 3, 4)
TRIPOD_B = (1, 2, 5)

#: Default dimensions (m), masses (kg) and servo constants (N m/rad, N m s/rad, N m).
HEXAPOD_DEFAULTS = {
    "torso_size": (0.065, 0.025, 0.01),  # half-sizes: 13 x 5 x 2 cm
    "torso_mass": 0.12,
    "leg_length": 0.04,        # hip to toe
    "arc_angle": math.pi,      # rad: a half circle of 2 cm radius
    "capsule_radius": 0.003,
    "arc_capsules": 8,
    "leg_mass": 0.005,
    "pitch": 0.05,             # fore-aft hip spacing
    "kp": 2.0,                 # N m/rad: 0.05 rad of error carries 0.1 N m
    # N m s/rad: about critical, 2 sqrt(kp I) = 0.0057 with I = 4.0e-6 kg m^2, a leg's
    # inertia about its hip (measured: mj_fullM of the home pose)
    "kv": 0.005,
    "torque_limit": 0.5,
    "z_surface": 0.0,
}


#: The alternating tripod's clock: the stance arc (rad, -SWEEP/2 .. +SWEEP/2 about the
#: vertical) and the fraction of the cycle in stance (both tripods down 10 % of the cycle).
SWEEP = math.radians(60.0)
DUTY = 0.55


def buehler_angle(t, frequency: float, offset) -> np.ndarray:
    """RHex's Buehler clock (Saranli, Buehler & Koditschek 2001): the hip angle (rad) sweeps
    the stance arc ``[-SWEEP/2, SWEEP/2]`` slowly over ``DUTY`` of the cycle and the rest of the
    circle fast; ``offset`` (cycles) shifts the phase; grows by 2 pi per cycle. ``t`` s,
    ``frequency`` Hz."""
    p = np.asarray(t, dtype=float) * frequency + offset
    whole, frac = np.floor(p), p - np.floor(p)
    stance = -SWEEP / 2 + SWEEP * frac / DUTY
    swing = SWEEP / 2 + (2 * math.pi - SWEEP) * (frac - DUTY) / (1 - DUTY)
    return 2 * math.pi * whole + np.where(frac < DUTY, stance, swing)


def tripod_offsets() -> np.ndarray:
    """Clock offsets (cycles) of legs 0-5: tripod A starts mid-stance (angle 0), tripod B
    mid-swing (angle pi), half a cycle later."""
    return np.array([DUTY / 2 if i in TRIPOD_A else DUTY / 2 + 0.5 for i in range(6)])


def _num(x: float) -> str:
    s = f"{float(x):.10g}"
    return "0" if s == "-0" else s


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


def _positive(name, value, high):
    if (isinstance(value, bool) or not isinstance(value, numbers.Real)
            or not (math.isfinite(value) and 0.0 < value <= high)):
        raise ValueError(f"{name} must be a number in (0, {high:g}], got {value!r}")
    return float(value)


def home_torso_height(leg_length: float = HEXAPOD_DEFAULTS["leg_length"],
                      capsule_radius: float = HEXAPOD_DEFAULTS["capsule_radius"],
                      z_surface: float = HEXAPOD_DEFAULTS["z_surface"]) -> float:
    """Torso centre height (m) at which a down-pointing leg's lowest point (its toe, for any
    ``|arc_angle| <= pi``) is on the surface."""
    return z_surface + leg_length + capsule_radius


def leg_arc(leg_length: float, arc_angle: float, count: int) -> list[tuple[float, float]]:
    """``count + 1`` points (x, z) in m from the hip (0, 0) to the toe (0, -leg_length) on the
    arc subtending ``arc_angle`` (rad), convex toward -x for a positive angle."""
    if arc_angle == 0.0:
        return [(0.0, -leg_length * k / count) for k in range(count + 1)]
    phi = abs(arc_angle)
    rho = leg_length / (2.0 * math.sin(phi / 2.0))
    centre = rho * math.cos(phi / 2.0)
    side = 1.0 if arc_angle > 0 else -1.0
    points = []
    for k in range(count + 1):
        a = math.pi - phi / 2.0 + phi * k / count
        points.append((side * (centre + rho * math.cos(a)), -leg_length / 2.0 + rho * math.sin(a)))
    points[0], points[-1] = (0.0, 0.0), (0.0, -leg_length)  # exact ends
    return points


def hexapod_xml(torso_size=HEXAPOD_DEFAULTS["torso_size"],
                torso_mass: float = HEXAPOD_DEFAULTS["torso_mass"],
                leg_length: float = HEXAPOD_DEFAULTS["leg_length"],
                arc_angle: float = HEXAPOD_DEFAULTS["arc_angle"],
                capsule_radius: float = HEXAPOD_DEFAULTS["capsule_radius"],
                arc_capsules: int = HEXAPOD_DEFAULTS["arc_capsules"],
                leg_mass: float = HEXAPOD_DEFAULTS["leg_mass"],
                pitch: float = HEXAPOD_DEFAULTS["pitch"],
                kp: float = HEXAPOD_DEFAULTS["kp"], kv: float = HEXAPOD_DEFAULTS["kv"],
                torque_limit: float = HEXAPOD_DEFAULTS["torque_limit"],
                z_surface: float = HEXAPOD_DEFAULTS["z_surface"],
                timestep: float = 1e-4) -> str:
    """MJCF text of the hexapod (module docstring); arguments in SI (m, kg, N m/rad, N m s/rad,
    N m, s). Raises ValueError naming a parameter out of its range."""
    size = tuple(torso_size)
    if len(size) != 3:
        raise ValueError(f"torso_size must be 3 half-sizes (m), got {torso_size!r}")
    size = tuple(_positive("torso_size", s, 1.0) for s in size)
    torso_mass = _positive("torso_mass", torso_mass, 100.0)
    leg_length = _positive("leg_length", leg_length, 1.0)
    if (isinstance(arc_angle, bool) or not isinstance(arc_angle, numbers.Real)
            or not (math.isfinite(arc_angle) and abs(arc_angle) <= math.pi)):
        raise ValueError(f"arc_angle must be a number in [-pi, pi] rad, got {arc_angle!r}")
    capsule_radius = _positive("capsule_radius", capsule_radius, leg_length / 4.0)
    if (isinstance(arc_capsules, bool) or not isinstance(arc_capsules, numbers.Integral)
            or not 2 <= int(arc_capsules) <= 64):
        raise ValueError(f"arc_capsules must be an integer in [2, 64], got {arc_capsules!r}")
    leg_mass = _positive("leg_mass", leg_mass, 100.0)
    pitch = _positive("pitch", pitch, 1.0)
    kp = _positive("kp", kp, 1e6)
    kv = _positive("kv", kv, 1e6)
    torque_limit = _positive("torque_limit", torque_limit, 1e3)
    timestep = _positive("timestep", timestep, 1e-2)
    z_surface = check_surface(z_surface)
    n = int(arc_capsules)
    arc = leg_arc(leg_length, float(arc_angle), n)  # leg frame: x forward, z up, hip at 0
    capsule_mass = leg_mass / n
    z0 = home_torso_height(leg_length, capsule_radius, z_surface)
    y_hip = size[1] + 1.5 * capsule_radius
    # the middle legs one capsule diameter and a half further out: the legs sweep discs of
    # radius leg_length that overlap their fore and aft neighbours' (pitch < 2 leg_length), so
    # a neighbour in another plane (3 capsule radii apart, 3 mm of clearance) never meets them
    y_middle = y_hip + 3.0 * capsule_radius
    g = GRANULAR_GEOM_GROUP
    out = ['<mujoco model="hexapod">',
           f'  <option timestep="{_num(timestep)}" integrator="implicitfast"/>',
           "  <default>",
           f'    <geom group="{g}" contype="0" conaffinity="0"/>',
           '    <joint type="hinge" axis="0 1 0" limited="false"/>',
           f'    <position kp="{_num(kp)}" kv="{_num(kv)}" ctrllimited="false" '
           f'forcelimited="true" forcerange="{_vec(-torque_limit, torque_limit)}"/>',
           "  </default>",
           "  <worldbody>",
           f'    <body name="torso" pos="{_vec(0, 0, z0)}">',
           '      <freejoint name="root"/>',
           f'      <geom name="torso" type="box" size="{_vec(*size)}" mass="{_num(torso_mass)}"'
           ' rgba="0.3 0.3 0.35 1"/>']
    for i in range(6):
        x = (1 - i // 2) * pitch  # legs 0, 1 at the front
        y = (y_middle if i // 2 == 1 else y_hip) * (1.0 if i % 2 == 0 else -1.0)
        out.append(f'      <body name="leg_{i}" pos="{_vec(x, y, 0)}">')
        out.append(f'        <joint name="hip_{i}"/>')
        for k in range(n):
            (xa, za), (xb, zb) = arc[k], arc[k + 1]
            out.append(f'        <geom name="leg_{i}_{k}" type="capsule" '
                       f'size="{_num(capsule_radius)}" fromto="{_vec(xa, 0, za, xb, 0, zb)}" '
                       f'mass="{_num(capsule_mass)}" rgba="0.8 0.5 0.2 1"/>')
        out.append("      </body>")
    out += ["    </body>", "  </worldbody>", "  <actuator>"]
    out += [f'    <position name="hip_servo_{i}" joint="hip_{i}"/>' for i in range(6)]
    out.append("  </actuator>")
    hips = [0.0 if i in TRIPOD_A else math.pi for i in range(6)]
    out += ["  <keyframe>",
            f'    <key name="home" qpos="{_vec(0, 0, z0, 1, 0, 0, 0, *hips)}" '
            f'ctrl="{_vec(*hips)}"/>',
            "  </keyframe>", "</mujoco>", ""]
    return "\n".join(out)
