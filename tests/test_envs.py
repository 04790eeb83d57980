"""Suite-wide checks over every registered task (in the manner of dm_control's suite_test.py).

Every (domain, task) of ``sandfish.envs.ALL_TASKS`` in both action modes: dm_env conformance
(``dm_env.test_utils``), observations finite and in spec, rewards in [0, 1], every model element
named, the same seed giving the same trajectory bit for bit, a randomised initial state.
Episodes are shortened with ``time_limit`` (a few control steps) so that episode ends are hit.
"""

from __future__ import annotations

import functools
import pickle
import unittest

import dm_env
import mujoco
import numpy as np
import pytest
from dm_control.rl import control
from dm_env import test_utils

from sandfish import envs

CASES = [(d, t, m) for d, t in envs.ALL_TASKS for m in envs.ACTION_MODES]
IDS = [f"{d}-{t}-{m}" for d, t, m in CASES]
# Three control steps per episode: 0.06 s for the sandfish, 0.15 s for the robot.
SHORT = {"sandfish": 0.06, "robot": 0.15}


def _load(domain, task, mode, seed=0, **kw):
    kwargs = {"random": seed, "action_mode": mode, "time_limit": SHORT[domain], **kw}
    return envs.load(domain, task, task_kwargs=kwargs)


def _policy(spec, seed):
    rng = np.random.RandomState(seed)
    return lambda: rng.uniform(spec.minimum, spec.maximum)


def _trajectory(domain, task, mode, seed, episodes=2):
    env = _load(domain, task, mode, seed)
    policy = _policy(env.action_spec(), seed)
    out = []
    for _ in range(episodes):
        ts = env.reset()
        out.append(ts)
        while not ts.last():
            ts = env.step(policy())
            out.append(ts)
    return env, out


@functools.cache
def _cached_trajectory(domain, task, mode):
    return _trajectory(domain, task, mode, seed=0)


def test_registry():
    assert set(envs.ALL_TASKS) == {(d, t) for d, ts in envs.TASKS_BY_DOMAIN.items() for t in ts}
    assert len(envs.ALL_TASKS) == sum(len(t) for t in envs.TASKS_BY_DOMAIN.values())
    assert set(envs.BENCHMARKING) <= set(envs.ALL_TASKS)
    assert {d for d, _ in envs.ALL_TASKS} == {"sandfish", "robot"}
    for d in ("sandfish", "robot"):
        assert {"swim", "swim_efficiently"} <= set(envs.TASKS_BY_DOMAIN[d])


@pytest.mark.parametrize("domain", ["sandfish", "robot"])
def test_every_element_named_and_two_cameras(domain):
    env = envs.load(domain, "swim")
    model = env.physics.model.ptr
    kinds = [("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"),
             ("camera", "ncam"), ("light", "nlight"), ("mesh", "nmesh"), ("texture", "ntex"),
             ("material", "nmat"), ("actuator", "nu"), ("sensor", "nsensor"),
             ("numeric", "nnumeric"), ("text", "ntext"), ("tuple", "ntuple")]
    for kind, size in kinds:
        obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
        for i in range(getattr(model, size)):
            assert mujoco.mj_id2name(model, obj, i), f"unnamed {kind} {i}"
    assert model.ncam >= 2
    assert env.physics.n_segments == (50 if domain == "sandfish" else 7)


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_observations_rewards_in_spec(domain, task, mode):
    env, traj = _cached_trajectory(domain, task, mode)
    obs_spec = env.observation_spec()
    action_spec = env.action_spec()
    assert np.all(np.isfinite(action_spec.minimum)) and np.all(np.isfinite(action_spec.maximum))
    assert np.all(action_spec.minimum < action_spec.maximum)
    assert any(ts.last() for ts in traj)
    for ts in traj:
        assert set(ts.observation) == set(obs_spec)
        for name, spec in obs_spec.items():
            arr = ts.observation[name]
            spec.validate(arr)
            assert np.all(np.isfinite(arr)), name
        if ts.first():
            assert ts.reward is None and ts.discount is None
        else:
            assert isinstance(ts.reward, float) and 0.0 <= ts.reward <= 1.0
            assert ts.discount == 1.0
    # the observations move (nothing constant over a random-action trajectory)
    for name in obs_spec:
        stacked = np.array([ts.observation[name] for ts in traj])
        assert not np.any(np.all(stacked == stacked[0], axis=0)), name


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_same_seed_same_trajectory_bit_for_bit(domain, task, mode):
    _, first = _cached_trajectory(domain, task, mode)
    _, second = _trajectory(domain, task, mode, seed=0)
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert a.step_type == b.step_type and a.reward == b.reward
        for key in a.observation:
            np.testing.assert_array_equal(a.observation[key], b.observation[key], err_msg=key)


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_initial_state_is_randomised(domain, task, mode):
    env = _load(domain, task, mode, seed=42)
    a, b = env.reset().observation, env.reset().observation
    assert not all(np.array_equal(a[k], b[k]) for k in a)
    other = _load(domain, task, mode, seed=43).reset().observation
    assert not np.array_equal(a["joint_angles"], other["joint_angles"])


