"""A MuJoCo body swimming inside the DEM bed: the paper's numerical model (section 4.1, figure 3).

The segments of the body (the box geoms ``segment_i`` of :mod:`sandfish.models`) are rigid
intruders of the DEM (:class:`sandfish.dem.intruders.BoxBodies`; with ``smooth_taper`` the
tapered sandfish's are wedges of the taper's own widths instead, :func:`taper_wedges`), and so
is a vertical cylinder at each joint (the "knuckle": radius the narrower segment's half
width, height its height, both less :data:`KNUCKLE_INSET` grain radii, centred on the hinge
axis, moving with the segment behind the joint; its radius no more than the joint's distance
to the head's front face and to the tail's back face, less the same inset, so that the body
ends where its end segments do: :func:`joint_distances_to_ends`). Without the
knuckles the wedge that opens between two boxes on the outer side of a bent joint fills with
grains that are then crushed as the joint straightens (measured on the tiny robot bed: 2.2 mm
overlaps, +-83 N between segments 0 and 1 after 0.125 s); the robot's lycra skin and the
animal's body have no such gap. Each grain touching a segment
feels the eq. 3.6 normal law with the grains' k and G_n and Coulomb friction mu_bp (table S1:
0.27 for the sandfish, section 4.1; 0.27 also in the 6 mm plastic column of table S1, the
robot's lycra skin, section 4.2), the tangential law being the grains' own
(:mod:`sandfish.dem.contact`). The coupling is staggered, one exchange every
``exchange_interval`` seconds of simulated time:

1. MuJoCo's pose of every segment (its geom centre and axes) and its velocity (linear at the
   centre and angular, ``mj_objectVelocity``) go to the DEM;
2. the DEM advances ``exchange_interval / dem_dt`` steps with every segment moving rigidly at
   that velocity (surface velocity v + omega x r at each contact) and returns each segment's
   net force and torque from its grain contacts, averaged over the steps;
3. those enter MuJoCo as ``xfrc_applied`` on the segment's body (the torque moved from the geom
   centre to the body's centre of mass) and MuJoCo advances the same interval with plain
   ``mj_step`` (the models' ``implicitfast`` integrator handles the servos' damping) in
   substeps of at most ``mujoco_dt``, the servos following the gait
   (:func:`sandfish.swim.servo_targets`). The project's implicit step
   (:mod:`sandfish.stepper`) is not used: it exists to integrate the stiff RFT force
   implicitly, and here the granular force is the DEM's, held constant over the exchange.

The body is held in its horizontal plane by its planar root (slides x, y, hinge z): the DEM's
vertical force and its torques about horizontal axes are taken by that constraint. What the
body gets equals minus what its segments put on the grains at every exchange (the momentum
residual, N, is recorded).

Insertion (as the rod drag, :mod:`sandfish.dem.rod_drag`): the bed is poured and settled
(:func:`sandfish.dem.bed.pour_bed`, the medium's packing), the body is placed in the gait's
t = 0 shape (:func:`sandfish.scenario.place_on_wave`) at the scenario's depth, the grains it
overlaps are removed, the bed re-settles around the body held still for :data:`RELAX_TIME`,
the packing fraction in a shell of two mean grain diameters around the body is measured, then
the gait starts. A bed of clearances is longer ahead of the snout by the farthest the body can
swim in the run (:func:`swim_reach`), and a body that comes within :data:`WALL_CLEARANCE` of
a side wall or the floor stops the run (:class:`BedTooSmall`): the DEM's walls hold the
grains, not the kinematic body, which would otherwise swim on through them.

Frames: MuJoCo's world frame (body mid-plane at z = 0, swimming along +x) is the DEM's shifted
by ``offset`` (DEM = MuJoCo + offset); SI units.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import time
from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
from scipy.spatial import cKDTree
from tqdm import tqdm

from sandfish.dem.bed import (
    PACKINGS,
    Bed,
    grains_for,
    load_bed,
    pour_bed,
    preparation_key,
    save_bed,
)
from sandfish.dem.engine import DemSystem
from sandfish.dem.intruders import SHAPE_BOX, SHAPE_CYLINDER, SHAPE_WEDGE, closest_on_intruder
from sandfish.dem.presets import get_preset
from sandfish.io import atomic_path, write_json_atomic
from sandfish.measurement import SwimResult, measure
from sandfish.scenario import Scenario, place_on_wave
from sandfish.swim import PoseRecorder, bare_body, servo_targets
from sandfish.validation import check_in_range

__all__ = ["BedSize", "MODES", "RELAX_TIME", "KNUCKLE_INSET", "WALL_CLEARANCE",
           "BED_DECIMALS", "MAX_GRAIN_FRICTION", "BedTooSmall", "EXCHANGE_DEM_STEPS",
           "COUPLING_MUJOCO_DT", "CouplingNumerics", "RingMeter", "Coupling", "BedPlan",
           "swim_reach", "plan_bed", "segment_geoms", "joint_distances_to_ends", "insert_body",
           "packing_near_bodies", "DemSwim", "swim_dem", "mode_table", "drag_segment"]

RELAX_TIME = 0.01  # s, bed re-settling around the body held still (the rod drag's 10 ms)
# Of the smallest grain radius: deeper than a resting grain's overlap on a face (~1e-5 m in
# the DEM presets, a few e-3 of a radius), shallow enough that no grain reaches into the
# joint's gap over the knuckle's end (0.15 mm for 3 mm glass, 0.3 mm for 6 mm plastic).
KNUCKLE_INSET = 0.1


# Grain diameters (the largest) the body must keep from the bed's side walls and floor: nearer,
# the grains between them are confined by the wall, not the bed.
WALL_CLEARANCE = 1.0


class BedTooSmall(RuntimeError):
    """The body came within :data:`WALL_CLEARANCE` of a wall of its bed (or left it): the run
    stops rather than report a swim through a wall."""


@dataclasses.dataclass(frozen=True)
class BedSize:
    """How big a bed a mode pours around a body (m).

    Either clearances around the gait's t = 0 shape (``ahead`` of the snout, beyond the
    distance the body can swim in the run: :func:`plan_bed`; ``behind`` the tail; ``side``
    beyond the lateral extent; ``floor`` below the body's bottom) with the depth the tiny bed
    can afford (``cover`` of grains above the body's top, used when no depth is given), or a
    fixed ``container`` (x, y, fill height) with the body a quarter of the spare length from
    its x- wall at the scenario's depth (a run that swims too far for it stops:
    :class:`BedTooSmall`).
    """

    ahead: float = 0.0
    behind: float = 0.0
    side: float = 0.0
    floor: float = 0.0
    cover: float | None = None
    container: tuple[float, float, float] | None = None


# Ref: section 3 (the sandfish's container: a granular volume 25 x 24 x 17 cm) and table S1
# (the robot's 6 mm plastic: 188 x 62 x 24 PD, PD = 5.87 mm). "tiny" is for tests (a thin
# cover of two grain diameters above and below the body: the depth is chosen to fit, not the
# model's burial depth), "user" for a laptop (the model's burial depth), "paper" for a cluster.
# The sides leave room for the body's sway (the gait's changing shape and its recoil: with
# 12 mm the tiny robot reached its bed's side wall within 0.07 s).
_PD_6MM = 5.87e-3
MODES: dict[str, dict[str, BedSize]] = {
    "tiny": {"sandfish": BedSize(ahead=0.02, behind=0.007, side=0.015, floor=0.007,
                                 cover=0.007),
             "robot": BedSize(ahead=0.03, behind=0.012, side=0.03, floor=0.012, cover=0.012)},
    "user": {"sandfish": BedSize(ahead=0.06, behind=0.02, side=0.03, floor=0.03),
             "robot": BedSize(ahead=0.15, behind=0.05, side=0.08, floor=0.05)},
    "paper": {"sandfish": BedSize(container=(0.25, 0.24, 0.17)),
              "robot": BedSize(container=(188 * _PD_6MM, 62 * _PD_6MM, 24 * _PD_6MM))},
}

#: Decimals (of a metre) a bed's footprint and fill height are rounded to by :func:`plan_bed`.
BED_DECIMALS = 6

#: The largest ``margin`` of :func:`plan_bed`: a user bed 4 times as roomy around the sandfish
#: holds about 20 times its grains (the default's 132,000: already an hour a cycle here).
MAX_BED_MARGIN = 4.0
#: The largest grain friction a swim takes (``DemSwim(grain_friction=...)``): the DEM's own
#: bound on mu_pp (sandfish.dem.engine.DemSystem).
MAX_GRAIN_FRICTION = 10.0

# medium -> (DEM preset, packing)
_MEDIUM_BED = {"glass-3mm-lp": ("glass-3mm", "lp"), "glass-3mm-cp": ("glass-3mm", "cp"),
               "plastic-6mm": ("plastic-6mm", "lp")}


#: DEM steps per exchange where no interval is given. The exchange is explicit (each segment
#: moves at a fixed velocity through the interval; MuJoCo then takes the interval's mean
#: force), so a stiff contact against a light segment rings: the body's net force alternates
#: sign every exchange when (contact stiffness) x interval^2 / (segment mass) passes 4.
#: Measured on the tapered sandfish (16 g, 50 segments) in LP at 4 Hz, resumed at t = 0.39 s
#: in its user bed: with 10 steps of 2e-5 s the net force alternated by about 2.5 N from one
#: exchange to the next (ring, :class:`RingMeter`, 2.60 N; the swimming force is a few tenths
#: of a newton) and MuJoCo followed it (the body's momentum changed by the same); with 5 steps
#: 0.20 N and no alternation. Eta hid it (-0.2 % between the two), the per-exchange force
#: records did not. 4 steps leave (5/4)^2 = 1.6 times the stiffness margin of 5; the run of
#: that point at 4 steps rang at 0.154 N (README, "The exchange's ring").
EXCHANGE_DEM_STEPS = 4

#: The coupling's largest MuJoCo step (s) where none is given. Measured in user mode at
#: 10-step exchanges (docs/dem/swim-checks): between 1e-4 s (the RFT scenes' step) and 5e-5 s
#: eta differed by 1.2-2.9 % on five points of the table, between 5e-5 and 2.5e-5 s by 0.5 %
#: (the tapered sandfish in LP at 4 Hz). MuJoCo's share of a run's wall time is small at either.
COUPLING_MUJOCO_DT = 5e-5


@dataclasses.dataclass(frozen=True)
class CouplingNumerics:
    """Time steps of the coupling (s). ``dem_dt`` None: the preset's; ``mujoco_dt`` None:
    :data:`COUPLING_MUJOCO_DT`; ``exchange_interval`` None: :data:`EXCHANGE_DEM_STEPS` DEM
    steps. The exchange interval must be a whole number of DEM steps; MuJoCo takes
    ceil(interval / mujoco_dt) equal substeps of it."""

    dem_dt: float | None = None
    mujoco_dt: float | None = None
    exchange_interval: float | None = None

    def resolve(self, preset_dt: float) -> tuple[float, int, int]:
        """(dem_dt, DEM steps per exchange, MuJoCo substeps per exchange) with the DEM preset's
        step ``preset_dt`` (s)."""
        dem_dt = float(preset_dt if self.dem_dt is None else self.dem_dt)
        if not (0.0 < dem_dt <= 1e-3):
            raise ValueError(f"dem_dt must lie in (0, 1e-3] s, got {self.dem_dt!r}")
        mj_dt = float(COUPLING_MUJOCO_DT if self.mujoco_dt is None else self.mujoco_dt)
        if not (0.0 < mj_dt <= 1e-3):
            raise ValueError(f"mujoco_dt must lie in (0, 1e-3] s, got {self.mujoco_dt!r}")
        interval = EXCHANGE_DEM_STEPS * dem_dt if self.exchange_interval is None else float(
            self.exchange_interval)
        n_dem = round(interval / dem_dt)
        if not (1 <= n_dem <= 100_000 and abs(n_dem * dem_dt - interval) <= 1e-9 * interval):
            raise ValueError(f"exchange_interval must be a whole number (1 to 1e5) of dem_dt = "
                             f"{dem_dt:g} s, got {self.exchange_interval!r}")
        n_mj = max(1, math.ceil(interval / mj_dt - 1e-9))
        return dem_dt, n_dem, n_mj


def segment_geoms(model) -> np.ndarray:
    """Ids of the box geoms ``segment_0 ... segment_{N-1}`` (head first) of a body model."""
    ids = []
    while True:
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"segment_{len(ids)}")
        if gid < 0:
            break
        if model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_BOX:
            raise ValueError(f"geom segment_{len(ids)} must be a box, got type "
                             f"{model.geom_type[gid]}")
        ids.append(gid)
    if not ids:
        raise ValueError("the model has no geom named segment_0")
    return np.array(ids)


class RingMeter:
    """The ring of an explicit exchange (:data:`EXCHANGE_DEM_STEPS`) in a force that arrives
    once per exchange: :attr:`rms` is the rms over the exchanges of half its change from one
    exchange to the next (N). A force alternating +-A every exchange gives |A|; a smooth force
    about 0; uncorrelated noise of rms s in each of k components s sqrt(k / 2)."""

    def __init__(self):
        self.sum_sq = 0.0  # N^2: sum of |F_n - F_(n-1)|^2 / 4
        self.pairs = 0
        self.last: np.ndarray | None = None

    def add(self, force) -> None:
        """The force (N, any shape, the same every call) of the next exchange."""
        force = np.array(force, dtype=float)
        if self.last is not None:
            half_step = 0.5 * (force - self.last)
            self.sum_sq += float(np.sum(half_step * half_step))
            self.pairs += 1
        self.last = force

    @property
    def rms(self) -> float:
        """N; 0 before two forces."""
        return math.sqrt(self.sum_sq / self.pairs) if self.pairs else 0.0

    def state(self) -> np.ndarray:
        """(sum_sq, pairs, last force...) for a checkpoint (:meth:`from_state`)."""
        last = np.full(2, np.nan) if self.last is None else self.last.reshape(-1)
        return np.concatenate([[self.sum_sq, self.pairs], last])

    @classmethod
    def from_state(cls, state) -> RingMeter:
        meter = cls()
        state = np.asarray(state, dtype=float)
        meter.sum_sq, meter.pairs = float(state[0]), int(state[1])
        meter.last = None if np.isnan(state[2:]).all() else state[2:].copy()
        return meter


def joint_distances_to_ends(model, geoms, joints) -> tuple[np.ndarray, np.ndarray]:
    """For each hinge of ``joints`` (ids), its distance (m) to the front face of the head
    segment ``geoms[0]`` and to the back face of the tail segment ``geoms[-1]``, along the
    straight body (the model's ``qpos0``; each segment box's x axis points forward)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    head, tail = int(geoms[0]), int(geoms[-1])
    axis = data.geom_xmat[head].reshape(3, 3)[:, 0]
    nose = data.geom_xpos[head] + axis * model.geom_size[head, 0]
    end = data.geom_xpos[tail] - data.geom_xmat[tail].reshape(3, 3)[:, 0] * model.geom_size[
        tail, 0]
    anchors = data.xanchor[np.asarray(joints, dtype=int)].reshape(-1, 3)
    return (nose - anchors) @ axis, (anchors - end) @ axis


