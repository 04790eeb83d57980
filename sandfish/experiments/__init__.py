"""Sweeps that reproduce the paper's figures, on a local pool or a Dask cluster.

* :mod:`~sandfish.experiments.config`: declarative sweeps (base + grids), validated up front.
* :mod:`~sandfish.experiments.points`: the point kinds (rft, inertia_free, simulate).
* :mod:`~sandfish.experiments.executors`: process pool, Dask, serial.
* :mod:`~sandfish.experiments.store`: one record per finished point; table + sidecar.
* :mod:`~sandfish.experiments.runner`: :func:`run_sweep` (resumable, progress bar).
* :mod:`~sandfish.experiments.figures`: the paper's panels from sweep rows.
* :mod:`~sandfish.experiments.results`: every number REPRODUCTION.md reports, from the rows.
* :mod:`~sandfish.experiments.verdicts`: those beside the paper's (:mod:`sandfish.targets`).
* :mod:`~sandfish.experiments.reproduction`: REPRODUCTION.md as Markdown.
"""

from sandfish.experiments.config import (
    Point,
    SweepConfig,
    config_from_dict,
    expand,
    load_config,
)
from sandfish.experiments.executors import EXECUTORS, SerialExecutor, open_executor
from sandfish.experiments.points import KINDS, evaluate, kind_available
from sandfish.experiments.runner import KindUnavailable, SweepResult, run_sweep
from sandfish.experiments.store import PointStore, read_table, write_table

__all__ = [
    "EXECUTORS",
    "KINDS",
    "KindUnavailable",
    "Point",
    "PointStore",
    "SerialExecutor",
    "SweepConfig",
    "SweepResult",
    "config_from_dict",
    "evaluate",
    "expand",
    "kind_available",
    "load_config",
    "open_executor",
    "read_table",
    "run_sweep",
    "write_table",
]
