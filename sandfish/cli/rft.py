"""``sandfish rft eta|curve|optimum``: the resistive force theory from the command line."""

from __future__ import annotations

import csv
import io
import json

import numpy as np

from sandfish import rft
from sandfish.cli.paths import check_input_file, check_output_file
from sandfish.cli.strict_json import dumps
from sandfish.io import write_text_atomic
from sandfish.media import medium_names


def _add_medium(p):
    p.add_argument("--medium", default="glass-3mm-lp", choices=medium_names())
    p.add_argument("--medium-file", default=None,
                   help="a medium JSON written by `sandfish dem fit` (overrides --medium)")


def resolve_medium(args):
    """The preset named by --medium, or the medium read from --medium-file."""
    if getattr(args, "medium_file", None):
        from sandfish.dem import load_medium

        check_input_file(args.medium_file, "--medium-file")
        try:
            return load_medium(args.medium_file)
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ValueError(f"--medium-file {args.medium_file!r} is not a JSON medium file "
                             f"({err})") from None
    return args.medium


def _add_common(p):
    _add_medium(p)
    p.add_argument("--head-drag", type=float, default=1.0,
                   help="factor on the leading end-cap force (1 flat head, 0.3 tapered bound)")
    p.add_argument("--thrust-scale", type=float, default=1.0,
                   help="factor on the net force of each body element (paper: 0.5)")


def register(subparsers) -> None:
    p = subparsers.add_parser("rft", help="granular resistive force theory (eq. 3.5)")
    sub = p.add_subparsers(dest="rft_command", metavar="RFT_COMMAND", required=True)

    e = sub.add_parser("eta", help="wave efficiency at one A/lambda")
    _add_common(e)
    e.add_argument("--a-over-lambda", type=float, default=0.22)
    e.add_argument("--json", action="store_true", help="print one JSON object")
    e.set_defaults(func=_eta)

    c = sub.add_parser("curve", help="eta and speed per cycle vs A/lambda (figures 6a, 7a)")
    _add_medium(c)
    c.add_argument("--points", type=int, default=100)
    c.add_argument("--out", required=True, help="PNG figure path")
    c.add_argument("--csv", default=None, help="also write the curves as CSV")
    c.set_defaults(func=_curve)

    o = sub.add_parser("optimum", help="A/lambda of the maximum speed per cycle")
    _add_common(o)
    o.add_argument("--json", action="store_true")
    o.set_defaults(func=_optimum)


def _eta(args) -> int:
    res = rft.solve(args.a_over_lambda, resolve_medium(args), head_drag=args.head_drag,
                    thrust_scale=args.thrust_scale)
    if args.json:
        print(dumps(res.as_dict(), "rft eta", sort_keys=True))
    else:
        print(f"{res.medium}: A/lambda = {res.a_over_lambda:g}, head drag {res.head_drag:g}, "
              f"thrust scale {res.thrust_scale:g}: eta = {res.eta:.4f}, "
              f"speed = {res.speed_per_cycle:.4f} bl/cycle")
    return 0


def _optimum(args) -> int:
    medium = resolve_medium(args)
    a_opt, spc = rft.optimal_a_over_lambda(medium, head_drag=args.head_drag,
                                           thrust_scale=args.thrust_scale)
    name = medium if isinstance(medium, str) else medium.name
    if not spc > 0:  # eq. 3.5 has no forward solution anywhere: no optimum to report
        raise ValueError(f"medium {name!r}: no forward motion at any A/lambda in [0.02, 0.6] "
                         f"(head drag {args.head_drag:g}, thrust scale {args.thrust_scale:g}), "
                         "so there is no optimal A/lambda")
    out = {"medium": name, "head_drag": args.head_drag,
           "thrust_scale": args.thrust_scale, "a_over_lambda": a_opt, "speed_per_cycle": spc}
    print(dumps(out, "rft optimum", sort_keys=True) if args.json else
          f"{name}: max speed {spc:.4f} bl/cycle at A/lambda = {a_opt:.4f}")
    return 0


def curves_csv(curves) -> str:
    """The named RFT curves as CSV text: one row per A/lambda, one column per curve and metric."""
    names = list(curves)
    a = curves[names[0]]["a_over_lambda"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    header = ["a_over_lambda"]
    for n in names:
        key = n.replace(" ", "_").replace("%", "pct").replace(",", "")
        header += [f"eta[{key}]", f"speed_per_cycle[{key}]"]
    w.writerow(header)
    for i in range(a.size):
        row = [f"{a[i]:.6g}"]
        for n in names:
            row += [f"{curves[n]['eta'][i]:.6g}", f"{curves[n]['speed_per_cycle'][i]:.6g}"]
        w.writerow(row)
    return buf.getvalue()


def _curve(args) -> int:
    if not 2 <= args.points <= 10000:
        raise ValueError(f"points must lie in [2, 10000], got {args.points}")
    check_output_file(args.out, "--out", create_folder=True)
    if args.csv:
        check_output_file(args.csv, "--csv", create_folder=True)
    from sandfish.plots import rft_figure, save_figure

    fig, curves = rft_figure(resolve_medium(args), n_points=args.points)
    save_figure(fig, args.out)
    if args.csv:
        write_text_atomic(args.csv, curves_csv(curves))
    flat = curves["flat head"]
    i = int(np.argmax(flat["speed_per_cycle"]))
    print(f"wrote {args.out}" + (f" and {args.csv}" if args.csv else "") +
          f"; flat head max speed {flat['speed_per_cycle'][i]:.3f} bl/cycle at "
          f"A/lambda ~ {flat['a_over_lambda'][i]:.3f}")
    return 0
