"""Rod drag: the square rod of section 3 dragged horizontally through a settled bed.

Geometry (world frame, z up): the rod moves at constant speed along world +x; its axis is yawed
by ``psi`` from +x, so ``psi`` is the angle between velocity and rod axis (figure 2). Its centre
sits ``depth`` below the free surface. Grains that overlap the rod where it is placed are removed
and the bed relaxes around the still rod for 10 ms before the drag starts.

Forces are resolved as in figure 2 / eq. 20, as resistive magnitudes (positive against motion):

- sides (the rod's four long faces): ``F_par`` along the rod axis, ``F_perp`` horizontal and
  normal to it, on the side the velocity's normal component points to;
- leading end cap: ``cap_perp`` normal to the cap face (along the axis), ``cap_par`` in the cap
  plane (horizontal). At psi = 90 degrees neither cap leads; the mean of the two is reported.

Time average: the mean over the second half of the travel (the first half is the transient of
the rod starting up in a resting bed), from 4 ms chunk means, whose spread gives the standard
error reported beside each mean.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from tqdm import tqdm

from sandfish import media
from sandfish.dem.bed import Bed, load_bed, pour_bed, preparation_key, save_bed
from sandfish.dem.contact import CONTACT_VERSION
from sandfish.dem.engine import DemSystem, Intruder
from sandfish.dem.presets import get_preset
from sandfish.integrity import CHECKSUM_FIELD, bytes_digest, read_checked_table
from sandfish.io import write_text_atomic

__all__ = ["DragConfig", "DragResult", "MODES", "PLASTIC_MODES", "mode_config", "drag_once",
           "rod_drag", "prepare_bed", "insert_rod", "result_from_series",
           "relax_and_travel_steps", "drag_setup", "write_csv", "read_csv", "CSV_COLUMNS",
           "bed_key", "resumed_rows", "checkpointed_bed", "table_meta"]


CSV_COLUMNS = ("psi_deg", "depth_m", "speed_m_s", "side_perp_N", "side_par_N", "cap_perp_N",
               "cap_par_N", "side_lift_N", "cap_lift_N", "side_perp_sem_N", "side_par_sem_N",
               "cap_perp_sem_N", "cap_par_sem_N")


@dataclasses.dataclass(frozen=True)
class DragConfig:
    """A rod-drag experiment. Lengths in m, speed in m/s, angles in degrees.

    Attributes:
      preset: DEM preset name.
      packing: "lp" or "cp".
      depth: depth of the rod's centre below the free surface.
      speed: drag speed, m/s in (1e-3, 1]. The paper's forces are speed independent below
        0.4 m/s; :mod:`sandfish.dem.rate_drag` drags up to 0.8 m/s to measure where they
        stop being (at 1 m/s the rod moves 20 um, 0.7 % of a 3 mm grain, per 2e-5 s step).
      travel: drag distance.
      margin: clearance between the rod's swept region and the side walls.
      fill_height: bed depth before the rod is placed.
      angles_deg: the psi values.
      shape: "box" (square rod, table S3) or "cylinder" (figure S1 validation rod).
      rod: rod dimensions (``sandfish.media.ROD_3MM`` by default).
      seed: bed seed.
    """

    preset: str = "glass-3mm"
    packing: str = "lp"
    depth: float = 0.025
    speed: float = 0.2
    travel: float = 0.02
    margin: float = 0.012
    fill_height: float = 0.045
    angles_deg: tuple[float, ...] = (0.0, 30.0, 60.0, 90.0)
    shape: str = "box"
    rod: media.Rod = media.ROD_3MM
    seed: int = 0

    def __post_init__(self):
        get_preset(self.preset)
        checks = (("depth", self.depth, 0.0, 1.0), ("speed", self.speed, 1e-3, 1.0),
                  ("travel", self.travel, 1e-3, 1.0), ("margin", self.margin, 0.0, 1.0),
                  ("fill_height", self.fill_height, 0.01, 1.0))
        for name, v, lo, hi in checks:
            if not (math.isfinite(v) and lo < v <= hi):
                raise ValueError(f"{name} must lie in ({lo}, {hi}], got {v!r}")
        for a in self.angles_deg:
            if not (math.isfinite(a) and 0.0 <= a <= 90.0):
                raise ValueError(f"angles_deg must lie in [0, 90] degrees, got {a!r}")
        if self.shape not in ("box", "cylinder"):
            raise ValueError(f"shape must be 'box' or 'cylinder', got {self.shape!r}")
        h2 = 0.5 * self.rod.height
        if not (h2 < self.depth < self.fill_height - h2):
            raise ValueError(
                f"depth must keep the rod between the surface and the floor: {h2:.4g} < depth"
                f" < {self.fill_height - h2:.4g} m for fill_height {self.fill_height} m, "
                f"got {self.depth!r}")

    @property
    def footprint(self) -> tuple[float, float]:
        """Box footprint (m): long enough along x for the travel at any psi, wide enough in y."""
        ext = max(self.rod.length, self.rod.width)
        return (2 * self.margin + self.travel + ext, 2 * self.margin + ext)

    def half_extents(self) -> tuple[float, float, float]:
        r = self.rod
        if self.shape == "box":
            return (0.5 * r.length, 0.5 * r.width, 0.5 * r.height)
        return (0.5 * r.length, 0.5 * r.width, 0.5 * r.width)


# Ref: section 3 (rod 1.6 x 1.6 x 4 cm), supplement figure S1 (depth 7.6 cm), table S1 (granular
# volume 25 x 24 x 17 cm). "tiny" is for tests, "user" for a laptop, "paper" for a cluster.
_SEVEN_ANGLES = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)
MODES: dict[str, DragConfig] = {
    "tiny": DragConfig(),
    "user": DragConfig(depth=0.04, speed=0.1, travel=0.04, margin=0.02, fill_height=0.07,
                       angles_deg=_SEVEN_ANGLES),
    "paper": DragConfig(depth=media.REFERENCE_DEPTH_M, speed=0.1, travel=0.1, margin=0.05,
                        fill_height=0.17, angles_deg=tuple(float(a) for a in range(0, 91, 10))),
}
# Ref: figure S4 (rod 1.6 x 1.6 x 7 cm in loosely packed 6 mm plastic; table S3's 6 mm rows are
# fitted to it). The beds keep the glass beds' clearances counted in grains (user: 6.8 grains to
# the walls, 7 under the rod; 34 grains of travel in paper mode), around the longer rod; user mode
# drags at media.REFERENCE_DEPTH_M, the depth the RFT reads table S3 at (22,301 grains).
PLASTIC_MODES: dict[str, DragConfig] = {
    "tiny": DragConfig(preset="plastic-6mm", rod=media.ROD_6MM, depth=0.03, travel=0.02,
                       margin=0.02, fill_height=0.06),
    "user": DragConfig(preset="plastic-6mm", rod=media.ROD_6MM, depth=media.REFERENCE_DEPTH_M,
                       speed=0.1, travel=0.06, margin=0.04, fill_height=0.125,
                       angles_deg=_SEVEN_ANGLES),
    "paper": DragConfig(preset="plastic-6mm", rod=media.ROD_6MM, depth=media.REFERENCE_DEPTH_M,
                        speed=0.1, travel=0.2, margin=0.1, fill_height=0.24,
                        angles_deg=tuple(float(a) for a in range(0, 91, 10))),
}
_MODES_BY_PRESET = {"glass-3mm": MODES, "plastic-6mm": PLASTIC_MODES}


def mode_config(mode: str, preset: str = "glass-3mm") -> DragConfig:
    """The rod drag of ``mode`` ("tiny", "user" or "paper") in the grains of ``preset``: in
    3 mm glass section 3's 4 cm rod (:data:`MODES`), in 6 mm plastic figure S4's 7 cm rod in
    beds scaled to the grains (:data:`PLASTIC_MODES`)."""
    by_mode = _MODES_BY_PRESET.get(get_preset(preset).name)
    if mode not in by_mode:
        raise ValueError(f"mode must be one of {', '.join(by_mode)}, got {mode!r}")
    return by_mode[mode]


@dataclasses.dataclass(frozen=True)
class DragResult:
    """Steady-state, time-averaged forces (N) for one drag; see the module docstring."""

    psi_deg: float
    depth_m: float
    speed_m_s: float
    side_perp_N: float
    side_par_N: float
    cap_perp_N: float
    cap_par_N: float
    side_lift_N: float
    cap_lift_N: float
    side_perp_sem_N: float
    side_par_sem_N: float
    cap_perp_sem_N: float
    cap_par_sem_N: float

    def row(self) -> list[float]:
        return [getattr(self, c) for c in CSV_COLUMNS]


def prepare_bed(cfg: DragConfig, progress: bool = False) -> Bed:
    """Pour and settle the bed for ``cfg`` (see :func:`sandfish.dem.bed.pour_bed`)."""
    return pour_bed(cfg.preset, cfg.footprint, cfg.fill_height, cfg.packing, seed=cfg.seed,
                    progress=progress)


def _resolve(face: np.ndarray, psi: float) -> np.ndarray:
    """Per-chunk face forces (..., 6, 3) -> (side_perp, side_par, cap_perp, cap_par,
    side_lift, cap_lift) resistive components (N)."""
    axis = np.array([math.cos(psi), math.sin(psi), 0.0])
    perp = np.array([math.sin(psi), -math.cos(psi), 0.0])
    side = face[..., 2:6, :].sum(axis=-2)
    if abs(math.cos(psi)) < 1e-9:
        cap = 0.5 * (face[..., 0, :] + face[..., 1, :])
    else:
        cap = face[..., 0, :]
    return np.stack([-(side @ perp), -(side @ axis), -(cap @ axis), -(cap @ perp),
                     side[..., 2], cap[..., 2]], axis=-1)


RELAX_TIME = 0.01  # s, bed relaxation around the resting rod before the drag
SAMPLE_TIME = 4e-3  # s, chunk over which face forces are averaged into one sample


def relax_and_travel_steps(cfg: DragConfig, dt: float) -> tuple[int, int]:
    """Number of steps of the resting relaxation and of the drag itself."""
    return int(round(RELAX_TIME / dt)), int(round(cfg.travel / cfg.speed / dt))


def insert_rod(bed: Bed, cfg: DragConfig, psi_deg: float, depth: float
               ) -> tuple[DemSystem, Intruder]:
    """A copy of the bed with the resting rod placed at ``depth`` and the grains it overlaps
    removed. The rod starts ``margin`` from the x- wall, centred in y."""
    psi = math.radians(psi_deg)
    system: DemSystem = copy.deepcopy(bed.system)
    half = cfg.half_extents()
    ext_x = abs(2 * half[0] * math.cos(psi)) + abs(2 * half[1] * math.sin(psi))
    center = (cfg.margin + 0.5 * ext_x, 0.5 * cfg.footprint[1], bed.surface_z - depth)
    rod = Intruder(cfg.shape, half, center, yaw=psi)
    system.set_intruder(rod)
    system.remove_particles(system.overlaps_intruder())
    system.set_intruder(rod)
    return system, rod


def result_from_series(faces: np.ndarray, psi_deg: float, depth: float, speed: float
                       ) -> DragResult:
    """Steady-state means and standard errors from per-sample face forces (samples, 6, 3):
    the second half of the samples (the first half is the start-up transient)."""
    series = _resolve(np.asarray(faces), math.radians(psi_deg))
    steady = series[len(series) // 2:]
    if len(steady) < 2:
        raise ValueError(f"need at least 4 force samples for a steady-state mean, got "
                         f"{len(series)} (travel too short?)")
    mean = steady.mean(axis=0)
    sem = steady.std(axis=0, ddof=1) / math.sqrt(len(steady) - 1)
    return DragResult(float(psi_deg), float(depth), float(speed), *map(float, mean),
                      *map(float, sem[:4]))


def drag_once(bed: Bed, cfg: DragConfig, psi_deg: float, depth: float | None = None,
              speed: float | None = None, progress: bool = False) -> DragResult:
    """Drag the rod once through a copy of ``bed`` at angle ``psi_deg`` (degrees)."""
    depth = cfg.depth if depth is None else float(depth)
    speed = cfg.speed if speed is None else float(speed)
    cfg = dataclasses.replace(cfg, depth=depth, speed=speed, angles_deg=(psi_deg,))
    system, rod = insert_rod(bed, cfg, psi_deg, depth)
    relax, travel = relax_and_travel_steps(cfg, system.dt)
    system.step(relax)
    system.set_intruder(dataclasses.replace(rod, velocity=(speed, 0.0, 0.0)))
    chunk_steps = max(1, int(round(SAMPLE_TIME / system.dt)))
    means: list[np.ndarray] = []
    system.advance(travel * system.dt, chunk=chunk_steps, progress=progress,
                   desc=f"drag psi={psi_deg:g}", callback=lambda s, f: means.append(f.copy()))
    return result_from_series(np.asarray(means), psi_deg, depth, speed)


def write_csv(path: str | os.PathLike, results: Sequence[DragResult], meta: dict) -> Path:
    """Write results as CSV with ``# key: value`` header lines (atomically); the line
    ``# checksum: sha256:...`` covers every other line, so an edited table is caught."""
    head = [f"# {k}: {v}" for k, v in meta.items() if k != CHECKSUM_FIELD]
    body = [",".join(CSV_COLUMNS), *(",".join(f"{v:.6g}" for v in r.row()) for r in results)]
    digest = bytes_digest("\n".join(head + body).encode())
    return write_text_atomic(path, "\n".join([*head, f"# {CHECKSUM_FIELD}: {digest}", *body])
                             + "\n")


