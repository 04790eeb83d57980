"""``sandfish swim``: simulate one swimming run in MuJoCo (or the inertia-free swimmer).

The options are the fields of :class:`sandfish.scenario.Scenario` (the same defaults and bounds
as :func:`sandfish.simulate`): an option left out takes the body's default.
"""

from __future__ import annotations

from sandfish.cli import strict_json
from sandfish.cli.gait_notes import print_gait_notes
from sandfish.cli.paths import check_output_file
from sandfish.media import medium_names
from sandfish.scenario import FIELDS, STEPPERS

# (option, Scenario field, argparse type) in the order --help shows them
_OPTIONS = (
    ("--a-over-lambda", "a_over_lambda", float),
    ("--frequency", "frequency", float),
    ("--xi", "xi", float),
    ("--cycles", "cycles", float),
    ("--transient-cycles", "transient_cycles", float),
    ("--n-segments", "n_segments", int),
    ("--depth", "depth", float),
    ("--dt", "dt", float),
    ("--v-eps", "v_eps", float),
    ("--dive-angle-deg", "dive_angle_deg", float),
    ("--head-drag", "head_drag", float),
    ("--head-stress-factor", "head_stress_factor", float),
    ("--samples-per-cycle", "samples_per_cycle", int),
    ("--law", "law", str),
    ("--zeta", "zeta", float),
)


def _help(field: str) -> str:
    param = FIELDS[field]
    default = "" if param.default is None else f"; default {param.default}"
    return f"{param.doc}: {param.allowed()}{default}"


def register(subparsers) -> None:
    p = subparsers.add_parser("swim", help="simulate sand-swimming and measure eta")
    p.add_argument("--body", default="sandfish", choices=FIELDS["body"].choices)
    p.add_argument("--medium", default=None, choices=medium_names(),
                   help="default glass-3mm-lp (sandfish), plastic-6mm (robot)")
    p.add_argument("--medium-file", default=None,
                   help="a medium JSON written by `sandfish dem fit` (overrides --medium)")
    p.add_argument("--shape", choices=("tapered", "uniform", "box"), default=None,
                   help="sandfish tapered (default) or uniform; robot box")
    for option, field, kind in _OPTIONS:
        p.add_argument(option, dest=field, type=kind, default=None, help=_help(field))
    p.add_argument("--joint-limits", choices=FIELDS["joint_limits"].choices,
                   default="constrain", help=_help("joint_limits"))
    p.add_argument("--stepper", choices=STEPPERS, default="auto",
                   help="auto (native where it loads), native, python, mj_step (plain MuJoCo)")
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
    from sandfish.scenario import Scenario

    if args.no_recoil and not args.inertia_free:
        raise ValueError("--no-recoil needs --inertia-free (MuJoCo dynamics always recoil)")
    if args.inertia_free and (args.dt is not None or args.stepper != "auto"):
        raise ValueError("--dt and --stepper apply to the MuJoCo simulation, not --inertia-free")
    if args.plot:
        check_output_file(args.plot, "--plot")
    fields = {field: getattr(args, field) for _, field, _ in _OPTIONS
              if getattr(args, field) is not None}
    medium = resolve_medium(args) if (args.medium or args.medium_file) else None
    scenario = Scenario(body=args.body, medium=medium, shape=args.shape, stepper=args.stepper,
                        joint_limits=args.joint_limits, **fields)
    if args.inertia_free:
        res = swim.simulate_inertia_free(scenario, recoil=not args.no_recoil)
    else:
        res = swim.simulate(scenario)
    if args.json:
        print(strict_json.dumps(res.as_dict(), "swim", sort_keys=True))
    else:
        m = res.metrics()
        print(f"{res.parameters['body']} in {res.parameters['medium']}: eta = {m['eta']:.4f}, "
              f"v_x = {m['v_x'] * 100:.3f} cm/s, lambda = {m['lambda'] * 100:.2f} cm, "
              f"A/lambda fitted = {m['a_over_lambda_fitted']:.3f}, "
              f"speed = {m['speed_per_cycle']:.3f} bl/cycle, "
              f"yaw = {m['yaw_amplitude_deg']:.1f} deg", flush=True)
    # after the result: a failed run stays one line
    print_gait_notes("sandfish swim", scenario, res.servo_saturation)
    if args.plot:
        # after the result is out: a failed plot loses nothing computed
        from sandfish.plots import save_figure, swim_figure

        try:
            save_figure(swim_figure(res), args.plot)
        except OSError as err:
            raise ValueError(f"--plot {args.plot!r} could not be written: {err}") from None
        if not args.json:
            print(f"wrote {args.plot}")
    return 0
