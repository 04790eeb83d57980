"""LIGGGHTS decks for the same beds and rod drags: full-size runs and our cross-check.

LIGGGHTS 3.8 (Debian package ``liggghts``, binary ``/usr/bin/liggghts``; MPI from
``openmpi-bin``, pulled in by the package) with ``model hertz/stiffness`` computes, per contact
(its ``normal_model_hertz_stiffness.h`` and ``tangential_model_*.h``)::

    F_n = sqrt(R* delta) (k_n delta - m* gamma_n v_n)
    no_history:  F_t = min(mu |F_n|, sqrt(R* delta) m* gamma_t |v_t|)
    history:     F_t = -sqrt(R* delta) (k_t s + m* gamma_t v_t), capped at mu |F_n|

with R* and m* the effective radius and mass (a wall: the grain's) and s the contact's
tangential displacement. Our law (eq. 3.6, either regularisation of :mod:`sandfish.dem.contact`)
is the same with, per pair of atom types (converted once, here)::

    k_n = k / sqrt(R*),  k_t = K_t / sqrt(R*),  gamma_n = G_n / (sqrt(R*) m*),
    gamma_t = G_t / (sqrt(R*) m*)

so the two engines integrate the same equations on the same bed (``limitForce on`` clips the
grain-grain normal force at zero as we do; LIGGGHTS's walls and meshes take no such keyword, so
there the damping may pull at the very end of a contact). Atom types: 1, 2 = the two grain
diameters, 3 = box walls, 4 = the rod. The rod is three STL meshes (sides, +x cap, -x cap)
moved by ``fix move/mesh``; ``fix mesh/surface/stress`` reports each one's force, which we
resolve exactly as our own.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

from sandfish.dem.engine import DemSystem, Intruder

__all__ = ["liggghts_binary", "contact_tables", "write_data_file", "write_deck", "run_liggghts",
           "read_face_forces", "read_final_state", "export_deck", "run_deck",
           "rod_drag_liggghts", "loop_time"]


def liggghts_binary() -> str:
    """Path of the LIGGGHTS executable; ValueError with the install hint if it is missing."""
    exe = shutil.which("liggghts")
    if exe is None:
        raise ValueError("liggghts not found on PATH: install the Debian package "
                         "(apt-get install liggghts)")
    return exe


def _types(system: DemSystem) -> tuple[np.ndarray, np.ndarray]:
    """Atom type (1 or 2) per grain, and the radius of each type."""
    radii = np.unique(system.rad)
    if len(radii) > 2:
        raise ValueError(f"LIGGGHTS export supports at most 2 grain sizes, got {len(radii)}")
    if len(radii) == 1:
        radii = np.array([radii[0], radii[0]])
    types = np.where(system.rad == radii[0], 1, 2)
    return types, radii


def contact_tables(system: DemSystem) -> dict[str, np.ndarray]:
    """Per-type-pair LIGGGHTS coefficients (4 x 4) that reproduce our contact law."""
    _, radii = _types(system)
    rho = system.preset.grains.density
    mass = rho * 4.0 / 3.0 * math.pi * radii**3
    kn = np.zeros((4, 4))
    kt = np.zeros((4, 4))
    gn = np.zeros((4, 4))
    gt = np.zeros((4, 4))
    mu = np.zeros((4, 4))
    for a in range(4):
        for b in range(4):
            grains = [t for t in (a, b) if t < 2]
            if len(grains) == 2:
                ra, rb = radii[a], radii[b]
                reff = ra * rb / (ra + rb)
                meff = mass[a] * mass[b] / (mass[a] + mass[b])
                friction = system.mu_pp
            elif len(grains) == 1:
                reff = radii[grains[0]]
                meff = mass[grains[0]]
                other = b if a == grains[0] else a
                friction = system.mu_wall if other == 2 else system.mu_bp
            else:  # wall-wall / wall-rod: never in contact; any positive value
                reff, meff, friction = radii[0], mass[0], 0.0
            kn[a, b] = system.k / math.sqrt(reff)
            kt[a, b] = system.kt / math.sqrt(reff)
            gn[a, b] = system.gn / (math.sqrt(reff) * meff)
            gt[a, b] = system.gt / (math.sqrt(reff) * meff)
            mu[a, b] = friction
    return {"kn": kn, "kt": kt, "gamman": gn, "gammat": gt, "mu": mu, "radii": radii}


def write_data_file(path: Path, system: DemSystem) -> None:
    """LIGGGHTS ``read_data`` file (atom_style granular: id type diameter density x y z)."""
    types, _ = _types(system)
    lo, hi = system.box.lo, system.box.hi
    rho = system.preset.grains.density
    lines = ["LIGGGHTS data file written by sandfish.dem", "", f"{system.n} atoms",
             "4 atom types", "", f"{lo[0]:.9g} {hi[0]:.9g} xlo xhi",
             f"{lo[1]:.9g} {hi[1]:.9g} ylo yhi", f"{lo[2]:.9g} {hi[2]:.9g} zlo zhi", "", "Atoms",
             ""]
    for i in range(system.n):
        x, y, z = system.pos[i]
        lines.append(f"{i + 1} {types[i]} {2 * system.rad[i]:.9g} {rho:.9g} "
                     f"{x:.12g} {y:.12g} {z:.12g}")
    lines += ["", "Velocities", ""]
    for i in range(system.n):
        v, w = system.vel[i], system.omg[i]
        lines.append(f"{i + 1} {v[0]:.9g} {v[1]:.9g} {v[2]:.9g} {w[0]:.9g} {w[1]:.9g} "
                     f"{w[2]:.9g}")
    path.write_text("\n".join(lines) + "\n")


def _write_stl(path: Path, name: str, quads) -> None:
    out = [f"solid {name}"]
    for quad in quads:
        a, b, c, d = (np.asarray(p) for p in quad)
        for tri in ((a, b, c), (a, c, d)):
            n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
            n = n / np.linalg.norm(n)
            out.append(f"facet normal {n[0]:.9g} {n[1]:.9g} {n[2]:.9g}\nouter loop")
            out += [f"vertex {p[0]:.12g} {p[1]:.12g} {p[2]:.12g}" for p in tri]
            out.append("endloop\nendfacet")
    out.append(f"endsolid {name}")
    path.write_text("\n".join(out) + "\n")


def _rod_meshes(folder: Path, rod: Intruder, center) -> None:
    """STL files rod_sides.stl, rod_capp.stl, rod_capm.stl (outward normals), world frame."""
    if rod.shape != "box":
        raise ValueError(f"LIGGGHTS export supports the square rod (shape 'box'), got "
                         f"{rod.shape!r}")
    hx, hy, hz = rod.half_extents
    R = rod.rotation
    c = np.asarray(center, float)

    def w(x, y, z):
        return c + R @ np.array([x, y, z])

    capp = [(w(hx, -hy, -hz), w(hx, hy, -hz), w(hx, hy, hz), w(hx, -hy, hz))]
    capm = [(w(-hx, -hy, -hz), w(-hx, -hy, hz), w(-hx, hy, hz), w(-hx, hy, -hz))]
    sides = [
        (w(-hx, hy, -hz), w(-hx, hy, hz), w(hx, hy, hz), w(hx, hy, -hz)),      # +y
        (w(-hx, -hy, -hz), w(hx, -hy, -hz), w(hx, -hy, hz), w(-hx, -hy, hz)),  # -y
        (w(-hx, -hy, hz), w(hx, -hy, hz), w(hx, hy, hz), w(-hx, hy, hz)),      # +z
        (w(-hx, -hy, -hz), w(-hx, hy, -hz), w(hx, hy, -hz), w(hx, -hy, -hz)),  # -z
    ]
    _write_stl(folder / "rod_capp.stl", "capp", capp)
    _write_stl(folder / "rod_capm.stl", "capm", capm)
    _write_stl(folder / "rod_sides.stl", "sides", sides)


def _matrix(name: str, m: np.ndarray) -> str:
    vals = " ".join(f"{v:.10g}" for v in m.ravel())
    return f"fix m_{name} all property/global {name} peratomtypepair 4 {vals}"


def write_deck(folder: str | os.PathLike, system: DemSystem, relax_steps: int, run_steps: int,
               sample_every: int = 200) -> Path:
    """Write ``in.sandfish`` (+ data file and rod meshes) reproducing ``system`` in LIGGGHTS.

    The deck relaxes ``relax_steps`` with the intruder (if any) at rest, then runs ``run_steps``
    with it moving at its velocity, writing the mean force on each rod mesh every
    ``sample_every`` steps to ``forces.txt``.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    write_data_file(folder / "bed.data", system)
    tab = contact_tables(system)
    lo, hi = system.box.lo, system.box.hi
    # wall/gran takes no limitForce keyword: wall contacts are not clipped at F_n = 0 there
    model = f"model hertz/stiffness tangential {system.tangential}"
    walls_gran = f"wall/gran {model}"
    pair = f"pair_style gran {model} limitForce on"
    lines = [
        "# sandfish.dem -> LIGGGHTS: same bed, same contact law (see sandfish/dem/liggghts.py)",
        "atom_style granular", "atom_modify map array", "boundary f f f", "newton off",
        "communicate single vel yes", "units si", "read_data bed.data",
        f"neighbor {system.preset.skin:.9g} bin", "neigh_modify delay 0",
        _matrix("kn", tab["kn"]), _matrix("kt", tab["kt"]),
        _matrix("gamman", tab["gamman"]), _matrix("gammat", tab["gammat"]),
        _matrix("coefficientFriction", tab["mu"]),
        pair, "pair_coeff * *", f"timestep {system.dt:.10g}",
        f"fix grav all gravity {-system.g[2]:.10g} vector 0.0 0.0 -1.0",
    ]
    planes = [("xplane", lo[0]), ("xplane", hi[0]), ("yplane", lo[1]), ("yplane", hi[1]),
              ("zplane", lo[2]), ("zplane", hi[2])]
    for w, (kind, value) in enumerate(planes):
        if system.box.walls[w]:
            lines.append(f"fix wall{w} all {walls_gran} primitive type 3 {kind} {value:.10g}")
    rod = system.intruder
    if rod is not None:
        _rod_meshes(folder, rod, system.intruder_center())
        for name in ("sides", "capp", "capm"):
            lines.append(f"fix {name} all mesh/surface/stress file rod_{name}.stl type 4")
        lines.append(f"fix rodwall all {walls_gran} mesh n_meshes 3 meshes sides capp capm")
    fixed = np.flatnonzero(system.inv_m == 0.0) + 1
    if len(fixed):
        lines.append("group frozen id " + " ".join(str(i) for i in fixed))
        lines.append("group mobile subtract all frozen")
        lines.append("fix integr mobile nve/sphere")
    else:
        lines.append("fix integr all nve/sphere")
    lines += ["thermo 1000", "thermo_modify lost error", f"run {int(relax_steps)}"]
    if rod is not None:
        vx, vy, vz = rod.velocity
        for name in ("sides", "capp", "capm"):
            lines.append(f"fix mv_{name} all move/mesh mesh {name} linear {vx:.10g} {vy:.10g} "
                         f"{vz:.10g}")
        cols = " ".join(f"f_{n}[{a}]" for n in ("sides", "capp", "capm") for a in (1, 2, 3))
        lines.append(f"fix faces all ave/time 1 {sample_every} {sample_every} {cols} "
                     "file forces.txt")
    lines.append(f"dump final all custom {max(1, int(run_steps))} final.dump id x y z vx vy vz")
    lines.append("dump_modify final sort id")
    lines.append(f"run {int(run_steps)}")
    deck = folder / "in.sandfish"
    deck.write_text("\n".join(lines) + "\n")
    return deck