def taper_wedges(scenario: Scenario, model, geoms) -> np.ndarray:
    """(M, 2) half widths (m) of the tapered sandfish's segments at their local -x and +x
    ends, from the taper of section 4.1 (:func:`sandfish.models.sandfish.tapered_width`): the
    smooth taper that the segments' boxes, each the taper's mean width over it, approximate by
    steps (:class:`Coupling`'s ``wedges``). ``model``, ``geoms``: the scenario's body and its
    segment geoms, head first. Raises ValueError for a body other than the tapered sandfish,
    or a segment whose x axis is not along the straight body."""
    if (scenario.body, scenario.shape) != ("sandfish", "tapered"):
        raise ValueError("smooth_taper applies to the tapered sandfish only, got body "
                         f"{scenario.body!r} of shape {scenario.shape!r}")
    from sandfish.models.sandfish import tapered_width

    ends = np.asarray(scenario.spec.segment_ends, dtype=float)
    widths = tapered_width(ends / ends[-1], float(np.max(scenario.spec.segment_widths)))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)  # qpos0: the straight body
    snout_ward = data.geom_xpos[geoms[0]] - data.geom_xpos[geoms[-1]]
    snout_ward /= np.linalg.norm(snout_ward)
    along = np.einsum("kj,j->k", data.geom_xmat[geoms].reshape(-1, 3, 3)[:, :, 0], snout_ward)
    if not np.all(np.abs(np.abs(along) - 1.0) < 1e-9):
        raise ValueError("the segments' x axes must lie along the straight body")
    front, back = 0.5 * widths[:-1], 0.5 * widths[1:]  # towards the snout, towards the tail
    return np.where((along > 0.0)[:, None], np.stack([back, front], 1),
                    np.stack([front, back], 1))


