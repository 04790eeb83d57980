"""DEM benchmark: particle-steps per second of sandfish.dem and of LIGGGHTS on one settled bed.

The bed: ~20,000 bidisperse 3 mm glass grains poured and settled by :func:`pour_bed`
(12 x 12 cm footprint), stepped at dt = 1e-5 s with the same contact law in both engines:
LIGGGHTS ``hertz/stiffness`` with ``tangential no_history`` (the law the speed goals of
BENCHMARKS.md's ratio rows apply to), then both with ``tangential history`` (our default, the
one the rod drags use). Runs are interleaved
(ours 1 thread, LIGGGHTS 1 rank, ours 2 threads, LIGGGHTS 2 ranks, repeated) and reported as
rates and ratios.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numba

from sandfish.bench import Row
from sandfish.dem.bed import pour_bed
from sandfish.dem.engine import DemSystem
from sandfish.dem.liggghts import loop_time, run_liggghts, write_deck

# s: the step of every DEM row in BENCHMARKS.md (half the glass-3mm preset's 2e-5 s), kept so
# that the rates compare across versions
DT = 1e-5


CACHE = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "sandfish"


def _bed(quick: bool) -> DemSystem:
    """The settled benchmark bed, poured once and cached (pouring costs ~3e8 particle-steps)."""
    height = 0.02 if quick else 0.0395
    path = CACHE / f"bench-bed-v3-glass-3mm-{height:g}.npz"
    if path.exists():
        s, _ = DemSystem.load(path)
    else:
        numba.set_num_threads(1)
        s = pour_bed("glass-3mm", (0.12, 0.12), height, "lp", seed=0,
                     max_settle_time=0.3).system
        s.save(path)
    s.dt = DT
    return s


def _ours(system: DemSystem, steps: int, threads: int) -> float:
    numba.set_num_threads(threads)
    system.step(10)  # compiled, neighbour list warm
    t0 = time.perf_counter()
    system.step(steps)
    return system.n * steps / (time.perf_counter() - t0)


def _liggghts(system: DemSystem, steps: int, ranks: int, folder: Path) -> float:
    deck = write_deck(folder / f"r{ranks}", system, 10, steps, sample_every=steps)
    seconds, _, nsteps, atoms = loop_time(run_liggghts(deck, ranks=ranks))[-1]
    return atoms * nsteps / seconds


def _rates(system: DemSystem, tangential: str, steps: int, repeats: int,
           max_threads: int) -> dict[str, float]:
    """Best particle-steps/s of each engine and parallelism, runs interleaved."""
    system.set_tangential(tangential)
    rates: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeats):
            rates.setdefault("ours-1", []).append(_ours(system, steps, 1))
            rates.setdefault("lig-1", []).append(_liggghts(system, steps, 1, Path(tmp)))
            rates.setdefault("ours-n", []).append(_ours(system, steps, max_threads))
            rates.setdefault("lig-2", []).append(_liggghts(system, steps, 2, Path(tmp)))
    return {k: max(v) for k, v in rates.items()}


def run(quick: bool) -> list[Row]:
    system = _bed(quick)
    steps = 100 if quick else 400
    repeats = 1 if quick else 2
    max_threads = min(2, numba.config.NUMBA_NUM_THREADS)
    note = f"{system.n} grains, dt {DT} s, {steps} steps, best of {repeats}"
    rows = []
    for tangential, goal in (("no_history", True), ("history", False)):
        best = _rates(system, tangential, steps, repeats, max_threads)
        law = f"tangential {tangential}"
        rows += [
            Row("dem", f"sandfish.dem, 1 thread, {law}", best["ours-1"], "particle-steps/s",
                note),
            Row("dem", f"sandfish.dem, {max_threads} threads, {law}", best["ours-n"],
                "particle-steps/s", note),
            Row("dem", f"LIGGGHTS 3.8, 1 rank, {law}", best["lig-1"], "particle-steps/s", note),
            Row("dem", f"LIGGGHTS 3.8, 2 ranks, {law}", best["lig-2"], "particle-steps/s",
                note),
            Row("dem", f"ratio ours(1 thread) / LIGGGHTS(1 rank), {law}",
                best["ours-1"] / best["lig-1"], "x", "goal >= 1.5"),
            Row("dem", f"ratio ours({max_threads} threads) / LIGGGHTS(2 ranks), {law}",
                best["ours-n"] / best["lig-2"], "x", "goal >= 1" if goal else ""),
        ]
    system.set_tangential("history")
    system.step(1)
    pairs = len(system.nidx)
    # run()'s scratch: acc, own (6 x N), disp2, ref (3 x N), rstart; pf (6 x pairs), hit_q, rq
    scratch = (48 + 48 + 8 + 24 + 8) * system.n + (48 + 1 + 8) * pairs
    rows.append(Row("dem", "memory per grain: arrays + stepping scratch",
                    (system.state_nbytes() + scratch) / system.n, "bytes",
                    f"{pairs / system.n:.2f} listed pairs per grain; linear in N"))
    numba.set_num_threads(max_threads)
    return rows
