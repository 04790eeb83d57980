"""Rate dependence of the rod drag: the rod of section 3 dragged at several speeds and depths.

The paper's force law is measured at one speed and stated to be speed independent below about
40 cm/s (section 3). Beyond that, granular drag gains an inertial part, of order the bulk
density times v^2 per frontal area (the Poncelet form of impact drag). This module drags the
table S3 rod through one settled bed of the project's DEM at every (psi, depth, speed) of a
:class:`RateConfig` and writes the same CSV as :mod:`sandfish.dem.rod_drag` (one row per drag,
its depth and speed columns filled), resumable row by row. :mod:`sandfish.granular.rate` fits
the rate law to that table.

Every drag travels the same distance (``base.travel``), so slow drags run longer in time: the
steady-state mean is taken over the second half of the travel at every speed.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

from tqdm import tqdm

from sandfish.dem.rod_drag import (
    MODES,
    DragConfig,
    DragResult,
    checkpointed_bed,
    drag_once,
    drag_setup,
    resumed_rows,
    table_meta,
    write_csv,
)

__all__ = ["RateConfig", "RATE_MODES", "rate_drag", "row_key"]


@dataclasses.dataclass(frozen=True)
class RateConfig:
    """The drags of a rate-dependence table.

    Attributes:
      base: bed, rod and travel (its own ``speed``, ``depth`` and ``angles_deg`` are unused).
      angles_deg: psi values, degrees in [0, 90].
      speeds: drag speeds at ``depths[0]``, m/s in (1e-3, 1].
      depths: rod-centre depths, m; the first is the main one, the others are dragged at the
        slowest and the fastest speed only (to tell a depth-independent inertial drag from one
        that grows with depth).
    """

    base: DragConfig
    angles_deg: tuple[float, ...] = (0.0, 90.0)
    speeds: tuple[float, ...] = (0.05, 0.1, 0.2, 0.4, 0.8)
    depths: tuple[float, ...] = (0.025,)

    def __post_init__(self):
        if not self.speeds or not self.depths or not self.angles_deg:
            raise ValueError("angles_deg, speeds and depths must each hold at least one value")
        for speed in self.speeds:
            for depth in self.depths:
                dataclasses.replace(self.base, speed=speed, depth=depth,
                                    angles_deg=self.angles_deg)  # validates each value

    def points(self) -> list[tuple[float, float, float]]:
        """Every (psi_deg, depth_m, speed_m_s) to drag, main depth first, slow to fast."""
        main, *others = self.depths
        ends = sorted({min(self.speeds), max(self.speeds)})
        out = [(a, main, v) for a in self.angles_deg for v in sorted(self.speeds)]
        out += [(a, d, v) for d in others for a in self.angles_deg for v in ends]
        return out


# "tiny": the tiny rod-drag bed made long enough for a 4 cm travel (10,353 grains of 3 mm glass;
# 18 drags in 557 s on 2 threads, measured); depths 1.5, 2.5 and 3.5 cm below the surface of a
# 4.5 cm fill.
RATE_MODES: dict[str, RateConfig] = {
    "tiny": RateConfig(base=dataclasses.replace(MODES["tiny"], travel=0.04),
                       depths=(0.025, 0.015, 0.035)),
}


def row_key(row: DragResult) -> tuple[float, float, float]:
    """(psi_deg, depth_m, speed_m_s) of a table row: the drag it is."""
    return (row.psi_deg, row.depth_m, row.speed_m_s)


def rate_drag(cfg: RateConfig, out: str | os.PathLike, *, progress: bool = True,
              resume: bool = True) -> tuple[list[DragResult], dict]:
    """Drag the rod at every point of ``cfg`` through one settled bed; write the CSV to ``out``.

    Checkpoints as :func:`sandfish.dem.rod_drag.rod_drag`: ``<out>.bed.npz`` and the table
    itself, rewritten atomically after every drag; with ``resume`` a rerun reuses both.
    """
    out = Path(out)
    t0 = time.perf_counter()
    bed_path = out.with_name(out.name + ".bed.npz")
    setup = {**drag_setup(cfg.base), "depth_m": " ".join(f"{d:g}" for d in cfg.depths),
             "speed_m_s": " ".join(f"{v:g}" for v in cfg.speeds),
             "angles_deg": " ".join(f"{a:g}" for a in cfg.angles_deg)}
    done = {row_key(r): r for r in resumed_rows(out, setup, resume)[0]}
    bed = checkpointed_bed(cfg.base, bed_path, resume, progress)
    meta = table_meta(setup, bed)
    points = cfg.points()
    todo = [p for p in points if p not in done]
    for psi, depth, speed in tqdm(todo, desc="drags", disable=not progress):
        done[(psi, depth, speed)] = drag_once(bed, cfg.base, psi, depth=depth, speed=speed,
                                              progress=progress)
        meta["wall_time_s"] = f"{time.perf_counter() - t0:.1f}"
        write_csv(out, [done[p] for p in points if p in done], meta)
    if not todo:
        write_csv(out, [done[p] for p in points], meta)
    return [done[p] for p in points], meta

