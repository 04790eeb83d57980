"""The environments' physics: force per substep, the match with simulate(), phase continuity,
argument checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sandfish import envs
from sandfish.envs.factory import resolve_medium
from sandfish.envs.tasks import GRAVITY
from sandfish.swim import simulate


def _env(domain="robot", task="swim", **kw):
    # physical actions (the gait parameters themselves) throughout this file
    kwargs = {"random": 0, "initial_phase": 0.0, "action_scale": "physical", **kw}
    return envs.load(domain, task, task_kwargs=kwargs)


class _Recorder:
    """Wraps GranularForce.generalized: records the state each call sees; ``hold`` returns the
    first result of every control step for all its substeps (the wrong, held force)."""

    def __init__(self, granular, hold=False):
        self.inner = granular.generalized
        self.hold = hold
        self.calls = []
        self.cached = None
        granular.generalized = self

    def new_control_step(self):
        self.cached = None

    def __call__(self, data, stiffness=True):
        self.calls.append((data.time, data.qvel.copy()))
        if self.hold and self.cached is not None:
            return self.cached
        q, k = self.inner(data, stiffness)
        result = (q.copy(), None if k is None else k.copy())
        if self.hold:
            self.cached = result
        return result


def _run(env, recorder, actions):
    env.reset()
    for a in actions:
        recorder.new_control_step()
        env.step(a)
    return env.physics.com_position(), env.physics.joint_angles()


def test_granular_force_acts_at_every_substep():
    # the Python step, instrumented; the native step is checked against it below
    env = _env(stepper="python")
    env.reset()
    physics = env.physics
    rec = _Recorder(physics.granular)
    n_sub = int(round(env.control_timestep() / physics.timestep()))
    assert n_sub == 500
    t0 = physics.data.time
    env.step(env.task.initial_gait)
    env.step(env.task.initial_gait)
    times = np.array([t for t, _ in rec.calls])
    # one evaluation per substep, each at that substep's own time and state
    assert times.size == 2 * n_sub
    np.testing.assert_allclose(times, t0 + physics.timestep() * np.arange(2 * n_sub), atol=1e-12)
    speeds = np.array([v for _, v in rec.calls])
    assert np.all(np.any(np.diff(speeds, axis=0) != 0.0, axis=1))


def test_holding_the_force_over_substeps_gives_another_motion():
    gait = [0.9, 1.0, 0.5]
    ref = _env(stepper="python")
    rec = _Recorder(ref.physics.granular)
    com, _ = _run(ref, rec, [gait] * 4)
    held = _env(stepper="python")
    hrec = _Recorder(held.physics.granular, hold=True)
    com_h, _ = _run(held, hrec, [gait] * 4)
    # a force held for the 500 substeps of each control step moves the body elsewhere (measured:
    # 6.9 mm off after 0.2 s and 4.4 cm of travel), so the per-substep test above matters
    travel = np.linalg.norm(com[:2])
    assert travel > 0.02
    assert np.linalg.norm(com_h[:2] - com[:2]) > 0.05 * travel


@pytest.mark.parametrize("domain", ["robot", "sandfish"])
def test_native_step_matches_the_instrumented_python_step(domain):
    """The native path (engine plugin, force in every substep's mj_forward) follows the Python
    path whose per-substep force is checked above, to round-off."""
    out = {}
    for kind in ("native", "python"):
        env = _env(domain, stepper=kind)
        assert env.physics.stepper_kind == kind
        env.reset()
        for _ in range(3):
            env.step(env.task.initial_gait)
        out[kind] = (env.physics.data.qpos.copy(), env.physics.data.qvel.copy())
    np.testing.assert_allclose(out["native"][0], out["python"][0], rtol=0, atol=1e-9)
    np.testing.assert_allclose(out["native"][1], out["python"][1], rtol=1e-7, atol=1e-7)


def test_matches_simulate_under_the_animal_gait_within_2_percent():
    """A/lambda = 0.22, xi = 1, f = 2 Hz: the env's mean forward speed over cycles 2-3 of a
    1.5 s episode against simulate() (1 transient cycle, 2 measured)."""
    f = 2.0
    env = _env("sandfish", initial_gait=(0.22, 1.0, f), time_limit=1.5)
    ts = env.reset()
    physics = env.physics
    times, coms = [physics.data.time], [physics.com_position()]
    while not ts.last():
        ts = env.step([0.22, 1.0, f])
        times.append(physics.data.time)
        coms.append(physics.com_position())
    times, coms = np.array(times), np.array(coms)
    start = int(np.argmin(np.abs(times - 1.0 / f)))
    v_env = (coms[-1, 0] - coms[start, 0]) / (times[-1] - times[start])
    result = simulate("sandfish", "glass-3mm-lp", a_over_lambda=0.22, frequency=f, xi=1.0)
    assert abs(v_env / result.v_x - 1.0) < 0.02, (v_env, result.v_x)
    # and the same trajectory: the env starts and drives the body as simulate() does
    np.testing.assert_allclose(coms[-1], result.com[-1], atol=1e-9)
    assert times[-1] == pytest.approx(result.time[-1], abs=1e-9)


def test_phase_is_continuous_when_the_gait_changes():
    env = _env("robot")
    env.reset()
    physics = env.physics
    dt_c = env.control_timestep()
    env.step([0.9, 1.0, 0.5])
    phase = physics.wave_phase()
    assert phase == pytest.approx(2 * math.pi * 0.5 * dt_c, abs=1e-9)
    env.step([0.9, 1.0, 0.9])  # frequency changes: the phase carries on at the new rate
    expected = math.fmod(phase + 2 * math.pi * 0.9 * dt_c, 2 * math.pi)
    assert physics.wave_phase() == pytest.approx(expected, abs=1e-9)
    # the joint targets follow the controller: measured angles track eq. 4.2 at the phase
    target = physics.GAIT.angles(physics.wave_phase(), physics.gait_parameters(),
                                 physics.n_segments)
    assert np.max(np.abs(physics.joint_angles() - target)) < 0.1


def test_joints_mode_holds_targets():
    env = _env("robot", action_mode="joints")
    env.reset()
    target = np.linspace(-0.3, 0.3, 6)
    for _ in range(4):
        env.step(target)
    assert not env.physics.gait_active()
    np.testing.assert_allclose(env.physics.joint_angles(), target, atol=0.03)


def test_physics_quantities():
    env = _env("sandfish", "swim_efficiently", time_limit=0.1)
    ts = env.reset()
    physics = env.physics
    assert abs(physics.mean_heading()) < 1e-12  # starts with the mean axis along +x
    head = physics.head_heading()
    assert abs(head) > 0.3  # the head of a one-period wave points off the mean axis
    while not ts.last():
        ts = env.step([0.22, 1.0, 2.0])
    v = physics.step_velocity()
    assert v[0] > 0.02
    assert ts.reward == pytest.approx(min(v[0] / env.task.target_speed, 1.0)
                                      / (1.0 + physics.step_power() / env.task.reference_power))
    forces = physics.segment_forces()
    assert forces.force.shape == (50, 3) and np.all(np.isfinite(forces.force))
    assert physics.step_power() > 0.0
    np.testing.assert_allclose(physics.com_velocity()[2], 0.0, atol=1e-12)
    swim = _env("sandfish", time_limit=0.1)  # swim does not record power
    with pytest.raises(RuntimeError, match="record_power"):
        swim.physics.step_power()


def test_swim_efficiently_reward_formula():
    env = _env("robot", "swim_efficiently", time_limit=0.1)
    env.reset()
    ts = env.step(env.task.initial_gait)
    physics, task = env.physics, env.task
    speed = min(max(physics.step_velocity()[0] / task.target_speed, 0.0), 1.0)
    p_ref = task.cot_ref * physics.body_mass() * GRAVITY * task.target_speed
    assert ts.reward == pytest.approx(speed / (1.0 + physics.step_power() / p_ref), rel=1e-12)
    assert ts.observation["power"][0] == physics.step_power()


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"action_mode": "torque"}, "action_mode must be one of gait, joints"),
    ({"action_scale": "raw"}, "action_scale must be one of normalized, physical"),
    ({"packing": "XP"}, "packing must be one of LP, CP"),
    ({"medium": "plastic-6mm", "packing": "CP"}, "is not a preset"),
    ({"depth": -0.1}, "depth must lie in"),
    ({"n_segments": 1}, "n_segments must be an integer in"),
    ({"shape": "round"}, "shape must be None or 'box' for the robot"),
    ({"time_limit": 0.0}, "time_limit must lie in"),
    ({"target_speed": -1.0}, "target_speed must lie in"),
    ({"initial_gait": (0.9, 1.0, 5.0)}, "frequency must lie in [0.1, 1] Hz, got 5.0"),
    ({"initial_phase": 7.0}, "initial_phase must lie in"),
    ({"colour": "red"}, "'colour' is not a robot/swim argument"),
    ({"cot_ref": 2.0}, "'cot_ref' is not a robot/swim argument"),
    ({"stepper": "gpu"}, "stepper must be one of auto, native, python"),
])
def test_bad_arguments_raise_value_error(kwargs, message):
    with pytest.raises(ValueError, match=_escape(message)):
        envs.load("robot", "swim", task_kwargs=kwargs)


def _escape(text):
    import re
    return re.escape(text)


def test_bad_names_and_actions_raise_value_error():
    with pytest.raises(ValueError, match="domain_name must be one of sandfish, robot"):
        envs.load("fish", "swim")
    with pytest.raises(ValueError, match="task_name must be one of swim, swim_efficiently"):
        envs.load("sandfish", "run")
    env = _env("sandfish", time_limit=0.04)
    env.reset()
    with pytest.raises(ValueError, match=_escape("a_over_lambda must lie in [0, 0.6], got 0.7")):
        env.step([0.7, 1.0, 2.0])
    with pytest.raises(ValueError, match="shape \\(3,\\)"):
        env.step([0.2, 1.0])
    joints = _env("sandfish", action_mode="joints", time_limit=0.04)
    joints.reset()
    with pytest.raises(ValueError, match="joint target 3 \\(motor_3\\) must lie in"):
        joints.step(np.where(np.arange(49) == 3, 2.0, 0.0))


def test_medium_packing_selects_the_preset():
    assert resolve_medium("glass-3mm", "LP").name == "glass-3mm-lp"
    assert resolve_medium("glass-3mm", "CP").name == "glass-3mm-cp"
    assert resolve_medium("plastic-6mm", "LP").name == "plastic-6mm"
    env = envs.load("sandfish", "swim", task_kwargs={"packing": "CP", "depth": 0.05,
                                                     "n_segments": 20, "shape": "uniform"})
    assert env.physics.medium.name == "glass-3mm-cp" and env.physics.depth == 0.05
    assert env.physics.n_segments == 20 and env.physics.spec.shape == "uniform"
    assert env.action_spec().shape == (3,)


def test_control_timestep_is_an_environment_argument():
    env = envs.load("robot", "swim", task_kwargs={"action_scale": "physical"},
                    environment_kwargs={"control_timestep": 0.01})
    assert env.control_timestep() == pytest.approx(0.01)
    env.reset()
    start = env.physics.data.time
    env.step(env.task.initial_gait)
    assert env.physics.data.time - start == pytest.approx(0.01, abs=1e-12)  # 100 substeps
    with pytest.raises(ValueError, match="control_timestep must lie in"):
        envs.load("robot", "swim", environment_kwargs={"control_timestep": 1e-5})
    with pytest.raises(ValueError, match="set control_timestep"):
        envs.load("robot", "swim", environment_kwargs={"n_sub_steps": 10})
