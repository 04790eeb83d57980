"""Build every figure and write REPRODUCTION.md (``sandfish reproduce``, ``make reproduce``)."""

from __future__ import annotations

import json
import logging
import math
import os
import platform
import time
from datetime import UTC, datetime
from pathlib import Path

from sandfish.experiments.config import config_from_dict
from sandfish.experiments.dem_swim_report import SWIM_REPORT
from sandfish.experiments.dem_swim_report import load_report as load_swim_report
from sandfish.experiments.dem_swim_report import markdown as dem_swim_markdown
from sandfish.experiments.figures import (
    DIVE_ANGLE_DEG,
    DIVE_HEAD_STRESS,
    FIGURE_NAMES,
    build_figure,
)
from sandfish.experiments.reproduction import render
from sandfish.experiments.results import DEM_SUMMARY, EXTRA_SWEEPS, compute, load_dem_summary
from sandfish.experiments.rft3d_report import RFT3D_SUMMARY
from sandfish.experiments.rft3d_report import load_summary as load_rft3d_summary
from sandfish.experiments.rft3d_report import markdown as rft3d_markdown
from sandfish.experiments.runner import run_sweep
from sandfish.experiments.verdicts import NOT_YET, judge
from sandfish.io import write_json_atomic, write_text_atomic
from sandfish.targets import target

__all__ = ["reproduce"]

TIMING_FILE = "reproduce-timing.json"


def _fmt(x, d=3):
    return NOT_YET if x is None or not math.isfinite(x) else f"{x:.{d}f}"


def _summary(results, speedup) -> list[str]:
    out = []
    for label, section, prefix in (("tapered sandfish", "sandfish", "sim"),
                                   ("robot", "robot", "robot")):
        paper = (f"{target(prefix + '.a_opt').quote()}, "
                 f"{target(prefix + '.speed_per_cycle_max').quote()} bl/cycle")
        for tag, model in (("sim", "MuJoCo simulation"), ("if", "inertia-free")):
            r = results[section][tag]
            out.append(f"- Optimum, {label} ({model}): A/lambda = {_fmt(r['a_opt'])}, max speed "
                       f"{_fmt(r['speed_max'])} bl/cycle (paper {paper}).")
    near = target("robot.xi_fastest").quote()
    for section, label in (("animal", "sandfish"), ("robot", "robot")):
        for tag, model in (("sim", "MuJoCo simulation"), ("if", "inertia-free")):
            out.append(f"- Fastest xi, {label} ({model}): "
                       f"{_fmt(results[section][tag]['fastest_xi'], 2)} on the grid "
                       f"(paper: near {near}).")
    p_rft, p_sim = target("rft.dive_eta_reduction"), target("sim.dive_speed_reduction")
    for label, d in results["dive"].items():
        out.append(f"- Dive {DIVE_ANGLE_DEG:g} deg, head stress {DIVE_HEAD_STRESS:g} x, {label}: "
                   f"eta {d['level']:.3f} -> {d['dive']:.3f}, {d['reduction']:.1f} % lower (paper: "
                   f"RFT about {p_rft.quote()} %, simulation about {p_sim.quote()} %).")
    if speedup:
        t1, t2 = speedup[1], speedup[2]
        out.append(f"- Sweep speed-up from 1 to 2 local workers: {t1 / t2:.2f} x "
                   f"({t1:.1f} s -> {t2:.1f} s for the same inertia-free sweep, fresh stores, "
                   f"workers already started; starting them took {speedup[-1]:.1f} s and "
                   f"{speedup[-2]:.1f} s). Control on the same pools, 4 equal pure-Python "
                   f"tasks: {speedup[('control', 1)] / speedup[('control', 2)]:.2f} x. The "
                   f"1-minute load average was {speedup['load']:.1f} on this machine's 2 cores, "
                   "shared with other jobs: when the control does not speed up either, the "
                   "cores were busy and the ratio measures the load, not the sweep.")
    return out