def run_liggghts(deck: str | os.PathLike, ranks: int = 1, timeout: float = 3600.0) -> str:
    """Run LIGGGHTS on ``deck`` in its folder (mpirun -np ranks when ranks > 1); returns the log.

    Raises RuntimeError with the log's tail if LIGGGHTS fails.
    """
    if not (isinstance(ranks, int) and 1 <= ranks <= 4096):
        raise ValueError(f"ranks must be an integer in [1, 4096], got {ranks!r}")
    deck = Path(deck)
    # "-screen none" makes LIGGGHTS 3.8 crash when a mesh fix prints to the (NULL) screen
    cmd = [liggghts_binary(), "-in", deck.name, "-echo", "none", "-screen", "screen.txt",
           "-log", "log.liggghts"]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    if ranks > 1:
        mpirun = shutil.which("mpirun")
        if mpirun is None:
            raise ValueError("mpirun not found: install openmpi-bin for --ranks > 1")
        cmd = [mpirun, "-np", str(ranks), "--oversubscribe", "--bind-to", "none"] + cmd
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    proc = subprocess.run(cmd, cwd=deck.parent, env=env, capture_output=True, text=True,
                          timeout=timeout)
    log_path = deck.parent / "log.liggghts"
    log = log_path.read_text(errors="replace") if log_path.exists() else ""
    if proc.returncode != 0 or "ERROR" in log:
        tail = "\n".join((log + proc.stdout + proc.stderr).strip().splitlines()[-15:])
        raise RuntimeError(f"LIGGGHTS failed (exit {proc.returncode}):\n{tail}")
    return log


