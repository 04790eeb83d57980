"""Cost of the granular force and the implicit step, as a ratio to a bare ``mj_step``.

For each body (sandfish 50 segments, uniform and tapered; robot 7 segments) the model starts on
its gait's t = 0 shape, and blocks of steps are timed from that same state, all methods in
interleaved rounds (best of rounds):

* bare ``mj_step`` of the model (its own implicitfast integrator, no granular force);
* ``mj_step`` with the granular force in the ``mjcb_passive`` callback (numba kernel, and the
  numpy reference): the explicit path;
* :class:`~sandfish.stepper.ImplicitStepper` steps (numba, numpy): the default path.

Control is held at the t = 0 gait targets so the gait function's cost is not counted.
"""

from __future__ import annotations

import time

import mujoco

from sandfish import kinematics, models
from sandfish.bench import Row
from sandfish.granular import GranularForce
from sandfish.stepper import DEFAULT_DT, ImplicitStepper, granular_callback

_CASES = (("sandfish", "uniform", "glass-3mm-lp"), ("sandfish", "tapered", "glass-3mm-lp"),
          ("robot", None, "plastic-6mm"))


def _start(body: str, shape: str | None):
    spec = models.body_spec(body, shape=shape)
    model = models.build_model(body, shape=shape)
    model.opt.timestep = DEFAULT_DT
    data = mujoco.MjData(model)
    n = spec.n_segments
    if body == "sandfish":
        beta = kinematics.sandfish_joint_angles(0.0, 0.22, 2.0, n)
    else:
        beta = kinematics.robot_joint_angles(0.0, kinematics.robot_beta0_for(0.2, 1.0, n), 1.0,
                                             0.5, n)
    joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"joint_{i}")
              for i in range(n - 1)]
    data.qpos[model.jnt_qposadr[joints]] = beta
    data.ctrl[:] = beta
    mujoco.mj_forward(model, data)
    return spec, model, data


def _block(step, data, state, steps: int) -> float:
    """Mean seconds per ``step()`` over one block started at ``state``."""
    data.qpos[:], data.qvel[:], data.time = state[0], state[1], 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return (time.perf_counter() - t0) / steps


def run(quick: bool = False) -> list[Row]:
    steps, repeats = (200, 3) if quick else (1000, 7)
    rows = []
    for body, shape, medium in _CASES:
        rows.extend(_case(body, shape, medium, steps, repeats))
    return rows


def _case(body, shape, medium, steps, repeats) -> list[Row]:
    """Time every method in interleaved rounds (best of rounds), so load drift hits all alike."""
    spec, model, data = _start(body, shape)
    state = (data.qpos.copy(), data.qvel.copy())
    label = f"{body} {shape or 'box'} N={spec.n_segments}"
    forces = {b: GranularForce(model, medium, spec.burial_depth, backend=b)
              for b in ("numba", "numpy")}
    steppers = {b: ImplicitStepper(model, data, g) for b, g in forces.items()}

    def bare():
        mujoco.mj_step(model, data)

    methods = {"bare": (bare, None)}
    for b in ("numba", "numpy"):
        methods[f"callback {b}"] = (bare, forces[b])
        methods[f"implicit {b}"] = (steppers[b].step, None)
    methods["kernel"] = (lambda: forces["numba"].generalized(data), None)
    best = dict.fromkeys(methods, float("inf"))
    for _ in range(repeats):
        for name, (step, callback_force) in methods.items():
            if callback_force is None:
                cost = _block(step, data, state, steps)
            else:
                with granular_callback(callback_force):
                    cost = _block(step, data, state, steps)
            best[name] = min(best[name], cost)
    ref = best["bare"]
    rows = [Row("granular", f"{label}: bare mj_step", ref * 1e6, "us/step",
                "model's implicitfast, no granular force")]
    for b in ("numba", "numpy"):
        cost = best[f"callback {b}"]
        rows.append(Row("granular", f"{label}: mj_step + passive callback ({b})", cost / ref,
                        "x bare", f"{cost * 1e6:.1f} us/step; explicit path"))
        cost = best[f"implicit {b}"]
        rows.append(Row("granular", f"{label}: ImplicitStepper.step ({b})", cost / ref,
                        "x bare", f"{cost * 1e6:.1f} us/step; dt = {DEFAULT_DT}"))
    cost = best["kernel"]
    rows.append(Row("granular", f"{label}: force + stiffness kernel alone (numba)", cost / ref,
                    "x bare", f"{cost * 1e6:.1f} us/call"))
    return rows
