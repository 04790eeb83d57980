"""What sets the sides' axial drag? The rod in a user-mode bed (6 mm plastic by default: figure
S4's rod, ``sandfish.dem.rod_drag.PLASTIC_MODES["user"]``; ``--preset glass-3mm --packing lp``
section 3's rod in the 3 mm glass bed, ``MODES["user"]``), dragged at psi = 0 and 90 deg with one
friction setting changed at a time from table S1's (mu_bp 0.27, mu_pp 0.08 in plastic and 0.10 in
glass, the tangential spring, grains that turn), every drag on a copy of one bed::

    NUMBA_NUM_THREADS=1 python examples/dem_rod_friction.py TABLE --mu-bp 0.15 0.45 \\
        --mu-pp 0.16 0.3 --tangential no_history --no-rotation

``TABLE`` is a ``sandfish dem rod-drag --mode user --preset <preset> --out TABLE`` table: its
bed checkpoint (``TABLE.bed.npz``) is reused, or poured and saved there. With ``--tables DIR``
every setting is dragged at all the mode's angles as well and written as a rod-drag table
``DIR/<setting>.csv`` (``sandfish dem fit`` refits eq. 20 to it: the RFT of that medium). The
bed was settled with table S1's friction; a changed mu_pp or friction model acts from the rod's
insertion on (10 ms of relaxation, then the drag). Prints one JSON object: per setting, the
sides' F_par at psi = 0 and F_perp at psi = 90 (N) with their standard errors, and F_par /
F_perp (table S3's 6 mm law: 0.52 / 3.02 N = 0.172; 3 mm LP: 0.56 / 4.95 N = 0.113). About 3
min per setting on one core.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
from pathlib import Path

from sandfish.dem.engine import TANGENTIAL_MODELS
from sandfish.dem.rod_drag import (
    checkpointed_bed,
    drag_once,
    drag_setup,
    mode_config,
    table_meta,
    write_csv,
)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", help="the plastic rod-drag table whose bed to use")
    ap.add_argument("--mu-bp", type=float, nargs="*", default=[], help="rod-grain friction")
    ap.add_argument("--mu-pp", type=float, nargs="*", default=[], help="grain-grain friction")
    ap.add_argument("--tangential", nargs="*", default=[], choices=TANGENTIAL_MODELS)
    ap.add_argument("--no-rotation", action="store_true",
                    help="also a setting whose grains translate but do not turn")
    ap.add_argument("--tables", default=None, help="folder for a full table per setting")
    ap.add_argument("--skip-default", action="store_true", help="leave out table S1's setting")
    ap.add_argument("--preset", default="plastic-6mm", choices=("plastic-6mm", "glass-3mm"),
                    help="the grains (and their rod and user bed)")
    ap.add_argument("--packing", default="lp", choices=("lp", "cp"), help="the bed's packing")
    args = ap.parse_args()
    for mu in (*args.mu_bp, *args.mu_pp):
        if not 0.0 <= mu <= 2.0:
            ap.error(f"friction coefficients must lie in [0, 2], got {mu}")
    cfg = dataclasses.replace(mode_config("user", args.preset), packing=args.packing)
    table = Path(args.table)
    bed = checkpointed_bed(cfg, table.with_name(table.name + ".bed.npz"), resume=True,
                           progress=False)
    settings = [] if args.skip_default else [("table S1", None, None)]
    settings += [(f"mu_bp {mu:g}", "mu_bp", mu) for mu in args.mu_bp]
    settings += [(f"mu_pp {mu:g}", "mu_pp", mu) for mu in args.mu_pp]
    settings += [(f"tangential {t}", "tangential", t) for t in args.tangential]
    settings += [("no rotation", "rotation", False)] if args.no_rotation else []
    out = {"grains": bed.system.n, "depth_m": cfg.depth, "speed_m_s": cfg.speed, "runs": []}
    for label, key, value in settings:
        changed = copy.deepcopy(bed)
        if key == "tangential":
            changed.system.set_tangential(value)
        elif key == "rotation":
            # no moment of inertia: the contacts' torques turn no grain
            changed.system.inv_i[:] = 0.0
            changed.system.omg[:] = 0.0
        elif key is not None:
            setattr(changed.system, key, value)
        if args.tables is not None:
            rows = [drag_once(changed, cfg, psi) for psi in cfg.angles_deg]
            by_psi = {r.psi_deg: r for r in rows}
            along, across = by_psi[0.0], by_psi[90.0]
            meta = {**table_meta(drag_setup(cfg), changed), "setting": label}
            write_csv(Path(args.tables) / f"{label.replace(' ', '-')}.csv", rows, meta)
        else:
            along, across = drag_once(changed, cfg, 0.0), drag_once(changed, cfg, 90.0)
        out["runs"].append({
            "setting": label, "side_par_psi0_N": along.side_par_N,
            "side_par_psi0_sem_N": along.side_par_sem_N, "side_perp_psi90_N": across.side_perp_N,
            "side_perp_psi90_sem_N": across.side_perp_sem_N,
            "par_over_perp": along.side_par_N / across.side_perp_N})
        print(json.dumps(out["runs"][-1]), flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
