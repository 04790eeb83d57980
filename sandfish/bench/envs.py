"""Speed of the dm-control environments (:mod:`sandfish.envs`): control and physics steps per
second of wall time, against the bare implicit step they are built on (native where it loads,
and the Python step for comparison).

For each case the environment is reset (seed 0) and blocks of control steps are timed with the
domain's initial gait as the action (gait mode) or the reset pose as joint targets (joints
mode); best of repeats. ``physics steps/s`` = control steps/s x substeps per control step. The
reference is the environment's own stepper alone on the same model and
state (the native one as a single compiled call), so the ratio is what the environment
(controller, per-substep bookkeeping, observation, reward) adds; ``swim_efficiently`` returns to
Python every substep to record the servo power. Rendering: one 320 x 240 frame of the tracking
camera (``MUJOCO_GL``).
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

from sandfish import envs  # noqa: E402
from sandfish.bench import Row  # noqa: E402
from sandfish.bench.timing import best_of  # noqa: E402

_CASES = (("sandfish", "swim", "gait", "auto"), ("sandfish", "swim", "gait", "python"),
          ("sandfish", "swim", "joints", "auto"), ("sandfish", "swim_efficiently", "gait", "auto"),
          ("robot", "swim", "gait", "auto"), ("robot", "swim_efficiently", "gait", "auto"))


def _case(domain, task, mode, stepper, steps, repeats) -> list[Row]:
    env = envs.load(domain, task, task_kwargs={"random": 0, "action_mode": mode,
                                               "action_scale": "physical",
                                               "time_limit": 1e3, "stepper": stepper})
    physics = env.physics
    n_sub = int(round(env.control_timestep() / physics.timestep()))

    def block():
        ts = env.reset()
        action = env.task.initial_gait if mode == "gait" else ts.observation["joint_angles"]
        for _ in range(steps):
            env.step(action)

    stepper = physics.stepper

    def bare():
        env.reset()
        if physics.stepper_kind == "native":
            stepper.run_controls(None, steps * n_sub)  # one compiled call
            return
        for _ in range(steps * n_sub):
            stepper.step(None)

    block()  # compile kernels, warm caches
    wall, bare_wall = float("inf"), float("inf")
    for _ in range(repeats):  # interleaved, so both see the same machine load
        wall = min(wall, best_of(block, 1))
        bare_wall = min(bare_wall, best_of(bare, 1))
    per_control = wall / steps
    bare_per_step = bare_wall / (steps * n_sub)
    label = f"{domain}/{task} ({mode}, {physics.stepper_kind} step), N={physics.n_segments}"
    ratio = per_control / (n_sub * bare_per_step)
    return [
        Row("envs", f"{label}: control steps", 1.0 / per_control, "steps/s",
            f"control step {env.control_timestep():g} s = {n_sub} substeps"),
        Row("envs", f"{label}: physics steps", n_sub / per_control, "steps/s",
            f"{ratio:.2f} x the bare {physics.stepper_kind} step ({bare_per_step * 1e6:.0f} us)"),
    ]


def run(quick: bool = False) -> list[Row]:
    steps, repeats = (3, 1) if quick else (10, 3)  # control steps per block, blocks
    rows = []
    for domain, task, mode, stepper in _CASES:
        rows.extend(_case(domain, task, mode, stepper, steps, repeats))
    env = envs.load("sandfish", "swim", task_kwargs={"random": 0})
    env.reset()
    env.physics.render(240, 320, camera_id="track")
    frame = best_of(lambda: env.physics.render(240, 320, camera_id="track"), 3 if quick else 10)
    rows.append(Row("envs", "sandfish: render 320x240 (track camera)", frame * 1e3, "ms/frame",
                    f"MUJOCO_GL={os.environ.get('MUJOCO_GL')}"))
    return rows
