"""Cost of sweeps: the same inertia-free sweep on 1 and 2 local worker processes (speed-up).

Each run uses a fresh store, so every point is computed. The workers are started and have
imported the models before the clock starts (start-up is measured separately), so the ratio is
that of the sweep itself. On a machine shared with other jobs the ratio is noisy.
"""

from __future__ import annotations

import tempfile
import time

from sandfish.bench import Row
from sandfish.experiments.config import config_from_dict
from sandfish.experiments.executors import open_executor
from sandfish.experiments.runner import run_sweep

__all__ = ["run", "speedup"]


def _sweep(points: int) -> dict:
    a = [round(0.1 + 0.3 * i / max(points - 1, 1), 4) for i in range(points)]
    return {"name": "bench-sweep", "base": {"kind": "inertia_free", "body": "sandfish",
                                            "cycles": 1.0, "steps_per_cycle": 96},
            "grid": {"a_over_lambda": a}}


def _warm_up() -> float:
    """Import what a point needs and hold the worker briefly (so every worker gets one)."""
    import sandfish.swim  # noqa: F401

    time.sleep(0.5)
    return time.perf_counter()


def _control(n: int) -> int:
    """Pure-Python work (no numpy, no I/O): what the machine's cores give two processes now."""
    total = 0
    for i in range(n):
        total += i * i
    return total


def speedup(points: int = 8, workers=(1, 2)) -> dict:
    """Wall time (s) of a ``points``-point inertia-free sweep for each worker count, with the
    workers already started; ``-n`` keys hold each pool's start-up time, ``("control", n)``
    the time of 4 equal pure-Python tasks on the same pool (the parallelism the machine gives
    at that moment, whatever the code)."""
    config = config_from_dict(_sweep(points))
    out = {}
    for n in workers:
        with tempfile.TemporaryDirectory() as store, open_executor("process", workers=n) as ex:
            t0 = time.perf_counter()
            for fut in [ex.submit(_warm_up) for _ in range(n)]:
                fut.result()
            out[-n] = time.perf_counter() - t0
            t0 = time.perf_counter()
            list(ex.map(_control, [2_000_000] * 4))
            out[("control", n)] = time.perf_counter() - t0
            t0 = time.perf_counter()
            res = run_sweep(config, store, executor=ex, progress=False)
            out[n] = time.perf_counter() - t0
            if res.computed != points:
                raise RuntimeError(f"bench sweep computed {res.computed} of {points} points")
    return out


def run(quick: bool = False) -> list[Row]:
    points = 6 if quick else 12
    times = speedup(points)
    rows = [Row("sweep", f"{points} inertia-free points, {n} worker(s)", times[n], "s",
                f"process pool, warm; start-up {times[-n]:.1f} s") for n in (1, 2)]
    rows.append(Row("sweep", "speed-up 1 -> 2 workers", times[1] / times[2], "x",
                    "2 cores shared with other jobs: noisy"))
    rows.append(Row("sweep", "control: pure-Python tasks, 1 -> 2 workers",
                    times[("control", 1)] / times[("control", 2)], "x",
                    "the parallelism the machine gave at that moment"))
    return rows
