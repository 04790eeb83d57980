"""Does the rod's friction set the sides' axial drag? Figure S4's rod in the user-mode 6 mm
plastic bed (``sandfish.dem.rod_drag.PLASTIC_MODES["user"]``), dragged at psi = 0 and 90 deg with
the body-particle friction mu_bp changed (table S1: 0.27), every drag on a copy of one bed::

    NUMBA_NUM_THREADS=1 python examples/dem_rod_friction.py TABLE --mu-bp 0.15 0.27 0.45

``TABLE`` is a ``sandfish dem rod-drag --mode user --preset plastic-6mm --out TABLE`` table:
its bed checkpoint (``TABLE.bed.npz``) is reused, or poured and saved there. Prints one JSON
object: per mu_bp, the sides' F_par at psi = 0 and F_perp at psi = 90 (N), their standard
errors, and the ratio of the two (the share that sets eta, section 5). About 3 min per mu_bp
on one core.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from sandfish.dem.rod_drag import PLASTIC_MODES, checkpointed_bed, drag_once


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("table", help="the plastic rod-drag table whose bed to use")
    ap.add_argument("--mu-bp", type=float, nargs="+", default=[0.15, 0.27, 0.45])
    args = ap.parse_args()
    for mu in args.mu_bp:
        if not 0.0 <= mu <= 2.0:
            ap.error(f"--mu-bp must lie in [0, 2], got {mu}")
    cfg = PLASTIC_MODES["user"]
    table = Path(args.table)
    bed = checkpointed_bed(cfg, table.with_name(table.name + ".bed.npz"), resume=True,
                           progress=False)
    out = {"grains": bed.system.n, "depth_m": cfg.depth, "speed_m_s": cfg.speed, "runs": []}
    for mu in args.mu_bp:
        bed.system.mu_bp = mu
        along, across = drag_once(bed, cfg, 0.0), drag_once(bed, cfg, 90.0)
        out["runs"].append({
            "mu_bp": mu, "side_par_psi0_N": along.side_par_N,
            "side_par_psi0_sem_N": along.side_par_sem_N, "side_perp_psi90_N": across.side_perp_N,
            "side_perp_psi90_sem_N": across.side_perp_sem_N,
            "par_over_perp": along.side_par_N / across.side_perp_N})
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
