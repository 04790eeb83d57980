"""``sandfish dem swim``: a body swimming in the DEM bed (:mod:`sandfish.dem.coupled`), beside
the same scenario through the RFT (:func:`sandfish.swim.simulate`)."""

from __future__ import annotations

from sandfish.cli import strict_json
from sandfish.cli.gait_notes import print_gait_notes
from sandfish.media import medium_names


def register_swim(sub) -> None:
    """Add ``swim`` to the ``sandfish dem`` subcommands ``sub``."""
    s = sub.add_parser("swim", help="a MuJoCo body swimming inside the DEM bed (section 4.1), "
                                    "beside the RFT")
    s.add_argument("--body", default="robot", choices=("sandfish", "robot"))
    s.add_argument("--shape", default=None, choices=("tapered", "uniform"),
                   help="sandfish body shape (the robot is a box)")
    s.add_argument("--n-segments", type=int, default=None)
    s.add_argument("--medium", default=None, choices=medium_names())
    s.add_argument("--a-over-lambda", type=float, default=None)
    s.add_argument("--frequency", type=float, default=None, help="Hz")
    s.add_argument("--cycles", type=float, default=2.0, help="cycles measured over")
    s.add_argument("--transient-cycles", type=float, default=1.0,
                   help="start-up cycles before the measurement")
    s.add_argument("--samples-per-cycle", type=int, default=24)
    s.add_argument("--mode", default="tiny", choices=("tiny", "user", "paper"))
    s.add_argument("--depth", type=float, default=None,
                   help="body mid-plane below the surface, m (default: the mode's)")
    s.add_argument("--bed-margin", type=float, default=1.0,
                   help="the mode's clearances around the body times this (1 to 4; tiny and "
                        "user): the larger-bed check that the walls do not matter")
    s.add_argument("--seed", type=int, default=0, help="bed seed")
    s.add_argument("--dem-dt", type=float, default=None, help="DEM step, s (preset's)")
    s.add_argument("--mujoco-dt", type=float, default=None,
                   help="largest MuJoCo step, s (default sandfish.dem.coupled."
                        "COUPLING_MUJOCO_DT)")
    s.add_argument("--exchange-interval", type=float, default=None,
                   help="s between exchanges (default sandfish.dem.coupled."
                        "EXCHANGE_DEM_STEPS DEM steps)")
    s.add_argument("--mu-pp", type=float, default=None,
                   help="grain-grain friction from the body's insertion on (default table S1's;"
                        " the bed keeps the packing it settled to)")
    s.add_argument("--smooth-taper", action="store_true",
                   help="the tapered sandfish's segments as wedges of the taper's own widths in "
                        "the DEM, not boxes of its mean width over each (MuJoCo's body is the "
                        "same)")
    s.add_argument("--no-grain-rotation", action="store_true",
                   help="from the body's insertion on the grains translate but do not turn "
                        "(the bed keeps the packing it settled to)")
    s.add_argument("--stop-after", type=int, default=None,
                   help="stop after this many samples (resume later from --out)")
    s.add_argument("--no-resume", action="store_true", help="ignore checkpoints in --out")
    s.add_argument("--quiet", action="store_true", help="no progress bars")
    s.add_argument("--out", required=True, help="folder: bed, checkpoints, results")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(func=dem_swim_command)


def _fmt(value, spec: str) -> str:
    return "n/a" if value is None else format(value, spec)


def dem_swim_command(args) -> int:
    from sandfish.dem.coupled import CouplingNumerics, DemSwim
    from sandfish.scenario import Scenario

    sc = Scenario(args.body, args.medium, args.a_over_lambda, args.frequency,
                  cycles=args.cycles, transient_cycles=args.transient_cycles,
                  shape=args.shape if args.body == "sandfish" else None,
                  n_segments=args.n_segments, seed=args.seed,
                  samples_per_cycle=args.samples_per_cycle)
    numerics = CouplingNumerics(args.dem_dt, args.mujoco_dt, args.exchange_interval)
    run = DemSwim(sc, args.mode, depth=args.depth, margin=args.bed_margin, numerics=numerics,
                  out=args.out, progress=not args.quiet, resume=not args.no_resume,
                  grain_friction=args.mu_pp, smooth_taper=args.smooth_taper,
                  grain_rotation=not args.no_grain_rotation)
    run.run(stop_after=args.stop_after)
    out = run.write_results()
    if args.json:
        print(strict_json.dumps(out, "dem swim", sort_keys=True))
    else:
        print(f"{sc.body} in {sc.medium_name} ({args.mode}, {out['grains']} grains): "
              f"eta = {_fmt(out['eta'], '.3f')} (RFT {_fmt(out['rft_eta'], '.3f')}), v_x = "
              f"{_fmt(out['v_x'], '.4f')} m/s, {out['steps']} DEM steps, "
              f"{out['wall_time_s']:.0f} s, momentum residual {out['momentum_residual']:.2g} N "
              f"-> {args.out}")
    print_gait_notes("sandfish dem swim", sc, out["servo_saturation"] or 0.0)
    return 0
