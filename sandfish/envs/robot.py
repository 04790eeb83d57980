"""Domain ``robot``: the N-segment sandfish-inspired servo robot (section 4.2) in 6 mm plastic.

Tasks: ``swim`` (:func:`swim`) and ``swim_efficiently`` (:func:`swim_efficiently`).

**Gait mode** (default) drives eq. 4.2, the robot's own open-loop controller
(:func:`sandfish.kinematics.robot_joint_angles`)::

    beta_i = beta_0 xi sin(2 pi xi i / N - phi),   dphi/dt = 2 pi f,   i = 1 .. N-1,

with the wave phase ``phi`` integrated per physics substep (continuous when f changes). The
amplitude is the paper's angular amplitude ``beta_0``; the one that gives a body shape of a
given A/lambda is :func:`sandfish.kinematics.robot_beta0_for` (0.90 rad for A/lambda = 0.2,
xi = 1, N = 7).

======  ==============  ========  ==========================================================
index   action          unit      range
======  ==============  ========  ==========================================================
0       ``beta_0``      rad       [0, pi/2] (the joint amplitude beta_0 xi is clipped by the
                                  servos' +-90 degree range)
1       ``xi``          periods   [0.3, 1.6] (section 6, the xi sweep)
2       ``frequency``   Hz        [0.1, 1] (robot experiments at 0.25-0.5 Hz; the servo's
                                  rated 7.5 rad/s is not enforced)
======  ==============  ========  ==========================================================

**Joints mode**: action = the N-1 servo targets ``motor_i``, rad in [-pi/2, pi/2].

**Action scale**: as the sandfish domain (:mod:`sandfish.envs.sandfish`): "normalized" (default)
maps every action element in [-1, 1] linearly onto the range above; "physical" takes the values.

Observations and rewards: as the sandfish domain (:mod:`sandfish.envs.sandfish`).

Timing: physics substep 1e-4 s, control step 0.05 s (500 substeps; 40 control steps per
cycle at 0.5 Hz). Episode end: the time limit (default 8 s, four cycles at 0.5 Hz).
"""

from __future__ import annotations

import math

from dm_control.utils import containers

from sandfish import kinematics
from sandfish.envs.controller import Gait
from sandfish.envs.factory import Domain, register_tasks
from sandfish.envs.physics import SwimPhysics
from sandfish.scenario import Scenario

__all__ = ["SUITE", "Physics", "GAIT", "DOMAIN", "swim", "swim_efficiently"]

SUITE = containers.TaggedTasks()

_TWO_PI = 2.0 * math.pi


def _angles(phase, p, n):
    # eq. 4.2 at t = phase / (2 pi) with f = 1: its phase argument is then exactly `phase`
    return kinematics.robot_joint_angles(phase / _TWO_PI, p[0], p[1], 1.0, n)


def _rates(phase, p, n):
    return kinematics.robot_joint_velocities(phase / _TWO_PI, p[0], p[1], 1.0, n) * p[2]


GAIT = Gait(equation="eq. 4.2", names=("beta_0", "xi", "frequency"),
            units=("rad", "periods", "Hz"), low=(0.0, 0.3, 0.1), high=(0.5 * math.pi, 1.6, 1.0),
            angles=_angles, rates=_rates)


class Physics(SwimPhysics):
    """Physics of the robot domain; gait = eq. 4.2 (:data:`GAIT`). Methods: see
    :class:`sandfish.envs.physics.SwimPhysics` (world frame, z up, SI)."""

    GAIT = GAIT


# cot_ref (our choice): P* = 1.0 m g v* = 0.87 W, close to the 0.91 W servo power measured at
# the robot's run (sandfish.scenario.BODY_DEFAULTS: A/lambda 0.2, xi 1, 0.5 Hz, figures 5-7;
# beta_0 = robot_beta0_for(0.2, 1, 7) = 0.8995 rad) in 6 mm plastic (0.065 m/s), so the power
# term is about 0.5 there.
DOMAIN = Domain.for_run(Scenario("robot"), Physics, control_timestep=0.05, time_limit=8.0,
                        cot_ref=1.0)

# The arguments of this domain's task factories between action_mode and initial_phase
# (the shared ones: sandfish.envs.factory.task_args_doc).
_DOMAIN_ARGS = """\
      medium: grains "plastic-6mm" (default) or "glass-3mm", a preset name or a ``Medium``.
      packing: "LP" (default; the only packing of plastic-6mm) or "CP".
      depth: depth of the body's mid-plane below the free surface, m (default 4 cm from the
        robot's top, section 4.2: 5.85 cm).
      n_segments: segments N (default 7), fixed total length 28 cm. shape: None ("box").
      target_speed: v*, m/s (default 0.5 bl/cycle at 1 Hz = 0.14 m/s).
      initial_gait: gait mode: the gait (beta_0, xi, f) of the starting shape; default
        (0.899 rad, 1, 0.5 Hz). Joints mode starts straight (joints uniform in +-0.05 rad).
"""


swim, swim_efficiently = register_tasks(
    SUITE, DOMAIN, _DOMAIN_ARGS, "P* is about the 0.9 W the A/lambda = 0.2 gait draws at 0.5 Hz")
