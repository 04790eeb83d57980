"""``sandfish dem collide|bed|rod-drag|fit|rate-drag|fit-rate|plate-intrusion|fit-zeta|
export-liggghts``: the DEM validation mode."""

from __future__ import annotations

import dataclasses
import math
import time

from sandfish.cli.strict_json import dumps
from sandfish.dem.presets import preset_names


def register(subparsers) -> None:
    p = subparsers.add_parser("dem", help="soft-sphere DEM: collisions, beds, rod drag, fits")
    sub = p.add_subparsers(dest="dem_command", metavar="DEM_COMMAND", required=True)

    c = sub.add_parser("collide", help="table S1 restitution experiment (grain on glued grain)")
    c.add_argument("--preset", default="glass-3mm", choices=preset_names())
    c.add_argument("--speed", type=float, default=0.48, help="impact speed, m/s")
    c.add_argument("--diameter", type=float, default=None, help="grain diameter, m")
    c.add_argument("--dt", type=float, default=None, help="time step, s")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=_collide)

    r = sub.add_parser("rod-drag", help="drag the square rod through a settled bed, write CSV")
    r.add_argument("--mode", default="user", choices=("tiny", "user", "paper"))
    r.add_argument("--preset", default=None, choices=preset_names(),
                   help="grains (default glass-3mm); the rod and the bed follow them: "
                        "plastic-6mm drags figure S4's 7 cm rod")
    r.add_argument("--packing", default="lp", choices=("lp", "cp"))
    r.add_argument("--shape", default=None, choices=("box", "cylinder"))
    r.add_argument("--angles", type=float, nargs="+", default=None, help="psi values, degrees")
    r.add_argument("--depth", type=float, default=None, help="rod centre depth, m")
    r.add_argument("--speed", type=float, default=None, help="drag speed, m/s in (0.001, 1]")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--engine", default="sandfish", choices=("sandfish", "liggghts"),
                   help="run our DEM, or LIGGGHTS on the same bed (see export-liggghts)")
    r.add_argument("--ranks", type=int, default=1, help="MPI ranks for --engine liggghts")
    r.add_argument("--no-resume", action="store_true", help="ignore existing checkpoints")
    r.add_argument("--quiet", action="store_true", help="no progress bars")
    r.add_argument("--out", required=True, help="CSV path (checkpoints are written beside it)")
    r.set_defaults(func=_rod_drag)

    f = sub.add_parser("fit", help="fit eq. 20 to a rod-drag CSV, compare with table S3")
    f.add_argument("table", help="rod-drag CSV")
    f.add_argument("--name", default=None, help="name of the new medium")
    f.add_argument("--out", default=None, help="write the Medium as JSON here")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.set_defaults(func=_fit)

    rd = sub.add_parser("rate-drag", help="drag the rod at several speeds and depths (the "
                        "rate law's DEM table), write CSV")
    rd.add_argument("--mode", default="tiny", choices=("tiny",))
    rd.add_argument("--no-resume", action="store_true", help="ignore existing checkpoints")
    rd.add_argument("--quiet", action="store_true", help="no progress bars")
    rd.add_argument("--out", required=True, help="CSV path (checkpoints are written beside it)")
    rd.set_defaults(func=_rate_drag)

    fr = sub.add_parser("fit-rate", help="fit the rate law (1 + a Fr + b Fr^2) to a rate-drag CSV")
    fr.add_argument("table", help="rate-drag CSV")
    fr.add_argument("--two-term", action="store_true",
                    help="fit a and b (default: the inertial b Fr^2 alone, a = 0)")
    fr.add_argument("--json", action="store_true", help="print one JSON object")
    fr.set_defaults(func=_fit_rate)

    pi = sub.add_parser("plate-intrusion", help="push a horizontal plate down and drag a "
                        "vertical one through a settled bed (zeta of 3D RFT), write CSV")
    pi.add_argument("--mode", default="tiny", choices=("tiny", "user", "paper"))
    pi.add_argument("--medium", default="glass-3mm-lp",
                    choices=("glass-3mm-lp", "glass-3mm-cp", "plastic-6mm"))
    pi.add_argument("--no-resume", action="store_true", help="ignore existing checkpoints")
    pi.add_argument("--quiet", action="store_true", help="no progress bars")
    pi.add_argument("--json", action="store_true", help="print the fit as one JSON object")
    pi.add_argument("--out", required=True, help="CSV path (checkpoints are written beside it)")
    pi.set_defaults(func=_plate_intrusion)

    fz = sub.add_parser("fit-zeta", help="fit zeta (and the drag's alpha_x) to a "
                        "plate-intrusion CSV")
    fz.add_argument("table", help="plate-intrusion CSV")
    fz.add_argument("--min-depth", type=float, default=None,
                    help="shallowest depth fitted, m (default: two plate thicknesses)")
    fz.add_argument("--json", action="store_true", help="print one JSON object")
    fz.set_defaults(func=_fit_zeta)

    x = sub.add_parser("export-liggghts",
                       help="write a LIGGGHTS deck for the same bed and rod drag (and run it)")
    x.add_argument("--mode", default="user", choices=("tiny", "user", "paper"))
    x.add_argument("--preset", default=None, choices=preset_names())
    x.add_argument("--packing", default="lp", choices=("lp", "cp"))
    x.add_argument("--angle", type=float, default=90.0, help="psi, degrees")
    x.add_argument("--bed", default=None, help="bed checkpoint (.npz) to start from")
    x.add_argument("--seed", type=int, default=0)
    x.add_argument("--run", action="store_true", help="run LIGGGHTS and convert its forces")
    x.add_argument("--ranks", type=int, default=1, help="MPI ranks (mpirun -np) with --run")
    x.add_argument("--out", required=True, help="output folder for the deck")
    x.set_defaults(func=_export)

    from sandfish.cli.dem_swim import register_swim

    register_swim(sub)


