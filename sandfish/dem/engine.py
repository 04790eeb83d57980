"""The soft-sphere DEM system: particle state, a rigid box, an optional moving intruder, and
optional rigid boxes moved by a body simulation (:mod:`sandfish.dem.coupled`).

World frame, z up, SI units. Particles are spheres (radius, mass, moment of inertia 2/5 m r^2)
that interact through the paper's contact law (see :mod:`sandfish.dem.contact`), with rigid box
walls and gravity. A particle with zero inverse mass is fixed (the "grain glued to a plate" of the
table S1 restitution experiment).
"""

from __future__ import annotations

import dataclasses
import math
import os

import numba
import numpy as np
from tqdm import tqdm

from sandfish.dem.contact import ContactLaw, ContactLaws
from sandfish.dem.energy import contact_energy_and_overlap
from sandfish.dem.integrate import forces_now, run
from sandfish.dem.intruders import (
    BODY_SLOTS,
    N_FACES,
    SHAPE_BOX,
    SHAPE_CYLINDER,
    SHAPE_WEDGE,
    BoxBodies,
    RodMotion,
    bodies_overlap_mask,
    body_poses,
    intruder_overlap_mask,
    no_bodies,
)
from sandfish.dem.neighbours import NeighbourList
from sandfish.dem.presets import GRAVITY, DemPreset, get_preset
from sandfish.dem.state import Container, GrainArrays, Stepping
from sandfish.io import atomic_path

__all__ = ["Box", "Intruder", "DemSystem", "TANGENTIAL_MODELS"]

TANGENTIAL_MODELS = ("history", "no_history")


