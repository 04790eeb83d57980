"""Shared parts of the sand-swimming domains: the physics, the gait controller, the tasks.

:class:`SwimPhysics` is a ``dm_control.mujoco.Physics`` whose :meth:`~SwimPhysics.step` runs
the project's stable implicit step (:mod:`sandfish.stepper`) once per physics substep, with the
granular resistive force (:mod:`sandfish.granular`) evaluated from *that substep's* state and
the gait controller's joint targets evaluated at *that substep's* wave phase. dm_control's
``control.Environment`` calls ``physics.step(n_sub_steps)`` once per control step, so nothing
the task sets before the step is held across substeps except the agent's action.

Controller state lives in ``data.userdata`` (slots below), so ``physics.copy()``, pickling (which
rebuilds the model from its configuration and restores the state) and
``mj_getState(mjSTATE_INTEGRATION)`` carry it with the MuJoCo state.

The stepper is chosen in one place, :func:`resolve_stepper` / :func:`make_stepper`: the native
(C) implicit step with the ``sandfish.granular`` engine plugin where it loads
(:mod:`sandfish.native`), else the Python :class:`~sandfish.stepper.ImplicitStepper`; the task
argument ``stepper`` ("auto", "native", "python") overrides it. Both evaluate the force from
every substep's own state (the plugin inside each substep's ``mj_forward``).

Frames and units: world frame, z up, SI (m, s, kg, N, rad). The bed's free surface is the plane
``z = depth`` above the body's mid-plane ``z = 0``; swimming "forward" means along world +x.
"""

from __future__ import annotations

import collections
import dataclasses
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable

import mujoco as mj
import numpy as np
from dm_control import mujoco
from dm_control.rl import control
from dm_control.suite import base
from dm_control.utils import rewards
from dm_env import specs

from sandfish import models, native
from sandfish.granular import DEFAULT_V_EPS, GranularForce, SegmentForces
from sandfish.media import MEDIA, Medium, get_medium
from sandfish.models.mjcf import model_filename, spec_model_xml, spec_scene_xml
from sandfish.models.spec import BodySpec
from sandfish.stepper import DEFAULT_DT, ImplicitStepper, check_warnings
from sandfish.validation import check_in_range

__all__ = [
    "STEPPERS",
    "resolve_stepper",
    "make_stepper",
    "ACTION_MODES",
    "PACKINGS",
    "GRAVITY",
    "Gait",
    "SwimPhysics",
    "Swim",
    "SwimEfficiently",
    "resolve_medium",
    "make_environment",
]

STEPPERS = ("auto", "native", "python")

ACTION_MODES = ("gait", "joints")
PACKINGS = ("LP", "CP")
GRAVITY = 9.81  # m/s^2, standard gravity for the cost of transport (the model is planar)
_TWO_PI = 2.0 * math.pi

# data.userdata slots (nuserdata = _N_USERDATA)
_GAIT_ON, _PHASE, _AMP, _XI, _FREQ, _X0, _Y0, _WORK, _DURATION = range(9)
_N_USERDATA = 9
_STATE = mj.mjtState.mjSTATE_INTEGRATION  # what a pickle carries (incl. time and userdata)


@dataclasses.dataclass(frozen=True)
class Gait:
    """A travelling-wave joint controller with three parameters set by the agent.

    Attributes:
      equation: the paper's equation, e.g. "eq. 4.1".
      names: the three parameter names (amplitude, xi, frequency), the action's order.
      units: their units.
      low, high: bounds of each parameter (the action spec's minimum and maximum).
      angles: ``angles(phase, params, n_segments) -> (N-1,)`` joint angles, rad, at wave phase
        ``phase`` (rad; the paper's ``2 pi f t``).
      rates: ``rates(phase, params, n_segments) -> (N-1,)`` their time derivative, rad/s, with
        the parameters held.
    """

    equation: str
    names: tuple[str, str, str]
    units: tuple[str, str, str]
    low: tuple[float, float, float]
    high: tuple[float, float, float]
    angles: Callable[[float, np.ndarray, int], np.ndarray]
    rates: Callable[[float, np.ndarray, int], np.ndarray]

    def check(self, params) -> np.ndarray:
        """``params`` as a (3,) float array; ValueError naming the first one out of bounds."""
        p = np.asarray(params, dtype=float)
        if p.shape != (3,):
            raise ValueError(f"gait parameters must be ({', '.join(self.names)}), shape (3,), "
                             f"got shape {p.shape}")
        for name, unit, v, lo, hi in zip(self.names, self.units, p, self.low, self.high,
                                         strict=True):
            if not (math.isfinite(v) and lo <= v <= hi):
                suffix = f" {unit}" if unit else ""
                raise ValueError(f"{name} must lie in [{lo:g}, {hi:g}]{suffix}, "
                                 f"got {float(v)!r}")
        return p


