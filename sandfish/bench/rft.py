"""Cost of the RFT solver: one eta, and a 100-point eta(A/lambda) curve (figure 6a)."""

from __future__ import annotations

import numpy as np

from sandfish import rft
from sandfish.bench import Row
from sandfish.bench.timing import best_of


def run(quick: bool = False) -> list[Row]:
    repeats = 3 if quick else 10
    a = np.linspace(0.006, 0.6, 100)
    rft.wave_efficiency(0.22)  # warm caches (quadrature nodes)
    one = best_of(lambda: rft.wave_efficiency(0.22), repeats * 10)
    curve = best_of(lambda: rft.curve(a), repeats)
    return [
        Row("rft", "eta at one A/lambda (brentq on eq. 3.5)", one * 1e3, "ms", "best of runs"),
        Row("rft", "100-point eta(A/lambda) curve", curve * 1e3, "ms", "best of runs"),
    ]