def read_csv(path: str | os.PathLike, verify: bool = False) -> tuple[list[DragResult], dict]:
    """Read a rod-drag CSV (ours or converted from LIGGGHTS). Returns (results, meta).

    ``verify``: the table must carry its checksum, match it and hold only finite numbers (a
    table to resume from); otherwise a checksum, where present, is still checked.
    Raises ValueError naming the file: not UTF-8 text, no header, bad columns, a value that is
    not a number, a checksum that does not match.
    """
    meta, lines = read_checked_table(
        path, CSV_COLUMNS, "rod-drag", require_checksum=verify,
        missing=" (written by an older sandfish, or edited): it cannot be resumed; pass another "
                "out", mismatch="; it cannot be reused")
    rows: list[DragResult] = []
    for number, line in lines:
        try:
            vals = [float(v) for v in line.split(",")]
            rows.append(DragResult(*vals))
        except (TypeError, ValueError):
            raise ValueError(f"{path}: line {number} is not a row of {len(CSV_COLUMNS)} "
                             f"numbers: {line!r}") from None
    if verify:
        bad = [r.psi_deg for r in rows if not all(math.isfinite(v) for v in r.row())]
        if bad:
            raise ValueError(f"{path}: rows at psi = {bad} deg hold NaN/Inf; it cannot be reused")
    return rows, meta