def resolve_stepper(stepper: str = "auto") -> str:
    """"native" or "python": the implicit step an environment runs (the one place it is chosen).

    "auto" takes the native step where its library builds and loads (else the Python one, with
    one warning); "native" requires it (raises ``sandfish.native.NativeUnavailable``).
    """
    if stepper not in STEPPERS:
        raise ValueError(f"stepper must be one of {', '.join(STEPPERS)}, got {stepper!r}")
    if stepper == "native":
        native.library()
        return "native"
    if stepper == "python":
        return "python"
    return "native" if native.load() is not None else "python"


def make_stepper(kind: str, model: mj.MjModel, data: mj.MjData, medium: Medium,
                 z_surface: float, v_eps: float, dt: float):
    """The stepper of ``kind`` ("native": the model carries the plugin; "python")."""
    if kind == "native":
        return native.NativeImplicitStepper(model, data, dt=dt)
    granular = GranularForce(model, medium, z_surface=z_surface, v_eps=v_eps)
    return ImplicitStepper(model, data, granular, dt=dt)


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


def _check_real(name, value, lo, hi, unit, lo_open=False) -> float:
    return float(check_in_range(name, value, lo, hi, lo_open=lo_open, unit=unit))



def scene_and_assets(spec: BodySpec, depth: float, plugin: dict | None = None) -> tuple[str, dict]:
    """The environment's MJCF: the body's model file and its scene with the bed at ``depth``.

    The scene (:func:`sandfish.models.mjcf.spec_scene_xml`) gets a top-view camera ``track``
    that follows the body's centre of mass, a visual bed long enough for a few body lengths of
    swimming, and ``nuserdata`` for the controller state. The model's hinges are unlimited (the
    implicit step has no constraint rows); the servo ``ctrlrange`` bounds the joint targets.
    ``plugin``: the ``sandfish.granular`` plugin's attributes to add to the model file.
    """
    bed = (max(spec.bed_size[0], 12.0 * spec.length), spec.bed_size[1], spec.bed_size[2])
    spec = dataclasses.replace(spec, burial_depth=depth, bed_size=bed)
    name = model_filename(spec)
    root = ET.fromstring(spec_scene_xml(spec, name))
    size = ET.Element("size", {"nuserdata": str(_N_USERDATA)})
    root.insert(1, size)
    # a checker texture on the semi-transparent bed, so that the tracking view shows progress
    asset = ET.Element("asset")
    ET.SubElement(asset, "texture", {"name": "sand", "type": "2d", "builtin": "checker",
                                     "rgb1": "0.86 0.76 0.55", "rgb2": "0.70 0.60 0.42",
                                     "width": "64", "height": "64"})
    tile = 0.25 * spec.length  # m per checker square pair
    ET.SubElement(asset, "material", {"name": "sand", "texture": "sand", "texuniform": "true",
                                      "texrepeat": f"{1.0 / tile:.6g} {1.0 / tile:.6g}",
                                      "rgba": "1 1 1 0.3"})
    root.insert(2, asset)
    world = root.find("worldbody")
    for geom in world.iter("geom"):
        if geom.get("name") == "bed":
            geom.attrib.pop("rgba", None)
            geom.set("material", "sand")
    height = depth + 1.6 * spec.length
    ET.SubElement(world, "camera", {"name": "track", "mode": "trackcom",
                                    "pos": f"0 0 {height:.6g}", "xyaxes": "1 0 0 0 1 0"})
    body = ET.fromstring(spec_model_xml(spec))
    # The implicit step has no constraint rows: a hinge pushed past its range by a random action
    # would activate a limit. Unlimited hinges; the servos' ctrlrange still bounds the targets.
    for joint in body.iter("joint"):
        if joint.get("range") is not None:
            joint.set("limited", "false")
    body_xml = ET.tostring(body, encoding="unicode")
    if plugin is not None:
        body_xml = native.add_plugin(body_xml, plugin)
    return ET.tostring(root, encoding="unicode"), {name: body_xml.encode()}


