"""Time-step study of the DEM swimming coupling (sandfish.dem.coupled), tiny mode.

The 7-segment robot in 6 mm plastic (tiny bed) swims half a cycle at 1 Hz from the gait's t = 0
shape, once at the default numerics, once with each of the DEM step, the MuJoCo step and the
exchange interval halved, and once with the DEM step changed by 1e-6 of itself (the spread of
the chaotic grain dynamics over half a cycle: the floor under which no change is resolved); all
start from the same poured bed. Prints the forward
displacement of the centre of mass, v_x, eta and the mean |force| on the segments, and each
one's change from the default::

    NUMBA_NUM_THREADS=1 python examples/dem_swim_convergence.py OUT_DIR
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import numpy as np

from sandfish.dem.coupled import CouplingNumerics, DemSwim
from sandfish.scenario import Scenario

SCENARIO = Scenario("robot", cycles=0.5, transient_cycles=0.0, samples_per_cycle=16,
                    frequency=1.0)
VARIANTS = {
    "default": CouplingNumerics(),
    "dem_dt/2": CouplingNumerics(dem_dt=3.5e-5, exchange_interval=7e-4),
    "mujoco_dt/2": CouplingNumerics(mujoco_dt=5e-5),
    "exchange/2": CouplingNumerics(exchange_interval=3.5e-4),
    # not a halving: the DEM step changed by one part in a million, to show how far two runs
    # of the same tiny bed drift apart from a round-off-sized difference in half a cycle
    "dem_dt*(1-1e-6)": CouplingNumerics(dem_dt=7e-5 * (1 - 1e-6)),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out")
    args = ap.parse_args()
    out = Path(args.out)
    rows = {}
    for name, numerics in VARIANTS.items():
        d = out / name.replace("/", "_half_").replace("*", "_times").replace("(", "_").replace(
            ")", "")
        d.mkdir(parents=True, exist_ok=True)
        if (out / "bed.npz").exists() and not (d / "bed.npz").exists():
            for name_ in ("bed.npz", "bed.npz.json"):  # the bed and its sealed record
                shutil.copy(out / name_, d / name_)
        run = DemSwim(SCENARIO, "tiny", numerics=numerics, out=d)
        run.run()
        if not (out / "bed.npz").exists():
            for name_ in ("bed.npz", "bed.npz.json"):
                shutil.copy(d / name_, out / name_)
        res, extra = run.result()
        force = run.segment_records()["force"]
        rows[name] = {"dx_m": float(res.com[-1, 0] - res.com[0, 0]), "v_x": res.v_x,
                      "eta": res.eta, "mean_abs_force_N": float(np.mean(np.linalg.norm(
                          force[:, :, :2], axis=-1))),
                      "wall_time_s": extra["wall_time_s"], "steps": extra["steps"],
                      "exchange_interval": extra["exchange_interval"],
                      "mujoco_dt": extra["mujoco_dt"], "dem_dt": extra["dem_dt"]}
        print(name, json.dumps(rows[name]), flush=True)
    base = rows["default"]
    for name, r in rows.items():
        change = (r["dx_m"] / base["dx_m"] - 1) * 100
        print(f"{name:12s} dx {r['dx_m'] * 100:.3f} cm ({change:+.1f} %)"
              f"  eta {r['eta']:.4f} ({(r['eta'] / base['eta'] - 1) * 100:+.1f} %)  mean |F| "
              f"{r['mean_abs_force_N']:.4f} N "
              f"({(r['mean_abs_force_N'] / base['mean_abs_force_N'] - 1) * 100:+.1f} %)")


if __name__ == "__main__":
    main()
