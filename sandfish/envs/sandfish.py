"""Domain ``sandfish``: the 50-segment tapered numerical sandfish (section 4.1) in 3 mm glass.

Tasks: ``swim`` (:func:`swim`) and ``swim_efficiently`` (:func:`swim_efficiently`).

**Gait mode** (default) drives eq. 4.1 of the paper, the travelling tangent-angle wave of the
numerical sandfish (:func:`sandfish.kinematics.sandfish_joint_angles`)::

    beta_i = atan[2 pi (A/lambda) cos(2 pi xi x_{i+1}/l + phi)]
             - atan[2 pi (A/lambda) cos(2 pi xi x_i/l + phi)],   dphi/dt = 2 pi f,

with the wave phase ``phi`` integrated per physics substep (continuous when f changes).

======  ================  ==========  ==================================================
index   action            unit        range (the paper's studied range)
======  ================  ==========  ==================================================
0       ``a_over_lambda`` 1           [0, 0.6] (figure 6a)
1       ``xi``            periods     [0.3, 1.6] (section 6, the xi sweep)
2       ``frequency``     Hz          [0.5, 4] (simulations at 2, 2.5 and 4 Hz)
======  ================  ==========  ==================================================

**Joints mode**: action = the 49 servo targets ``motor_0 .. motor_48``, rad in [-pi/2, pi/2]
(held over the control step).

**Action scale** (task argument ``action_scale``): "normalized" (default, the convention of
``dm_control.suite``): every action element lies in [-1, 1] and maps linearly onto the range
above (-1 the lower bound, +1 the upper; :class:`sandfish.envs.tasks.ActionScale`), e.g. the
animal's gait (0.22, 1, 2 Hz) is (-0.267, 0.077, -0.143); "physical": the values themselves.

Observations (all float64):

====================  =======  ======  =====================================================
key                   shape    unit    meaning
====================  =======  ======  =====================================================
``joint_angles``      (N-1,)   rad     hinge angles, head first
``joint_velocities``  (N-1,)   rad/s   their rates
``heading``           (2,)     1       (cos, sin) of the mean-axis yaw from world +x
``com_velocity``      (2,)     m/s     centre-of-mass velocity (x, y), world frame
``wave_phase``        (2,)     1       (cos, sin) of phi (gait mode only)
``gait``              (3,)     mixed   gait parameters in force (gait mode only)
``power``             (1,)     W       mean servo power of the step (swim_efficiently)
====================  =======  ======  =====================================================

Rewards (in [0, 1], per control step; ``v`` = mean CoM velocity along +x over the step):
``swim``: ``clip(v / v*, 0, 1)``; ``swim_efficiently``: ``clip(v / v*, 0, 1) / (1 + P / P*)``
with ``P*`` = ``cot_ref`` m g v* (see :class:`sandfish.envs.tasks.SwimEfficiently`).

Timing: physics substep 1e-4 s (the implicit step's :data:`sandfish.stepper.DEFAULT_DT`),
control step 0.02 s (200 substeps; 25 control steps per cycle at 2 Hz). Episode end: the time
limit (default 3 s, six cycles at 2 Hz); no early termination, discount 1.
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
    # eq. 4.1 at t = phase / (2 pi) with f = 1: its phase argument is then exactly `phase`
    return kinematics.sandfish_joint_angles(phase / _TWO_PI, p[0], 1.0, n, xi=p[1])


def _rates(phase, p, n):
    return kinematics.sandfish_joint_velocities(phase / _TWO_PI, p[0], 1.0, n, xi=p[1]) * p[2]


# Ref: figure 6a (A/lambda 0-0.6), section 6 (0.3 < xi < 1.6), figures 1e/6a/7a (2-4 Hz).
GAIT = Gait(equation="eq. 4.1", names=("a_over_lambda", "xi", "frequency"),
            units=("", "periods", "Hz"), low=(0.0, 0.3, 0.5), high=(0.6, 1.6, 4.0),
            angles=_angles, rates=_rates)


class Physics(SwimPhysics):
    """Physics of the sandfish domain; gait = eq. 4.1 (:data:`GAIT`). Methods: see
    :class:`sandfish.envs.physics.SwimPhysics` (world frame, z up, SI)."""

    GAIT = GAIT


# The animal's run (sandfish.scenario.BODY_DEFAULTS; ref: section 4.1: A/lambda = 0.22 and
# xi = 1 from the animal; f = 2 Hz, figure 7a), the defaults of every path.
_ANIMAL = Scenario("sandfish")
# cot_ref (our choice): P* = 50 m g v* = 1.88 W, the servo power measured at that gait in this
# environment (3 mm LP, 1.88 W at 0.123 m/s over cycles 2-3), so the power term is 0.5 there.
DOMAIN = Domain.for_run(_ANIMAL, Physics, control_timestep=0.02, time_limit=3.0, cot_ref=50.0)

# The arguments of this domain's task factories between action_mode and initial_phase
# (the shared ones: sandfish.envs.factory.task_args_doc).
_DOMAIN_ARGS = """\
      medium: grains "glass-3mm" (default) or "plastic-6mm", a preset name or a ``Medium``.
      packing: "LP" (loosely packed, default) or "CP" (closely packed).
      depth: depth of the body's mid-plane below the free surface, m (default the medium's
        reference depth, 7.6 cm).
      n_segments: segments, default 50. shape: "tapered" (default) or "uniform".
      target_speed: v*, m/s (default 0.5 bl/cycle at 4 Hz = 0.24 m/s for the 12 cm body).
      initial_gait: gait mode: the gait (A/lambda, xi, f) of the starting shape; default
        (0.22, 1, 2 Hz). Joints mode starts straight (joints uniform in +-0.05 rad).
"""


swim, swim_efficiently = register_tasks(
    SUITE, DOMAIN, _DOMAIN_ARGS, "P* is the 1.9 W the animal's gait draws at 2 Hz",
    shape=_ANIMAL.shape)