class SwimPhysics(mujoco.Physics):
    """Physics of a segmented body swimming in a granular bed (world frame, z up, SI).

    Built by :meth:`build`, not by ``from_xml_string`` directly. Subclasses set :attr:`GAIT`.
    Every physics substep of :meth:`step` evaluates the joint targets (gait mode) and the
    granular force from the current state, then takes one stable implicit step of
    ``timestep()`` seconds.
    """

    GAIT: Gait  # set by each domain

    @classmethod
    def build(cls, spec: BodySpec, medium: Medium, depth: float, dt: float = DEFAULT_DT,
              v_eps: float = DEFAULT_V_EPS, stepper: str = "auto",
              record_power: bool = False) -> SwimPhysics:
        """Compile ``spec``'s scene with the bed surface ``depth`` m above the body's mid-plane
        (``z = 0``) and attach the granular force of ``medium``.

        Args:
          dt: physics substep, s. v_eps: speed regularisation of the force, m/s.
          stepper: "auto", "native" or "python" (:func:`resolve_stepper`).
          record_power: record the servo power of every substep (:meth:`step_power`); costs a
            return to Python per substep on the native path.
        """
        kind = resolve_stepper(stepper)
        plugin = (native.plugin_attributes(medium, depth, v_eps) if kind == "native"
                  else None)
        xml, assets = scene_and_assets(spec, depth, plugin)
        physics = cls.from_xml_string(xml, assets=assets)
        physics.model.opt.timestep = dt
        physics._configure({"spec": spec, "medium": medium, "depth": float(depth),
                            "v_eps": float(v_eps), "stepper": kind, "dt": float(dt),
                            "record_power": bool(record_power)})
        return physics

    def _configure(self, config: dict) -> None:
        self._config = config
        self._stepper = None
        self._granular = None
        spec: BodySpec = config["spec"]
        n = spec.n_segments
        self._joints = [f"joint_{i}" for i in range(n - 1)]
        self._motors = [f"motor_{i}" for i in range(n - 1)]
        self._lengths = np.asarray(spec.segment_lengths, dtype=float)
        self._lead = float(spec.servo.kv) / float(spec.servo.kp)

    # --- copies and pickles keep the configuration ------------------------------------------
    def copy(self, share_model: bool = False) -> SwimPhysics:
        new = super().copy(share_model=share_model)
        new._configure(self._config)
        return new

    def __getstate__(self):
        # Not the raw MjData: its pickle would copy the native plugin's data pointer (two owners,
        # a double free). The configuration plus the full integration state rebuild it exactly.
        state = np.empty(mj.mj_stateSize(self.model.ptr, _STATE))
        mj.mj_getState(self.model.ptr, self.data.ptr, state, _STATE)
        return (self._config, state)

    def __setstate__(self, state):
        config, values = state
        fresh = type(self).build(config["spec"], config["medium"], config["depth"],
                                 config["dt"], config["v_eps"], config["stepper"],
                                 config["record_power"])
        super().__setstate__(fresh.data)
        self._configure(config)
        mj.mj_setState(self.model.ptr, self.data.ptr, values, _STATE)
        mj.mj_forward(self.model.ptr, self.data.ptr)

    # --- configuration ----------------------------------------------------------------------
    @property
    def spec(self) -> BodySpec:
        """The body (:class:`~sandfish.models.BodySpec`: segment sizes, masses, servos)."""
        return self._config["spec"]

    @property
    def medium(self) -> Medium:
        """The granular medium (:class:`~sandfish.media.Medium`)."""
        return self._config["medium"]

    @property
    def depth(self) -> float:
        """Depth of the body's mid-plane below the bed's free surface, m."""
        return self._config["depth"]

    @property
    def n_segments(self) -> int:
        return self.spec.n_segments

    @property
    def stepper_kind(self) -> str:
        """"native" (C step, engine plugin) or "python" (:class:`ImplicitStepper`)."""
        return self._config["stepper"]

    @property
    def stepper(self):
        """The stepper of the current ``data`` (built on first use, rebuilt after a reload)."""
        raw_model, raw_data = self.model.ptr, self.data.ptr
        if self._stepper is None or self._stepper.data is not raw_data:
            self._stepper = make_stepper(self.stepper_kind, raw_model, raw_data, self.medium,
                                         self.depth, self._config["v_eps"], self.timestep())
        return self._stepper

    @property
    def granular(self) -> GranularForce:
        """The Python granular force model (:class:`~sandfish.granular.GranularForce`): the
        stepper's own on the Python path, the plugin's reference twin on the native path."""
        stepper = self.stepper
        if isinstance(stepper, ImplicitStepper):
            return stepper.granular
        if self._granular is None or self._granular.model is not self.model.ptr:
            self._granular = GranularForce(self.model.ptr, self.medium, z_surface=self.depth,
                                           v_eps=self._config["v_eps"])
        return self._granular

    # --- stepping ---------------------------------------------------------------------------
    def step(self, nstep: int = 1) -> None:
        """Advance ``nstep`` physics substeps of ``timestep()`` s (one control step).

        Per substep: in gait mode the joint targets ``beta + (kv/kp) beta'`` at that substep's
        wave phase ``phi_0 + 2 pi f k dt`` (rate feed-forward, as :func:`sandfish.swim.simulate`;
        evaluated for all substeps at once, the parameters being held); in joints mode the
        held targets of :meth:`set_joint_targets`. Then one implicit step with the granular force
        of the substep's own state, and the phase advances by ``2 pi f dt``. Afterwards derived
        quantities are refreshed (``mj_forward``) and the step's mean CoM velocity and
        mechanical work are recorded (:meth:`step_velocity`, :meth:`step_power`).

        Raises:
          sandfish.stepper.SimulationError: NaN/Inf state or a MuJoCo warning.
        """
        stepper = self.stepper
        model, data_ptr = self.model.ptr, self.data.ptr
        u = data_ptr.userdata
        dt = self.timestep()
        mj.mj_forward(model, data_ptr)
        u[_X0:_Y0 + 1] = self.named.data.subtree_com["segment_0"][:2]
        gait_on = u[_GAIT_ON] > 0.5
        phase0 = float(u[_PHASE])
        dphase = _TWO_PI * float(u[_FREQ]) * dt
        if gait_on:
            # the controller at every substep's phase (parameters are held within the step)
            params = u[_AMP:_FREQ + 1].copy()
            phases = phase0 + dphase * np.arange(nstep)
            n = self.n_segments
            targets = (self.GAIT.angles(phases, params, n)
                       + self._lead * self.GAIT.rates(phases, params, n))
        work = 0.0
        with self.check_invalid_state():
            if self.stepper_kind == "native" and not self._config["record_power"]:
                # one compiled call for the whole control step, one control row per substep
                stepper.run_controls(targets if gait_on else None, nstep)
            else:
                for k in range(nstep):
                    stepper.step(targets[k] if gait_on else None)
                    if self._config["record_power"]:
                        # |servo torque x joint speed| at the substep's start state
                        work += float(np.sum(np.abs(data_ptr.actuator_force
                                                    * data_ptr.actuator_velocity))) * dt
            if gait_on:
                u[_PHASE] = phase0 + dphase * nstep
            u[_PHASE] = math.fmod(u[_PHASE], _TWO_PI)
            check_warnings(data_ptr)
            mj.mj_forward(model, data_ptr)
        u[_WORK] = work
        u[_DURATION] = nstep * dt

    def set_gait(self, params) -> None:
        """Drive the joints by the gait controller with ``params`` (see :attr:`GAIT`) from the
        next step on. The wave phase carries on where it is (phase-continuous)."""
        p = self.GAIT.check(params)
        u = self.data.userdata
        u[_GAIT_ON] = 1.0
        u[_AMP:_FREQ + 1] = p

    def set_joint_targets(self, targets) -> None:
        """Hold the servo targets ``targets`` (N-1,), rad, for the next step (joints mode);
        ValueError if one lies outside the actuators' ``ctrlrange``."""
        q = np.asarray(targets, dtype=float)
        if q.shape != (self.n_segments - 1,):
            raise ValueError(f"joint targets must have shape ({self.n_segments - 1},), "
                             f"got {q.shape}")
        lo, hi = self.named.model.actuator_ctrlrange[self._motors].T
        bad = ~(np.isfinite(q) & (q >= lo) & (q <= hi))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(f"joint target {i} (motor_{i}) must lie in [{lo[i]:g}, {hi[i]:g}] "
                             f"rad, got {q[i]!r}")
        self.data.userdata[_GAIT_ON] = 0.0
        self.named.data.ctrl[self._motors] = q

    def set_wave_phase(self, phase: float) -> None:
        """Set the controller's wave phase, rad in [0, 2 pi)."""
        self.data.userdata[_PHASE] = _check_real("phase", phase, 0.0, _TWO_PI, "rad")

    def set_pose(self, joint_angles, joint_velocities=None) -> None:
        """Put the body at the origin with ``joint_angles`` (N-1,) rad and the mean axis along
        world +x (as :func:`sandfish.swim.simulate` starts), at rest apart from
        ``joint_velocities`` (rad/s, default 0). Refreshes derived quantities."""
        q = np.asarray(joint_angles, dtype=float)
        qd = np.zeros_like(q) if joint_velocities is None else np.asarray(joint_velocities,
                                                                          dtype=float)
        named = self.named.data
        named.qpos[["root_x", "root_y"]] = 0.0
        named.qvel[["root_x", "root_y", "root_yaw"]] = 0.0
        named.qpos[self._joints] = q
        named.qvel[self._joints] = qd
        named.qpos["root_yaw"] = -self._mean_offset(q)
        self.forward()

    # --- documented quantities --------------------------------------------------------------
    def com_position(self) -> np.ndarray:
        """(3,) centre of mass of the body, world frame, m."""
        return self.named.data.subtree_com["segment_0"].copy()

    def com_velocity(self) -> np.ndarray:
        """(3,) instantaneous centre-of-mass velocity, world frame, m/s."""
        mj.mj_subtreeVel(self.model.ptr, self.data.ptr)
        return self.named.data.subtree_linvel["segment_0"].copy()

    def step_velocity(self) -> np.ndarray:
        """(2,) mean centre-of-mass velocity (x, y) over the latest :meth:`step`, world frame,
        m/s: displacement / duration (zeros before the first step of an episode)."""
        u = self.data.userdata
        if u[_DURATION] <= 0.0:
            return np.zeros(2)
        return (self.com_position()[:2] - u[_X0:_Y0 + 1]) / u[_DURATION]

    def step_power(self) -> float:
        """Mean mechanical power of the servos over the latest :meth:`step`, W:
        ``sum_j |tau_j q'_j|`` (servo torque times joint speed, each substep's start state),
        time-averaged. Negative work is counted as cost (the servos cannot recover it).

        Raises:
          RuntimeError: the physics was built without ``record_power`` (only the
            ``swim_efficiently`` task records it).
        """
        if not self._config["record_power"]:
            raise RuntimeError("step_power needs a physics built with record_power=True "
                               "(the swim_efficiently task)")
        u = self.data.userdata
        return float(u[_WORK] / u[_DURATION]) if u[_DURATION] > 0.0 else 0.0

    def head_heading(self) -> float:
        """Yaw of the head segment's forward (local +x) axis from world +x, rad in (-pi, pi]."""
        x_axis = self.named.data.xmat["segment_0"].reshape(3, 3)[:, 0]
        return float(math.atan2(x_axis[1], x_axis[0]))

    def mean_heading(self) -> float:
        """Yaw of the body's mean axis (length-weighted mean segment direction), rad in
        (-pi, pi]: the swimming direction of an undulating body."""
        raw = float(self.named.data.qpos["root_yaw"][0]) + self._mean_offset(self.joint_angles())
        return float(math.atan2(math.sin(raw), math.cos(raw)))

    def _mean_offset(self, q) -> float:
        seg = np.concatenate([[0.0], np.cumsum(q)])
        return float(np.sum(seg * self._lengths) / np.sum(self._lengths))

    def joint_angles(self) -> np.ndarray:
        """(N-1,) hinge angles ``joint_0 .. joint_{N-2}``, head first, rad (positive turns the
        child segment counter-clockwise about +z)."""
        return self.named.data.qpos[self._joints].copy()

    def joint_velocities(self) -> np.ndarray:
        """(N-1,) hinge angular velocities, rad/s."""
        return self.named.data.qvel[self._joints].copy()

    def segment_forces(self) -> SegmentForces:
        """Granular force on every segment at the current state, world frame, N (and its
        parts, :class:`~sandfish.granular.SegmentForces`; index i = ``segment_i``)."""
        return self.granular.forces(self.data.ptr)

    def wave_phase(self) -> float:
        """The gait controller's wave phase, rad in [0, 2 pi): the paper's ``2 pi f t``,
        integrated as ``2 pi f dt`` per substep so it stays continuous when f changes."""
        return float(math.fmod(self.data.userdata[_PHASE], _TWO_PI))

    def gait_parameters(self) -> np.ndarray:
        """(3,) the gait parameters in force, in :attr:`GAIT`'s order and units."""
        return self.data.userdata[_AMP:_FREQ + 1].copy()

    def gait_active(self) -> bool:
        """True in gait mode (joint targets from the controller), False for held targets."""
        return bool(self.data.userdata[_GAIT_ON] > 0.5)

    def body_length(self) -> float:
        """Snout to tail tip, m."""
        return self.spec.length

    def body_mass(self) -> float:
        """Total mass, kg."""
        return self.spec.mass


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
        self.target_speed = _check_real("target_speed", target_speed, 0.0, 10.0, "m/s",
                                        lo_open=True)
        self.initial_phase = (None if initial_phase is None
                              else _check_real("initial_phase", initial_phase, 0.0, _TWO_PI,
                                               "rad"))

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
        physics.data.userdata[[_WORK, _DURATION]] = 0.0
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
        self.cot_ref = _check_real("cot_ref", cot_ref, 0.0, 1e4, "", lo_open=True)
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