def _conformance_case(domain, task, mode):
    class Case(test_utils.EnvironmentTestMixin, unittest.TestCase):
        def make_object_under_test(self):
            return _load(domain, task, mode)

        def make_action_sequence(self):  # random actions across two episode ends
            policy = _policy(self.environment.action_spec(), 1)
            for _ in range(7):
                yield policy()

    return Case


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_dm_env_conformance(domain, task, mode):
    suite = unittest.defaultTestLoader.loadTestsFromTestCase(_conformance_case(domain, task, mode))
    result = unittest.TextTestRunner(verbosity=0, stream=open("/dev/null", "w")).run(suite)
    problems = [f"{t}: {e}" for t, e in result.failures + result.errors]
    assert result.testsRun >= 4 and not problems, problems


@pytest.mark.parametrize("domain", ["sandfish", "robot"])
def test_flat_observation_and_fresh_arrays(domain):
    env = envs.load(domain, "swim", task_kwargs={"time_limit": SHORT[domain]},
                    environment_kwargs={"flat_observation": True})
    assert set(env.observation_spec()) == {control.FLAT_OBSERVATION_KEY}
    env = _load(domain, "swim", "gait", action_scale="physical")
    first = env.reset()
    second = env.step(env.task.initial_gait)
    assert second.step_type == dm_env.StepType.MID
    for name, arr in first.observation.items():
        assert not np.may_share_memory(arr, second.observation[name]), name


@pytest.mark.parametrize("domain", ["sandfish", "robot"])
def test_render_headless_top_and_tracking(domain):
    env = _load(domain, "swim", "gait", action_scale="physical")
    env.reset()
    env.step(env.task.initial_gait)
    for camera in ("top", "track"):
        frame = env.physics.render(height=48, width=64, camera_id=camera)
        assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
        assert frame.std() > 1.0, camera  # not a blank image


def test_copy_and_pickle_keep_controller_state():
    env = _load("robot", "swim", "gait", seed=3, action_scale="physical")
    env.reset()
    env.step([0.7, 1.2, 0.8])
    physics = env.physics
    for clone in (physics.copy(), pickle.loads(pickle.dumps(physics))):
        np.testing.assert_array_equal(clone.gait_parameters(), [0.7, 1.2, 0.8])
        assert clone.wave_phase() == physics.wave_phase()
        clone.step(50)
        reference = physics.copy()
        reference.step(50)
        np.testing.assert_array_equal(clone.data.qpos, reference.data.qpos)
        np.testing.assert_array_equal(clone.data.qvel, reference.data.qvel)


def test_gait_beyond_the_joints_is_reported_by_the_one_check():
    # The robot's gait action accepts beta_0 up to pi/2 and xi up to 1.6: 144 deg of joint
    # angle, clipped by the servos' 90 deg ctrlrange. sandfish.scenario.gait_limits_exceeded
    # says so, as it does for simulate and sandfish swim.
    env = envs.load("robot", "swim", task_kwargs={"random": 0, "action_scale": "physical"})
    env.reset()
    env.step([1.57, 1.6, 1.0])
    exceeded = env.physics.gait_limits_exceeded()
    assert exceeded[0].startswith("joint range: needs 143.9 deg")
    assert exceeded[1].startswith("joint speed:")
    env.step(env.task.initial_gait)  # the paper's robot gait: A/lambda 0.2 at 0.5 Hz
    assert env.physics.gait_limits_exceeded() == ()