class Coupling:
    """One MuJoCo model and one :class:`DemSystem`, exchanged every interval (module docstring).

    Args:
      model, data: MuJoCo model and data (its box geoms ``geoms`` are the DEM's intruders).
      system: the DEM (its ``dt`` is the DEM step).
      geoms: geom ids of the segments, head first.
      offset: (3,) DEM position of MuJoCo's origin, m.
      dem_steps, mujoco_substeps: per exchange.
      knuckles: close the joints' gaps with cylinders (module docstring); needs the hinges
        ``joint_i`` between segments i and i + 1.
      wedges: None (each segment the DEM body of its box), or (M, 2) the half widths (m) of
        each segment at its two ends, local -x then +x: the segment is then a
        :data:`~sandfish.dem.intruders.SHAPE_WEDGE` of those end widths in the DEM (its mass
        and inertia stay the box's in MuJoCo; :func:`taper_wedges`).

    The DEM's bodies are the M segment boxes, then the M - 1 knuckles; ``owner[k]`` is the
    index of the segment that carries DEM body ``k``.
    """

    def __init__(self, model, data, system: DemSystem, geoms, offset, dem_steps: int,
                 mujoco_substeps: int, knuckles: bool = True, wedges=None):
        self.model, self.data, self.system = model, data, system
        self.geoms = np.asarray(geoms, dtype=int)
        m = len(self.geoms)
        self.bodies = model.geom_bodyid[self.geoms]
        if len(set(self.bodies.tolist())) != m:
            raise ValueError("each segment geom must sit in a body of its own")
        self.offset = np.asarray(offset, dtype=float)
        self.dem_steps = int(dem_steps)
        self.mujoco_substeps = int(mujoco_substeps)
        self.interval = self.dem_steps * system.dt
        self.model.opt.timestep = self.interval / self.mujoco_substeps
        size = model.geom_size[self.geoms]
        self.joints = np.array([model.joint(f"joint_{i}").id for i in range(m - 1)]
                               if knuckles else [], dtype=int)
        for i, jid in enumerate(self.joints):
            if model.jnt_bodyid[jid] != self.bodies[i + 1]:
                raise ValueError(f"joint_{i} must sit in the body of segment_{i + 1}")
        kn = np.arange(len(self.joints))
        # the knuckle's flat ends sit KNUCKLE_INSET grain radii inside the segments' top and
        # bottom faces: coplanar, a grain resting on the body over a joint touched every
        # knuckle whose disc lies under it as well as the segment, each with the same overlap
        # (the tapered sandfish's knuckles, 8 mm in radius 2.4 mm apart: up to 7 of them and
        # two segments, 9 times the one contact's force); its radius as much inside their
        # sides (flush, a grain on a side within sqrt(2 R overlap), ~0.4 mm, of a joint touched
        # the knuckle too: a third of the tapered sandfish's side, 2.4 mm segments)
        inset = KNUCKLE_INSET * float(np.min(system.rad)) if system.n else 0.0
        radius = np.minimum(size[kn, 1], size[kn + 1, 1]) - inset
        # and no longer than the joint's distance to the head's front face or the tail's back
        # face, less the same inset: a knuckle reaches no further along the body than its ends
        # (the uniform sandfish's segments are 2.4 mm long and 16 mm wide, and a full knuckle
        # at its first joint stood 5.6 mm ahead of the flat head: a rounded nose of 8 mm radius)
        front, back = joint_distances_to_ends(model, self.geoms, self.joints)
        radius = np.minimum(radius, np.minimum(front, back) - inset)
        knuckle_half = np.stack([np.minimum(size[kn, 2], size[kn + 1, 2]) - inset, radius,
                                 radius], axis=1).reshape(-1, 3)
        seg_half, seg_shape, seg_taper = size.copy(), np.full(m, SHAPE_BOX), np.zeros(m)
        if wedges is not None:
            ends = np.asarray(wedges, dtype=float)
            if ends.shape != (m, 2) or not np.all(np.isfinite(ends)) or np.any(ends < 0.0):
                raise ValueError(f"wedges must be ({m}, 2) half widths >= 0 m, got {ends!r}")
            seg_half[:, 1] = 0.5 * (ends[:, 0] + ends[:, 1])
            seg_taper = (ends[:, 1] - ends[:, 0]) / (2.0 * size[:, 0])
            seg_shape[:] = SHAPE_WEDGE
        self.half = np.concatenate([seg_half, knuckle_half])
        self.taper = np.concatenate([seg_taper, np.zeros(len(self.joints))])
        self.shape = np.concatenate([seg_shape, np.full(len(self.joints), SHAPE_CYLINDER)]
                                    ).astype(np.int64)
        self.owner = np.concatenate([np.arange(m), kn + 1]).astype(int)
        self.exchanges = 0
        self.momentum_residual = 0.0  # N, largest |sum of body forces + grains' reaction|
        self.ring = RingMeter()  # of the body's net horizontal force, exchange to exchange
        self.load = np.zeros((m, 6))
        self._centers = np.zeros((len(self.owner), 3))

    def segment_state(self) -> tuple[np.ndarray, ...]:
        """Centres (DEM frame), rotations, linear and angular velocities (world) of the DEM's
        bodies now (segments, then knuckles; MuJoCo's kinematics must be current)."""
        d = self.data
        m = len(self.geoms)
        centers = d.geom_xpos[self.geoms].copy()
        rotations = d.geom_xmat[self.geoms].reshape(-1, 3, 3).copy()
        vel = np.zeros((m, 3))
        omg = np.zeros((m, 3))
        res = np.zeros(6)
        for k, gid in enumerate(self.geoms):
            mujoco.mj_objectVelocity(self.model, d, mujoco.mjtObj.mjOBJ_GEOM, int(gid), res, 0)
            omg[k] = res[:3]
            vel[k] = res[3:]
        if len(self.joints):
            own = self.owner[m:]
            anchor = d.xanchor[self.joints].copy()
            axis = d.xaxis[self.joints]
            seg_x = rotations[own, :, 0]
            ey = seg_x - np.sum(seg_x * axis, axis=1)[:, None] * axis
            ey /= np.linalg.norm(ey, axis=1)[:, None]
            ez = np.cross(axis, ey)
            k_rot = np.stack([axis, ey, ez], axis=2)
            k_vel = vel[own] + np.cross(omg[own], anchor - centers[own])
            centers = np.concatenate([centers, anchor])
            rotations = np.concatenate([rotations, k_rot])
            vel = np.concatenate([vel, k_vel])
            omg = np.concatenate([omg, omg[own]])
        return centers + self.offset, rotations, vel, omg

    def place_bodies(self) -> None:
        """Hand the current poses and velocities to the DEM (the grains keep the forces of the
        DEM's last step, taken with the segments where the DEM had moved them: MuJoCo's poses
        differ from those by the segments' acceleration over one exchange)."""
        mujoco.mj_forward(self.model, self.data)
        centers, rotations, vel, omg = self.segment_state()
        self._check_inside(centers, rotations)
        self._centers = centers - self.offset
        self.system.set_bodies(centers, rotations, self.half, vel, omg, self.shape,
                               self.taper, keep_forces=True)

    def _check_inside(self, centers: np.ndarray, rotations: np.ndarray) -> None:
        """Raise :class:`BedTooSmall` if a body's bounding box (DEM frame) comes within
        :data:`WALL_CLEARANCE` grain diameters of the container's x, y walls or floor."""
        box = self.system.box
        margin = WALL_CLEARANCE * 2.0 * float(np.max(self.system.rad)) if self.system.n else 0.0
        widest = self.half.copy()
        widest[:, 1] += np.abs(self.taper) * self.half[:, 0]  # a wedge's wide end
        reach = np.einsum("kij,kj->ki", np.abs(rotations), widest)  # a box's
        cyl = self.shape == SHAPE_CYLINDER  # axis (column 0) of half length h, radius r
        axis = rotations[cyl][:, :, 0]
        h, r = self.half[cyl, 0], self.half[cyl, 1]
        reach[cyl] = (np.abs(axis) * h[:, None]
                      + r[:, None] * np.sqrt(np.clip(1.0 - axis * axis, 0.0, None)))
        low = centers - reach
        high = centers + reach
        for axis, name in ((0, "x"), (1, "y"), (2, "z")):
            under = low[:, axis] < box.lo[axis] + margin
            over = high[:, axis] > box.hi[axis] - margin if axis < 2 else np.zeros(len(low), bool)
            for side, hit in (("-", under), ("+", over)):
                if hit.any():
                    k = int(np.argmax(hit))
                    part = (f"segment {k}" if k < len(self.geoms)
                            else f"the knuckle of joint {k - len(self.geoms)}")
                    raise BedTooSmall(
                        f"{part} came within {margin * 1e3:.1f} mm of the bed's {name}{side} "
                        f"wall at t = {self.data.time:.4g} s: the bed is too small for this "
                        "run (use a larger mode or fewer cycles)")

    def segment_loads(self, dem_load: np.ndarray) -> np.ndarray:
        """Per segment (M x 6): the force (N) and the torque about the segment's geom centre
        (N m) of its box and knuckle, from the DEM bodies' loads (torque about their centres)."""
        m = len(self.geoms)
        out = dem_load[:m].copy()
        own = self.owner[m:]  # each segment carries at most one knuckle: no index repeats
        knuckle = dem_load[m:]
        out[own, :3] += knuckle[:, :3]
        out[own, 3:] += knuckle[:, 3:] + np.cross(self._centers[m:] - self._centers[own],
                                                  knuckle[:, :3])
        return out

    def apply(self, load: np.ndarray) -> None:
        """Put the segments' loads (M x 6: force, N, torque about the geom centre, N m) into
        ``xfrc_applied`` of their bodies (torque moved to the body's centre of mass)."""
        d = self.data
        d.xfrc_applied[:] = 0.0
        arm = d.geom_xpos[self.geoms] - d.xipos[self.bodies]
        f = load[:, :3]
        d.xfrc_applied[self.bodies, :3] += f  # one segment per body: no index repeats
        d.xfrc_applied[self.bodies, 3:] += load[:, 3:] + np.cross(arm, f)

    def exchange(self, control: Callable[[float], np.ndarray] | None) -> np.ndarray:
        """One exchange: DEM over the interval with the segments moving at MuJoCo's velocities,
        their mean loads into MuJoCo, MuJoCo over the interval (``control(t)`` -> ctrl, or None
        for the controls as they are). Returns the loads (M x 6, N and N m, world frame)."""
        self.place_bodies()
        self.system.step(self.dem_steps, keep_list=True)  # short calls: keep the list
        load = self.segment_loads(self.system.body_load)
        self.apply(load)
        # what the body gets (xfrc_applied) against what its segments put on the grains
        residual = float(np.linalg.norm(self.data.xfrc_applied[:, :3].sum(axis=0)
                                        + self.system.body_reaction))
        self.momentum_residual = max(self.momentum_residual, residual)
        self.ring.add(load[:, :2].sum(axis=0))
        for _ in range(self.mujoco_substeps):
            if control is not None:
                self.data.ctrl[:] = control(self.data.time)
            mujoco.mj_step(self.model, self.data)
        if not (np.all(np.isfinite(self.data.qpos)) and np.all(np.isfinite(self.data.qvel))):
            raise FloatingPointError(f"MuJoCo state became non-finite at t = "
                                     f"{self.data.time:.6g} s (exchange {self.exchanges})")
        self.exchanges += 1
        self.load = load
        return load


