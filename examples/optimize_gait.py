"""Find the fastest A/lambda of a single-period wave with a derivative-free optimiser.

Runs the ``sandfish/swim`` environment in ``gait`` mode with the action (A/lambda, xi = 1, f)
held for a whole episode, and maximises the episode's mean forward speed over the cycles after
a start-up transient with scipy's bounded Brent method (``minimize_scalar``, no derivatives).
Prints the optimum beside the paper's (Maladen et al. 2011, figure 7a: 0.23 +- 0.01 for the
tapered numerical sandfish, 0.19-0.21 from the RFT, 0.24 +- 0.01 for the robot simulation)::

    MUJOCO_GL=egl .venv/bin/python examples/optimize_gait.py [--frequency 2] [--xatol 0.005]

Each evaluation simulates ``transient + cycles`` cycles (default 1 + 2 at 2 Hz: 1.5 s, a few
seconds of wall time for the 50-segment body).
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("MUJOCO_GL", "egl")

from scipy import optimize  # noqa: E402

from sandfish import envs  # noqa: E402

PAPER = "paper (figure 7a): 0.23 +- 0.01 tapered simulation; RFT 0.19-0.21; robot sim 0.24"


def mean_forward_speed(a_over_lambda: float, frequency: float, cycles: float,
                       transient: float, medium: str = "glass-3mm",
                       packing: str = "LP") -> tuple[float, float]:
    """(mean +x speed over the cycles after the transient in m/s, episode return) of the
    ``sandfish/swim`` task with the gait action (a_over_lambda, 1, frequency) held."""
    gait = (float(a_over_lambda), 1.0, float(frequency))
    env = envs.load("sandfish", "swim", task_kwargs={
        "random": 0, "initial_phase": 0.0, "initial_gait": gait, "action_scale": "physical",
        "medium": medium,
        "packing": packing, "time_limit": (transient + cycles) / frequency})
    physics = env.physics
    ts = env.reset()
    episode_return, x0 = 0.0, None
    while not ts.last():
        ts = env.step(gait)
        episode_return += ts.reward
        if x0 is None and physics.data.time >= transient / frequency - 1e-9:
            x0, t0 = physics.com_position()[0], physics.data.time
    return (physics.com_position()[0] - x0) / (physics.data.time - t0), episode_return


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frequency", type=float, default=2.0, help="Hz (figure 7a: 2)")
    parser.add_argument("--cycles", type=float, default=2.0, help="measured cycles")
    parser.add_argument("--transient", type=float, default=1.0, help="start-up cycles")
    parser.add_argument("--low", type=float, default=0.05, help="lowest A/lambda")
    parser.add_argument("--high", type=float, default=0.5, help="highest A/lambda")
    parser.add_argument("--xatol", type=float, default=0.005, help="A/lambda tolerance")
    parser.add_argument("--packing", choices=envs.PACKINGS, default="LP")
    args = parser.parse_args(argv)
    lo, hi = envs.sandfish.GAIT.low, envs.sandfish.GAIT.high
    if not lo[0] <= args.low < args.high <= hi[0]:
        raise ValueError(f"--low < --high must lie in [{lo[0]:g}, {hi[0]:g}], "
                         f"got {args.low!r}, {args.high!r}")
    length = envs.load("sandfish", "swim").physics.body_length()
    history = []

    def objective(a):
        t = time.perf_counter()
        speed, ret = mean_forward_speed(a, args.frequency, args.cycles, args.transient,
                                        packing=args.packing)
        history.append((a, speed))
        print(f"  A/lambda {a:.4f}: {speed:.4f} m/s = {speed / (args.frequency * length):.3f} "
              f"bl/cycle, episode return {ret:.2f} ({time.perf_counter() - t:.1f} s)",
              flush=True)
        return -speed

    t0 = time.perf_counter()
    res = optimize.minimize_scalar(objective, bounds=(args.low, args.high), method="bounded",
                                   options={"xatol": args.xatol})
    best = float(res.x)
    speed = -float(res.fun)
    print(f"fastest single-period wave (xi = 1, f = {args.frequency:g} Hz, 3 mm "
          f"{args.packing}): A/lambda = {best:.3f}, {speed:.4f} m/s = "
          f"{speed / (args.frequency * length):.3f} bl/cycle "
          f"({len(history)} episodes, {time.perf_counter() - t0:.0f} s)")
    print(PAPER)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
