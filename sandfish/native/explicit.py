"""The swimming run of :func:`sandfish.swim.simulate` through MuJoCo's own loop (plain ``mj_step``).

What an exported scene does in MuJoCo's viewer: the plugin's force explicit, the servos as
MuJoCo integrates them (``implicitfast``), stepped in C by ``mujoco.rollout`` one sample
interval at a time. Measures eta etc. exactly as :func:`~sandfish.swim.simulate` does (same
start, gait, samples and metrics), so the timestep / regularisation trade-off of the exported
scenes can be put beside the implicit path's numbers.
"""

from __future__ import annotations

import time as _time

import mujoco
import numpy as np
from mujoco import rollout

from sandfish import swim
from sandfish.granular import DEFAULT_V_EPS
from sandfish.native.scene import granular_model
from sandfish.stepper import SimulationError, check_warnings

__all__ = ["explicit_swim"]


def explicit_swim(body: str = "sandfish", medium="glass-3mm-lp", a_over_lambda: float = 0.22,
                  frequency: float = 2.0, cycles: float = 1.0, transient_cycles: float = 1.0,
                  shape: str | None = None, dt: float = 2e-5,
                  v_eps: float = DEFAULT_V_EPS) -> swim.SwimResult:
    """The run of ``simulate`` (same arguments) with plain ``mj_step`` at ``dt`` s.

    Raises:
      SimulationError: NaN/Inf state or a MuJoCo warning (an unstable timestep).
    """
    med, spec, build_kw, gait, depth = swim._resolve(
        body, medium, a_over_lambda, frequency, 1.0, cycles, transient_cycles, shape,
        None, None, dt, v_eps)
    t_wall = _time.perf_counter()
    model = granular_model(body, med, z_surface=depth, v_eps=v_eps, root="planar",
                           **build_kw)
    model.opt.timestep = dt
    data = mujoco.MjData(model)
    n = gait.n_segments
    hinge_q = np.array([model.jnt_qposadr[model.joint(f"joint_{i}").id] for i in range(n - 1)])
    hinge_v = np.array([model.jnt_dofadr[model.joint(f"joint_{i}").id] for i in range(n - 1)])
    yaw_q = model.jnt_qposadr[model.joint("root_yaw").id]
    actuators = np.array([model.actuator(f"motor_{i}").id for i in range(n - 1)])
    lengths = np.asarray(spec.segment_lengths, dtype=float)
    q0 = gait.angles(0.0)
    data.qpos[hinge_q] = q0
    data.qvel[hinge_v] = gait.rates(0.0)
    data.qpos[yaw_q] = -float(swim._mean_axis_angle(np.zeros(()), q0, lengths))
    lead = float(spec.servo.kv) / float(spec.servo.kp)
    period = 1.0 / gait.frequency
    n_samples = int(round((transient_cycles + cycles) * swim._SAMPLES_PER_CYCLE))
    sample_dt = (transient_cycles + cycles) * period / n_samples
    root_body = model.body("segment_0").id
    head_half = 0.5 * float(spec.segment_lengths[0])
    spec_full = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.zeros(mujoco.mj_stateSize(model, spec_full))
    rec = {k: [] for k in ("t", "com", "yaw", "q", "cmd", "snout")}

    def record():
        mujoco.mj_forward(model, data)
        rec["t"].append(data.time)
        rec["com"].append(data.subtree_com[root_body].copy())
        rec["yaw"].append(data.qpos[yaw_q])
        rec["q"].append(data.qpos[hinge_q].copy())
        rec["cmd"].append(gait.angles(data.time))
        x_axis = data.xmat[root_body].reshape(3, 3)[:, 0]
        rec["snout"].append((data.xpos[root_body] + head_half * x_axis)[:2].copy())

    record()
    steps = 0
    for k in range(1, n_samples + 1):
        m_steps = int(round((k * sample_dt - data.time) / dt))
        t = data.time + dt * np.arange(m_steps)
        ctrl = np.zeros((1, m_steps, model.nu))
        ctrl[0][:, actuators] = gait.angles(t) + lead * gait.rates(t)
        mujoco.mj_getState(model, data, state, spec_full)
        out, _ = rollout.rollout(model, data, state[None], ctrl)
        mujoco.mj_setState(model, data, out[0, -1], spec_full)
        steps += m_steps
        if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
            raise SimulationError(f"state became NaN/Inf by t = {data.time:.6g} s at dt = {dt}")
        record()
    check_warnings(data)
    wall = _time.perf_counter() - t_wall
    params = swim._params(body, med, gait.a_over_lambda, gait.frequency, gait.xi, cycles,
                          transient_cycles, build_kw, spec, depth, dt, v_eps, 0, "mj_step",
                          True)
    return swim._measure(np.array(rec["t"]), np.array(rec["com"]), np.array(rec["yaw"]),
                         np.array(rec["q"]), np.array(rec["cmd"]), np.array(rec["snout"]),
                         spec, gait, transient_cycles, wall, steps, params)