@dataclasses.dataclass(frozen=True)
class BedPlan:
    """Where the bed and the body go (m): the box ``footprint`` (x, y), ``fill_height``, the
    body's mid-plane ``depth`` below the free surface, the DEM preset and packing, and the
    grains a pour at the packing's target fraction would hold; ``behind``: clearance between
    the x- wall and the tail; ``shape_lo``/``shape_hi``: (x, y) bounds of the body's t = 0
    shape, MuJoCo frame."""

    preset: str
    packing: str
    footprint: tuple[float, float]
    fill_height: float
    depth: float
    grains: int
    shape_lo: tuple[float, float]
    shape_hi: tuple[float, float]
    behind: float

    def key(self, seed: int) -> str:
        """The key of this plan's bed poured from ``seed``
        (:func:`sandfish.dem.bed.preparation_key`): a bed checkpoint is reused only for it."""
        return preparation_key(self.preset, self.packing, self.footprint, self.fill_height, seed)


def _shape_extent(scenario: Scenario) -> tuple[np.ndarray, np.ndarray, float]:
    """(x, y) bounds of the body's footprint in the gait's t = 0 shape (MuJoCo frame, root at
    the origin) and the largest segment half height."""
    model = bare_body(scenario)
    data = mujoco.MjData(model)
    place_on_wave(model, data, scenario.wave, scenario.spec.segment_lengths)
    mujoco.mj_forward(model, data)
    geoms = segment_geoms(model)
    corners = []
    for gid in geoms:
        rot = data.geom_xmat[gid].reshape(3, 3)
        h = model.geom_size[gid]
        for sx in (-1, 1):
            for sy in (-1, 1):
                corners.append(data.geom_xpos[gid] + rot @ (h * np.array([sx, sy, 0.0])))
    corners = np.array(corners)[:, :2]
    return corners.min(axis=0), corners.max(axis=0), float(model.geom_size[geoms, 2].max())


