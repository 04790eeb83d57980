"""The DEM-swimming coupling's cost in a user bed: the measurement of ``make bench``'s
``dem_swim`` rows (:func:`sandfish.bench.dem_swim.coupling_cost_of`), made on a run of the
DEM-swimming report, resumed from its last checkpoint (the body swimming on its gait in the
bed it swam in), instead of the bench's tiny robot bed::

    NUMBA_NUM_THREADS=1 python examples/dem_swim_cost.py WORK NAME [--exchanges 20]

``WORK/NAME`` is the folder of point or check ``NAME`` of
:mod:`sandfish.experiments.dem_swim_report` (``--work WORK``; or ``sandfish dem swim --out``
with that point's arguments) holding its checkpoint. Prints one JSON object: seconds per
exchange of the coupled run, of the DEM with the body and no MuJoCo, of the bare DEM (the
same grains, no body) in the same calls and in one call, of the bed before the insertion (the
folder's ``bed.npz``) in one call, the neighbour-list builds of each, and their ratios. The
cores should be otherwise idle: the ratios are of wall times.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sandfish.bench.dem_swim import coupling_cost_of
from sandfish.dem.bed import load_bed
from sandfish.experiments.dem_swim_report import CHECKS, POINTS, open_run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("work")
    ap.add_argument("name", choices=[p.name for p in (*POINTS, *CHECKS)])
    ap.add_argument("--exchanges", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    point = next(p for p in (*POINTS, *CHECKS) if p.name == args.name)
    folder = Path(args.work) / point.name
    if not (folder / "run.npz").is_file():
        raise SystemExit(f"dem_swim_cost: error: {folder} holds no checkpoint (run.npz)")
    run = open_run(point, folder)
    settled = None
    if (folder / "bed.npz").is_file():
        settled = load_bed(folder / "bed.npz", run.plan.key(run.scenario.seed)).system
    c = coupling_cost_of(run, args.exchanges, args.repeats, settled)
    c.update(coupled_over_bare=c["coupled"] / c["bare_one_call"],
             dem_with_body_over_bare_calls=c["dem_with_body"] / c["bare_calls"],
             coupled_over_dem_with_body=c["coupled"] / c["dem_with_body"])
    if settled is not None:
        c["coupled_over_settled_per_grain_step"] = (
            c["coupled"] / c["grains"]) / (c["settled_one_call"] / c["settled_grains"])
    print(json.dumps({"name": point.name, **c}, indent=1, sort_keys=True))


if __name__ == "__main__":
    main()
