"""dm_control suite conventions over every registered task (the checks of dm_control's
``suite/suite_test.py``), and exact replay from a saved physics state.

For every (domain, task) of ``sandfish.envs.ALL_TASKS``, both action modes and both action
scales: the action spec's bounds ([-1, 1] for the benchmarking tasks' default
``action_scale="normalized"``; the gait's bounds or the servos' ``ctrlrange`` for "physical"),
the normalized map onto those bounds, the same seed giving the same observations and rewards
bit for bit, observations float64 and finite, rewards in [0, 1], every model element named.

Replay (what MPC / CEM planners need): the controller's state (wave phase, gait parameters) and
the step record live in ``data.userdata`` (sandfish/envs/physics.py), so saving the state
mid-episode, running k control steps with a fixed action sequence, restoring and rerunning must
give the same rewards and observations bit for bit.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from sandfish import envs

MODES = envs.ACTION_MODES
CASES = [(d, t, m) for d, t in envs.ALL_TASKS for m in MODES]
IDS = [f"{d}-{t}-{m}" for d, t, m in CASES]
# Four control steps per episode: 0.08 s for the sandfish, 0.2 s for the robot.
SHORT = {"sandfish": 0.08, "robot": 0.2}
KINDS = [("body", "nbody"), ("joint", "njnt"), ("geom", "ngeom"), ("site", "nsite"),
         ("camera", "ncam"), ("light", "nlight"), ("mesh", "nmesh"), ("texture", "ntex"),
         ("material", "nmat"), ("actuator", "nu"), ("sensor", "nsensor"),
         ("numeric", "nnumeric"), ("text", "ntext"), ("tuple", "ntuple"),
         ("tendon", "ntendon"), ("equality", "neq"), ("plugin", "nplugin")]


def _load(domain, task, mode, seed=0, **kw):
    kwargs = {"random": seed, "action_mode": mode, "time_limit": SHORT[domain], **kw}
    return envs.load(domain, task, task_kwargs=kwargs)


def _episode(env, seed):
    """(observations, rewards) of one episode under uniform random actions in the spec."""
    spec = env.action_spec()
    rng = np.random.RandomState(seed)
    ts = env.reset()
    observations, rewards = [ts.observation], []
    while not ts.last():
        ts = env.step(rng.uniform(spec.minimum, spec.maximum))
        observations.append(ts.observation)
        rewards.append(ts.reward)
    return observations, rewards


def test_every_registered_task_is_benchmarking():
    # every task the suite registers follows the suite's conventions (tagged "benchmarking")
    assert set(envs.BENCHMARKING) == set(envs.ALL_TASKS)
    assert len(envs.ALL_TASKS) == 4


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_action_spec_bounds(domain, task, mode):
    env = _load(domain, task, mode)
    spec = env.action_spec()
    n = 3 if mode == "gait" else env.physics.n_segments - 1
    assert spec.shape == (n,) and spec.dtype == np.float64
    np.testing.assert_array_equal(spec.minimum, -np.ones(n))
    np.testing.assert_array_equal(spec.maximum, np.ones(n))
    assert len(spec.name.split("\t")) == n  # every element named
    physical = _load(domain, task, mode, action_scale="physical").action_spec()
    if mode == "gait":
        gait = env.physics.GAIT
        np.testing.assert_array_equal(physical.minimum, gait.low)
        np.testing.assert_array_equal(physical.maximum, gait.high)
        assert physical.name.split("\t") == list(gait.names)
    else:
        lo, hi = env.physics.model.actuator_ctrlrange.T
        np.testing.assert_array_equal(physical.minimum, lo)
        np.testing.assert_array_equal(physical.maximum, hi)
        assert physical.name == spec.name
    # the map: -1 and +1 give the bounds exactly, 0 the middle, linear in between
    scale = env.task.physical_scale(env.physics)
    np.testing.assert_array_equal(scale.to_physical(-np.ones(n)), physical.minimum)
    np.testing.assert_array_equal(scale.to_physical(np.ones(n)), physical.maximum)
    np.testing.assert_allclose(scale.to_physical(np.zeros(n)),
                               0.5 * (physical.minimum + physical.maximum), rtol=1e-15)
    a = np.random.RandomState(5).uniform(-1.0, 1.0, n)
    x = scale.to_physical(a)
    np.testing.assert_allclose(x, physical.minimum + 0.5 * (a + 1.0)
                               * (physical.maximum - physical.minimum), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(scale.to_normalized(x), a, rtol=0, atol=1e-14)


@pytest.mark.parametrize("mode", MODES)
def test_normalized_and_physical_actions_drive_the_same_run(mode):
    normalized = _load("robot", "swim", mode, seed=2)
    physical = _load("robot", "swim", mode, seed=2, action_scale="physical")
    scale = normalized.task.physical_scale(normalized.physics)
    normalized.reset(), physical.reset()
    rng = np.random.RandomState(2)
    for _ in range(3):
        a = rng.uniform(-1.0, 1.0, normalized.action_spec().shape)
        ts_n, ts_p = normalized.step(a), physical.step(scale.to_physical(a))
        assert ts_n.reward == ts_p.reward
        for key in ts_n.observation:
            np.testing.assert_array_equal(ts_n.observation[key], ts_p.observation[key])


@pytest.mark.parametrize("mode", MODES)
def test_actions_outside_the_spec_raise_value_error(mode):
    env = _load("robot", "swim", mode)
    env.reset()
    n = env.action_spec().shape[0]
    name = "beta_0" if mode == "gait" else "motor_0"
    with pytest.raises(ValueError, match=rf"normalized action 0 \({name}\) must lie in "
                                         r"\[-1, 1\], got 1.5"):
        env.step(np.where(np.arange(n) == 0, 1.5, 0.0))
    with pytest.raises(ValueError, match="got nan"):
        env.step(np.full(n, np.nan))
    with pytest.raises(ValueError, match=f"action must have shape \\({n},\\)"):
        env.step(np.zeros(n + 1))


@pytest.mark.parametrize(("domain", "task", "mode"), CASES, ids=IDS)
def test_same_seed_same_bits_float64_finite_reward_in_unit_interval(domain, task, mode):
    env = _load(domain, task, mode, seed=7)
    first = _episode(env, seed=7)
    second = _episode(_load(domain, task, mode, seed=7), seed=7)
    assert len(first[0]) == len(second[0]) == 5 and first[1] == second[1]
    spec = env.observation_spec()
    for a, b in zip(first[0], second[0], strict=True):
        assert list(a) == list(spec)
        for key in a:
            assert a[key].dtype == np.float64 and spec[key].dtype == np.float64, key
            assert np.all(np.isfinite(a[key])), key
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    for reward in first[1]:
        assert isinstance(reward, float) and 0.0 <= reward <= 1.0
    # another seed, another run (the seed reaches the starting state)
    other = _episode(_load(domain, task, mode, seed=8), seed=7)
    assert not np.array_equal(other[0][0]["joint_angles"], first[0][0]["joint_angles"])


@pytest.mark.parametrize("domain", ["sandfish", "robot"])
def test_every_model_element_named(domain):
    model = envs.load(domain, "swim").physics.model.ptr
    for kind, size in KINDS:
        obj = getattr(mujoco.mjtObj, f"mjOBJ_{kind.upper()}")
        names = [mujoco.mj_id2name(model, obj, i) for i in range(getattr(model, size))]
        assert all(names), f"unnamed {kind}: {names}"
        assert len(set(names)) == len(names), f"duplicate {kind} names"


# --- replay ---------------------------------------------------------------------------------
REPLAY = [(d, t, m, s) for d, t, m in CASES for s in envs.STEPPERS if s != "auto"
          if (d, t) in (("robot", "swim_efficiently"), ("sandfish", "swim")) or s == "native"]


def _run(env, actions):
    out = []
    for a in actions:
        ts = env.step(a)
        out.append((ts.reward, {k: v.copy() for k, v in ts.observation.items()}))
    return out


def _assert_same(first, second):
    for (r1, o1), (r2, o2) in zip(first, second, strict=True):
        assert r1 == r2
        for key in o1:
            np.testing.assert_array_equal(o1[key], o2[key], err_msg=key)


def _mid_episode(domain, task, mode, stepper, seed=4, warmup=3, k=4):
    """An env after ``warmup`` random steps, and a fixed sequence of ``k`` random actions."""
    env = _load(domain, task, mode, seed=seed, time_limit=100.0, stepper=stepper)
    spec = env.action_spec()
    rng = np.random.RandomState(seed)
    env.reset()
    for _ in range(warmup):
        env.step(rng.uniform(spec.minimum, spec.maximum))
    return env, [rng.uniform(spec.minimum, spec.maximum) for _ in range(k)]


@pytest.mark.parametrize(("domain", "task", "mode", "stepper"), REPLAY,
                         ids=[f"{d}-{t}-{m}-{s}" for d, t, m, s in REPLAY])
def test_replay_from_saved_state_is_bit_exact(domain, task, mode, stepper):
    env, actions = _mid_episode(domain, task, mode, stepper)
    physics = env.physics
    if stepper == "native" and physics.stepper_kind != "native":
        pytest.skip("native granular plugin not built")
    observation = env.task.get_observation(physics)
    saved = physics.get_state()
    raw = np.empty(mujoco.mj_stateSize(physics.model.ptr, mujoco.mjtState.mjSTATE_INTEGRATION))
    mujoco.mj_getState(physics.model.ptr, physics.data.ptr, raw,
                       mujoco.mjtState.mjSTATE_INTEGRATION)
    np.testing.assert_array_equal(saved, raw)  # get_state() is the full integration state
    reference = _run(env, actions)
    # physics.set_state
    physics.set_state(saved)
    restored = env.task.get_observation(physics)
    for key in observation:
        np.testing.assert_array_equal(restored[key], observation[key], err_msg=key)
    _assert_same(reference, _run(env, actions))
    # mj_setState of mjSTATE_INTEGRATION on the raw data, then mj_forward
    mujoco.mj_setState(physics.model.ptr, physics.data.ptr, raw,
                       mujoco.mjtState.mjSTATE_INTEGRATION)
    mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
    _assert_same(reference, _run(env, actions))
    # and into a copy of the physics (a planner's scratch copy)
    clone = physics.copy()
    clone.set_state(saved)
    clone.step(5)
    physics.set_state(saved)
    physics.step(5)
    np.testing.assert_array_equal(clone.get_state(), physics.get_state())


def test_fullphysics_state_alone_loses_the_controller():
    # mjSTATE_FULLPHYSICS has no userdata: the wave phase and gait parameters stay at their
    # later values, and the replay differs (the reason get_state() saves mjSTATE_INTEGRATION)
    env, actions = _mid_episode("robot", "swim", "gait", "python")
    physics = env.physics
    sig = mujoco.mjtState.mjSTATE_FULLPHYSICS
    saved = physics.get_state(sig)
    phase = physics.wave_phase()
    reference = _run(env, actions)
    physics.set_state(saved, sig)
    assert physics.wave_phase() != phase
    replayed = env.step(actions[0]).observation
    assert not np.array_equal(replayed["wave_phase"], reference[0][1]["wave_phase"])
    assert not np.array_equal(replayed["joint_angles"], reference[0][1]["joint_angles"])


def test_set_state_rejects_a_wrong_size():
    physics = envs.load("robot", "swim").physics
    state = physics.get_state()
    with pytest.raises(ValueError, match=f"physics_state must have shape \\({state.size},\\)"):
        physics.set_state(state[:-1])
