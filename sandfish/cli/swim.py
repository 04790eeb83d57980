"""``sandfish swim``: simulate one swimming run in MuJoCo (or the inertia-free swimmer)."""

from __future__ import annotations

import json

from sandfish.media import medium_names


def register(subparsers) -> None:
    p = subparsers.add_parser("swim", help="simulate sand-swimming and measure eta")
    p.add_argument("--body", default="sandfish", choices=("sandfish", "robot"))
    p.add_argument("--medium", default="glass-3mm-lp", choices=medium_names())
    p.add_argument("--medium-file", default=None,
                   help="a medium JSON written by `sandfish dem fit` (overrides --medium)")
    p.add_argument("--a-over-lambda", type=float, default=0.22)
    p.add_argument("--frequency", type=float, default=2.0, help="Hz")
    p.add_argument("--xi", type=float, default=1.0, help="periods on the body")
    p.add_argument("--cycles", type=float, default=2.0, help="cycles averaged over")
    p.add_argument("--transient-cycles", type=float, default=1.0)
    p.add_argument("--shape", choices=("tapered", "uniform"), default=None)
    p.add_argument("--n-segments", type=int, default=None)
    p.add_argument("--depth", type=float, default=None, help="m below the free surface")
    p.add_argument("--dt", type=float, default=None, help="s (default 1e-4)")
    p.add_argument("--inertia-free", action="store_true",
                   help="zero-net-force swimmer instead of MuJoCo dynamics")
    p.add_argument("--no-recoil", action="store_true",
                   help="with --inertia-free: hold yaw and lateral motion (the RFT assumption)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, help="write trajectory and midlines as PNG")
    p.set_defaults(func=_swim)


def _swim(args) -> int:
    from sandfish import swim
    from sandfish.cli.rft import resolve_medium

    common = dict(body=args.body, medium=resolve_medium(args), a_over_lambda=args.a_over_lambda,
                  frequency=args.frequency, xi=args.xi, cycles=args.cycles, shape=args.shape,
                  n_segments=args.n_segments, depth=args.depth)
    if args.no_recoil and not args.inertia_free:
        raise ValueError("--no-recoil needs --inertia-free (MuJoCo dynamics always recoil)")
    if args.inertia_free:
        if args.dt is not None:
            raise ValueError("--dt applies to the MuJoCo simulation, not --inertia-free")
        res = swim.simulate_inertia_free(recoil=not args.no_recoil, **common)
    else:
        kw = {} if args.dt is None else {"dt": args.dt}
        res = swim.simulate(transient_cycles=args.transient_cycles, **common, **kw)
    if args.plot:
        from sandfish.plots import save_figure, swim_figure

        save_figure(swim_figure(res), args.plot)
    if args.json:
        print(json.dumps(res.as_dict(), sort_keys=True))
    else:
        m = res.metrics()
        print(f"{res.parameters['body']} in {res.parameters['medium']}: eta = {m['eta']:.4f}, "
              f"v_x = {m['v_x'] * 100:.3f} cm/s, lambda = {m['lambda'] * 100:.2f} cm, "
              f"A/lambda fitted = {m['a_over_lambda_fitted']:.3f}, "
              f"speed = {m['speed_per_cycle']:.3f} bl/cycle, yaw = {m['yaw_amplitude_deg']:.1f} deg"
              + (f"; wrote {args.plot}" if args.plot else ""))
    return 0
