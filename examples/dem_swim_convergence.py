"""Time-step study of the DEM swimming coupling (sandfish.dem.coupled), tiny mode, over beds.

A body swims the report's protocol (half a start-up cycle, one measured cycle, 24 samples per
cycle: sandfish.experiments.dem_swim_report.Point) in the tiny bed, once at the coupling's
defaults (sandfish.dem.coupled.EXCHANGE_DEM_STEPS DEM steps per exchange, COUPLING_MUJOCO_DT)
and once with each of the exchange interval and the MuJoCo step halved, and once with the DEM
step changed by 1e-6 of itself (not a halving: how far two runs of one bed drift apart from a
round-off-sized difference, the floor under which a change is not resolved). Each variant
starts from the same poured bed; the study is repeated on the beds poured from ``--seeds``, so
that a variant's change of eta, paired bed by bed, has a mean and a standard error over beds
instead of one chaotic draw::

    NUMBA_NUM_THREADS=1 python examples/dem_swim_convergence.py OUT_DIR [--body sandfish]
        [--seeds 0 1 2 3]

The sandfish is the tapered body in 3 mm LP glass at 4 Hz, the robot the 7-segment one in 6 mm
plastic at 1 Hz (A/lambda 0.22 and 0.2). Prints a JSON line per run, then per variant the mean
change of eta from the default run of the same bed and its standard error. Resumable: a
finished run's ``result.json`` in its folder is read back.
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
from pathlib import Path

import numpy as np

from sandfish.dem.coupled import COUPLING_MUJOCO_DT, EXCHANGE_DEM_STEPS, CouplingNumerics, DemSwim
from sandfish.dem.presets import get_preset
from sandfish.scenario import Scenario

SCENARIOS = {
    "sandfish": Scenario("sandfish", "glass-3mm-lp", 0.22, 4.0, cycles=1.0, transient_cycles=0.5,
                         shape="tapered", samples_per_cycle=24),
    "robot": Scenario("robot", "plastic-6mm", 0.2, 1.0, cycles=1.0, transient_cycles=0.5,
                      samples_per_cycle=24),
}
PRESET = {"sandfish": "glass-3mm", "robot": "plastic-6mm"}


def variants(body: str) -> dict[str, CouplingNumerics]:
    dt = get_preset(PRESET[body]).dt
    interval = EXCHANGE_DEM_STEPS * dt
    return {
        "default": CouplingNumerics(),
        "exchange_half": CouplingNumerics(exchange_interval=interval / 2),
        "mujoco_half": CouplingNumerics(mujoco_dt=COUPLING_MUJOCO_DT / 2),
        "dem_dt_perturbed": CouplingNumerics(dem_dt=dt * (1 - 1e-6)),
    }


def run_one(scenario: Scenario, numerics: CouplingNumerics, folder: Path, bed: Path) -> dict:
    """The run in ``folder`` (its result.json if finished), on the bed in folder ``bed``."""
    done = folder / "result.json"
    if done.is_file():
        return json.loads(done.read_text())
    folder.mkdir(parents=True, exist_ok=True)
    if (bed / "bed.npz").exists() and not (folder / "bed.npz").exists():
        for name in ("bed.npz", "bed.npz.json"):  # the bed and its sealed record
            shutil.copy(bed / name, folder / name)
    run = DemSwim(scenario, "tiny", numerics=numerics, out=folder)
    run.run()
    if not (bed / "bed.npz").exists():
        for name in ("bed.npz", "bed.npz.json"):
            shutil.copy(folder / name, bed / name)
    res, extra = run.result()
    row = {"eta": res.eta, "v_x": res.v_x, "wall_time_s": extra["wall_time_s"],
           "steps": extra["steps"], "grains": extra["grains"], "dem_dt": extra["dem_dt"],
           "mujoco_dt": extra["mujoco_dt"], "exchange_interval": extra["exchange_interval"]}
    done.write_text(json.dumps(row))
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    ap.add_argument("--body", choices=sorted(SCENARIOS), default="sandfish")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    args = ap.parse_args()
    out = Path(args.out) / args.body
    eta: dict[str, dict[int, float]] = {}
    for seed in args.seeds:
        scenario = SCENARIOS[args.body].replace(seed=seed)
        bed = out / f"seed-{seed}"
        bed.mkdir(parents=True, exist_ok=True)
        for name, numerics in variants(args.body).items():
            row = run_one(scenario, numerics, bed / name, bed)
            eta.setdefault(name, {})[seed] = row["eta"]
            print(json.dumps({"seed": seed, "variant": name, **row}), flush=True)
    base = eta["default"]
    for name, by_seed in eta.items():
        if name == "default":
            continue
        change = np.array([by_seed[s] / base[s] - 1 for s in args.seeds]) * 100
        sem = change.std(ddof=1) / math.sqrt(len(change)) if len(change) > 1 else math.nan
        print(f"{name:17s} eta change {change.mean():+.2f} % +- {sem:.2f} (standard error, "
              f"{len(change)} beds); per bed {np.array2string(change, precision=2)}")


if __name__ == "__main__":
    main()
