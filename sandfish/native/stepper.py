"""`NativeImplicitStepper`: the implicit step of :class:`sandfish.stepper.ImplicitStepper` in C.

Same interface (``step(ctrl)``, ``run(duration, control, on_step)``, ``steps``, ``dt``,
``last_forces``, ``refresh()``) and the same checks (NaN/Inf state, active constraint rows, any
MuJoCo warning raise :class:`~sandfish.stepper.SimulationError`), plus :meth:`run_controls`,
which takes one control row per step and loops in compiled code without returning to Python.
The model must carry the ``sandfish.granular`` plugin (:func:`sandfish.native.granular_model`),
whose force and stiffness the step uses; its actuators are checked as
:class:`~sandfish.stepper.Servos` checks them.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable

import mujoco
import numpy as np

from sandfish.native.loader import library
from sandfish.stepper import DEFAULT_DT, Servos, SimulationError, check_warnings

__all__ = ["NativeImplicitStepper", "SOLVERS", "status_error", "granular_generalized"]

# "tree": O(nv) elimination over the kinematic tree (default); "dense": M and K formed, LU with
# partial pivoting (as the Python reference). Same system, same numbers to round-off.
SOLVERS = {"tree": 0, "dense": 1}

_DP = ctypes.POINTER(ctypes.c_double)
_MESSAGES = {
    1: "constraint rows active: the implicit step has no contacts or limits "
       "(disable contact, drop joint limits)",
    2: "velocity became NaN/Inf",
    3: "implicit solve failed: singular matrix",
    4: "model has no sandfish.granular plugin instance",
    5: "out of memory",
}


def _ptr(a: np.ndarray):
    return a.ctypes.data_as(_DP)


def status_error(status: int, step: int, time: float) -> SimulationError:
    """The SimulationError for a native status code (see plugins/granular/stepper.c)."""
    what = _MESSAGES.get(status, f"native status {status}")
    return SimulationError(f"{what} at step {step} (t = {time:.6g} s)")


def granular_generalized(model: mujoco.MjModel, data: mujoco.MjData, stiffness: bool = True):
    """Native Q (nv,) and K = -dQ/dqvel (nv, nv) (or None), per-segment force and cap torque.

    ``data`` must hold the current kinematics (after ``mj_forward``). World frame, SI (N, N m).
    Returns (q, k, force (N, 3), torque (N, 3)). Raises ValueError without the plugin.
    """
    lib = library()
    n_seg = lib.sandfish_granular_generalized(model._address, data._address, None, None, None,
                                              None)
    if n_seg < 0:
        raise ValueError("model has no sandfish.granular plugin instance")
    q = np.zeros(model.nv)
    k = np.zeros((model.nv, model.nv)) if stiffness else None
    f, t = np.zeros((n_seg, 3)), np.zeros((n_seg, 3))
    lib.sandfish_granular_generalized(model._address, data._address, _ptr(q),
                                      _ptr(k) if stiffness else None, _ptr(f), _ptr(t))
    return q, k, f, t


class NativeImplicitStepper:
    """Semi-implicit Euler step, implicit in the granular force and the servos, in compiled code.

    Args:
      model, data: compiled model with the sandfish.granular plugin, and its data (advanced in
        place).
      dt: timestep, s, in (0, 1e-2] (default :data:`sandfish.stepper.DEFAULT_DT`);
        ``model.opt.timestep`` is not used.
      solver: "tree" (O(nv), default) or "dense" (see :data:`SOLVERS`).
    After a step, ``data.qpos``/``qvel``/``time`` hold the new state and ``qacc`` = dv / dt;
    positions, velocities and forces describe the step's start; sensors, energy, camera poses
    and (tree solver) ``qM`` are not computed: call :meth:`refresh` to read them.

    Raises:
      ValueError: no plugin instance, unsupported actuators, a bad dt or solver.
      NativeUnavailable: the native library cannot be built or loaded.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float = DEFAULT_DT,
                 solver: str = "tree"):
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {tuple(SOLVERS)}, got {solver!r}")
        self.solver = solver
        self._lib = library()
        if self._lib.sandfish_granular_instance(model._address) < 0:
            raise ValueError("model has no sandfish.granular plugin instance: build it with "
                             "sandfish.native.granular_model or add the plugin to its MJCF")
        v = float(dt)
        if not (math.isfinite(v) and 0.0 < v <= 1e-2):
            raise ValueError(f"dt must lie in (0, 1e-2] s, got {dt!r}")
        Servos(model)  # the same actuator checks as the Python step
        self.model, self.data, self.dt = model, data, v
        self.last_forces = np.zeros(model.nv)
        self.steps = 0
        self._failed = ctypes.c_int(0)

    def refresh(self) -> None:
        """Recompute ``data``'s derived quantities from its current state (``mj_forward``)."""
        mujoco.mj_forward(self.model, self.data)

    def run_controls(self, ctrl: np.ndarray | None, n_steps: int | None = None) -> None:
        """Take one step per row of ``ctrl`` (T, nu), in compiled code.

        ``ctrl=None`` keeps ``data.ctrl`` for ``n_steps`` steps. Checks for NaN/Inf, active
        constraints and MuJoCo warnings after the block.
        """
        m, d = self.model, self.data
        if ctrl is None:
            rows, ptr = int(n_steps or 0), None
        else:
            c = np.ascontiguousarray(ctrl, dtype=float)
            if c.ndim != 2 or c.shape[1] != m.nu:
                raise ValueError(f"ctrl must have shape (T, {m.nu}), got {c.shape}")
            if not np.all(np.isfinite(c)):
                raise ValueError("ctrl must be finite")
            rows, ptr = c.shape[0], _ptr(c)
        if rows <= 0:
            return
        status = self._lib.sandfish_implicit_run(m._address, d._address, rows, self.dt, ptr,
                                                 _ptr(self.last_forces), SOLVERS[self.solver],
                                                 ctypes.byref(self._failed))
        done = rows if status == 0 else self._failed.value
        self.steps += done
        if status:
            raise status_error(status, self.steps + 1, d.time)
        check_warnings(d)

    def step(self, ctrl=None) -> None:
        """One step of ``dt`` with ``ctrl`` (nu,) (None keeps ``data.ctrl``)."""
        if ctrl is None:
            self.run_controls(None, 1)
            return
        c = np.asarray(ctrl, dtype=float)
        if c.shape != (self.model.nu,):
            raise ValueError(f"ctrl must have shape ({self.model.nu},), got {c.shape}")
        self.run_controls(c[None, :])

    def run(self, duration: float, control: Callable[[float], np.ndarray] | None = None,
            on_step: Callable[[mujoco.MjData], None] | None = None) -> None:
        """Advance ``duration`` seconds (rounded to whole steps), as ImplicitStepper.run.

        Without ``on_step`` the whole block runs in one native call (``control`` is evaluated
        first at every step's start time ``t0 + k dt``).
        """
        d = float(duration)
        if not (math.isfinite(d) and d >= 0):
            raise ValueError(f"duration must be finite and >= 0 s, got {duration!r}")
        n = int(round(d / self.dt))
        if on_step is None:
            if control is None:
                self.run_controls(None, n)
                return
            t = self.data.time
            rows = np.empty((n, self.model.nu))
            for k in range(n):
                rows[k] = control(t)
                t += self.dt
            self.run_controls(rows)
            return
        for _ in range(n):
            self.step(None if control is None else control(self.data.time))
            on_step(self.data)
        check_warnings(self.data)
