"""dm-control environments for sand-swimming: the sandfish and the servo robot.

A small suite in the style of ``dm_control.suite``::

    from sandfish import envs
    env = envs.load("sandfish", "swim", task_kwargs={"random": 0})
    ts = env.reset()
    ts = env.step([-0.27, 0.077, -0.14])   # gait mode, normalized: A/lambda, xi, f in [-1, 1]

Actions are normalized to [-1, 1] (the convention of ``dm_control.suite``), mapped linearly onto
the gait parameters' bounds (eq. 4.1: A/lambda, xi, f) or the servos' ``ctrlrange``; the task
argument ``action_scale="physical"`` takes them in physical units instead (for experiments:
``env.step([0.22, 1.0, 2.0])``). ``env.task.physical_scale(env.physics)`` maps between the two.

Domains: ``sandfish`` (:mod:`sandfish.envs.sandfish`, 50-segment tapered lizard, 3 mm glass)
and ``robot`` (:mod:`sandfish.envs.robot`, N-segment servo robot, 6 mm plastic). Tasks:
``swim`` and ``swim_efficiently``. :data:`ALL_TASKS` and :data:`BENCHMARKING` are tuples of
``(domain_name, task_name)``; :data:`TASKS_BY_DOMAIN` maps each domain to its task names.

Modules, in the shape of ``dm_control.suite``: the domains (:mod:`~sandfish.envs.sandfish`,
:mod:`~sandfish.envs.robot`: gait, defaults, task factories) are built from
:mod:`~sandfish.envs.scene` (the MJCF), :mod:`~sandfish.envs.steppers` (which implicit step
runs), :mod:`~sandfish.envs.controller` (the gait controller), :mod:`~sandfish.envs.physics`
(:class:`SwimPhysics`: stepping, controller state, saved states, physics quantities),
:mod:`~sandfish.envs.tasks` (the tasks, rewards and action scaling) and
:mod:`~sandfish.envs.factory` (task arguments to an environment). :mod:`sandfish.envs.gym`
(imported on its own) registers the tasks with Gymnasium (``sandfish/Swim-v0``, ...).
"""

from __future__ import annotations

import inspect

from sandfish.envs import robot, sandfish
from sandfish.envs.factory import PACKINGS
from sandfish.envs.physics import SwimPhysics
from sandfish.envs.steppers import STEPPERS, resolve_stepper
from sandfish.envs.tasks import ACTION_MODES, ACTION_SCALES

__all__ = ["load", "ALL_TASKS", "BENCHMARKING", "TASKS_BY_DOMAIN", "DOMAINS", "ACTION_MODES",
           "ACTION_SCALES", "PACKINGS", "STEPPERS", "SwimPhysics", "resolve_stepper"]

DOMAINS = {"sandfish": sandfish, "robot": robot}


def _tasks(tag=None) -> tuple[tuple[str, str], ...]:
    out = []
    for name, module in DOMAINS.items():
        suite = module.SUITE if tag is None else module.SUITE.tagged(tag)
        out.extend((name, task) for task in suite)
    return tuple(out)


ALL_TASKS = _tasks()
BENCHMARKING = _tasks("benchmarking")
TASKS_BY_DOMAIN = {name: tuple(module.SUITE) for name, module in DOMAINS.items()}


def load(domain_name: str, task_name: str, task_kwargs: dict | None = None,
         environment_kwargs: dict | None = None):
    """A ``dm_control.rl.control.Environment`` of ``domain_name`` / ``task_name``.

    Args:
      domain_name: "sandfish" or "robot".
      task_name: "swim" or "swim_efficiently".
      task_kwargs: the task factory's arguments (``random`` seeds the task, as in dm_control;
        ``action_mode``, ``action_scale``, ``medium``, ``packing``, ``depth``, ``n_segments``,
        ``shape``, ...).
      environment_kwargs: passed to ``control.Environment`` (``control_timestep``,
        ``flat_observation``, ...).
    Raises:
      ValueError: unknown domain, task or argument, or an argument out of range.
    """
    if domain_name not in DOMAINS:
        raise ValueError(f"domain_name must be one of {', '.join(DOMAINS)}, got {domain_name!r}")
    suite = DOMAINS[domain_name].SUITE
    if task_name not in suite:
        raise ValueError(f"task_name must be one of {', '.join(suite)} for domain "
                         f"{domain_name!r}, got {task_name!r}")
    factory = suite[task_name]
    kwargs = dict(task_kwargs or {})
    allowed = _allowed(factory)
    for key in kwargs:
        if key not in allowed:
            raise ValueError(f"{key!r} is not a {domain_name}/{task_name} argument; allowed: "
                             f"{', '.join(sorted(allowed))}")
    if environment_kwargs is not None:
        kwargs["environment_kwargs"] = environment_kwargs
    return factory(**kwargs)


def _allowed(factory) -> set[str]:
    names = {"time_limit", "random"}
    names |= {p for p in inspect.signature(
        DOMAINS["sandfish"].DOMAIN.environment).parameters if p not in ("self", "task_name",
                                                                      "environment_kwargs")}
    if factory.__name__ == "swim":
        names.discard("cot_ref")
    return names
