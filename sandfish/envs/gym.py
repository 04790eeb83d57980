"""Gymnasium environments of the sandfish suite: :class:`SwimEnv` and its registered ids.

Importing this module registers four ids with Gymnasium (Gymnasium 1.x discovers third-party
environments only by import: it has no plugin entry point, so ``gymnasium.make`` needs either
``import sandfish.envs.gym`` first or the ``"module:id"`` form, which imports the module)::

    import gymnasium
    import sandfish.envs.gym  # noqa: F401  (registers the ids)
    env = gymnasium.make("sandfish/Swim-v0", render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())

=================================  ========  ===================  =======================
id                                 domain    task                 control step, episode
=================================  ========  ===================  =======================
``sandfish/Swim-v0``               sandfish  swim                 0.02 s, 3 s (150 steps)
``sandfish/SwimEfficiently-v0``    sandfish  swim_efficiently     0.02 s, 3 s (150 steps)
``sandfish/RobotSwim-v0``          robot     swim                 0.05 s, 8 s (160 steps)
``sandfish/RobotSwimEfficiently-v0``  robot  swim_efficiently     0.05 s, 8 s (160 steps)
=================================  ========  ===================  =======================

Each wraps the dm-control environment ``sandfish.envs.load(domain, task, task_kwargs)``: the
same physics, rewards and observations, bit for bit under the same seed.
"""

from __future__ import annotations

import gymnasium
import numpy as np
from gymnasium import spaces

from sandfish import envs

__all__ = ["ENV_IDS", "SwimEnv", "register"]

# id -> (domain_name, task_name) of sandfish.envs.load
ENV_IDS = {
    "sandfish/Swim-v0": ("sandfish", "swim"),
    "sandfish/SwimEfficiently-v0": ("sandfish", "swim_efficiently"),
    "sandfish/RobotSwim-v0": ("robot", "swim"),
    "sandfish/RobotSwimEfficiently-v0": ("robot", "swim_efficiently"),
}
_SEED_LIMIT = 2**32  # numpy.random.RandomState seeds the dm-control task


