"""How a domain's task factories build an environment: checked arguments to physics, task and
``dm_control.rl.control.Environment``.

A domain module (:mod:`sandfish.envs.sandfish`, :mod:`sandfish.envs.robot`) fixes a
:class:`Domain` (its body, :class:`~sandfish.envs.physics.SwimPhysics` subclass, defaults and
timing) and registers its public task factories with :func:`register_tasks`. Every factory
checks its arguments (ValueError naming the argument, the value and the allowed range), picks
the medium (:func:`resolve_medium`), builds the physics and the task
(:mod:`sandfish.envs.tasks`) and wraps them with :func:`make_environment`.

Units: SI (m, s); depths are of the body's mid-plane below the bed's free surface.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from dm_control.rl import control

from sandfish import models
from sandfish.envs.physics import SwimPhysics
from sandfish.envs.tasks import Swim, SwimEfficiently
from sandfish.media import MEDIA, Medium, get_medium
from sandfish.models.spec import BodySpec
from sandfish.scenario import Scenario
from sandfish.validation import check_in_range

__all__ = ["PACKINGS", "grain_name", "resolve_medium", "body_and_medium", "make_environment",
           "Domain", "task_args_doc", "register_tasks"]

PACKINGS = ("LP", "CP")


def resolve_medium(medium: str | Medium, packing: str) -> Medium:
    """The :class:`~sandfish.media.Medium` for a grain name (or preset) and a packing.

    ``medium`` is a grain name ("glass-3mm", "plastic-6mm"), a full preset name
    ("glass-3mm-cp") or a ``Medium``. ``packing`` "LP" or "CP" picks the preset
    ``f"{medium}-{packing.lower()}"``; a medium with a single preset (plastic-6mm, loosely packed)
    accepts "LP" only.
    """
    if packing not in PACKINGS:
        raise ValueError(f"packing must be one of {', '.join(PACKINGS)}, got {packing!r}")
    if isinstance(medium, Medium):
        return medium
    if not isinstance(medium, str):
        raise ValueError(f"medium must be a name or a Medium, got {medium!r}")
    candidates = [f"{medium}-{packing.lower()}"]
    if packing == "LP" or medium.endswith(f"-{packing.lower()}"):
        candidates.append(medium)
    for name in candidates:
        if name in MEDIA:
            return get_medium(name)
    combos = sorted({(n.rsplit("-", 1)[0], n.rsplit("-", 1)[1].upper())
                     if n.endswith(("-lp", "-cp")) else (n, "LP") for n in MEDIA})
    raise ValueError(f"medium {medium!r} with packing {packing!r} is not a preset; allowed "
                     f"(medium, packing): {', '.join(f'{m}/{p}' for m, p in combos)}")


def grain_name(preset: str) -> str:
    """The grain name of a medium preset: "glass-3mm-lp" -> "glass-3mm" (packing dropped)."""
    for packing in PACKINGS:
        suffix = f"-{packing.lower()}"
        if preset.endswith(suffix):
            return preset[:-len(suffix)]
    return preset


def make_environment(physics: SwimPhysics, task: Swim, time_limit: float,
                     control_timestep: float, environment_kwargs=None) -> control.Environment:
    """``control.Environment`` with the checked time limit and control timestep (s)."""
    time_limit = float(check_in_range("time_limit", time_limit, 0.0, 1e6, lo_open=True,
                                      unit="s"))
    kwargs = dict(environment_kwargs or {})
    if "n_sub_steps" in kwargs:
        raise ValueError("environment_kwargs: set control_timestep (s), not n_sub_steps")
    control_timestep = float(check_in_range("control_timestep",
                                            kwargs.pop("control_timestep", control_timestep),
                                            physics.timestep(), 1.0, unit="s"))
    return control.Environment(physics, task, time_limit=time_limit,
                               control_timestep=control_timestep, **kwargs)


def body_and_medium(body: str, medium, packing: str, depth, n_segments, shape) -> tuple:
    """Checked (spec, medium, depth) for a domain's task kwargs."""
    kw = {"n_segments": n_segments}
    if body == "sandfish":
        kw["shape"] = shape
    elif shape not in (None, "box"):
        raise ValueError(f"shape must be None or 'box' for the robot, got {shape!r}")
    spec = models.body_spec(body, **kw)
    med = resolve_medium(medium, packing)
    if depth is None:
        depth = spec.burial_depth
    half = 0.5 * float(np.max(spec.segment_heights))
    depth = float(check_in_range("depth", depth, half, 1.0,
                                 unit="m (the body's half height to 1 m)"))
    return spec, med, depth


