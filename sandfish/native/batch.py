"""Many independent sandfish rollouts at once: the native implicit step on a pthread pool.

``mujoco.rollout`` runs plain ``mj_step`` (explicit in the granular force, so it needs the
exported scene's small timestep); :func:`rollout_batch` is its equivalent for the stable
implicit step: each ``(model, data)`` pair advances by its own control rows on one of
``threads`` worker threads, in C, with the GIL released.
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import mujoco
import numpy as np

from sandfish.native.loader import library
from sandfish.native.stepper import (
    C_INT_MAX,
    SOLVERS,
    check_count,
    check_dt,
    check_model,
    check_pair,
    check_solver,
    control_rows,
    status_error,
)
from sandfish.stepper import DEFAULT_DT, Servos, check_warnings

__all__ = ["rollout_batch"]

_DP = ctypes.POINTER(ctypes.c_double)


def rollout_batch(models: mujoco.MjModel | Sequence[mujoco.MjModel],
                  datas: Sequence[mujoco.MjData], ctrl: np.ndarray, dt: float = DEFAULT_DT,
                  threads: int = 1, solver: str = "tree") -> None:
    """Advance every ``datas[i]`` by ``ctrl.shape[1]`` implicit steps of ``dt`` s, in parallel.

    Args:
      models: one model (shared, read only) or a sequence of one per data; each with the
        sandfish.granular plugin.
      datas: a sequence (list or tuple) of the rollouts' data, each made for its model
        (``mujoco.MjData(model)``), advanced in place (distinct objects).
      ctrl: (B, T, nu) control rows per rollout and step (B = len(datas)), real and finite.
      dt: timestep, s, in (0, 1e-2].
      threads: worker threads, an integer >= 1 (more than B start B).
      solver: "tree" or "dense" (:data:`sandfish.native.stepper.SOLVERS`).
    Every argument is checked before any native code runs.

    Raises:
      ValueError: mismatched shapes or lengths, a data made for another model (see
        :func:`sandfish.native.stepper.check_pair`), a model without the plugin, shared data,
        bad dt/threads/solver, non-finite controls.
      SimulationError: a rollout went unstable or MuJoCo warned (the first failing index named).
    """
    if isinstance(datas, mujoco.MjData) or not isinstance(datas, Sequence):
        raise ValueError("datas must be a list or tuple of mujoco.MjData (one per rollout), "
                         f"got {type(datas).__name__}")
    b = len(datas)
    if b == 0:
        raise ValueError("datas must hold at least one MjData, got none")
    if b > C_INT_MAX:
        raise ValueError(f"datas holds {b} rollouts, more than {C_INT_MAX}")
    if isinstance(models, mujoco.MjModel):
        ms = [models] * b
    elif isinstance(models, Sequence):
        ms = list(models)
    else:
        raise ValueError("models must be a mujoco.MjModel or a list or tuple of them, "
                         f"got {type(models).__name__}")
    if len(ms) != b:
        raise ValueError(f"need one model per data (or one shared), got {len(ms)} models for "
                         f"{b} datas")
    for i, m in enumerate(ms):
        check_model(f"models[{i}]", m)
    for i, (m, d) in enumerate(zip(ms, datas, strict=True)):
        check_pair(m, d, "models" if isinstance(models, mujoco.MjModel) else f"models[{i}]",
                   f"datas[{i}]")
    if len({d._address for d in datas}) != b:
        raise ValueError("each rollout needs its own MjData (datas holds one twice)")
    solver = check_solver(solver)
    threads = check_count("threads", threads, lo=1)
    v = check_dt(dt)
    nu = ms[0].nu
    for i, m in enumerate(ms):
        if m.nu != nu:
            raise ValueError(f"all models must have the same number of actuators: models[0] has "
                             f"{nu}, models[{i}] has {m.nu}")
    c = control_rows("ctrl", ctrl, (b, None, nu))
    lib = library()
    for i, m in {m._address: (i, m) for i, m in reversed(list(enumerate(ms)))}.values():
        if lib.sandfish_granular_instance(m._address) < 0:
            raise ValueError(f"models[{i}] has no sandfish.granular plugin instance")
        Servos(m)
    vp = ctypes.c_void_p
    mptr = (vp * b)(*[m._address for m in ms])
    dptr = (vp * b)(*[d._address for d in datas])
    rows = (_DP * b)(*[c[i].ctypes.data_as(_DP) for i in range(b)])
    status = (ctypes.c_int * b)()
    failed = (ctypes.c_int * b)()
    if lib.sandfish_implicit_batch(b, mptr, dptr, c.shape[1], v, rows, min(threads, b),
                                   SOLVERS[solver], status, failed):
        raise RuntimeError("could not start the worker threads")
    for i in range(b):
        if status[i]:
            err = status_error(status[i], failed[i] + 1, datas[i].time)
            raise type(err)(f"rollout {i}: {err}")
        check_warnings(datas[i])
