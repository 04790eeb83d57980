"""``sandfish demo``: the main job on the embedded default (see README).

The tapered 50-segment sandfish swims in loosely packed 3 mm glass beads at the animal's
kinematics; the command prints its wave efficiency beside the paper's and writes a plot of the
trajectory and midlines, and the RFT figure (figures 6a, 7a) beside it.
"""

from __future__ import annotations

from pathlib import Path

from sandfish import rft
from sandfish.cli.paths import check_output_dir, check_output_file

# Ref: section 3 / 4.1: the animal's A/lambda = 0.22, xi = 1; figure 1d-e simulations at 2 Hz.
ANIMAL_A_OVER_LAMBDA = 0.22
DEMO_FREQUENCY_HZ = 2.0
# Ref: section 4.1 and figure 1e: tapered simulation 0.57 +- 0.01; animal 0.54 +- 0.13.
PAPER_ETA_SIMULATION = 0.57
PAPER_ETA_ANIMAL = (0.54, 0.13)
SWIM_FIGURE, RFT_FIGURE = "demo_sandfish_swim.png", "rft_eta_speed.png"  # written in --out


def register(subparsers) -> None:
    p = subparsers.add_parser("demo", help="the main job on the default (see README)")
    p.add_argument("--out", default="docs/figures", help="folder for the figures")
    p.set_defaults(func=_demo)


def _demo(args) -> int:
    from sandfish import swim
    from sandfish.plots import rft_figure, save_figure, swim_figure

    out = Path(args.out)
    check_output_dir(out, "--out")
    for name in (SWIM_FIGURE, RFT_FIGURE):
        check_output_file(out / name, "--out", create_folder=True)
    print(f"Sandfish (tapered, 50 segments) in 3 mm glass beads, loosely packed: "
          f"A/lambda = {ANIMAL_A_OVER_LAMBDA}, xi = 1, f = {DEMO_FREQUENCY_HZ:g} Hz ...")
    res = swim.simulate("sandfish", "glass-3mm-lp", ANIMAL_A_OVER_LAMBDA, DEMO_FREQUENCY_HZ,
                        shape="tapered", cycles=2)
    m = res.metrics()
    print(f"  wave efficiency eta = {m['eta']:.3f}   (paper: simulation {PAPER_ETA_SIMULATION}, "
          f"animal {PAPER_ETA_ANIMAL[0]} +- {PAPER_ETA_ANIMAL[1]})")
    print(f"  v_x = {m['v_x'] * 100:.2f} cm/s, lambda = {m['lambda'] * 100:.2f} cm, "
          f"A/lambda fitted = {m['a_over_lambda_fitted']:.3f}, "
          f"{m['speed_per_cycle']:.3f} bl/cycle, yaw +- {m['yaw_amplitude_deg']:.1f} deg "
          f"({m['steps']} steps in {m['wall_time_s']:.1f} s)")
    flat = rft.wave_efficiency(ANIMAL_A_OVER_LAMBDA, "glass-3mm-lp", head_drag=1.0)
    tapered = rft.wave_efficiency(ANIMAL_A_OVER_LAMBDA, "glass-3mm-lp", head_drag=0.3)
    print(f"  RFT: eta = {flat:.3f} (flat head; paper 0.66), {tapered:.3f} (30% head drag; "
          "paper 0.75)")
    path = out / SWIM_FIGURE
    save_figure(swim_figure(res), path)
    rft_path = out / RFT_FIGURE
    save_figure(rft_figure("glass-3mm-lp")[0], rft_path)
    print(f"wrote {path} and {rft_path}")
    return 0
