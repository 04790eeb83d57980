"""Fingerprint of the DEM kernels: a tiny bed stepped with both tangential laws, then rod drags.

Refactors of :mod:`sandfish.dem` must leave every bit of these arrays unchanged (the project's
"same seed, same bits" rule). Run it before and after a change and compare::

    NUMBA_NUM_THREADS=1 python examples/dem_same_bits.py before-1.npz
    NUMBA_NUM_THREADS=2 python examples/dem_same_bits.py before-2.npz
    ... change the code ...
    NUMBA_NUM_THREADS=1 python examples/dem_same_bits.py after-1.npz
    python examples/dem_same_bits.py --compare before-1.npz after-1.npz

It uses only the public :class:`sandfish.dem.engine.DemSystem` API, so it runs on any version
of the kernels. The bed: 512 jittered 3 mm glass grains (radii 1.4-1.6 mm) dropped for 3,000
steps of 2e-5 s into a closed 3 x 3 x 6 cm box (grain-grain and wall contacts, list rebuilds).
Then, for each law and for the square rod and the cylinder (yawed 30 degrees), the rod is put
into the pile, the grains it overlaps are removed, 50 steps of rest and 300 steps of drag at
0.2 m/s along +x (grain-rod contacts, their history, the per-face forces).
"""

from __future__ import annotations

import argparse
import copy
import sys

import numpy as np

from sandfish.dem.engine import Box, DemSystem, Intruder

ARRAYS = ("pos", "vel", "omg", "frc", "trq", "nstart", "nidx", "shear", "shear_wall",
          "shear_rod")


def _bed(tangential: str) -> DemSystem:
    rng = np.random.default_rng(7)
    grid = np.stack(np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = grid * 3.4e-3 + np.array([3.5e-3, 3.5e-3, 4e-3]) + rng.uniform(-3e-4, 3e-4,
                                                                          grid.shape)
    rad = rng.uniform(1.4e-3, 1.6e-3, len(pos))
    box = Box((0.0, 0.0, 0.0), (0.03, 0.03, 0.06), walls=(True,) * 6)
    system = DemSystem("glass-3mm", pos, rad, box, tangential=tangential)
    system.vel[:] = rng.uniform(-0.05, 0.05, pos.shape)
    return system


def _record(out: dict, tag: str, system: DemSystem) -> None:
    for name in ARRAYS:
        out[f"{tag}/{name}"] = np.array(getattr(system, name))
    energy = system.energy()
    out[f"{tag}/energy"] = np.array([energy[k] for k in sorted(energy)])
    out[f"{tag}/overlaps"] = system.overlaps()


def fingerprint() -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    for tangential in ("history", "no_history"):
        bed = _bed(tangential)
        bed.step(3000)
        _record(out, f"{tangential}/bed", bed)
        for shape in ("box", "cylinder"):
            system = copy.deepcopy(bed)
            rod = Intruder(shape, (0.008, 0.003, 0.003), (0.011, 0.015, 0.008),
                           yaw=np.radians(30.0))
            system.set_intruder(rod)
            out[f"{tangential}/{shape}/removed"] = system.overlaps_intruder()
            system.remove_particles(system.overlaps_intruder())
            system.set_intruder(rod)
            rest = system.step(50)
            system.set_intruder(Intruder(shape, rod.half_extents, rod.center, rod.yaw,
                                         velocity=(0.2, 0.0, 0.0)))
            faces = [system.step(100) for _ in range(3)]
            out[f"{tangential}/{shape}/faces"] = np.array([rest, *faces])
            _record(out, f"{tangential}/{shape}", system)
    return out


def compare(a_path: str, b_path: str) -> int:
    a, b = np.load(a_path), np.load(b_path)
    if set(a.files) != set(b.files):
        print(f"different keys: {sorted(set(a.files) ^ set(b.files))}")
        return 1
    bad = [k for k in sorted(a.files) if not np.array_equal(a[k], b[k])]
    for k in bad:
        diff = np.max(np.abs(a[k].astype(float) - b[k].astype(float))) \
            if a[k].shape == b[k].shape else "shape"
        print(f"DIFFERENT {k}: max |a - b| = {diff}")
    print(f"{len(a.files) - len(bad)} of {len(a.files)} arrays bit-identical")
    return 1 if bad else 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="+", help="output .npz, or two .npz with --compare")
    parser.add_argument("--compare", action="store_true")
    args = parser.parse_args(argv)
    if args.compare:
        if len(args.paths) != 2:
            parser.error("--compare takes two paths")
        return compare(*args.paths)
    np.savez(args.paths[0], **fingerprint())
    print(f"wrote {args.paths[0]}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