def swim_reach(scenario: Scenario) -> float:
    """The farthest the body can swim forward in the run (m): every cycle (start-up and
    measured) at most one wavelength, as eta = v_x / (f lambda) <= 1 (a body cannot outrun its
    own wave), the wavelength taken as the t = 0 shape's length along x over xi (the body
    holds xi wavelengths)."""
    lo, hi, _ = _shape_extent(scenario)
    return _reach(scenario, lo, hi)


def _reach(scenario: Scenario, lo, hi) -> float:
    """:func:`swim_reach` from the t = 0 shape's bounds ``lo``, ``hi`` (m)."""
    wavelength = float(hi[0] - lo[0]) / scenario.xi
    return (scenario.transient_cycles + scenario.cycles) * wavelength


def plan_bed(scenario: Scenario, mode: str, depth: float | None = None,
             margin: float = 1.0) -> BedPlan:
    """The bed of ``mode`` for ``scenario`` (see :data:`MODES`); ``depth`` (m) overrides the
    mode's (tiny: cover + half height; user and paper: the scenario's, by default the model's
    burial depth). ``margin`` (1 to :data:`MAX_BED_MARGIN`) multiplies the mode's clearances
    (ahead, behind, side, floor) to show that the walls do not matter; the paper mode's
    container is fixed (margin 1 only)."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {', '.join(MODES)}, got {mode!r}")
    margin = float(check_in_range("margin", margin, 1.0, MAX_BED_MARGIN))
    if scenario.medium_name not in _MEDIUM_BED:
        raise ValueError(f"medium must be one of {', '.join(_MEDIUM_BED)} for the DEM, got "
                         f"{scenario.medium_name!r}")
    preset, packing = _MEDIUM_BED[scenario.medium_name]
    size = MODES[mode][scenario.body]
    lo, hi, half_h = _shape_extent(scenario)
    if depth is None:
        depth = half_h + size.cover if size.cover is not None else scenario.depth
    depth = float(depth)
    if size.container is not None:
        if margin != 1.0:
            raise ValueError(f"margin must be 1 in the {mode} mode (its container is fixed), "
                             f"got {margin!r}")
        fx, fy, fill = size.container
        behind = 0.25 * (fx - float(hi[0] - lo[0]))
    else:
        behind = margin * size.behind
        fx = (float(hi[0] - lo[0]) + _reach(scenario, lo, hi)
              + margin * (size.ahead + size.behind))
        fy = float(hi[1] - lo[1]) + 2 * margin * size.side
        fill = depth + half_h + margin * size.floor
    if not (half_h < depth < fill - half_h):
        raise ValueError(f"depth must keep the body in the bed: {half_h:.4g} < depth < "
                         f"{fill - half_h:.4g} m, got {depth!r}")
    # the box to the micrometre (a 3000th of a 3 mm grain): the footprint is a sum over the
    # body's shape and reach whose last bit moved when the order of its terms did (a code
    # change made a 1-ulp wider robot bed, so a new key and a new 16-minute pour)
    fx, fy, fill = (round(float(v), BED_DECIMALS) for v in (fx, fy, fill))
    n = grains_for(get_preset(preset), (fx, fy), fill, PACKINGS[packing])
    return BedPlan(preset, packing, (fx, fy), float(fill), depth, n, tuple(map(float, lo)),
                   tuple(map(float, hi)), float(behind))


def mode_table(body: str | None = None) -> list[dict]:
    """Per mode and body (default scenarios): footprint, fill height, depth and grains."""
    rows = []
    for mode in MODES:
        for b in (body,) if body else ("sandfish", "robot"):
            p = plan_bed(Scenario(b), mode)
            rows.append({"mode": mode, "body": b, "preset": p.preset,
                         "footprint_m": p.footprint, "fill_height_m": p.fill_height,
                         "depth_m": p.depth, "grains": p.grains})
    return rows


def packing_near_bodies(system: DemSystem, shell: float, surface_z: float,
                        samples: int = 50_000, seed: int = 0) -> float:
    """Volume fraction of grains in the shell of thickness ``shell`` (m) around the bodies of
    ``system.bodies`` (outside every one, within ``shell`` of one, below the free surface
    ``surface_z``, m), by Monte Carlo. Within a grain diameter of a flat wall a packing is
    looser than in the bulk (one layer touches it), so this is below the bulk fraction."""
    bodies = system.bodies
    lo = (bodies.center - bodies.bounding_radius[:, None]).min(axis=0) - shell
    hi = (bodies.center + bodies.bounding_radius[:, None]).max(axis=0) + shell
    rng = np.random.default_rng(seed)
    pts = rng.uniform(lo, hi, size=(samples, 3))
    near = np.zeros(len(pts), bool)
    inside_any = np.zeros(len(pts), bool)
    for b in range(bodies.center.shape[0]):
        local = (pts - bodies.center[b]) @ bodies.rotation[b]
        for i, p in enumerate(local):
            qx, qy, qz, inside, _ = closest_on_intruder(int(bodies.shape[b]),
                                                        bodies.half_extents[b], p[0], p[1],
                                                        p[2])
            if inside:
                inside_any[i] = True
            elif (p[0] - qx) ** 2 + (p[1] - qy) ** 2 + (p[2] - qz) ** 2 < shell * shell:
                near[i] = True
    keep = near & ~inside_any & (pts[:, 2] < surface_z)
    keep &= np.all((pts > np.asarray(system.box.lo)) & (pts < np.asarray(system.box.hi)),
                   axis=1)
    pts = pts[keep]
    if len(pts) == 0:
        raise ValueError("no sample points in the shell around the body")
    tree = cKDTree(system.pos)
    dist, idx = tree.query(pts, k=4, distance_upper_bound=2.0 * float(system.rad.max()))
    ok = np.isfinite(dist)
    safe = np.where(ok, idx, 0)
    return float(np.any(ok & (dist < system.rad[safe]), axis=1).mean())


def insert_body(bed: Bed, model, data, plan: BedPlan, dem_dt: float | None = None
                ) -> tuple[DemSystem, np.ndarray]:
    """A copy of ``bed`` with the body (its current MuJoCo pose, at rest) placed at
    ``plan.depth``. Returns (the copy, offset: DEM position of MuJoCo's origin, m): the tail
    ``plan.behind`` from the x- wall, the shape centred in y."""
    system: DemSystem = copy.deepcopy(bed.system)
    if dem_dt is not None:
        if not (0.0 < dem_dt <= 1e-3):
            raise ValueError(f"dem_dt must lie in (0, 1e-3] s, got {dem_dt!r}")
        system.dt = float(dem_dt)
    lo, hi = np.asarray(plan.shape_lo), np.asarray(plan.shape_hi)
    offset = np.array([plan.behind - lo[0], 0.5 * plan.footprint[1] - 0.5 * (lo[1] + hi[1]),
                       bed.surface_z - plan.depth])
    return system, offset


class DemSwim:
    """A scenario swum in the DEM, stepwise and resumable (see :func:`swim_dem`)."""

    def __init__(self, scenario: Scenario, mode: str = "tiny", *, depth: float | None = None,
                 margin: float = 1.0, numerics: CouplingNumerics = CouplingNumerics(),
                 out: str | os.PathLike | None = None, still: bool = False,
                 progress: bool = False, resume: bool = True,
                 grain_friction: float | None = None, smooth_taper: bool = False,
                 grain_rotation: bool = True):
        if not isinstance(smooth_taper, bool):
            raise ValueError(f"smooth_taper must be True or False, got {smooth_taper!r}")
        if not isinstance(grain_rotation, bool):
            raise ValueError(f"grain_rotation must be True or False, got {grain_rotation!r}")
        self.smooth_taper = smooth_taper
        self.grain_rotation = grain_rotation
        if grain_friction is not None and not (math.isfinite(grain_friction)
                                               and 0.0 <= grain_friction <= MAX_GRAIN_FRICTION):
            raise ValueError(f"grain_friction must lie in [0, {MAX_GRAIN_FRICTION:g}], got "
                             f"{grain_friction!r}")
        self.grain_friction = None if grain_friction is None else float(grain_friction)
        self.plan = plan_bed(scenario, mode, depth, margin)
        self.margin = float(margin)
        # the scenario at the depth the body swims at (the RFT twin runs at the same depth)
        self.scenario = scenario.replace(depth=self.plan.depth)
        self.mode = mode
        self.still = bool(still)
        self.progress = progress
        self.out = None if out is None else Path(out)
        sc = self.scenario
        preset = get_preset(self.plan.preset)
        self.dem_dt, self.dem_steps, self.mj_substeps = numerics.resolve(preset.dt)
        self.numerics = numerics
        self.model = bare_body(sc)
        self.data = mujoco.MjData(self.model)
        self.geoms = segment_geoms(self.model)
        self.wedges = taper_wedges(sc, self.model, self.geoms) if smooth_taper else None
        self.recorder = PoseRecorder(self.model, sc)
        self.records = {k: [] for k in ("time", "psi", "depth", "velocity", "force", "axis")}
        self.t_wall0 = time.perf_counter()
        self.wall_before = 0.0
        self.sample = 0
        self.ctrl_hold = sc.wave.angles(np.asarray(0.0)) if still else None
        self.actuators = np.array([self.model.actuator(f"motor_{i}").id
                                   for i in range(len(self.geoms) - 1)])
        if resume and self.out is not None and (self.out / "run.npz").exists():
            self._load()
            return
        bed = self._bed(resume)
        place_on_wave(self.model, self.data, sc.wave, sc.spec.segment_lengths)
        # the body held still while the bed re-settles: shape of t = 0, no velocities
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        system, offset = insert_body(bed, self.model, self.data, self.plan, self.dem_dt)
        if self.grain_friction is not None:
            # the bed keeps the packing it settled to with table S1's friction
            system.mu_pp = self.grain_friction
        if not self.grain_rotation:
            # the grains keep their positions and stop turning: no moment of inertia is
            # overcome, the torques of their contacts turn nothing (a checkpoint keeps it)
            system.inv_i[:] = 0.0
            system.omg[:] = 0.0
        self.surface_z = bed.surface_z
        self.coupling = Coupling(self.model, self.data, system, self.geoms, offset,
                                 self.dem_steps, self.mj_substeps, wedges=self.wedges)
        self.coupling.place_bodies()  # at rest: qvel is zero
        self.removed = int(system.overlaps_bodies().sum())
        system.remove_particles(system.overlaps_bodies())  # (forces recomputed on the next step)
        system.step(int(round(RELAX_TIME / system.dt)))
        self.packing_near_body = packing_near_bodies(
            system, 2.0 * preset.grains.mean_diameter, bed.surface_z, seed=sc.seed)
        self.bed_volume_fraction = bed.volume_fraction
        # the gait starts from the t = 0 shape with its rates (as sandfish.swim.simulate)
        place_on_wave(self.model, self.data, sc.wave, sc.spec.segment_lengths)
        if still:
            self.data.qvel[:] = 0.0
        self.data.ctrl[:] = self.control(0.0)
        self.recorder.record(self.data)

    # --- pieces -------------------------------------------------------------------------------
    def _bed(self, resume: bool) -> Bed:
        p = self.plan
        bed_path = None if self.out is None else self.out / "bed.npz"
        key = p.key(self.scenario.seed)
        if resume and bed_path is not None and bed_path.exists():
            return load_bed(bed_path, key)  # refused, named, if prepared for another plan
        bed = pour_bed(p.preset, p.footprint, p.fill_height, p.packing, seed=self.scenario.seed,
                       progress=self.progress)
        if bed_path is not None:
            save_bed(bed, bed_path, key)
        return bed

    def control(self, t: float) -> np.ndarray:
        """The controls at time ``t`` (s): the gait's servo targets (rad), or the t = 0 shape
        held for a run made ``still``."""
        ctrl = np.zeros(self.model.nu)
        ctrl[self.actuators] = self.ctrl_hold if self.still else servo_targets(self.scenario,
                                                                     np.asarray(t))
        return ctrl

    @property
    def system(self) -> DemSystem:
        return self.coupling.system

    @property
    def n_samples(self) -> int:
        return self.scenario.n_samples

    def _record_segments(self, load: np.ndarray, state, t_state: float) -> None:
        m = len(self.geoms)
        centers, rotations, vel = state[0][:m], state[1][:m], state[2][:m]
        axis = rotations[:, :, 0]
        vh = vel[:, :2]
        speed = np.linalg.norm(vh, axis=1)
        cos_psi = np.abs(np.sum(vh * axis[:, :2], axis=1)) / np.maximum(
            speed * np.linalg.norm(axis[:, :2], axis=1), 1e-300)
        psi = np.where(speed > 0.0, np.arccos(np.clip(cos_psi, 0.0, 1.0)), np.nan)
        self.records["time"].append(t_state)
        self.records["psi"].append(psi)
        self.records["depth"].append(self.surface_z - centers[:, 2])
        self.records["velocity"].append(vel)
        self.records["force"].append(load[:, :3].copy())
        self.records["axis"].append(axis[:, :2] / np.maximum(
            np.linalg.norm(axis[:, :2], axis=1), 1e-300)[:, None])

    def run(self, stop_after: int | None = None, checkpoint_every: int = 1) -> bool:
        """Advance sample by sample to the end (or ``stop_after`` samples in all, to test a
        resume); checkpoint every ``checkpoint_every`` samples into ``out``. Returns True when
        the run is complete."""
        sc = self.scenario
        sample_dt = sc.duration / self.n_samples
        end = self.n_samples if stop_after is None else min(self.n_samples, int(stop_after))
        control = self.control
        with tqdm(total=self.n_samples, initial=self.sample, desc="dem swim", unit="sample",
                  disable=not self.progress, leave=False) as bar:
            while self.sample < end:
                k = self.sample + 1
                first = True
                while self.data.time < k * sample_dt - 1e-12:
                    if first:
                        mujoco.mj_forward(self.model, self.data)
                        state = self.coupling.segment_state()
                        t_state = self.data.time
                    load = self.coupling.exchange(control)
                    if first:
                        self._record_segments(load, state, t_state)
                        first = False
                self.recorder.record(self.data)
                self.sample = k
                bar.update(1)
                if self.out is not None and (k % checkpoint_every == 0 or k == end):
                    self._save()
        return self.sample >= self.n_samples

    # --- checkpoints --------------------------------------------------------------------------
    def _save(self) -> None:
        full = mujoco.mjtState.mjSTATE_INTEGRATION
        state = np.zeros(mujoco.mj_stateSize(self.model, full))
        mujoco.mj_getState(self.model, self.data, state, full)
        c = self.coupling
        # two DEM files in turn: run.npz, written last, names the one that matches it, so an
        # interruption between the two writes leaves the previous pair intact
        dem_file = f"dem_{self.sample % 2}.npz"
        self.system.save(self.out / dem_file, sample=self.sample)
        rec = {f"pose_{k}": np.array(v) for k, v in self.recorder.rec.items()}
        seg = {f"seg_{k}": np.array(v) for k, v in self.records.items()}
        wall = self.wall_before + time.perf_counter() - self.t_wall0
        with atomic_path(self.out / "run.npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, mj_state=state, sample=self.sample, exchanges=c.exchanges,
                         momentum_residual=c.momentum_residual, offset=c.offset, load=c.load,
                         ring=c.ring.state(),
                         surface_z=self.surface_z, removed=self.removed,
                         packing_near_body=self.packing_near_body,
                         bed_volume_fraction=self.bed_volume_fraction, wall_time_s=wall,
                         setup=np.asarray(self._setup()), dem_file=np.asarray(dem_file),
                         **rec, **seg)

    def _setup(self) -> str:
        sc = self.scenario
        return (f"{sorted(sc.as_dict().items())!r} mode={self.mode} still={self.still} "
                f"dem_dt={self.dem_dt!r} dem_steps={self.dem_steps} "
                f"mj_substeps={self.mj_substeps} plan={self.plan!r}"
                + ("" if self.grain_friction is None else f" mu_pp={self.grain_friction!r}")
                + (" smooth_taper=True" if self.smooth_taper else "")
                + ("" if self.grain_rotation else " grain_rotation=False"))

    def _load(self) -> None:
        with np.load(self.out / "run.npz", allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        if str(data["setup"]) != self._setup():
            raise ValueError(f"{self.out} holds a run of another setup ({str(data['setup'])}); "
                             f"pass another out (or resume=False)")
        missing = [key for key in (*(f"pose_{k}" for k in self.recorder.rec),
                                   *(f"seg_{k}" for k in self.records), "ring")
                   if key not in data]
        if missing:
            raise ValueError(f"{self.out}: run.npz lacks {', '.join(missing)} (written by an "
                             "older sandfish): pass another out (or resume=False)")
        dem_file = str(data["dem_file"])
        system, meta = DemSystem.load(self.out / dem_file)
        if int(meta["sample"]) != int(data["sample"]):
            raise ValueError(f"{self.out}: {dem_file} (sample {meta['sample']}) and run.npz "
                             f"(sample {int(data['sample'])}) disagree")
        full = mujoco.mjtState.mjSTATE_INTEGRATION
        mujoco.mj_setState(self.model, self.data, data["mj_state"], full)
        self.coupling = Coupling(self.model, self.data, system, self.geoms, data["offset"],
                                 self.dem_steps, self.mj_substeps, wedges=self.wedges)
        self.coupling.exchanges = int(data["exchanges"])
        self.coupling.momentum_residual = float(data["momentum_residual"])
        self.coupling.ring = RingMeter.from_state(data["ring"])
        self.coupling.load = data["load"]
        self.sample = int(data["sample"])
        self.surface_z = float(data["surface_z"])
        self.removed = int(data["removed"])
        self.packing_near_body = float(data["packing_near_body"])
        self.bed_volume_fraction = float(data["bed_volume_fraction"])
        self.wall_before = float(data["wall_time_s"])
        for k in self.recorder.rec:
            self.recorder.rec[k] = list(data[f"pose_{k}"])
        for k in self.records:
            self.records[k] = list(data[f"seg_{k}"])
        mujoco.mj_forward(self.model, self.data)

    # --- results ------------------------------------------------------------------------------
    def segment_records(self) -> dict[str, np.ndarray]:
        """Per sampled exchange (T) and segment (M): ``time`` (T,; s, the state's: the
        exchange's start, when the pose of the sample before was recorded), ``psi`` (T, M;
        rad, angle between the segment's horizontal velocity and its axis, NaN at rest),
        ``depth`` (T, M; m below the free surface), ``velocity`` (T, M, 3; m/s), ``force``
        (T, M, 3; N, the DEM's force on the segment over the exchange), ``axis`` (T, M, 2; the
        unit horizontal direction of the segment's long axis, snout-ward). World frame."""
        return {k: np.array(v) for k, v in self.records.items()}

    def result(self) -> tuple[SwimResult, dict]:
        """The measured run (:func:`sandfish.measurement.measure`) and the DEM's numbers:
        ``steps`` are the DEM steps of the swim (``dem_steps_with_bed`` adds the pour and the
        re-settling), ``wall_time_s`` includes the insertion (and a pour, if this run did it)."""
        sc = self.scenario
        c = self.coupling
        wall = self.wall_before + time.perf_counter() - self.t_wall0
        steps = int(c.exchanges * c.dem_steps)
        res = measure(self.recorder.samples(), sc, transient_cycles=sc.transient_cycles,
                      wall_time_s=wall, steps=steps, method="dem")
        extra = {"grains": int(self.system.n), "steps": steps,
                 "dem_steps_with_bed": int(self.system.steps),
                 "exchanges": int(c.exchanges), "wall_time_s": wall,
                 "momentum_residual": float(c.momentum_residual),
                 "net_force_jitter": c.ring.rms,
                 "packing_near_body": float(self.packing_near_body),
                 "bed_volume_fraction": float(self.bed_volume_fraction),
                 "grains_removed": int(self.removed), "depth": float(self.plan.depth),
                 "footprint_m": list(self.plan.footprint),
                 "fill_height_m": float(self.plan.fill_height), "mode": self.mode,
                 "bed_margin": self.margin,
                 "dem_dt": self.dem_dt, "mujoco_dt": float(self.model.opt.timestep),
                 "exchange_interval": c.interval, "mu_pp": float(self.system.mu_pp),
                 "smooth_taper": self.smooth_taper, "grain_rotation": self.grain_rotation}
        return res, extra


    def rft_twin(self) -> SwimResult:
        """The same body and gait at the same depth through today's MuJoCo-RFT swimmer
        (:func:`sandfish.swim.simulate` of :attr:`scenario`): the run's side-by-side."""
        from sandfish.swim import simulate

        return simulate(self.scenario)

    def report(self) -> dict:
        """The run as ``sandfish dem swim --json`` prints it: the measured metrics
        (:meth:`result`), the DEM's numbers, ``rft_eta`` and ``rft_v_x`` (:meth:`rft_twin`),
        ``complete``, ``samples``, the scenario's body, shape, medium, A/lambda, frequency
        and N, and ``limits_exceeded`` (:func:`sandfish.scenario.gait_limits_exceeded`).
        Non-finite numbers are None (strict JSON)."""
        res, extra = self.result()
        sc = self.scenario
        rft = self.rft_twin()
        out = {**res.metrics(), **extra, "rft_eta": rft.eta, "rft_v_x": rft.v_x,
               "complete": self.sample >= self.n_samples, "samples": self.sample,
               "body": sc.body, "shape": sc.shape, "medium": sc.medium_name,
               "a_over_lambda": sc.a_over_lambda, "frequency": sc.frequency,
               "n_segments": sc.n_segments,
               # what the gait asks beyond the servos (the run swims another shape there)
               "limits_exceeded": list(sc.limits_exceeded)}
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in out.items()}

    def write_results(self) -> dict:
        """Write :meth:`report` as ``result.json``, and the segment records with the pose
        records (``pose_<key>``: :class:`sandfish.swim.PoseRecorder`'s, one per sample and at
        t = 0) as ``segments.npz``, into ``out`` (each atomically: a reader never sees half a
        file); returns the report."""
        if self.out is None:
            raise ValueError("this run has no out folder to write its results to")
        poses = {f"pose_{k}": np.array(v) for k, v in self.recorder.rec.items()}
        with atomic_path(self.out / "segments.npz") as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **self.segment_records(), **poses)
        report = self.report()
        write_json_atomic(self.out / "result.json", report)
        return report


def swim_dem(scenario: Scenario, mode: str = "tiny", *, depth: float | None = None,
             margin: float = 1.0, numerics: CouplingNumerics = CouplingNumerics(),
             out: str | os.PathLike | None = None, still: bool = False, progress: bool = False,
             resume: bool = True, grain_friction: float | None = None,
             smooth_taper: bool = False, grain_rotation: bool = True
             ) -> tuple[SwimResult, dict, dict]:
    """Swim ``scenario`` in a DEM bed of ``mode`` (module docstring). With ``out`` the poured bed
    and a checkpoint after every sample are written there and a rerun resumes from them.
    ``still`` holds the servos on the t = 0 shape (no gait) from rest. ``grain_friction``:
    the grains' mu_pp from the body's insertion on (None: table S1's; the bed is poured and
    settled with table S1's either way, so it keeps that packing), one of the parameters that
    "can be easily varied" in the simulation (section 8). ``smooth_taper``: the tapered
    sandfish's segments are wedges of the taper's own widths in the DEM instead of boxes of
    its mean width over each (:func:`taper_wedges`; MuJoCo's body is the same).
    ``grain_rotation`` False: from the body's insertion on the grains translate but do not
    turn (the bed was settled turning): a medium whose grains cannot roll past the body.

    Returns (the measured :class:`SwimResult`, the DEM's numbers: grains, steps, wall_time_s,
    momentum_residual, packing near the body, ...; the per-segment records of
    :meth:`DemSwim.segment_records`)."""
    run = DemSwim(scenario, mode, depth=depth, margin=margin, numerics=numerics, out=out,
                  still=still, progress=progress, resume=resume, grain_friction=grain_friction,
                  smooth_taper=smooth_taper, grain_rotation=grain_rotation)
    run.run()
    res, extra = run.result()
    return res, extra, run.segment_records()


def _segment_model(half_extents, yaw: float, drive_gain: float, mass: float):
    """One box segment ``segment_0`` on a slide along world x with a velocity servo ``drive``
    of gain ``drive_gain`` (N s/m); axis yawed by ``yaw`` (rad); no gravity (the DEM's weight
    on it is taken by the slide)."""
    hx, hy, hz = half_extents
    c, s = math.cos(yaw / 2), math.sin(yaw / 2)
    xml = f"""<mujoco model="segment_drag">
  <option timestep="1e-4" integrator="implicitfast" gravity="0 0 0"/>
  <worldbody>
    <body name="segment_0" quat="{c!r} 0 0 {s!r}">
      <joint name="slide_x" type="slide" axis="{c * c - s * s!r} {-2 * s * c!r} 0"/>
      <geom name="segment_0" type="box" size="{hx!r} {hy!r} {hz!r}" mass="{mass!r}"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator><velocity name="drive" joint="slide_x" kv="{drive_gain!r}"/></actuator>
</mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def drag_segment(bed: Bed, cfg, psi_deg: float, *, drive_gain: float = 1e4, mass: float = 0.1,
                 numerics: CouplingNumerics = CouplingNumerics()) -> dict:
    """The rod drag of :func:`sandfish.dem.rod_drag.drag_once` with the rod a MuJoCo body: one
    box segment on a slide along world x, driven at ``cfg.speed`` by a stiff velocity servo
    (``drive_gain``, N s/m), coupled to the DEM as a swimming body's segments are.

    Same bed, rod, placement (:func:`sandfish.dem.rod_drag.insert_rod`), 10 ms rest, travel
    and 4 ms sample means, steady state over the second half. Returns the mean force on the
    segment along the drag (``drag_N``, resistive: positive against the motion), its vertical
    component (``lift_N``), the measured mean speed (m/s), the largest momentum residual (N)
    and the samples."""
    from sandfish.dem.rod_drag import SAMPLE_TIME, insert_rod, relax_and_travel_steps

    system, rod = insert_rod(bed, cfg, psi_deg, cfg.depth)
    system.set_intruder(None)
    psi = math.radians(psi_deg)
    model = _segment_model(rod.half_extents, psi, drive_gain, mass)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    dem_dt, n_dem, n_mj = numerics.resolve(system.dt)
    system.dt = dem_dt
    coupling = Coupling(model, data, system, segment_geoms(model), np.asarray(rod.center),
                        n_dem, n_mj, knuckles=False)
    relax, travel = relax_and_travel_steps(cfg, dem_dt)
    for _ in range(int(round(relax / n_dem))):
        coupling.exchange(lambda t: np.zeros(1))
    per_sample = max(1, int(round(SAMPLE_TIME / coupling.interval)))
    n_ex = int(round(travel / n_dem))
    x0 = float(data.qpos[0])
    t0 = float(data.time)
    means, acc = [], []
    direction = np.array([1.0, 0.0, 0.0])
    for k in range(n_ex):
        load = coupling.exchange(lambda t: np.full(1, cfg.speed))
        acc.append(load[0, :3])
        if (k + 1) % per_sample == 0:
            means.append(np.mean(acc, axis=0))
            acc = []
    means = np.array(means)
    steady = means[len(means) // 2:]
    return {"drag_N": float(-(steady @ direction).mean()), "lift_N": float(steady[:, 2].mean()),
            "speed_m_s": (float(data.qpos[0]) - x0) / (float(data.time) - t0),
            "momentum_residual": coupling.momentum_residual, "samples": means,
            "grains": system.n}
