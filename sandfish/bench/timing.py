"""Wall-clock timing shared by the benchmark topics."""

from __future__ import annotations

import time

__all__ = ["best_of"]


def best_of(fn, repeats: int) -> float:
    """The shortest wall time of ``repeats`` calls of ``fn()``, s (``time.perf_counter``); the
    best of runs, so that load from other processes inflates it least."""
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best
