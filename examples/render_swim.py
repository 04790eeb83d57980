"""Render the sandfish (or the robot) swimming, top view, to a GIF and a PNG frame.

The bed is drawn semi-transparent above the body (the scene's ``bed`` geom, its top at the free
surface). Headless: set ``MUJOCO_GL=egl`` (the default here). Example::

    MUJOCO_GL=egl .venv/bin/python examples/render_swim.py --seconds 1.5 --out out/swim.gif

Writes the GIF (one frame per control step, played in real time) and ``<out>.png``, the last
frame. Prints the mean forward speed of the run.
"""

from __future__ import annotations

import argparse
import os
import pathlib

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from sandfish import envs  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--domain", choices=("sandfish", "robot"), default="sandfish")
    parser.add_argument("--seconds", type=float, default=1.5, help="simulated time, s")
    parser.add_argument("--camera", choices=("track", "top"), default="track",
                        help="track: top view following the body; top: fixed top view")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--out", default="out/sandfish_swim.gif")
    args = parser.parse_args(argv)
    if not 0.0 < args.seconds <= 60.0:
        raise ValueError(f"--seconds must lie in (0, 60] s, got {args.seconds!r}")
    env = envs.load(args.domain, "swim", task_kwargs={"random": 0, "initial_phase": 0.0,
                                                      "action_scale": "physical",
                                                      "time_limit": args.seconds})
    gait = env.task.initial_gait  # the paper's gait: A/lambda 0.22 (sandfish), xi 1
    physics = env.physics
    ts = env.reset()
    start = physics.com_position()
    frames = [physics.render(args.height, args.width, camera_id=args.camera)]
    while not ts.last():
        ts = env.step(gait)
        frames.append(physics.render(args.height, args.width, camera_id=args.camera))
    speed = (physics.com_position()[0] - start[0]) / physics.data.time
    out = pathlib.Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    images = [Image.fromarray(np.asarray(f)) for f in frames]
    duration_ms = int(round(1000 * env.control_timestep()))
    images[0].save(out, save_all=True, append_images=images[1:], duration=duration_ms, loop=0)
    png = out.with_suffix(".png")
    images[-1].save(png)
    print(f"{args.domain}: {len(frames)} frames, {physics.data.time:.2f} s simulated, mean "
          f"forward speed {speed:.4f} m/s (gait {', '.join(f'{g:.3g}' for g in gait)})")
    print(f"wrote {out} and {png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