def bed_key(cfg: DragConfig) -> str:
    """Names the settled bed of ``cfg`` by what it is prepared from
    (:func:`sandfish.dem.bed.preparation_key`): a bed checkpoint is reused only for it."""
    return preparation_key(cfg.preset, cfg.packing, cfg.footprint, cfg.fill_height, cfg.seed)


def drag_setup(cfg: DragConfig) -> dict[str, str]:
    """What a rod-drag table was computed with (its CSV header); a resumed table must match."""
    return {"preset": cfg.preset, "packing": cfg.packing, "shape": cfg.shape,
            "footprint_m": "x".join(f"{v:.4g}" for v in cfg.footprint),
            "fill_height_m": str(cfg.fill_height), "seed": str(cfg.seed),
            "depth_m": str(cfg.depth), "speed_m_s": str(cfg.speed), "travel_m": str(cfg.travel),
            "rod_m": f"{cfg.rod.width}x{cfg.rod.height}x{cfg.rod.length}",
            "contact": CONTACT_VERSION}


def resumed_rows(out: Path, setup: dict[str, str],
                 resume: bool) -> tuple[list[DragResult], dict]:
    """The rows of the table at ``out`` to resume from and its header (none and {} without
    ``resume`` or a file).

    Raises ValueError: the table fails its checksum, or was written with another setup.
    """
    if not (resume and out.exists()):
        return [], {}
    rows, old = read_csv(out, verify=True)
    for key, value in setup.items():
        if old.get(key) != value:
            raise ValueError(f"{out} was written with {key} = {old.get(key)!r}, this run "
                             f"has {value!r}: pass another out (or resume=False)")
    return rows, old


