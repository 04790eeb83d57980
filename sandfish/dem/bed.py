"""Bed preparation: poured, settled granular beds at a target volume fraction.

Protocol (our stand-in for the paper's air-fluidised bed, section 2):

1. Grains (50:50 by number of the preset's two diameters, species shuffled with the seed) are
   placed on a jittered cubic lattice of spacing 1.2 d_max (volume fraction ~0.3) filling the
   container's footprint from the floor up, at rest.
2. They fall and settle under gravity with a *preparation* particle friction ``mu_prep``
   (``DemPreset.prep``): high friction (1.0) for the loosely packed bed, 0.15 for the closely
   packed one. This is how the packing is controlled (a fluidised bed does it with air pulses).
   Settling stops when the kinetic energy per grain falls below 1e-4 m g d.
3. The friction is set back to the table S1 value; the bed slumps a little, is quenched for
   20 ms (global viscous drag 30/s) and settles freely until the kinetic energy per grain is
   below 1e-6 m g d (at rest: the median grain then moves < 0.1 um in 50 ms).

Measured on the tiny rod-drag beds (8.4 x 6.4 cm, 4.5 cm deep, seed 0): LP 0.611 (0.607 before
step 3; preparation friction 3 or 10 instead of 1 gave 0.612 / 0.609, so 0.60 is not reached
with table S1's slippery mu_pp = 0.10), CP 0.617. The tangential spring of the default friction
holds a packing once it has settled (with the history-free friction a bed at rest crept
~+0.005 in 0.1 s, and LP ended near 0.62 too).

The volume fraction is measured in the bulk: by Monte Carlo sampling points in the region at
least two mean diameters from every wall, from the floor and from the free surface.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from sandfish.dem.contact import CONTACT_VERSION
from sandfish.dem.engine import Box, DemSystem
from sandfish.dem.presets import DemPreset, get_preset
from sandfish.integrity import IntegrityError, bytes_digest, content_key, read_sealed, write_sealed

__all__ = ["Bed", "PACKINGS", "pour_bed", "bulk_volume_fraction", "surface_height",
           "preparation_key", "save_bed", "load_bed"]

# Ref: section 2, loosely (LP) and closely (CP) packed preparations.
PACKINGS = {"lp": 0.60, "cp": 0.62}


@dataclasses.dataclass
class Bed:
    """A settled bed: the system plus what was measured on it.

    Attributes:
      system: the DEM system (grains at rest in the box).
      packing: "lp" or "cp".
      volume_fraction: bulk volume fraction measured after settling.
      surface_z: height of the free surface, m (world z).
      settle_time: simulated preparation time, s.
    """

    system: DemSystem
    packing: str
    volume_fraction: float
    surface_z: float
    settle_time: float


def _lattice(preset: DemPreset, footprint, n_grains: int, rng) -> tuple[np.ndarray, np.ndarray]:
    g = preset.grains
    dmax = max(g.diameters)
    a = 1.2 * dmax
    nx = int((footprint[0] - a) // a) + 1
    ny = int((footprint[1] - a) // a) + 1
    if nx < 1 or ny < 1:
        raise ValueError(f"footprint {footprint!r} m too small for {dmax} m grains")
    nz = -(-n_grains // (nx * ny))
    ix, iy, iz = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij")
    cells = np.stack([ix.ravel(), iy.ravel(), iz.ravel()], axis=1)
    order = np.lexsort((cells[:, 0], cells[:, 1], cells[:, 2]))[:n_grains]
    cells = cells[order]
    offset = 0.5 * (np.asarray(footprint[:2]) - a * np.array([nx - 1, ny - 1]))
    pos = np.empty((n_grains, 3))
    pos[:, 0] = offset[0] + a * cells[:, 0]
    pos[:, 1] = offset[1] + a * cells[:, 1]
    pos[:, 2] = 0.5 * a + a * cells[:, 2]
    pos += rng.uniform(-0.08, 0.08, size=pos.shape) * dmax
    counts = np.round(np.asarray(g.number_fractions) * n_grains).astype(int)
    counts[-1] = n_grains - counts[:-1].sum()
    diam = np.repeat(np.asarray(g.diameters), counts)
    rng.shuffle(diam)
    return pos, 0.5 * diam


def grains_for(preset: DemPreset, footprint, fill_height: float, phi: float) -> int:
    """Number of grains that fill ``footprint`` (m x m) to ``fill_height`` (m) at ``phi``."""
    g = preset.grains
    mean_vol = float(np.dot(g.number_fractions, math.pi / 6 * np.asarray(g.diameters) ** 3))
    return int(round(phi * footprint[0] * footprint[1] * fill_height / mean_vol))


def surface_height(system: DemSystem) -> float:
    """Free-surface height (m): median over interior columns (2 d_max wide) of the highest
    grain top in each column."""
    pos, rad = system.pos, system.rad
    lo = np.asarray(system.box.lo)
    hi = np.asarray(system.box.hi)
    w = 4.0 * float(rad.max())
    nx = max(1, int((hi[0] - lo[0]) / w))
    ny = max(1, int((hi[1] - lo[1]) / w))
    cx = np.clip(((pos[:, 0] - lo[0]) / (hi[0] - lo[0]) * nx).astype(int), 0, nx - 1)
    cy = np.clip(((pos[:, 1] - lo[1]) / (hi[1] - lo[1]) * ny).astype(int), 0, ny - 1)
    top = np.full((nx, ny), -np.inf)
    np.maximum.at(top, (cx, cy), pos[:, 2] + rad)
    inner = top[1:-1, 1:-1] if nx > 2 and ny > 2 else top
    vals = inner[np.isfinite(inner)]
    return float(np.median(vals))


def bulk_volume_fraction(system: DemSystem, surface_z: float | None = None,
                         margin: float | None = None, samples: int = 200_000,
                         seed: int = 0, exclude=None) -> float:
    """Volume fraction in the bulk, by sampling points uniformly in the region ``margin``
    (default 2 mean diameters) away from the walls, the floor and the free surface.

    ``exclude(points) -> bool mask`` removes points (e.g. those inside an intruder).
    """
    pos, rad = system.pos, system.rad
    if surface_z is None:
        surface_z = surface_height(system)
    m = 4.0 * float(rad.mean()) if margin is None else float(margin)
    lo = np.asarray(system.box.lo) + m
    hi = np.array([system.box.hi[0] - m, system.box.hi[1] - m, surface_z - m])
    if np.any(hi <= lo):
        raise ValueError(f"bed too small to measure a bulk volume fraction with margin {m} m")
    rng = np.random.default_rng(seed)
    pts = rng.uniform(lo, hi, size=(samples, 3))
    if exclude is not None:
        pts = pts[~exclude(pts)]
    tree = cKDTree(pos)
    dist, idx = tree.query(pts, k=4, distance_upper_bound=2.0 * float(rad.max()))
    ok = np.isfinite(dist)
    inside = np.zeros(len(pts), bool)
    safe = np.where(ok, idx, 0)
    inside = np.any(ok & (dist < rad[safe]), axis=1)
    return float(inside.mean())


def pour_bed(preset: str | DemPreset, footprint=(0.08, 0.08), fill_height: float = 0.05,
             packing: str = "lp", seed: int = 0, progress: bool = False,
             max_settle_time: float = 1.5) -> Bed:
    """Pour and settle a bed in a box of ``footprint`` (m x m), about ``fill_height`` (m) deep.

    The number of grains is the one that fills the box to ``fill_height`` at the packing's
    target volume fraction. Returns the settled :class:`Bed` with its measured bulk volume
    fraction. Deterministic for a given seed (and any thread count).
    """
    p = get_preset(preset)
    if packing not in PACKINGS:
        raise ValueError(f"packing must be one of {', '.join(PACKINGS)}, got {packing!r}")
    fx, fy = (float(v) for v in footprint)
    dmax = max(p.grains.diameters)
    if not (10 * dmax <= fx <= 2.0 and 10 * dmax <= fy <= 2.0):
        raise ValueError(f"footprint must lie in [{10 * dmax:.3g}, 2] m per side, "
                         f"got {footprint!r}")
    if not (8 * dmax <= fill_height <= 1.0):
        raise ValueError(f"fill_height must lie in [{8 * dmax:.3g}, 1] m, got {fill_height!r}")
    rng = np.random.default_rng(seed)
    n = grains_for(p, (fx, fy), fill_height, PACKINGS[packing])
    pos, rad = _lattice(p, (fx, fy), n, rng)
    top = float(pos[:, 2].max()) + dmax
    box = Box((0.0, 0.0, 0.0), (fx, fy, max(top, 2 * fill_height)))
    mu_prep, viscous_prep = p.prep[packing]
    system = DemSystem(p, pos, rad, box, mu_pp=mu_prep)
    mean_d = p.grains.mean_diameter
    ke_stop = 1e-4 * p.particle_mass(mean_d) * 9.81 * mean_d
    # fall: the time to drop the column's height, then settle until (nearly) at rest
    fall = math.sqrt(2.0 * top / 9.81)
    if viscous_prep > 0:
        fall = max(fall, top / (9.81 / viscous_prep))
    system.advance(fall, progress=progress, desc=f"pour {packing}", viscous=viscous_prep)
    t = fall
    chunk = 0.02
    while t < max_settle_time and system.kinetic_energy_per_grain() > ke_stop:
        system.advance(chunk, progress=False, viscous=viscous_prep)
        t += chunk
    # back to the table S1 friction: the packing slumps a little (measured: phi 0.607 -> 0.611
    # in 50 ms for LP) and comes to rest again; quench briefly, then settle freely by the same
    # criterion
    system.mu_pp = p.grains.mu_pp
    system.advance(0.02, viscous=30.0)
    t += 0.02
    settle_end = t + max_settle_time
    while True:
        system.advance(chunk)
        t += chunk
        if system.kinetic_energy_per_grain() <= ke_stop * 1e-2 or t >= settle_end:
            break
    z_s = surface_height(system)
    phi = bulk_volume_fraction(system, z_s, seed=seed)
    return Bed(system=system, packing=packing, volume_fraction=phi, surface_z=z_s,
               settle_time=t)


def preparation_key(preset: str, packing: str, footprint, fill_height: float, seed: int) -> str:
    """Names a settled bed by what it was prepared from (grains, packing, box footprint in m,
    fill height in m, seed, contact law): a bed checkpoint is reused only for the same key."""
    return content_key({"preset": preset, "packing": packing,
                        "footprint_m": [float(v) for v in footprint],
                        "fill_height_m": float(fill_height), "seed": int(seed),
                        "contact": CONTACT_VERSION})


def save_bed(bed: Bed, path: str | os.PathLike, key: str) -> None:
    """Checkpoint a settled bed: ``path`` (npz) and ``<path>.json``, a sealed record of the
    bed's key and the npz bytes' digest (:mod:`sandfish.integrity`)."""
    bed.system.save(path, packing=bed.packing, volume_fraction=bed.volume_fraction,
                    surface_z=bed.surface_z, settle_time=bed.settle_time, bed_key=key)
    write_sealed(f"{path}.json", {"bed_key": key,
                                  "npz_sha256": bytes_digest(Path(path).read_bytes())})


def load_bed(path: str | os.PathLike, key: str) -> Bed:
    """A bed checkpoint of :func:`save_bed`, verified: ValueError naming the file if its record
    is missing or damaged, its bytes changed, or it was prepared for another key."""
    path = Path(path)
    try:
        record = read_sealed(f"{path}.json", expect={"bed_key": key})
    except IntegrityError as err:
        raise ValueError(f"bed checkpoint {path} cannot be reused: {err.reason} "
                         f"({err.path.name}); delete it to prepare the bed again") from None
    if bytes_digest(path.read_bytes()) != record["npz_sha256"]:
        raise ValueError(f"bed checkpoint {path} cannot be reused: its bytes changed since it "
                         "was written; delete it to prepare the bed again")
    system, m = DemSystem.load(path)
    return Bed(system, str(m["packing"]), float(m["volume_fraction"]), float(m["surface_z"]),
               float(m["settle_time"]))