def loop_time(log: str) -> list[tuple[float, int, int, int]]:
    """(seconds, procs, steps, atoms) of every ``Loop time`` line in a LIGGGHTS log."""
    pat = r"Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps with (\d+) atoms"
    return [(float(a), int(b), int(c), int(d)) for a, b, c, d in re.findall(pat, log)]


def read_face_forces(path: str | os.PathLike) -> np.ndarray:
    """``forces.txt`` (fix ave/time) -> (samples, 6, 3) face forces in our face order."""
    rows = [line.split() for line in Path(path).read_text().splitlines()
            if line.strip() and not line.startswith("#")]
    data = np.array(rows, dtype=float)[:, 1:]
    if data.ndim != 2 or data.shape[1] != 9:
        raise ValueError(f"{path}: expected 9 force columns, got shape {data.shape}")
    faces = np.zeros((len(data), 6, 3))
    faces[:, 2] = data[:, 0:3]  # sides: all four in one mesh
    faces[:, 0] = data[:, 3:6]  # +x cap
    faces[:, 1] = data[:, 6:9]  # -x cap
    return faces


def read_final_state(folder: str | os.PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Positions and velocities (N x 3 each, atom order) of the last ``final.dump`` snapshot."""
    lines = Path(folder, "final.dump").read_text().splitlines()
    start = max(i for i, line in enumerate(lines) if line.startswith("ITEM: ATOMS"))
    data = np.array([line.split() for line in lines[start + 1:] if line.strip()], dtype=float)
    data = data[np.argsort(data[:, 0])]
    return data[:, 1:4], data[:, 4:7]


def _drag_system(cfg, psi_deg: float, bed_path=None):
    """Bed with the rod inserted as :func:`sandfish.dem.rod_drag.drag_once` does (no relax)."""
    from sandfish.dem.rod_drag import DragConfig, bed_key, insert_rod, load_bed, prepare_bed

    assert isinstance(cfg, DragConfig)
    if bed_path is not None:
        bed = load_bed(bed_path, bed_key(cfg))
    else:
        bed = prepare_bed(cfg)
    system, rod = insert_rod(bed, cfg, psi_deg, cfg.depth)
    system.set_intruder(dataclasses.replace(rod, velocity=(cfg.speed, 0.0, 0.0)))
    return bed, system


def export_deck(cfg, out: str | os.PathLike, psi_deg: float = 90.0, bed_path=None) -> Path:
    """Write the deck for one rod drag of ``cfg`` at ``psi_deg`` into folder ``out``."""
    from sandfish.dem.rod_drag import relax_and_travel_steps

    bed, system = _drag_system(cfg, psi_deg, bed_path)
    relax, travel = relax_and_travel_steps(cfg, system.dt)
    deck = write_deck(out, system, relax, travel, sample_every=max(1, int(round(4e-3 /
                                                                                system.dt))))
    meta = Path(out) / "sandfish_meta.txt"
    meta.write_text("\n".join([f"psi_deg: {psi_deg}", f"depth_m: {cfg.depth}",
                               f"speed_m_s: {cfg.speed}", f"preset: {cfg.preset}",
                               f"packing: {cfg.packing}", f"grains: {system.n}",
                               f"volume_fraction: {bed.volume_fraction:.4f}",
                               f"rod_m: {cfg.rod.width}x{cfg.rod.height}x{cfg.rod.length}"])
                    + "\n")
    return deck


def run_deck(deck: str | os.PathLike, ranks: int = 1) -> Path:
    """Run an exported deck and convert its forces into our rod-drag CSV (``forces.csv``)."""
    from sandfish.dem.rod_drag import result_from_series, write_csv

    deck = Path(deck)
    t0 = time.perf_counter()
    run_liggghts(deck, ranks=ranks)
    meta = dict(line.split(": ", 1) for line in
                (deck.parent / "sandfish_meta.txt").read_text().splitlines())
    faces = read_face_forces(deck.parent / "forces.txt")
    res = result_from_series(faces, float(meta["psi_deg"]), float(meta["depth_m"]),
                             float(meta["speed_m_s"]))
    meta.update(engine=f"LIGGGHTS ({ranks} ranks)",
                wall_time_s=f"{time.perf_counter() - t0:.1f}")
    return write_csv(deck.parent / "forces.csv", [res], meta)


def rod_drag_liggghts(cfg, out: str | os.PathLike, ranks: int = 1, progress: bool = True):
    """Every angle of ``cfg`` through LIGGGHTS on our bed; one CSV like :func:`rod_drag`."""
    from sandfish.dem.rod_drag import bed_key, prepare_bed, read_csv, save_bed, write_csv

    out = Path(out)
    bed_path = out.with_name(out.name + ".bed.npz")
    if not bed_path.exists():
        save_bed(prepare_bed(cfg, progress=progress), bed_path, bed_key(cfg))
    results, meta = [], {}
    t0 = time.perf_counter()
    for psi in cfg.angles_deg:
        folder = out.with_name(f"{out.stem}.liggghts.psi{psi:g}")
        deck = export_deck(cfg, folder, psi, bed_path=bed_path)
        rows, meta = read_csv(run_deck(deck, ranks=ranks))
        results += rows
        meta["wall_time_s"] = f"{time.perf_counter() - t0:.1f}"
        write_csv(out, results, meta)
    return results, meta
