"""The tasks of both domains: :class:`Swim` and :class:`SwimEfficiently`.

Each task starts an episode (the body straight or in the initial gait's shape, segment_0 at the
origin, the mean axis along world +x), maps the agent's action to the physics (gait parameters
or servo targets), and returns the observation and a reward in [0, 1] per control step built
from ``dm_control.utils.rewards.tolerance``, as the tasks of ``dm_control.suite`` do.

Frames and units: world frame, z up, SI (m, s, kg, W, rad); "forward" is world +x.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control import mujoco
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from sandfish.envs.controller import Gait
from sandfish.envs.physics import SwimPhysics
from sandfish.validation import check_in_range

__all__ = ["ACTION_MODES", "GRAVITY", "Swim", "SwimEfficiently"]

ACTION_MODES = ("gait", "joints")
GRAVITY = 9.81  # m/s^2, standard gravity for the cost of transport (the model is planar)
_TWO_PI = 2.0 * math.pi


class Swim(base.Task):
    """Swim forward (world +x) as fast as possible.

    Reward per control step: ``tolerance(v, bounds=(v*, inf), margin=v*, sigmoid="linear",
    value_at_margin=0)`` = ``clip(v / v*, 0, 1)``, with ``v`` the mean CoM velocity along +x over
    the step (:meth:`SwimPhysics.step_velocity`) and ``v*`` the ``target_speed``.
    """

    def __init__(self, gait: Gait, action_mode: str, initial_gait, target_speed: float,
                 initial_phase: float | None = None, random=None):
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {', '.join(ACTION_MODES)}, "
                             f"got {action_mode!r}")
        super().__init__(random=random)
        self.gait = gait
        self.action_mode = action_mode
        self.initial_gait = gait.check(initial_gait)
        self.target_speed = float(check_in_range("target_speed", target_speed, 0.0, 10.0,
                                                 lo_open=True, unit="m/s"))
        self.initial_phase = (None if initial_phase is None
                              else float(check_in_range("initial_phase", initial_phase, 0.0,
                                                        _TWO_PI, unit="rad")))

    # --- episode ----------------------------------------------------------------------------
    def initialize_episode(self, physics: SwimPhysics) -> None:
        """Gait mode: the body starts in the initial gait's shape at a wave phase drawn
        uniformly in [0, 2 pi) (or ``initial_phase``), joints moving at the gait's rates.
        Joints mode: straight, each joint at a uniform random angle in [-0.05, 0.05] rad, at
        rest, servos holding that pose. Both: segment_0 at the origin, the mean axis along +x,
        no root motion."""
        n = physics.n_segments
        if self.action_mode == "gait":
            phase = (self.random.uniform(0.0, _TWO_PI) if self.initial_phase is None
                     else self.initial_phase)
            p = self.initial_gait
            physics.set_wave_phase(phase)
            physics.set_gait(p)
            rates = self.gait.rates(phase, p, n)
            physics.set_pose(self.gait.angles(phase, p, n), rates)
        else:
            q = self.random.uniform(-0.05, 0.05, size=n - 1)
            physics.set_wave_phase(0.0)
            physics.set_joint_targets(q)
            physics.set_pose(q)
        physics.clear_step_record()
        super().initialize_episode(physics)

    def action_spec(self, physics: SwimPhysics):
        if self.action_mode == "gait":
            return specs.BoundedArray(shape=(3,), dtype=float, minimum=self.gait.low,
                                      maximum=self.gait.high, name="\t".join(self.gait.names))
        return mujoco.action_spec(physics)

    def before_step(self, action, physics: SwimPhysics) -> None:
        if self.action_mode == "gait":
            physics.set_gait(action)
        else:
            physics.set_joint_targets(action)

    # --- observation and reward -------------------------------------------------------------
    def get_observation(self, physics: SwimPhysics) -> collections.OrderedDict:
        obs = collections.OrderedDict()
        obs["joint_angles"] = physics.joint_angles()
        obs["joint_velocities"] = physics.joint_velocities()
        heading = physics.mean_heading()
        obs["heading"] = np.array([math.cos(heading), math.sin(heading)])
        obs["com_velocity"] = physics.com_velocity()[:2]
        if self.action_mode == "gait":
            phase = physics.wave_phase()
            obs["wave_phase"] = np.array([math.cos(phase), math.sin(phase)])
            obs["gait"] = physics.gait_parameters()
        return obs

    def speed_reward(self, physics: SwimPhysics) -> float:
        v = float(physics.step_velocity()[0])
        return float(rewards.tolerance(v, bounds=(self.target_speed, math.inf),
                                       margin=self.target_speed, sigmoid="linear",
                                       value_at_margin=0.0))

    def get_reward(self, physics: SwimPhysics) -> float:
        return self.speed_reward(physics)


class SwimEfficiently(Swim):
    """Swim forward at the target speed for little mechanical power (low cost of transport).

    Reward per control step: ``s * e`` with the speed term ``s = clip(v / v*, 0, 1)`` of
    :class:`Swim` and the power term ``e = tolerance(P, bounds=(0, 0), margin=P*,
    sigmoid="reciprocal", value_at_margin=0.5) = 1 / (1 + P / P*)``, ``P`` the step's mean servo
    power (:meth:`SwimPhysics.step_power`, W) and ``P* = cot_ref * m g v*`` the power at which a
    body of mass ``m`` moving at ``v*`` has the cost of transport ``cot_ref``. The observation
    adds ``power`` (W).
    """

    def __init__(self, gait: Gait, action_mode: str, initial_gait, target_speed: float,
                 cot_ref: float, mass: float, initial_phase: float | None = None, random=None):
        super().__init__(gait, action_mode, initial_gait, target_speed, initial_phase, random)
        self.cot_ref = float(check_in_range("cot_ref", cot_ref, 0.0, 1e4, lo_open=True))
        self.reference_power = self.cot_ref * float(mass) * GRAVITY * self.target_speed

    def get_observation(self, physics):
        obs = super().get_observation(physics)
        obs["power"] = np.array([physics.step_power()])
        return obs

    def get_reward(self, physics):
        power = physics.step_power()
        e = float(rewards.tolerance(power, bounds=(0.0, 0.0), margin=self.reference_power,
                                    sigmoid="reciprocal", value_at_margin=0.5))
        return self.speed_reward(physics) * e
