"""The DEM part of the reproduction: restitution, beds, rod drags, eq. 20 refits, eta.

``python -m sandfish.dem.reproduce [--quick] [--work out/dem] [--out docs/dem]`` (``make
reproduce-dem``) runs, each step resumable from ``--work``:

1. the table S1 collision for both presets;
2. rod drags in the ``user`` mode (``tiny`` with ``--quick``) in LP and CP 3 mm glass, and
   figure S4's rod in LP 6 mm plastic;
3. eq. 20 refits of the three tables, stored as media (JSON), and the RFT wave efficiency at
   A/lambda = 0.22 (flat head, as the paper's 0.66 / 0.59) with each; with the plastic one
   also the continuous robot body's (figure 5b, 0.56);
4. the speed check: the mode's LP bed, psi = 90, at 5 / 10 / 20 cm/s.

It writes the tables and media into ``--out`` and a ``summary.json`` there, which
``sandfish reproduce`` reads for the DEM section of REPRODUCTION.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import shutil
import sys
import time
from pathlib import Path

from sandfish import rft
from sandfish.dem.collide import collide
from sandfish.dem.contact import CONTACT_VERSION
from sandfish.dem.fit import fit_table, save_medium
from sandfish.dem.presets import PRESETS
from sandfish.dem.rod_drag import MODES, DragConfig, drag_once, mode_config, prepare_bed, rod_drag
from sandfish.experiments.figures import ROBOT_A_OVER_LAMBDA, ROBOT_RFT_BODY
from sandfish.io import write_json_atomic
from sandfish.media import Medium

__all__ = ["reproduce_dem", "SPEEDS_M_S"]

SPEEDS_M_S = (0.05, 0.1, 0.2)
# Ref: paper-targets.md, RFT eta at A/lambda = 0.22, flat head: 0.66 (3 mm LP), 0.59 (CP)
A_OVER_LAMBDA = 0.22


def _constants(fit) -> dict:
    return {k: getattr(fit, k) for k in ("c_s", "c_f", "c_l", "gamma")}


def _speed_check(work: Path, mode: str, progress: bool) -> list[dict]:
    """psi = 90 side force on the mode's LP bed at every speed (cached as JSON)."""
    import json

    cfg = MODES[mode]
    path = work / f"speed-{mode}.json"
    if path.exists():
        cached = json.loads(path.read_text())
        if cached.get("contact") == CONTACT_VERSION:
            return cached["rows"]
    bed = prepare_bed(cfg, progress=progress)
    rows = []
    for speed in SPEEDS_M_S:
        r = drag_once(bed, cfg, 90.0, speed=speed, progress=progress)
        rows.append({"depth_m": cfg.depth, "speed_m_s": speed, "side_perp_N": r.side_perp_N,
                     "side_perp_sem_N": r.side_perp_sem_N, "grains": bed.system.n,
                     "volume_fraction": bed.volume_fraction})
    write_json_atomic(path, {"contact": CONTACT_VERSION, "rows": rows})
    return rows


def _drag_and_fit(cfg: DragConfig, table: Path, name: str, out: Path, progress: bool
                  ) -> tuple[dict, Medium]:
    """Drag (or resume) the rod of ``cfg`` into ``table``, refit eq. 20 as medium ``name``, copy
    the table and the medium into ``out``; the summary's entry for them, and the medium."""
    t0 = time.perf_counter()
    _, meta = rod_drag(cfg, table, progress=progress)
    outcome = fit_table(table, name=name)
    medium_path = save_medium(out / f"{table.stem}-medium.json", outcome.medium)
    shutil.copyfile(table, out / table.name)
    ref = outcome.reference
    return {
        "grains": int(meta["grains"]), "volume_fraction": float(meta["volume_fraction"]),
        "depth_m": float(meta["depth_m"]), "speed_m_s": float(meta["speed_m_s"]),
        "wall_time_s": float(meta.get("wall_time_s", time.perf_counter() - t0)),
        "side": _constants(outcome.medium.side), "cap": _constants(outcome.medium.cap),
        "side_r2": outcome.side.r_squared, "cap_r2": outcome.cap.r_squared,
        "table_s3_side": _constants(ref.side), "table_s3_cap": _constants(ref.cap),
        "eta_rft": rft.wave_efficiency(A_OVER_LAMBDA, outcome.medium, head_drag=1.0),
        "eta_rft_table_s3": rft.wave_efficiency(A_OVER_LAMBDA, ref, head_drag=1.0),
        "medium_file": medium_path.name, "table_file": table.name,
    }, outcome.medium


def reproduce_dem(work: str | Path = "out/dem", out: str | Path = "docs/dem", *,
                  quick: bool = False, progress: bool = True) -> dict:
    """Run (or resume) every step; returns the summary also written to ``out/summary.json``."""
    work, out = Path(work), Path(out)
    work.mkdir(parents=True, exist_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    mode = "tiny" if quick else "user"
    summary: dict = {"mode": mode, "collisions": {}, "packings": {}}
    for preset in PRESETS:
        res = collide(preset, speed=0.48)
        summary["collisions"][preset] = res.as_dict()
    for packing in ("lp", "cp"):
        cfg = dataclasses.replace(MODES[mode], packing=packing)
        summary["packings"][packing], _ = _drag_and_fit(
            cfg, work / f"{mode}-{packing}.csv", f"dem-glass-3mm-{packing}", out, progress)
    # the robot's medium (figure S4's rod in 6 mm plastic); its eta is figure 5b's continuous
    # robot body (A/lambda 0.2, 28 x 3 x 3.7 cm) under the refitted law, head drag as fitted
    cfg = mode_config(mode, "plastic-6mm")
    entry, medium = _drag_and_fit(cfg, work / f"{mode}-plastic-lp.csv", "dem-plastic-6mm-lp",
                                  out, progress)
    entry["eta_rft_robot"] = rft.wave_efficiency(ROBOT_A_OVER_LAMBDA, medium, head_drag=1.0,
                                                 **ROBOT_RFT_BODY)
    entry["eta_rft_robot_table_s3"] = rft.wave_efficiency(
        ROBOT_A_OVER_LAMBDA, "plastic-6mm", head_drag=1.0, **ROBOT_RFT_BODY)
    summary["plastic"] = entry
    summary["speed_check"] = _speed_check(work, mode, progress)
    write_json_atomic(out / "summary.json", summary)
    return summary


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sandfish.dem.reproduce")
    parser.add_argument("--quick", action="store_true", help="tiny beds (minutes)")
    parser.add_argument("--work", default="out/dem", help="resumable working folder")
    parser.add_argument("--out", default="docs/dem", help="tables, media and summary.json")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    s = reproduce_dem(args.work, args.out, quick=args.quick, progress=not args.quiet)
    for packing, p in s["packings"].items():
        print(f"{packing}: {p['grains']} grains, phi {p['volume_fraction']:.3f}, "
              f"eta(0.22) {p['eta_rft']:.3f} (table S3 {p['eta_rft_table_s3']:.3f}), "
              f"{p['wall_time_s']:.0f} s")
    print(f"DEM reproduction: {time.perf_counter() - t0:.0f} s -> {args.out}/summary.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