def checkpointed_bed(cfg: DragConfig, bed_path: Path, resume: bool, progress: bool) -> Bed:
    """The settled bed of ``cfg``: the sealed checkpoint at ``bed_path`` (with ``resume``), or
    poured now and saved there."""
    key = bed_key(cfg)
    if resume and bed_path.exists():
        return load_bed(bed_path, key)
    bed = prepare_bed(cfg, progress=progress)
    save_bed(bed, bed_path, key)
    return bed


def table_meta(setup: dict[str, str], bed: Bed) -> dict:
    """A drag table's header: its setup and the bed's grains, packing, surface and timestep."""
    return {**setup, "grains": bed.system.n, "volume_fraction": f"{bed.volume_fraction:.4f}",
            "surface_z_m": f"{bed.surface_z:.5f}", "dt_s": bed.system.dt,
            "engine": "sandfish.dem"}


def rod_drag(cfg: DragConfig, out: str | os.PathLike, *, progress: bool = True,
             resume: bool = True) -> tuple[list[DragResult], dict]:
    """Prepare the bed, drag the rod at every angle of ``cfg``, write the CSV to ``out``.

    Checkpoints: the settled bed (``<out>.bed.npz``) and the rows finished so far (``out``
    itself, rewritten atomically after every angle). With ``resume`` a rerun reuses both; a
    table that holds every angle already is returned as it stands (rows and header, verified),
    without its bed.
    """
    out = Path(out)
    t0 = time.perf_counter()
    bed_path = out.with_name(out.name + ".bed.npz")
    setup = drag_setup(cfg)
    rows, old_meta = resumed_rows(out, setup, resume)
    done = {r.psi_deg: r for r in rows}
    todo = [a for a in cfg.angles_deg if a not in done]
    if done and not todo:
        return [done[a] for a in cfg.angles_deg], old_meta
    bed = checkpointed_bed(cfg, bed_path, resume, progress)
    meta = table_meta(setup, bed)
    results = [done[a] for a in cfg.angles_deg if a in done]
    for psi in tqdm(todo, desc="angles", disable=not progress):
        results.append(drag_once(bed, cfg, psi, progress=progress))
        results.sort(key=lambda r: r.psi_deg)
        meta["wall_time_s"] = f"{time.perf_counter() - t0:.1f}"
        write_csv(out, results, meta)
    if not todo:
        write_csv(out, results, meta)
    return results, meta
