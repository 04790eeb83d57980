"""The Gymnasium entry point (sandfish/envs/gym.py): registered ids, Gymnasium's own checker,
spaces from the dm_env specs, seeding, the match with the dm-control environment, rendering."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sandfish.envs.gym as sandfish_gym
from sandfish import envs

IDS = list(sandfish_gym.ENV_IDS)
# Five control steps per episode: 0.1 s for the sandfish, 0.25 s for the robot.
SHORT = {"sandfish": 0.1, "robot": 0.25}
# check_env's only warnings: the observation Box is unbounded (joint angles and velocities have
# no bound; Gymnasium's own MuJoCo environments warn the same)
INFINITE_BOX = ("minimum value is -infinity", "maximum value is infinity")


def _make(env_id, **kw):
    domain = sandfish_gym.ENV_IDS[env_id][0]
    return gymnasium.make(env_id, time_limit=SHORT[domain], **kw)


def test_ids_registered_on_import_and_by_module_prefix():
    assert set(IDS) <= set(gymnasium.registry)
    assert IDS == ["sandfish/Swim-v0", "sandfish/SwimEfficiently-v0", "sandfish/RobotSwim-v0",
                   "sandfish/RobotSwimEfficiently-v0"]
    assert set(sandfish_gym.ENV_IDS.values()) == set(envs.ALL_TASKS)
    env = gymnasium.make("sandfish.envs.gym:sandfish/RobotSwim-v0")
    assert env.unwrapped.dm_env.physics.n_segments == 7
    sandfish_gym.register()  # a second registration does nothing


@pytest.mark.parametrize("env_id", IDS)
@pytest.mark.parametrize("mode", envs.ACTION_MODES)
def test_check_env_passes(env_id, mode):
    env = _make(env_id, render_mode="rgb_array", action_mode=mode)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    others = [str(w.message) for w in caught
              if not any(text in str(w.message) for text in INFINITE_BOX)]
    assert not others, others


@pytest.mark.parametrize("env_id", IDS)
def test_spaces_from_the_dm_env_specs(env_id):
    env = _make(env_id).unwrapped
    dm = env.dm_env
    action = dm.action_spec()
    assert env.action_space.dtype == np.float64 and env.observation_space.dtype == np.float64
    np.testing.assert_array_equal(env.action_space.low, action.minimum)
    np.testing.assert_array_equal(env.action_space.high, action.maximum)
    np.testing.assert_array_equal(env.action_space.low, -1.0)
    n = dm.physics.n_segments - 1
    size = 2 * n + 9 + (1 if "Efficiently" in env_id else 0)
    assert env.observation_space.shape == (size,)
    assert env.observation_slices["joint_angles"] == slice(0, n)
    assert env.observation_slices["gait"] == slice(2 * n + 6, 2 * n + 9)
    assert env.metadata["render_fps"] == round(1.0 / dm.control_timestep())
    physical = _make(env_id, action_scale="physical").unwrapped
    np.testing.assert_array_equal(physical.action_space.high, dm.physics.GAIT.high)


@pytest.mark.parametrize("env_id", ["sandfish/SwimEfficiently-v0", "sandfish/RobotSwim-v0"])
def test_same_as_the_dm_control_environment_bit_for_bit(env_id):
    domain, task = sandfish_gym.ENV_IDS[env_id]
    env = _make(env_id)
    dm = envs.load(domain, task, task_kwargs={"random": 11, "time_limit": SHORT[domain]})
    obs, info = env.reset(seed=11)
    ts = dm.reset()
    flat = env.unwrapped.flatten_observation
    np.testing.assert_array_equal(obs, flat(ts.observation))
    assert info == {"time": 0.0}
    rng = np.random.RandomState(11)
    steps = 0
    while not ts.last():
        a = rng.uniform(-1.0, 1.0, 3)
        obs, reward, terminated, truncated, info = env.step(a)
        ts = dm.step(a)
        steps += 1
        np.testing.assert_array_equal(obs, flat(ts.observation))
        assert reward == ts.reward and not terminated and truncated == ts.last()
        assert info["time"] == dm.physics.data.time
    assert steps == 5 and truncated
    with pytest.raises(RuntimeError, match="call reset"):
        env.unwrapped.step(np.zeros(3))


def test_reset_seed_is_deterministic_and_seeds_differ():
    env = _make("sandfish/Swim-v0")
    first, _ = env.reset(seed=3)
    env.step(env.action_space.sample())
    again, _ = env.reset(seed=3)
    np.testing.assert_array_equal(first, again)
    other, _ = env.reset(seed=4)
    assert not np.array_equal(first, other)
    unseeded, _ = env.reset()  # carries on from the seeded stream
    assert not np.array_equal(unseeded, first)
    with pytest.raises(ValueError, match=r"seed must be an integer in \[0, 2\*\*32\)"):
        env.reset(seed=2**40)


def test_render_rgb_array_and_bad_arguments():
    env = _make("sandfish/RobotSwim-v0", render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 1.0
    assert _make("sandfish/RobotSwim-v0").unwrapped.render() is None
    with pytest.raises(ValueError, match="render_mode must be None or one of rgb_array"):
        sandfish_gym.SwimEnv(render_mode="depth_array")
    with pytest.raises(ValueError, match=r"width must be an integer in \[1, 4096\]"):
        _make("sandfish/Swim-v0", width=0)
    with pytest.raises(ValueError, match="camera must be one of track, top"):
        _make("sandfish/Swim-v0", camera="side")
    with pytest.raises(ValueError, match="action_mode must be one of gait, joints"):
        _make("sandfish/Swim-v0", action_mode="torque")
    env = _make("sandfish/Swim-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"must lie in \[-1, 1\]"):
        env.step(np.array([2.0, 0.0, 0.0]))