@dataclasses.dataclass(frozen=True)
class Domain:
    """What a domain fixes: its body, physics class, defaults and timing.

    Attributes:
      body: "sandfish" or "robot" (:func:`sandfish.models.body_spec`).
      physics: the :class:`SwimPhysics` subclass.
      medium: default grain name. initial_gait: default initial gait parameters.
      control_timestep: s. time_limit: default episode length, s.
      cot_ref: default reference cost of transport of :class:`SwimEfficiently`.
    """

    body: str
    physics: type[SwimPhysics]
    medium: str
    initial_gait: tuple[float, float, float]
    control_timestep: float
    time_limit: float
    cot_ref: float

    @classmethod
    def for_run(cls, scenario: Scenario, physics: type[SwimPhysics], *,
                control_timestep: float, time_limit: float, cot_ref: float) -> Domain:
        """A domain whose defaults are ``scenario``'s run (sandfish.scenario.BODY_DEFAULTS): its
        grains and its gait, the amplitude given as the GAIT's first parameter (A/lambda, or
        the robot's beta_0)."""
        wave = scenario.wave
        amplitude = wave.beta_0 if physics.GAIT.names[0] == "beta_0" else wave.a_over_lambda
        return cls(body=scenario.body, physics=physics,
                   medium=grain_name(scenario.medium_name),
                   initial_gait=(amplitude, wave.xi, wave.frequency),
                   control_timestep=control_timestep, time_limit=time_limit, cot_ref=cot_ref)

    def default_target_speed(self, spec: BodySpec) -> float:
        """0.5 body lengths per cycle at the highest frequency the gait allows, m/s: above the
        paper's best (0.41 bl/cycle sandfish, 0.28 robot; figure 7), so the reward does not
        saturate within the gaits the paper studies."""
        return 0.5 * self.physics.GAIT.high[2] * spec.length

    def environment(self, task_name: str, *, time_limit=None, random=None,
                    action_mode: str = "gait", action_scale: str = "normalized", medium=None,
                    packing: str = "LP", depth=None,
                    n_segments=None, shape=None, target_speed=None, initial_gait=None,
                    initial_phase=None, cot_ref=None, stepper: str = "auto",
                    environment_kwargs=None) -> control.Environment:
        """Build a task environment of this domain (arguments: see the domain's factories)."""
        spec, med, depth = body_and_medium(self.body, medium or self.medium, packing, depth,
                                           n_segments, shape)
        physics = self.physics.build(spec, med, depth, stepper=stepper,
                                     record_power=task_name == "swim_efficiently")
        gait = self.physics.GAIT
        speed = self.default_target_speed(spec) if target_speed is None else target_speed
        start = self.initial_gait if initial_gait is None else initial_gait
        if task_name == "swim":
            if cot_ref is not None:
                raise ValueError("cot_ref is a swim_efficiently argument, not swim's")
            task = Swim(gait, action_mode, start, speed, initial_phase, random, action_scale)
        else:
            task = SwimEfficiently(gait, action_mode, start, speed,
                                   self.cot_ref if cot_ref is None else cot_ref, spec.mass,
                                   initial_phase, random, action_scale)
        return make_environment(physics, task,
                                self.time_limit if time_limit is None else time_limit,
                                self.control_timestep, environment_kwargs)

    def factory(self, task_name: str, doc: str, **defaults) -> Callable:
        """The public task factory ``task_name(time_limit=None, random=None,
        environment_kwargs=None, **task_kwargs)`` of this domain, documented by ``doc``."""

        def make(time_limit=None, random=None, environment_kwargs=None, **task_kwargs):
            for key, value in defaults.items():
                task_kwargs.setdefault(key, value)
            return self.environment(task_name, time_limit=time_limit, random=random,
                                    environment_kwargs=environment_kwargs, **task_kwargs)

        make.__name__ = make.__qualname__ = task_name
        make.__doc__ = doc
        return make


def task_args_doc(domain: Domain, domain_args: str) -> str:
    """The "Args:" section of a domain's task factories: the arguments every domain shares
    around ``domain_args``, the domain's own lines (``medium`` to ``initial_gait``, indented
    six spaces, each ending in a newline)."""
    return ("\n    Args:\n"
            f"      time_limit: episode length, s (default {domain.time_limit:g}).\n"
            "      random: seed or ``numpy.random.RandomState`` (initial wave phase, joints-mode "
            "pose).\n"
            f'      action_mode: "gait" ({domain.physics.GAIT.equation} parameters, default) or '
            '"joints" (servo targets).\n'
            '      action_scale: "normalized" (default: every action element in [-1, 1], mapped '
            "linearly onto the\n        gait parameters' bounds or the servos' ctrlrange, as "
            'dm_control.suite) or "physical"\n        (the gait parameters / servo targets in '
            "their units).\n"
            + domain_args
            + "      initial_phase: wave phase at the start, rad; default drawn from ``random``.\n"
            "      cot_ref: swim_efficiently only: reference cost of transport (dimensionless).\n"
            '      stepper: "auto" (native C step where it loads, default), "native" or '
            '"python".\n'
            "      environment_kwargs: passed to ``control.Environment`` (e.g. "
            "``control_timestep``).\n")


def register_tasks(suite, domain: Domain, domain_args: str, cot_note: str, **defaults):
    """Add the domain's ``swim`` and ``swim_efficiently`` factories to ``suite`` (tagged
    "benchmarking"), documented by :func:`task_args_doc` of ``domain_args``; ``cot_note`` says
    what the default ``cot_ref`` means. Returns both."""
    args_doc = task_args_doc(domain, domain_args)
    swim = domain.factory("swim", "Swim along world +x as fast as possible: reward "
                          "``clip(v / v*, 0, 1)``.\n" + args_doc, **defaults)
    efficient = domain.factory(
        "swim_efficiently", "Swim along +x at v* for little servo power: reward "
        "``clip(v / v*, 0, 1) / (1 + P / P*)``, P* = cot_ref m g v* (default cot_ref "
        f"{domain.cot_ref:g}: {cot_note}).\n" + args_doc, **defaults)
    return suite.add("benchmarking")(swim), suite.add("benchmarking")(efficient)