class SwimEnv(gymnasium.Env):
    """Swim through a granular bed along world +x (Maladen et al. 2011, section 4).

    A segmented body (the 50-segment tapered numerical sandfish of section 4.1 in 3 mm glass
    beads, or the 7-segment servo robot of section 4.2 in 6 mm plastic particles) lies buried
    in a bed whose resistive forces (granular resistive force theory, section 3) act on every
    segment at every 1e-4 s physics substep. The agent drives it once per control step: the
    three parameters of a travelling-wave controller (gait mode) or every servo target
    (joints mode).

    ## Action space

    ``Box(-1, 1, (3,), float64)`` in gait mode (default), ``Box(-1, 1, (N-1,), float64)`` in
    joints mode; each element maps linearly onto its physical range (-1 the lower bound, +1 the
    upper; :class:`sandfish.envs.tasks.ActionScale`). With ``action_scale="physical"`` the
    Box bounds are the physical ranges themselves. An action outside the Box raises ValueError.

    ======  =============================  ========  ==========================================
    index   gait mode (sandfish; robot)    unit      physical range
    ======  =============================  ========  ==========================================
    0       A/lambda (eq. 4.1); beta_0      1; rad    [0, 0.6]; [0, pi/2]
            (eq. 4.2)
    1       xi, spatial periods on the body  1       [0.3, 1.6] (section 6)
    2       frequency f                     Hz        [0.5, 4]; [0.1, 1]
    ======  =============================  ========  ==========================================

    Joints mode: element i is the servo target of ``motor_i`` (hinge ``joint_i``), rad in
    [-pi/2, pi/2] (the servos' ``ctrlrange``), held over the control step.

    ## Observation space

    ``Box(-inf, inf, (D,), float64)``: the dm-control observations flattened in this order
    (``n`` = N-1 joints: 49 sandfish, 6 robot; :attr:`observation_slices` gives each key's
    slice). World frame, z up, SI units.

    ===================  ===============  ======  =============================================
    key                  elements         unit    meaning
    ===================  ===============  ======  =============================================
    ``joint_angles``     [0, n)           rad     hinge angles, head first
    ``joint_velocities`` [n, 2n)          rad/s   their rates
    ``heading``          [2n, 2n+2)       1       (cos, sin) of the mean-axis yaw from +x
    ``com_velocity``     [2n+2, 2n+4)     m/s     centre-of-mass velocity (x, y)
    ``wave_phase``       [2n+4, 2n+6)     1       (cos, sin) of the wave phase (gait mode)
    ``gait``             [2n+6, 2n+9)     mixed   gait parameters in force, physical units
                                                  (gait mode)
    ``power``            last             W       mean servo power of the step
                                                  (``*SwimEfficiently*`` only)
    ===================  ===============  ======  =============================================

    D = 2n + 9 (gait) or 2n + 4 (joints), plus 1 for the efficient tasks: 107 for
    ``sandfish/Swim-v0``, 21 for ``sandfish/RobotSwim-v0`` (gait mode).

    Both spaces are float64: the dm-control specs are float64, so observations and rewards
    match the dm-control environment bit for bit, and a float32 bound of a physical range
    would round outside it (1.6 -> 1.60000002). Wrap with
    ``gymnasium.wrappers.DtypeObservation`` for a float32 learner.

    ## Rewards

    In [0, 1] per control step, ``v`` the mean centre-of-mass velocity along +x over the step
    (m/s), ``v*`` the ``target_speed`` (default 0.5 body lengths per cycle at the highest
    frequency: 0.24 m/s sandfish, 0.14 m/s robot):

    - ``Swim``: ``clip(v / v*, 0, 1)``;
    - ``SwimEfficiently``: ``clip(v / v*, 0, 1) / (1 + P / P*)``, ``P`` the step's mean servo
      power ``sum_j |tau_j q'_j|`` (W), ``P* = cot_ref m g v*`` (default cot_ref 50 sandfish,
      1 robot: about the power of the paper's gait, so the power term is about 0.5 there).

    ## Starting state

    Gait mode: the body in the shape of ``initial_gait`` at a wave phase drawn uniformly in
    [0, 2 pi) (or ``initial_phase``); joints mode: straight with every hinge uniform in
    [-0.05, 0.05] rad, at rest. Segment 0 at the origin, the mean body axis along +x.
    ``reset(seed=s)`` seeds these draws (0 <= s < 2**32): the same seed gives the same episode.

    ## Episode end

    No termination (``terminated`` is always False: nothing ends a swim early). ``truncated``
    is True at the time limit (``time_limit``: default 3 s sandfish, 8 s robot); call
    ``reset()`` before stepping on. ``info`` is ``{"time": simulated time, s}``.

    ## Arguments

    ``gymnasium.make(id, render_mode=None, width=320, height=240, camera="track",
    **task_kwargs)``:

    - ``render_mode``: None or "rgb_array" (a ``(height, width, 3)`` uint8 top view through
      the bed; ``camera`` "track" follows the body, "top" is fixed).
    - ``task_kwargs``: the dm-control task arguments (:func:`sandfish.envs.load`):
      ``action_mode`` ("gait" | "joints"), ``action_scale`` ("normalized" | "physical"),
      ``time_limit`` (s), ``random``, ``medium``, ``packing``, ``depth`` (m), ``n_segments``,
      ``shape``, ``target_speed`` (m/s), ``initial_gait``, ``initial_phase`` (rad),
      ``cot_ref``, ``stepper``, and ``environment_kwargs`` (e.g. ``control_timestep``, s).

    ## Version history

    - v0: first release (dm-control suite of :mod:`sandfish.envs`; normalized actions).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}

    def __init__(self, domain: str = "sandfish", task: str = "swim",
                 render_mode: str | None = None, width: int = 320, height: int = 240,
                 camera: str = "track", environment_kwargs: dict | None = None, **task_kwargs):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of "
                             f"{', '.join(self.metadata['render_modes'])}, got {render_mode!r}")
        for name, value in (("width", width), ("height", height)):
            if not (isinstance(value, int | np.integer) and 1 <= value <= 4096):
                raise ValueError(f"{name} must be an integer in [1, 4096] pixels, got {value!r}")
        if camera not in ("track", "top"):
            raise ValueError(f"camera must be one of track, top, got {camera!r}")
        self.dm_env = envs.load(domain, task, task_kwargs=task_kwargs,
                                environment_kwargs=environment_kwargs)
        self.render_mode = render_mode
        self.width, self.height, self.camera = int(width), int(height), camera
        self.metadata = {**self.metadata,
                         "render_fps": int(round(1.0 / self.dm_env.control_timestep()))}

        action = self.dm_env.action_spec()
        self.action_space = spaces.Box(low=action.minimum.astype(np.float64),
                                       high=action.maximum.astype(np.float64),
                                       shape=action.shape, dtype=np.float64)
        self.observation_slices: dict[str, slice] = {}
        start = 0
        for key, spec in self.dm_env.observation_spec().items():
            size = int(np.prod(spec.shape))
            self.observation_slices[key] = slice(start, start + size)
            start += size
        self.observation_space = spaces.Box(low=-np.inf, high=np.inf, shape=(start,),
                                            dtype=np.float64)
        self._needs_reset = True

    @property
    def physics(self):
        """The dm-control physics (:class:`sandfish.envs.SwimPhysics`): saved states
        (``get_state``/``set_state``), physics quantities."""
        return self.dm_env.physics

    def flatten_observation(self, observation) -> np.ndarray:
        """The dm-control observation dict as the flat float64 vector of
        :attr:`observation_space` (keys in :attr:`observation_slices` order)."""
        return np.concatenate([np.asarray(observation[key], dtype=np.float64).ravel()
                               for key in self.observation_slices])

    def _info(self) -> dict:
        return {"time": float(self.physics.data.time)}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``seed`` (0 <= seed < 2**32) seeds the starting state's draws
        (wave phase, joints-mode pose). ``options`` is not used."""
        super().reset(seed=seed)
        if seed is not None:
            if not 0 <= int(seed) < _SEED_LIMIT:
                raise ValueError(f"seed must be an integer in [0, 2**32), got {seed!r}")
            self.dm_env.task.random.seed(int(seed))
        step = self.dm_env.reset()
        self._needs_reset = False
        return self.flatten_observation(step.observation), self._info()

    def step(self, action):
        """One control step; returns (observation, reward, terminated, truncated, info)."""
        if self._needs_reset:
            raise RuntimeError("call reset() before step() (at the start and after an "
                               "episode ends)")
        step = self.dm_env.step(np.asarray(action, dtype=np.float64))
        terminated = bool(step.last() and step.discount == 0.0)
        truncated = bool(step.last() and not terminated)
        self._needs_reset = step.last()
        return (self.flatten_observation(step.observation), float(step.reward), terminated,
                truncated, self._info())

    def render(self):
        """An RGB frame (height, width, 3) uint8 of ``camera`` when ``render_mode`` is
        "rgb_array"; None otherwise."""
        if self.render_mode != "rgb_array":
            return None
        return self.physics.render(height=self.height, width=self.width,
                                   camera_id=self.camera)

    def close(self) -> None:
        self.dm_env.close()


def register() -> None:
    """Register :data:`ENV_IDS` with Gymnasium (done on import; a second call does nothing)."""
    for env_id, (domain, task) in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="sandfish.envs.gym:SwimEnv",
                               kwargs={"domain": domain, "task": task})


register()
