"""``sandfish demo``: the main job on the embedded default (see README)."""

from __future__ import annotations

from pathlib import Path

from sandfish import rft
from sandfish.media import medium_names

# Ref: section 3: the RFT at the animal's kinematics, A/lambda = 0.22, xi = 1.
ANIMAL_A_OVER_LAMBDA = 0.22


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="the main job on the default (see README)")
    p.add_argument("--out", default="docs/figures", help="folder for the figure")
    p.set_defaults(func=_demo)


def _demo(args) -> int:
    from sandfish.plots import rft_figure, save_figure

    print(f"RFT wave efficiency at A/lambda = {ANIMAL_A_OVER_LAMBDA}, xi = 1 "
          "(paper section 3: 0.66 LP, 0.59 CP for a flat head):")
    for name in medium_names():
        flat = rft.wave_efficiency(ANIMAL_A_OVER_LAMBDA, name, head_drag=1.0)
        tapered = rft.wave_efficiency(ANIMAL_A_OVER_LAMBDA, name, head_drag=0.3)
        print(f"  {name:14s} eta = {flat:.3f} (flat head)   {tapered:.3f} (30% head drag)")
    out = Path(args.out) / "rft_eta_speed.png"
    fig, _ = rft_figure("glass-3mm-lp")
    save_figure(fig, out)
    print(f"wrote {out}")
    return 0
