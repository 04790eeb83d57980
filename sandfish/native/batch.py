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
from sandfish.native.stepper import SOLVERS, status_error
from sandfish.stepper import DEFAULT_DT, Servos, check_warnings

__all__ = ["rollout_batch"]

_DP = ctypes.POINTER(ctypes.c_double)


def rollout_batch(models: mujoco.MjModel | Sequence[mujoco.MjModel],
                  datas: Sequence[mujoco.MjData], ctrl: np.ndarray, dt: float = DEFAULT_DT,
                  threads: int = 1, solver: str = "tree") -> None:
    """Advance every ``datas[i]`` by ``ctrl.shape[1]`` implicit steps of ``dt`` s, in parallel.

    Args:
      models: one model (shared, read only) or one per data; each with the sandfish.granular
        plugin.
      datas: the data of each rollout, advanced in place (distinct objects).
      ctrl: (B, T, nu) control rows per rollout and step (B = len(datas)).
      dt: timestep, s, in (0, 1e-2].
      threads: worker threads (>= 1).
      solver: "tree" or "dense" (:data:`sandfish.native.stepper.SOLVERS`).
    Raises:
      ValueError: mismatched shapes, a model without the plugin, shared data, bad dt/threads.
      SimulationError: a rollout went unstable or MuJoCo warned (the first failing index named).
    """
    lib = library()
    b = len(datas)
    ms = [models] * b if isinstance(models, mujoco.MjModel) else list(models)
    if len(ms) != b or b == 0:
        raise ValueError(f"need one model per data (or one shared), got {len(ms)} for {b}")
    if len({id(d) for d in datas}) != b:
        raise ValueError("each rollout needs its own MjData")
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {tuple(SOLVERS)}, got {solver!r}")
    if not (isinstance(threads, int) and threads >= 1):
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    v = float(dt)
    if not (np.isfinite(v) and 0.0 < v <= 1e-2):
        raise ValueError(f"dt must lie in (0, 1e-2] s, got {dt!r}")
    c = np.ascontiguousarray(ctrl, dtype=float)
    nu = ms[0].nu
    if c.ndim != 3 or c.shape[0] != b or c.shape[2] != nu:
        raise ValueError(f"ctrl must have shape ({b}, T, {nu}), got {c.shape}")
    if not np.all(np.isfinite(c)):
        raise ValueError("ctrl must be finite")
    for m in {id(m): m for m in ms}.values():
        if m.nu != nu:
            raise ValueError("all models must have the same number of actuators")
        if lib.sandfish_granular_instance(m._address) < 0:
            raise ValueError("model has no sandfish.granular plugin instance")
        Servos(m)
    vp = ctypes.c_void_p
    mptr = (vp * b)(*[m._address for m in ms])
    dptr = (vp * b)(*[d._address for d in datas])
    rows = (_DP * b)(*[c[i].ctypes.data_as(_DP) for i in range(b)])
    status = (ctypes.c_int * b)()
    failed = (ctypes.c_int * b)()
    if lib.sandfish_implicit_batch(b, mptr, dptr, c.shape[1], v, rows, threads,
                                   SOLVERS[solver], status, failed):
        raise RuntimeError("could not start the worker threads")
    for i in range(b):
        if status[i]:
            err = status_error(status[i], failed[i] + 1, datas[i].time)
            raise type(err)(f"rollout {i}: {err}")
        check_warnings(datas[i])