def _config(args):
    from sandfish.dem.rod_drag import mode_config

    cfg = mode_config(args.mode, getattr(args, "preset", None) or "glass-3mm")
    changes = {"packing": args.packing, "seed": args.seed}
    for key in ("shape", "depth", "speed"):
        v = getattr(args, key, None)
        if v is not None:
            changes[key] = v
    if getattr(args, "angles", None):
        changes["angles_deg"] = tuple(args.angles)
    return dataclasses.replace(cfg, **changes)


def _collide(args) -> int:
    from sandfish.dem.collide import collide

    res = collide(args.preset, speed=args.speed, diameter=args.diameter, dt=args.dt)
    if args.json:
        print(dumps(res.as_dict(), "dem collide", sort_keys=True))
    else:
        print(f"{res.preset}: d = {res.diameter * 1e3:.2f} mm, v = {res.speed} m/s, "
              f"e = {res.restitution:.4f}, contact {res.contact_time_s * 1e3:.3f} ms, "
              f"max overlap {res.max_overlap_over_radius * 100:.2f} % of radius")
    return 0


def _rod_drag(args) -> int:
    from sandfish.dem.rod_drag import rod_drag

    cfg = _config(args)
    t0 = time.perf_counter()
    if args.engine == "liggghts":
        from sandfish.dem.liggghts import rod_drag_liggghts

        results, meta = rod_drag_liggghts(cfg, args.out, ranks=args.ranks,
                                          progress=not args.quiet)
    else:
        results, meta = rod_drag(cfg, args.out, progress=not args.quiet,
                                 resume=not args.no_resume)
    _report_table(results, "angles", meta, t0, args.out)
    return 0


def _report_table(results, what: str, meta: dict, t0: float, out) -> None:
    """One line on a written drag table: rows, grains, packing, wall time, where."""
    print(f"{len(results)} {what}, {meta['grains']} grains, phi = {meta['volume_fraction']}, "
          f"{time.perf_counter() - t0:.1f} s -> {out}")


def _fit(args) -> int:
    from sandfish.dem.fit import comparison_lines, fit_table, save_medium

    outcome = fit_table(args.table, name=args.name)
    if args.out:
        save_medium(args.out, outcome.medium)
    if args.json:
        m = outcome.medium
        out = {"side": dataclasses.asdict(m.side), "cap": dataclasses.asdict(m.cap),
               "volume_fraction": m.volume_fraction, "reference_depth": m.reference_depth}
        for surface, report in (("side", outcome.side), ("cap", outcome.cap)):
            r2 = report.r_squared  # NaN where the table's forces do not vary (fit_force_law)
            out[f"{surface}_r2"] = r2 if math.isfinite(r2) else None
            if not math.isfinite(r2):
                out[f"{surface}_r2_reason"] = ("the table's forces are all equal, so R^2 "
                                               "(1 - residual / variance) is undefined")
        print(dumps(out, "dem fit", sort_keys=True))
    else:
        print("\n".join(comparison_lines(outcome)))
    return 0


def _rate_drag(args) -> int:
    from sandfish.dem.rate_drag import RATE_MODES, rate_drag

    t0 = time.perf_counter()
    results, meta = rate_drag(RATE_MODES[args.mode], args.out, progress=not args.quiet,
                              resume=not args.no_resume)
    _report_table(results, "drags", meta, t0, args.out)
    return 0


def _fit_rate(args) -> int:
    from sandfish.dem.rate_fit import fit_rate_table, table_lines

    fit = fit_rate_table(args.table, two_term=args.two_term)
    if args.json:
        out = {"linear": fit.law.linear, "quadratic": fit.law.quadratic,
               "linear_sem": fit.law_sem[0], "quadratic_sem": fit.law_sem[1],
               "largest_residual": float(max(abs(fit.relative_residuals)))}
        print(dumps(out, "dem fit-rate", sort_keys=True))
    else:
        print("\n".join(table_lines(fit)))
    return 0


def _plate_intrusion(args) -> int:
    from sandfish.dem.plate_intrusion import plate_config, plate_intrusion

    t0 = time.perf_counter()
    cfg = plate_config(args.mode, args.medium)
    rows, meta = plate_intrusion(cfg, args.out, progress=not args.quiet,
                                 resume=not args.no_resume)
    if not args.json:
        _report_table(rows, "rows", meta, t0, args.out)
    return _print_zeta(args.out, None, args.json, "dem plate-intrusion")


def _fit_zeta(args) -> int:
    return _print_zeta(args.table, args.min_depth, args.json, "dem fit-zeta")


def _print_zeta(table, min_depth, as_json: bool, what: str) -> int:
    from sandfish.dem.plate_intrusion import fit_table, summary_lines

    fit, meta = fit_table(table, min_depth=min_depth)
    if as_json:
        print(dumps(fit.as_dict(), what, sort_keys=True))
    else:
        print("\n".join(summary_lines(fit, meta)))
    return 0


def _export(args) -> int:
    from sandfish.dem.liggghts import export_deck, run_deck

    cfg = _config(args)
    deck = export_deck(cfg, args.out, psi_deg=args.angle, bed_path=args.bed)
    print(f"wrote {deck}")
    if args.run:
        csv = run_deck(deck, ranks=args.ranks)
        print(f"LIGGGHTS forces -> {csv}")
    return 0
