"""Benchmarks (``make bench``): speed and memory, measured and written as a table.

Each topic module in :data:`TOPICS` exposes ``run(quick: bool) -> list[Row]``. Numbers are
measured, never asserted: the tests check physics, these check cost.
"""

from __future__ import annotations

import dataclasses

TOPICS = ("rft", "granular", "dem", "dem_swim", "sweep", "envs", "native", "rft3d")


@dataclasses.dataclass
class Row:
    """One measured benchmark line."""

    topic: str
    case: str
    value: float
    unit: str
    note: str = ""