def _timing(figures_dir: Path, quick: bool, wall: float, computed: int, points: int,
            workers) -> dict:
    """Record this run; a run that computed every point (a fresh store) is also kept as the
    grid's wall time."""
    path = figures_dir / TIMING_FILE
    try:
        timing = json.loads(path.read_text()) if path.is_file() else {}
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        timing = f"not valid JSON ({err})"
    if not isinstance(timing, dict):  # damaged: say so, and start the record afresh
        logging.getLogger(__name__).warning("%s is not a timing record (%s): writing a new one",
                                            path, timing if isinstance(timing, str) else
                                            type(timing).__name__)
        timing = {}
    mode = "quick" if quick else "full"
    entry = {"grid": mode, "wall_s": wall, "computed_points": computed, "points": points,
             "date": datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC"),
             "machine": f"{platform.machine()}, {platform.processor() or 'cpu'}",
             "load": os.getloadavg()[0], "workers": workers}
    timing["last"] = entry
    if computed == points:
        timing[mode] = entry
    write_json_atomic(path, timing)
    return timing


def _entry_text(t) -> str:
    return (f"{t['wall_s']:.0f} s wall time for the figures' sweeps, {t['computed_points']} of "
            f"{t['points']} distinct points computed, {t['date']}, {t['machine']}, "
            f"{t.get('workers', '?')} worker(s), 1-minute load average "
            f"{t.get('load', float('nan')):.1f} (2 cores shared with other jobs)")


def _meta(quick, timing, missing) -> list[str]:
    lines = [f"Grid of this file: **{'quick' if quick else 'full'}** "
             f"(`sandfish reproduce{' --quick' if quick else ''}`); this run: "
             f"{_entry_text(timing['last'])}.", "",
             "Wall time of each grid computed from an empty store:"]
    for mode in ("quick", "full"):
        t = timing.get(mode)
        lines.append(f"- {mode} grid: " + (_entry_text(t) + "." if t else
                                          "not run from an empty store on this machine yet."))
    if missing:
        lines += ["", "Sweeps or points that could not run here (their targets read \"not yet "
                      "measured\" or use the points that did run):"]
        lines += [f"- `{k}`: {v}" for k, v in sorted(missing.items())]
    return lines


def reproduce(*, quick: bool = False, store="out/store", figures_dir="docs/figures",
              out="REPRODUCTION.md", executor=None, progress=True, speedup=True,
              dem_summary=None) -> Path:
    """Build every figure into ``figures_dir`` and write ``out``; returns its path.

    ``dem_summary``: the DEM summary (``make reproduce-dem``) to report; by default
    ``docs/dem/summary.json`` in the repository that holds ``out`` (REPRODUCTION.md sits at the
    repository root), whatever the working directory. Its absence leaves the DEM targets
    "not yet measured".
    """
    t0 = time.perf_counter()
    data, missing, computed = {}, {}, 0
    for name in FIGURE_NAMES:
        res = build_figure(name, quick=quick, store=store, out=figures_dir, executor=executor,
                           progress=progress)
        data.update(res.data)
        missing.update(res.missing)
        computed += res.computed
        if progress:
            print(f"[reproduce] {name}: {res.computed} computed, {res.wall_s:.1f} s")
    for spec in EXTRA_SWEEPS:
        res = run_sweep(config_from_dict(spec), store, executor=executor, progress=progress,
                        allow_failures=True)
        data[spec["name"]] = res.rows
        computed += res.computed
    points = len({row["point"] for rows in data.values() for row in rows})
    wall = time.perf_counter() - t0
    workers = getattr(executor, "_max_workers", None) or ("default" if executor is None else "?")
    timing = _timing(Path(figures_dir), quick, wall, computed, points, workers)
    times = None
    if speedup:
        from sandfish.bench.sweep import speedup as measure_speedup

        times = measure_speedup(6 if quick else 12)
        times["load"] = os.getloadavg()[0]
    if dem_summary is None:
        dem_summary = Path(out).resolve().parent / DEM_SUMMARY
    results = compute(data, load_dem_summary(dem_summary))
    root = Path(out).resolve().parent
    rft3d = load_rft3d_summary(root / RFT3D_SUMMARY)
    swim = load_swim_report(root / SWIM_REPORT)
    text = render(judge(results), summary=_summary(results, times),
                  meta=_meta(quick, timing, missing),
                  extra=rft3d_markdown(rft3d) + dem_swim_markdown(swim))
    return write_text_atomic(out, text)