def make_environment(physics: SwimPhysics, task: Swim, time_limit: float,
                     control_timestep: float, environment_kwargs=None) -> control.Environment:
    """``control.Environment`` with the checked time limit and control timestep (s)."""
    time_limit = _check_real("time_limit", time_limit, 0.0, 1e6, "s", lo_open=True)
    kwargs = dict(environment_kwargs or {})
    if "n_sub_steps" in kwargs:
        raise ValueError("environment_kwargs: set control_timestep (s), not n_sub_steps")
    control_timestep = _check_real("control_timestep",
                                   kwargs.pop("control_timestep", control_timestep),
                                   physics.timestep(), 1.0, "s")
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
    depth = _check_real("depth", depth, half, 1.0, "m (the body's half height to 1 m)")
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
    physics: type
    medium: str
    initial_gait: tuple[float, float, float]
    control_timestep: float
    time_limit: float
    cot_ref: float

    def default_target_speed(self, spec: BodySpec) -> float:
        """0.5 body lengths per cycle at the highest frequency the gait allows, m/s: above the
        paper's best (0.41 bl/cycle sandfish, 0.28 robot; figure 7), so the reward does not
        saturate within the gaits the paper studies."""
        return 0.5 * self.physics.GAIT.high[2] * spec.length

    def environment(self, task_name: str, *, time_limit=None, random=None,
                    action_mode: str = "gait", medium=None, packing: str = "LP", depth=None,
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
            task = Swim(gait, action_mode, start, speed, initial_phase, random)
        else:
            task = SwimEfficiently(gait, action_mode, start, speed,
                                   self.cot_ref if cot_ref is None else cot_ref, spec.mass,
                                   initial_phase, random)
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


def register_tasks(suite, domain: Domain, args_doc: str, cot_note: str, **defaults):
    """Add the domain's ``swim`` and ``swim_efficiently`` factories to ``suite`` (tagged
    "benchmarking"); ``cot_note`` says what the default ``cot_ref`` means. Returns both."""
    swim = domain.factory("swim", "Swim along world +x as fast as possible: reward "
                          "``clip(v / v*, 0, 1)``.\n" + args_doc, **defaults)
    efficient = domain.factory(
        "swim_efficiently", "Swim along +x at v* for little servo power: reward "
        "``clip(v / v*, 0, 1) / (1 + P / P*)``, P* = cot_ref m g v* (default cot_ref "
        f"{domain.cot_ref:g}: {cot_note}).\n" + args_doc, **defaults)
    return suite.add("benchmarking")(swim), suite.add("benchmarking")(efficient)
