"""The tasks of both domains: :class:`Swim` and :class:`SwimEfficiently`.

Each task starts an episode (the body straight or in the initial gait's shape, segment_0 at the
origin, the mean axis along world +x), maps the agent's action to the physics (gait parameters
or servo targets; :class:`ActionScale`), and returns the observation and a reward in [0, 1]
per control step built from ``dm_control.utils.rewards.tolerance``, as the tasks of
``dm_control.suite`` do.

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

__all__ = ["ACTION_MODES", "ACTION_SCALES", "ActionScale", "GRAVITY", "Swim", "SwimEfficiently"]

ACTION_MODES = ("gait", "joints")
# "normalized": actions in [-1, 1], mapped linearly onto the physical bounds (the convention of
# dm_control.suite, whose tasks take actuator controls in [-1, 1]); "physical": actions in the
# physical units and bounds themselves (gait parameters, servo targets in rad), for experiments.
ACTION_SCALES = ("normalized", "physical")
GRAVITY = 9.81  # m/s^2, standard gravity for the cost of transport (the model is planar)
_TWO_PI = 2.0 * math.pi


class ActionScale:
    """The linear map of a normalized action ``a`` in [-1, 1] onto physical bounds [lo, hi]:
    ``x = lo (1 - t) + hi t`` with ``t = (a + 1) / 2`` (exact at both ends: -1 gives ``lo``,
    +1 gives ``hi``), clipped to [lo, hi] against rounding in between.

    Args:
      low, high: (n,) physical bounds (the gait's parameter bounds, or the servos'
        ``ctrlrange``, rad), finite, ``low < high``.
      names: (n,) element names, for error messages.
    """

    def __init__(self, low, high, names):
        self.low = np.asarray(low, dtype=float)
        self.high = np.asarray(high, dtype=float)
        self.names = tuple(names)
        if not (self.low.shape == self.high.shape == (len(self.names),)
                and np.all(np.isfinite(self.low)) and np.all(np.isfinite(self.high))
                and np.all(self.low < self.high)):
            raise ValueError(f"action bounds must be finite with low < high, one per name "
                             f"{self.names}, got low={self.low!r}, high={self.high!r}")

    def to_physical(self, action) -> np.ndarray:
        """The physical values of the normalized ``action``; ValueError naming the first
        element outside [-1, 1] (or not finite) or a wrong shape."""
        a = np.asarray(action, dtype=float)
        if a.shape != self.low.shape:
            raise ValueError(f"action must have shape {self.low.shape} ({', '.join(self.names)}"
                             f"), got shape {a.shape}")
        bad = ~(np.isfinite(a) & (a >= -1.0) & (a <= 1.0))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"normalized action {i} ({self.names[i]}) must lie in [-1, 1], "
                             f"got {float(a[i])!r}")
        t = 0.5 * (a + 1.0)
        return np.clip(self.low * (1.0 - t) + self.high * t, self.low, self.high)

    def to_normalized(self, physical) -> np.ndarray:
        """The normalized action in [-1, 1] of ``physical`` values within the bounds (the
        inverse map, up to rounding); ValueError naming the first one outside them."""
        x = np.asarray(physical, dtype=float)
        if x.shape != self.low.shape:
            raise ValueError(f"physical action must have shape {self.low.shape}, "
                             f"got shape {x.shape}")
        bad = ~(np.isfinite(x) & (x >= self.low) & (x <= self.high))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"{self.names[i]} must lie in [{self.low[i]:g}, "
                             f"{self.high[i]:g}], got {float(x[i])!r}")
        return np.clip(2.0 * (x - self.low) / (self.high - self.low) - 1.0, -1.0, 1.0)


class Swim(base.Task):
    """Swim forward (world +x) as fast as possible.

    Reward per control step: ``tolerance(v, bounds=(v*, inf), margin=v*, sigmoid="linear",
    value_at_margin=0)`` = ``clip(v / v*, 0, 1)``, with ``v`` the mean CoM velocity along +x over
    the step (:meth:`SwimPhysics.step_velocity`) and ``v*`` the ``target_speed``.

    Actions (``action_scale``): "normalized" (default): each element in [-1, 1], mapped
    linearly onto the gait parameters' bounds (gait mode) or the servos' ``ctrlrange`` (joints
    mode) by :class:`ActionScale`; "physical": the gait parameters or servo targets (rad)
    themselves, within those bounds. Either way an action outside the spec raises ValueError.
    """

    def __init__(self, gait: Gait, action_mode: str, initial_gait, target_speed: float,
                 initial_phase: float | None = None, random=None,
                 action_scale: str = "normalized"):
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode must be one of {', '.join(ACTION_MODES)}, "
                             f"got {action_mode!r}")
        if action_scale not in ACTION_SCALES:
            raise ValueError(f"action_scale must be one of {', '.join(ACTION_SCALES)}, "
                             f"got {action_scale!r}")
        super().__init__(random=random)
        self.gait = gait
        self.action_mode = action_mode
        self.action_scale = action_scale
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

    def physical_scale(self, physics: SwimPhysics) -> ActionScale:
        """The map between normalized actions and physical ones of this task's action mode:
        the gait's parameter bounds, or the servos' ``ctrlrange`` (rad)."""
        if self.action_mode == "gait":
            return ActionScale(self.gait.low, self.gait.high, self.gait.names)
        spec = mujoco.action_spec(physics)
        names = [physics.model.id2name(i, "actuator") for i in range(physics.model.nu)]
        return ActionScale(spec.minimum, spec.maximum, names)

    def action_spec(self, physics: SwimPhysics):
        scale = self.physical_scale(physics)
        if self.action_scale == "normalized":
            low, high = -np.ones_like(scale.low), np.ones_like(scale.high)
        else:
            low, high = scale.low, scale.high
        return specs.BoundedArray(shape=scale.low.shape, dtype=float, minimum=low,
                                  maximum=high, name="\t".join(scale.names))

    def physical_action(self, action, physics: SwimPhysics) -> np.ndarray:
        """``action`` in physical units (gait parameters, or servo targets in rad)."""
        if self.action_scale == "normalized":
            return self.physical_scale(physics).to_physical(action)
        return np.asarray(action, dtype=float)

    def before_step(self, action, physics: SwimPhysics) -> None:
        values = self.physical_action(action, physics)
        if self.action_mode == "gait":
            physics.set_gait(values)
        else:
            physics.set_joint_targets(values)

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
                 cot_ref: float, mass: float, initial_phase: float | None = None, random=None,
                 action_scale: str = "normalized"):
        super().__init__(gait, action_mode, initial_gait, target_speed, initial_phase, random,
                         action_scale)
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