@dataclasses.dataclass(frozen=True)
class Box:
    """Axis-aligned container [lo, hi] (m). ``walls``: rigid faces (x-, x+, y-, y+, z-, z+)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    walls: tuple[bool, ...] = (True, True, True, True, True, False)

    def __post_init__(self):
        for a, (l, h) in enumerate(zip(self.lo, self.hi, strict=True)):
            if not (math.isfinite(l) and math.isfinite(h) and h > l):
                raise ValueError(f"box extent along axis {a} must be finite with hi > lo, "
                                 f"got lo={l!r}, hi={h!r}")
        if len(self.walls) != 6:
            raise ValueError(f"walls must have 6 flags, got {len(self.walls)}")

    @property
    def size(self) -> np.ndarray:
        return np.asarray(self.hi) - np.asarray(self.lo)


@dataclasses.dataclass(frozen=True)
class Intruder:
    """A rigid body moved kinematically at constant velocity (its forces are measured).

    Attributes:
      shape: "box" (square rod) or "cylinder" (figure S1 validation rod).
      half_extents: box: (half length along the rod axis, half width, half height), m;
        cylinder: (half length, radius, radius), m.
      center: centre at t = 0 of the drag (world, m).
      yaw: angle (rad) of the rod axis from world +x, about +z. The rod's local y is horizontal,
        local z is world up.
      velocity: constant translational velocity (world, m/s).
    """

    shape: str
    half_extents: tuple[float, float, float]
    center: tuple[float, float, float]
    yaw: float = 0.0
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self):
        if self.shape not in ("box", "cylinder"):
            raise ValueError(f"shape must be 'box' or 'cylinder', got {self.shape!r}")
        if not all(h > 0 for h in self.half_extents):
            raise ValueError(f"half_extents must be > 0 m, got {self.half_extents!r}")

    @property
    def shape_code(self) -> int:
        return SHAPE_BOX if self.shape == "box" else SHAPE_CYLINDER

    @property
    def rotation(self) -> np.ndarray:
        """Rod-frame axes as columns: world = rotation @ local."""
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    @property
    def bounding_radius(self) -> float:
        return float(np.linalg.norm(self.half_extents))

    @property
    def axis(self) -> np.ndarray:
        return self.rotation[:, 0]


class DemSystem:
    """Spheres in a box under gravity, stepped by :func:`sandfish.dem.integrate.run`.

    Args:
      preset: a :class:`DemPreset` or its name (contact constants, dt).
      positions: (N, 3) centres, m.
      radii: (N,) radii, m.
      box: the container.
      fixed: optional (N,) bool, True for immobile particles.
      friction, damping: False switches mu (all contacts) or G_n off (energy checks).
      mu_pp: override of the particle friction (bed preparation), or None for the preset's.
      gravity: magnitude (m/s^2) along world -z.
      dt: time step (s), or None for the preset's.
      tangential: "history" (tangential spring, Coulomb cap; the default) or "no_history"
        (viscous regularisation): see :mod:`sandfish.dem.contact`.
    """

    def __init__(self, preset: str | DemPreset, positions, radii, box: Box, *, fixed=None,
                 friction: bool = True, damping: bool = True, mu_pp: float | None = None,
                 gravity: float = GRAVITY, dt: float | None = None,
                 tangential: str = "history"):
        self.preset = get_preset(preset)
        pos = np.ascontiguousarray(positions, dtype=float)
        rad = np.ascontiguousarray(radii, dtype=float)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise ValueError(f"positions must have shape (N, 3), got {pos.shape}")
        if rad.shape != (pos.shape[0],):
            raise ValueError(f"radii must have shape ({pos.shape[0]},), got {rad.shape}")
        if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(rad)) and np.all(rad > 0)):
            raise ValueError("positions must be finite and radii finite and > 0 m")
        self.dt = float(self.preset.dt if dt is None else dt)
        if not (0.0 < self.dt <= 1e-3):
            raise ValueError(f"dt must lie in (0, 1e-3] s, got {dt!r}")
        if not (math.isfinite(gravity) and gravity >= 0.0):
            raise ValueError(f"gravity must be finite and >= 0 m/s^2, got {gravity!r}")
        g = self.preset.grains
        self.box = box
        self.pos = pos.copy()
        self.rad = rad.copy()
        self.vel = np.zeros_like(pos)
        self.omg = np.zeros_like(pos)
        self.frc = np.zeros_like(pos)
        self.trq = np.zeros_like(pos)
        mass = g.density * 4.0 / 3.0 * math.pi * rad**3
        self.mass = mass
        fixed = np.zeros(len(rad), bool) if fixed is None else np.asarray(fixed, bool)
        self.inv_m = np.where(fixed, 0.0, 1.0 / mass)
        self.inv_i = np.where(fixed, 0.0, 1.0 / (0.4 * mass * rad**2))
        self.g = np.array([0.0, 0.0, -float(gravity)])
        self.k = g.hardness
        self.gn = g.damping if damping else 0.0
        self.friction = bool(friction)
        mu = g.mu_pp if mu_pp is None else float(mu_pp)
        if not (0.0 <= mu <= 10.0):
            raise ValueError(f"mu_pp must lie in [0, 10], got {mu_pp!r}")
        self.mu_pp = mu if friction else 0.0
        self.mu_wall = self.preset.wall_friction if friction else 0.0
        self.mu_bp = g.mu_bp if friction else 0.0
        self.time = 0.0
        self.steps = 0
        # neighbour-list builds since this object was made or loaded (not checkpointed): the
        # coupling's cost measurement (sandfish.bench.dem_swim) counts them
        self.list_builds = 0
        self.intruder: Intruder | None = None
        self.intruder_time = 0.0  # time since the intruder's reference position
        self._forces_valid = False
        # contact history: half neighbour list (start, index) and the tangential displacement
        # (m) of every listed pair, of every grain on each box face and on the intruder
        self.nstart = np.zeros(self.n + 1, np.int64)
        self.nidx = np.zeros(0, np.int64)
        self.shear = np.zeros((3, 0))
        # positions at which the neighbour list was built (inf: not built for these grains)
        self.list_ref = np.full((self.n, 3), np.inf)
        self.shear_wall = np.zeros((self.n, 18))
        self.shear_rod = np.zeros((self.n, 3))
        # the boxes of a coupled body (none by default), their contact history per grain and
        # their mean load (force, torque about the centre; N, N m) over the last step() call
        self.bodies: BoxBodies = no_bodies()
        self.slot_body = np.full((self.n, BODY_SLOTS), -1, np.int64)
        self.shear_body = np.zeros((self.n, BODY_SLOTS, 3))
        self.body_load = np.zeros((0, 6))
        self.body_reaction = np.zeros(3)
        self.set_tangential(tangential)

    # --- state ------------------------------------------------------------------------------
    @property
    def n(self) -> int:
        return len(self.rad)

    def _rod_motion(self) -> RodMotion:
        """The intruder at its current centre, for the kernels (``on`` False without one)."""
        rod = self.intruder
        if rod is None:
            z3 = np.zeros(3)
            return RodMotion(False, 0, z3, np.eye(3), np.ones(3), 0.0, z3)
        c = np.asarray(rod.center, float) + np.asarray(rod.velocity, float) * self.intruder_time
        return RodMotion(True, rod.shape_code, c, rod.rotation,
                         np.asarray(rod.half_extents, float), rod.bounding_radius,
                         np.asarray(rod.velocity, float))

    def intruder_center(self) -> np.ndarray | None:
        """Current centre (m, world) of the intruder, or None."""
        return None if self.intruder is None else self._rod_motion().center

    def set_intruder(self, intruder: Intruder | None):
        """Place (or remove) the intruder. The grains' contact history on it is kept when only
        its velocity changes (same shape, size, yaw and current centre), cleared otherwise."""
        old = self.intruder
        same_body = (old is not None and intruder is not None
                     and dataclasses.replace(old, velocity=intruder.velocity,
                                             center=intruder.center) == intruder
                     and np.array_equal(self.intruder_center(), np.asarray(intruder.center)))
        if not same_body:
            self.shear_rod[:] = 0.0
        self.intruder = intruder
        self.intruder_time = 0.0
        self._forces_valid = False

    def overlaps_intruder(self) -> np.ndarray:
        """(N,) bool: particles touching or inside the intruder (all False without one)."""
        rod = self._rod_motion()
        if not rod.on:
            return np.zeros(self.n, bool)
        return intruder_overlap_mask(self.pos, self.rad, rod)

    def set_bodies(self, center, rotation, half_extents, velocity, omega, shape=None,
                   taper=None, *, keep_forces: bool = False) -> None:
        """Place M rigid boxes (a body's segments) at their current poses and velocities, for
        the next :meth:`step` (they move kinematically over it: see
        :class:`sandfish.dem.intruders.BoxBodies` for the arrays, world frame, SI). The grains'
        contact history on box ``b`` is kept while the number of boxes stays the same.
        ``shape``: (M,) ``SHAPE_BOX`` (default), ``SHAPE_CYLINDER`` or ``SHAPE_WEDGE`` per
        body; ``taper``: (M,) a wedge's change of half width per m of its local x (default 0;
        a wedge's half width must stay >= 0 at both ends, the others' taper 0).

        ``keep_forces``: the grains keep the forces of the last step (with the boxes where the
        DEM had moved them) for the first half kick, instead of a fresh force pass at the new
        poses; for a coupling that re-places the boxes every few steps by a small correction
        (:mod:`sandfish.dem.coupled`: the pass cost a quarter of the run)."""
        center = np.ascontiguousarray(center, dtype=float).reshape(-1, 3)
        m = center.shape[0]
        rotation = np.ascontiguousarray(rotation, dtype=float).reshape(m, 3, 3)
        half = np.ascontiguousarray(half_extents, dtype=float).reshape(m, 3)
        velocity = np.ascontiguousarray(velocity, dtype=float).reshape(m, 3)
        omega = np.ascontiguousarray(omega, dtype=float).reshape(m, 3)
        taper = (np.zeros(m) if taper is None
                 else np.ascontiguousarray(taper, dtype=float).reshape(m))
        if not np.all(half > 0):
            raise ValueError(f"half_extents must be > 0 m, got {half!r}")
        for name, arr in (("center", center), ("rotation", rotation), ("velocity", velocity),
                          ("omega", omega), ("taper", taper)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} of the bodies must be finite, got {arr!r}")
        shape = (np.full(m, SHAPE_BOX, np.int64) if shape is None
                 else np.ascontiguousarray(shape, dtype=np.int64).reshape(m))
        if not np.all((shape == SHAPE_BOX) | (shape == SHAPE_CYLINDER)
                      | (shape == SHAPE_WEDGE)):
            raise ValueError(f"shape must hold {SHAPE_BOX} (box), {SHAPE_CYLINDER} "
                             f"(cylinder) or {SHAPE_WEDGE} (wedge), got {shape!r}")
        wedge = shape == SHAPE_WEDGE
        narrowest = half[:, 1] - np.abs(taper) * half[:, 0]
        if np.any(taper[~wedge] != 0.0) or np.any(narrowest[wedge] < -1e-12 * half[wedge, 1]):
            raise ValueError("taper must be 0 on boxes and cylinders and keep a wedge's half "
                             f"width >= 0 at both ends (|taper| <= half width / half length), "
                             f"got {taper!r}")
        if m != self.bodies.center.shape[0]:
            self.slot_body[:] = -1
            self.shear_body[:] = 0.0
        widest = half.copy()
        widest[:, 1] += np.abs(taper) * half[:, 0]
        self.bodies = BoxBodies(center, rotation, np.concatenate([half, taper[:, None]], 1),
                                np.linalg.norm(widest, axis=1), velocity, omega, shape)
        if not keep_forces:
            self._forces_valid = False

    def overlaps_bodies(self) -> np.ndarray:
        """(N,) bool: particles touching or inside any box of :attr:`bodies`."""
        return bodies_overlap_mask(self.pos, self.rad, self.bodies)

    def remove_particles(self, mask):
        """Delete the particles where ``mask`` is True (e.g. those overlapping a new intruder)."""
        keep = ~np.asarray(mask, bool)
        owner = np.repeat(np.arange(self.n), np.diff(self.nstart))
        kept_pair = keep[owner] & keep[self.nidx]
        new_id = np.cumsum(keep) - 1
        counts = np.bincount(new_id[owner[kept_pair]], minlength=int(keep.sum()))
        self.nstart = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
        self.nidx = np.ascontiguousarray(new_id[self.nidx[kept_pair]], dtype=np.int64)
        self.shear = np.ascontiguousarray(self.shear[:, kept_pair])
        for name in ("pos", "rad", "vel", "omg", "frc", "trq", "mass", "inv_m", "inv_i",
                     "shear_wall", "shear_rod", "slot_body", "shear_body", "list_ref"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name)[keep]))
        self._forces_valid = False

    def set_tangential(self, tangential: str) -> None:
        """Switch the friction regularisation ("history" or "no_history"); clears the contact
        history."""
        if tangential not in TANGENTIAL_MODELS:
            raise ValueError(f"tangential must be one of {', '.join(TANGENTIAL_MODELS)}, got "
                             f"{tangential!r}")
        friction = self.friction
        history = tangential == "history"
        self.tangential = tangential
        self.gt = (self.preset.spring_damping if history else self.preset.tangential_damping
                   ) if friction else 0.0
        self.kt = (self.preset.tangential_stiffness_ratio * 1.5 * self.k
                   if friction and history else 0.0)
        self.shear[:] = 0.0
        self.shear_wall[:] = 0.0
        self.shear_rod[:] = 0.0
        self.slot_body[:] = -1
        self.shear_body[:] = 0.0
        self._forces_valid = False

    def _container(self) -> Container:
        return Container(np.asarray(self.box.lo, float), np.asarray(self.box.hi, float),
                         np.array(self.box.walls, dtype=np.bool_))

    def _laws(self) -> ContactLaws:
        """The eq. 3.6 constants of grain pairs, walls and the intruder."""
        def law(mu):
            return ContactLaw(float(self.k), float(self.gn), float(self.gt), float(self.kt),
                              float(mu))
        return ContactLaws(law(self.mu_pp), law(self.mu_wall), law(self.mu_bp),
                           self.tangential == "history")

    def _grain_arrays(self) -> GrainArrays:
        return GrainArrays(self.pos, self.vel, self.omg, self.frc, self.trq, self.rad,
                           self.inv_m, self.inv_i, self.shear_wall, self.shear_rod)

    def _neighbour_list(self) -> NeighbourList:
        return NeighbourList(self.nstart, self.nidx, self.shear)

    def _keep_list(self, nlist: NeighbourList) -> None:
        self.nstart, self.nidx, self.shear = nlist

    def _refresh_forces(self):
        self.body_load = np.zeros((self.bodies.center.shape[0], 6))
        self.body_reaction = np.zeros(3)
        self._keep_list(forces_now(self._grain_arrays(), self._neighbour_list(),
                                   self._container(), self._rod_motion(), self._laws(),
                                   float(self.preset.skin), numba.get_num_threads() == 1,
                                   self.bodies, self.slot_body, self.shear_body,
                                   self.body_load, self.body_reaction))
        self.list_ref = self.pos.copy()
        self.list_builds += 1
        self._forces_valid = True

    # --- stepping ---------------------------------------------------------------------------
    def step(self, nsteps: int, *, viscous: float = 0.0, keep_list: bool = False) -> np.ndarray:
        """Advance ``nsteps`` time steps. Returns the intruder's per-face forces (6 x 3, N,
        world frame; face order in :data:`sandfish.dem.intruders.N_FACES`) averaged over them.

        ``keep_list``: keep the neighbour list of the previous call while it is valid instead
        of rebuilding it on entry (:func:`sandfish.dem.integrate.run`): for many short calls.
        Both are the same physics; the round-off follows the list's build.

        The boxes of :attr:`bodies` move over the steps at their velocities and end there;
        their load averaged over the steps is left in :attr:`body_load` (M x 6: force, N,
        and torque about the box centre, N m, world frame) and what they put on the grains in
        :attr:`body_reaction` (3, N)."""
        nsteps = int(nsteps)
        if nsteps < 0:
            raise ValueError(f"nsteps must be >= 0, got {nsteps}")
        if not self._forces_valid:
            self._refresh_forces()
        face_sum = np.zeros((N_FACES, 3))
        if nsteps == 0:
            return face_sum
        rod = self._rod_motion()
        stepping = Stepping(float(self.dt), self.g, float(self.preset.skin), float(viscous),
                            numba.get_num_threads() == 1)
        bodies = self.bodies
        body_sum = np.zeros((bodies.center.shape[0], 6))
        reaction_sum = np.zeros(3)
        builds, nlist, self.list_ref = run(self._grain_arrays(), self._neighbour_list(),
                                      self._container(), rod, self._laws(), stepping, nsteps,
                                      face_sum, bodies, self.slot_body, self.shear_body,
                                      body_sum, reaction_sum, self.list_ref, bool(keep_list))
        self._keep_list(nlist)
        self.list_builds += builds
        if bodies.center.shape[0] > 0:
            center = np.empty_like(bodies.center)
            rotation = np.empty_like(bodies.rotation)
            body_poses(bodies, nsteps * self.dt, center, rotation)
            self.bodies = bodies._replace(center=center, rotation=rotation)
        self.body_load = body_sum / nsteps
        self.body_reaction = reaction_sum / nsteps
        if not np.all(np.isfinite(self.pos)):
            raise FloatingPointError(
                f"DEM state became non-finite after {self.steps + nsteps} steps "
                f"(dt={self.dt} s too large for this preset?)")
        self.steps += nsteps
        self.time += nsteps * self.dt
        if rod.on:
            self.intruder_time += nsteps * self.dt
        return face_sum / nsteps

    def advance(self, duration: float, *, chunk: int = 500, progress: bool = False,
                desc: str = "DEM", viscous: float = 0.0, callback=None) -> None:
        """Advance by ``duration`` seconds in chunks of ``chunk`` steps (tqdm bar if asked).

        ``callback(system, face_mean)`` is called after every chunk with the chunk's mean
        intruder face forces.
        """
        total = int(round(duration / self.dt))
        if total < 0:
            raise ValueError(f"duration must be >= 0 s, got {duration!r}")
        with tqdm(total=total, desc=desc, unit="step", disable=not progress,
                  leave=False) as bar:
            done = 0
            while done < total:
                m = min(chunk, total - done)
                face = self.step(m, viscous=viscous)
                done += m
                bar.update(m)
                if callback is not None:
                    callback(self, face)

    # --- diagnostics ------------------------------------------------------------------------
    def _contact_state(self):
        return contact_energy_and_overlap(self.pos, self.rad, float(self.k), self._container(),
                                          self._rod_motion())

    def energy(self) -> dict:
        """Energies (J): kinetic (translation + rotation), gravitational (m g z), elastic."""
        mobile = self.inv_m > 0
        m = self.mass[mobile]
        kin = 0.5 * float(np.sum(m[:, None] * self.vel[mobile] ** 2))
        inertia = 0.4 * m * self.rad[mobile] ** 2
        rot = 0.5 * float(np.sum(inertia[:, None] * self.omg[mobile] ** 2))
        grav = float(np.sum(m * (-self.g[2]) * self.pos[mobile, 2]))
        elastic, _ = self._contact_state()
        return {"kinetic": kin + rot, "gravitational": grav, "elastic": float(elastic),
                "total": kin + rot + grav + float(elastic)}

    def overlaps(self) -> np.ndarray:
        """Per particle, its largest overlap (m) with any grain, wall or the intruder."""
        return self._contact_state()[1]

    def state_nbytes(self) -> int:
        """Bytes held by the system's arrays (grain state, neighbour list, contact history);
        the stepping kernel adds 136 bytes per grain and 57 per listed pair of scratch while it
        runs."""
        return int(sum(getattr(self, name).nbytes for name in self._ARRAYS))

    def kinetic_energy_per_grain(self) -> float:
        mobile = self.inv_m > 0
        return 0.5 * float(np.sum(self.mass[mobile, None] * self.vel[mobile] ** 2)) / max(
            1, int(mobile.sum()))

    # --- checkpoints ------------------------------------------------------------------------
    _ARRAYS = ("pos", "rad", "vel", "omg", "frc", "trq", "mass", "inv_m", "inv_i", "g",
               "nstart", "nidx", "shear", "shear_wall", "shear_rod", "slot_body", "shear_body",
               "list_ref")

    def save(self, path: str | os.PathLike, **meta) -> None:
        """Write a checkpoint (npz, atomically); ``meta`` values must be numbers or strings."""
        scalars = dict(time=self.time, steps=self.steps, dt=self.dt, k=self.k, gn=self.gn,
                       gt=self.gt, kt=self.kt, mu_pp=self.mu_pp, mu_wall=self.mu_wall,
                       mu_bp=self.mu_bp, friction=self.friction,
                       intruder_time=self.intruder_time, forces_valid=self._forces_valid)
        arrays = {name: getattr(self, name) for name in self._ARRAYS}
        extra = {"box_lo": np.asarray(self.box.lo), "box_hi": np.asarray(self.box.hi),
                 "box_walls": np.asarray(self.box.walls), "preset": np.asarray(self.preset.name),
                 "tangential": np.asarray(self.tangential)}
        if self.intruder is not None:
            r = self.intruder
            extra.update(rod_shape=np.asarray(r.shape), rod_half=np.asarray(r.half_extents),
                         rod_center=np.asarray(r.center), rod_yaw=np.asarray(r.yaw),
                         rod_velocity=np.asarray(r.velocity))
        if self.bodies.center.shape[0] > 0:
            extra.update({f"bodies_{k}": np.asarray(v)
                          for k, v in self.bodies._asdict().items()})
        meta_arrays = {f"meta_{k}": np.asarray(v) for k, v in meta.items()}
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays, **extra, **meta_arrays,
                         **{f"s_{k}": np.asarray(v) for k, v in scalars.items()})

    @classmethod
    def load(cls, path: str | os.PathLike) -> tuple[DemSystem, dict]:
        """Read a checkpoint written by :meth:`save`. Returns (system, meta)."""
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        if "tangential" not in data:
            raise ValueError(f"{path}: checkpoint from a sandfish.dem without contact history; "
                             "prepare it again")
        box = Box(tuple(data["box_lo"]), tuple(data["box_hi"]),
                  tuple(bool(w) for w in data["box_walls"]))
        sys_ = cls(str(data["preset"]), data["pos"], data["rad"], box, dt=float(data["s_dt"]),
                   tangential=str(data["tangential"]))
        for name in cls._ARRAYS:
            if name in data:  # checkpoints from before the coupled bodies lack their history
                setattr(sys_, name, np.ascontiguousarray(data[name]))
        if "bodies_center" in data:
            arrays = {k: np.ascontiguousarray(data[f"bodies_{k}"]) for k in BoxBodies._fields}
            half = arrays["half_extents"]
            if half.shape[1] == 3:  # checkpoints from before the wedges: no taper column
                arrays["half_extents"] = np.ascontiguousarray(
                    np.concatenate([half, np.zeros((half.shape[0], 1))], axis=1))
            sys_.bodies = BoxBodies(**arrays)
        for name in ("time", "k", "gn", "gt", "kt", "mu_pp", "mu_wall", "mu_bp", "intruder_time"):
            setattr(sys_, name, float(data[f"s_{name}"]))
        sys_.steps = int(data["s_steps"])
        sys_.friction = bool(data["s_friction"])
        if "rod_shape" in data:
            sys_.intruder = Intruder(str(data["rod_shape"]), tuple(data["rod_half"]),
                                     tuple(data["rod_center"]), float(data["rod_yaw"]),
                                     tuple(data["rod_velocity"]))
        sys_._forces_valid = bool(data["s_forces_valid"])
        meta = {k[5:]: data[k].item() for k in data if k.startswith("meta_")}
        return sys_, meta
