"""Swimming simulation: a MuJoCo body undulating in a granular medium, measured like the paper.

:func:`simulate` builds the body (:mod:`sandfish.models`), drives its joint servos with the
paper's gait (eq. 4.1 for the sandfish, eq. 4.2 for the robot, :mod:`sandfish.kinematics`),
applies the granular resistive force to every segment at every physics step
(:mod:`sandfish.granular`) and integrates with the stable implicit step
(:mod:`sandfish.stepper`). It then measures what the paper measures: the average forward speed
over whole cycles after a start-up transient, the wavelength and amplitude fitted to the
simulated midline, the wave efficiency ``eta = v_x / (f lambda)``, the speed per cycle in body
lengths, the yaw amplitude and the lateral oscillation of the centre of mass.

:func:`simulate_inertia_free` runs the same body, gait and force law through the inertia-free
swimmer (:mod:`sandfish.inertia_free`) and reports the same metrics.

Frames and units: world frame, z up, SI. The body starts straight along +x (head at +x) in the
gait's t = 0 shape, its segment centres at z = 0, below a free surface at ``z = depth``.
"""

from __future__ import annotations

import dataclasses
import math
import time as _time

import mujoco
import numpy as np

from sandfish import kinematics, models, native
from sandfish.granular import DEFAULT_V_EPS, GranularForce
from sandfish.inertia_free import PlanarBody, planar_shape
from sandfish.inertia_free import swim as _inertia_free_swim
from sandfish.media import get_medium
from sandfish.stepper import DEFAULT_DT, ImplicitStepper
from sandfish.validation import check_choice, check_in_range, check_positive

__all__ = ["SwimResult", "simulate", "simulate_inertia_free", "default_depth", "BODIES"]

BODIES = ("sandfish", "robot")

_SAMPLES_PER_CYCLE = 24  # midline / pose samples per cycle for the fits


@dataclasses.dataclass
class SwimResult:
    """A swimming run and what was measured on it.

    Attributes:
      time: (T,) sample times, s.
      com: (T, 3) centre of mass, world frame, m.
      heading: (T,) yaw of the body's mean axis (length-weighted mean segment direction), rad.
      joint_angles: (T, N-1) measured hinge angles, rad.
      snout: (T, 2) world (x, y) of the snout tip, m.
      window: (t_start, t_end) of the whole cycles averaged over, s.
      v_x: mean forward (+x) speed of the centre of mass over the window, m/s.
      wavelength: lambda fitted to the simulated midline (mean over the window samples), m.
      amplitude: A fitted to the simulated midline, m.
      xi_fitted: periods on the body fitted to the midline.
      eta: v_x / (f lambda).
      speed_per_cycle: v_x / (f L), body lengths per cycle.
      yaw_amplitude_deg: half peak-to-peak heading over the window, degrees.
      lateral_amplitude: half peak-to-peak of the lateral CoM excursion (linear drift removed), m.
      tracking_error_rms_deg: RMS of measured minus commanded joint angles over the window.
      wall_time_s: wall-clock time of the run, s. steps: physics steps taken.
      parameters: the run's parameters.
      segment_lengths: (N,) segment lengths, head first, m.
    """

    time: np.ndarray
    com: np.ndarray
    heading: np.ndarray
    joint_angles: np.ndarray
    snout: np.ndarray
    window: tuple[float, float]
    v_x: float
    wavelength: float
    amplitude: float
    xi_fitted: float
    eta: float
    speed_per_cycle: float
    yaw_amplitude_deg: float
    lateral_amplitude: float
    tracking_error_rms_deg: float
    wall_time_s: float
    steps: int
    parameters: dict
    segment_lengths: np.ndarray

    @property
    def a_over_lambda_fitted(self) -> float:
        return self.amplitude / self.wavelength

    def metrics(self) -> dict:
        """Scalar results, JSON-ready."""
        return {
            "eta": self.eta,
            "v_x": self.v_x,
            "speed_per_cycle": self.speed_per_cycle,
            "lambda": self.wavelength,
            "amplitude": self.amplitude,
            "a_over_lambda_fitted": self.a_over_lambda_fitted,
            "xi_fitted": self.xi_fitted,
            "yaw_amplitude_deg": self.yaw_amplitude_deg,
            "lateral_amplitude": self.lateral_amplitude,
            "tracking_error_rms_deg": self.tracking_error_rms_deg,
            "wall_time_s": self.wall_time_s,
            "steps": self.steps,
        }

    def params(self) -> dict:
        return dict(self.parameters)

    def world_midlines(self) -> np.ndarray:
        """(T, M, 2) midline points from snout to tail tip in the world frame, m."""
        lengths = self.segment_lengths
        head_yaw = self.head_yaw
        lines = np.stack([kinematics.midline(q, lengths, head_angle=float(h))
                          for q, h in zip(self.joint_angles, head_yaw, strict=True)])
        return lines + self.snout[:, None, :]

    @property
    def head_yaw(self) -> np.ndarray:
        """(T,) yaw of the head segment, rad."""
        lengths = self.segment_lengths
        return self.heading - _mean_axis_angle(np.zeros(self.heading.size), self.joint_angles,
                                               lengths)

    def as_dict(self) -> dict:
        return {**self.params(), **self.metrics()}


def default_depth(spec) -> float:
    """Default depth (m) of the body's mid-plane below the free surface: the model's burial depth.

    Sandfish: the force fits' reference depth; robot: 4 cm from its top (section 4.2) plus half
    its height. Both are :attr:`sandfish.models.BodySpec.burial_depth`, the depth the exported
    scenes draw the bed at.
    """
    return float(spec.burial_depth)


@dataclasses.dataclass(frozen=True)
class _Gait:
    """The commanded joint angles and rates of a run."""

    body: str
    a_over_lambda: float
    frequency: float
    xi: float
    n_segments: int
    beta_0: float | None

    def angles(self, t):
        if self.body == "robot":
            return kinematics.robot_joint_angles(t, self.beta_0, self.xi, self.frequency,
                                                 self.n_segments)
        return kinematics.sandfish_joint_angles(t, self.a_over_lambda, self.frequency,
                                                self.n_segments, xi=self.xi)

    def rates(self, t):
        if self.body == "robot":
            return kinematics.robot_joint_velocities(t, self.beta_0, self.xi, self.frequency,
                                                     self.n_segments)
        return kinematics.sandfish_joint_velocities(t, self.a_over_lambda, self.frequency,
                                                    self.n_segments, xi=self.xi)


def _resolve(body, medium, a_over_lambda, frequency, xi, cycles, transient_cycles, shape,
             n_segments, depth, dt, v_eps):
    check_choice("body", body, BODIES)
    med = get_medium(medium)
    a = float(check_in_range("a_over_lambda", a_over_lambda, 0.0, 0.6, lo_open=True))
    f = float(check_in_range("frequency", frequency, 0.0, 20.0, lo_open=True, unit="Hz"))
    xi = float(check_in_range("xi", xi, 0.1, 3.0))
    check_in_range("cycles", cycles, 0.5, 1000.0)
    check_in_range("transient_cycles", transient_cycles, 0.0, 100.0)
    check_in_range("dt", dt, 1e-7, 1e-3, unit="s")
    check_positive("v_eps", v_eps, unit="m/s")
    build_kw = {"n_segments": n_segments}
    if body == "sandfish":
        build_kw["shape"] = shape or "tapered"
    elif shape not in (None, "uniform"):
        raise ValueError(f"shape must be 'uniform' (or omitted) for the robot, got {shape!r}")
    spec = models.body_spec(body, **build_kw)
    n = int(spec.n_segments)
    if depth is None:
        depth = default_depth(spec)
    depth = check_positive("depth", depth, unit="m")
    beta_0 = kinematics.robot_beta0_for(a, xi, n) if body == "robot" else None
    gait = _Gait(body, a, f, xi, n, beta_0)
    # The implicit step has no joint-limit constraints: refuse a gait the joints cannot follow
    # (e.g. the paper's robot beyond xi ~ 1.3, section 6) instead of failing mid-run.
    phases = np.linspace(0.0, 1.0 / f, 64, endpoint=False)
    peak = float(np.max(np.abs(gait.angles(phases))))
    limit = float(spec.servo.ctrl_range)
    if peak > limit:
        raise ValueError(
            f"a_over_lambda = {a:g}, xi = {xi:g} needs joint angles up to {math.degrees(peak):.1f}"
            f" deg at n_segments = {n}, beyond the {body}'s joint range of "
            f"+-{math.degrees(limit):.0f} deg")
    return med, spec, build_kw, gait, depth


def _params(body, med, a, f, xi, cycles, transient, build_kw, spec, depth, dt, v_eps, seed,
            method, recoil, dive_angle_deg=0.0, head_stress_factor=1.0):
    return {"body": body, "medium": med.name, "a_over_lambda": a, "frequency": f, "xi": xi,
            "cycles": float(cycles), "transient_cycles": float(transient),
            "shape": build_kw.get("shape", "uniform"), "n_segments": int(spec.n_segments),
            "depth": float(depth), "dt": float(dt), "v_eps": float(v_eps), "seed": int(seed),
            "method": method, "recoil": bool(recoil), "dive_angle_deg": dive_angle_deg,
            "head_stress_factor": head_stress_factor}


def _mean_axis_angle(heading_head, joint_angles, lengths):
    """Length-weighted mean segment direction (rad) from head yaw and hinge angles."""
    seg = heading_head[..., None] + np.concatenate(
        [np.zeros(joint_angles.shape[:-1] + (1,)), np.cumsum(joint_angles, axis=-1)], axis=-1)
    return np.sum(seg * lengths, axis=-1) / np.sum(lengths)


def _midline_fit(joint_angles, lengths):
    fits = [kinematics.fit_sinusoid(kinematics.midline(q, lengths, points_per_segment=4))
            for q in joint_angles]
    return (float(np.mean([ft.wavelength for ft in fits])),
            float(np.mean([ft.amplitude for ft in fits])),
            float(np.mean([ft.xi for ft in fits])))


def _lateral_amplitude(t, y):
    coef = np.polyfit(t - t[0], y, 1)
    return float(0.5 * np.ptp(y - np.polyval(coef, t - t[0])))


def simulate(body: str = "sandfish", medium="glass-3mm-lp", a_over_lambda: float = 0.22,
             frequency: float = 2.0, xi: float = 1.0, cycles: float = 2.0,
             transient_cycles: float = 1.0, shape: str | None = None,
             n_segments: int | None = None, depth: float | None = None, dt: float = DEFAULT_DT,
             v_eps: float = DEFAULT_V_EPS, seed: int = 0,
             dive_angle_deg: float = 0.0, head_stress_factor: float = 1.0,
             use_native: bool | None = None) -> SwimResult:
    """Simulate swimming in MuJoCo and measure it.

    Args:
      body: "sandfish" (50-segment lizard, eq. 4.1 gait) or "robot" (N-segment servo robot,
        eq. 4.2 gait with beta_0 chosen for ``a_over_lambda``).
      medium: preset name or :class:`~sandfish.media.Medium`.
      a_over_lambda: commanded A/lambda, in (0, 0.6].
      frequency: wave frequency f, Hz, in (0, 20].
      xi: periods on the body, in [0.1, 3].
      cycles: whole cycles averaged over after ``transient_cycles`` of start-up.
      shape: sandfish "tapered" (default) or "uniform"; the robot is uniform.
      n_segments: segments (default 50 for the sandfish, 7 for the robot).
      depth: depth of the body's centre below the free surface, m (default: the model's
        burial depth, :func:`default_depth`).
      dt: physics timestep, s (default 1e-4, the implicit step's).
      v_eps: speed regularisation of the granular force, m/s.
      seed: recorded for sweeps; the run itself is deterministic (no random input).
      dive_angle_deg: tilt of the swimming plane, head down, in [-60, 60] deg (section 7: the
        sandfish "constrained in a plane at 22 deg"); the force then grows along the body with
        depth, and gravity is compensated (the bed holds the body). Speeds are measured in the
        plane.
      head_stress_factor: factor on the leading-face (head) force, in [0, 10] (section 7: 1.5
        for the 22 deg dive).
      use_native: the compiled plugin and implicit step (:mod:`sandfish.native`; the same
        numbers as the Python path to ~1e-12); None (default) uses it where it builds, else
        the Python path with one warning; False forces the Python reference; True requires it.
    Raises:
      ValueError: a parameter out of range (named in the message).
      sandfish.stepper.SimulationError: the run went unstable or MuJoCo warned.
      sandfish.native.NativeUnavailable: ``use_native=True`` where it cannot be built.
    """
    med, spec, build_kw, gait, depth = _resolve(body, medium, a_over_lambda, frequency, xi,
                                                cycles, transient_cycles, shape, n_segments,
                                                depth, dt, v_eps)
    hsf = float(check_in_range("head_stress_factor", head_stress_factor, 0.0, 10.0))
    head_drag = float(spec.head_drag) * hsf
    pitch = math.radians(float(check_in_range("dive_angle_deg", dive_angle_deg, -60.0, 60.0,
                                              unit="deg")))
    t_wall = _time.perf_counter()
    if use_native is None:
        use_native = native.load() is not None
    if use_native:
        model = native.granular_model(body, med, z_surface=depth, v_eps=v_eps,
                                      head_drag=head_drag, root="planar",
                                      dive_angle_deg=dive_angle_deg, **build_kw)
        data = mujoco.MjData(model)
        stepper = native.NativeImplicitStepper(model, data, dt=dt)
    else:
        model = models.build_model(body, root="planar", dive_angle_deg=dive_angle_deg,
                                   **build_kw)
        data = mujoco.MjData(model)
        granular = GranularForce(model, med, z_surface=depth, v_eps=v_eps, head_drag=head_drag)
        stepper = ImplicitStepper(model, data, granular, dt=dt)
    # world -> swimming-plane coordinates (the plane is pitched head-down by the dive angle)
    plane = np.array([[math.cos(pitch), 0.0, -math.sin(pitch)], [0.0, 1.0, 0.0],
                      [math.sin(pitch), 0.0, math.cos(pitch)]])

    hinge_q = np.array([model.jnt_qposadr[model.joint(f"joint_{i}").id]
                        for i in range(gait.n_segments - 1)])
    hinge_v = np.array([model.jnt_dofadr[model.joint(f"joint_{i}").id]
                        for i in range(gait.n_segments - 1)])
    yaw_q = model.jnt_qposadr[model.joint("root_yaw").id]
    actuators = np.array([model.actuator(f"motor_{i}").id for i in range(gait.n_segments - 1)])
    ctrl = np.zeros(model.nu)

    # start in the gait's t = 0 shape and rates, so the servos need no start-up jerk, with the
    # body's mean axis (not its head) along +x: the head of a single-period wave is 54 deg off
    # the mean axis at A/lambda = 0.22, and a head-along-x start swims off at that angle
    lengths = np.asarray(spec.segment_lengths, dtype=float)
    q0 = gait.angles(0.0)
    data.qpos[hinge_q] = q0
    data.qvel[hinge_v] = gait.rates(0.0)
    data.qpos[yaw_q] = -float(_mean_axis_angle(np.zeros(()), q0, lengths))

    # Position servo with rate feed-forward: commanding beta + (kv/kp) beta' turns MuJoCo's
    # kp (ctrl - q) - kv q' into kp (beta - q) + kv (beta' - q'), so the servo's damping
    # causes no phase lag; what remains of the tracking error is the load over kp.
    lead = float(spec.servo.kv) / float(spec.servo.kp)

    def control(t):
        ctrl[actuators] = gait.angles(t) + lead * gait.rates(t)
        return ctrl

    def advance(duration):
        if not use_native:
            stepper.run(duration, control)
            return
        t = data.time + dt * np.arange(int(round(duration / dt)))  # the same gait, vectorised
        rows = np.zeros((t.size, model.nu))
        rows[:, actuators] = gait.angles(t) + lead * gait.rates(t)
        stepper.run_controls(rows)

    period = 1.0 / gait.frequency
    total = (transient_cycles + cycles) * period
    n_samples = int(round((transient_cycles + cycles) * _SAMPLES_PER_CYCLE))
    sample_dt = total / n_samples
    root_body = model.body("segment_0").id
    times, coms, yaws, joints, commanded, snouts = [], [], [], [], [], []
    head_half = 0.5 * float(spec.segment_lengths[0])

    def record():
        mujoco.mj_forward(model, data)
        times.append(data.time)
        coms.append(plane @ data.subtree_com[root_body])
        yaws.append(data.qpos[yaw_q])
        joints.append(data.qpos[hinge_q].copy())
        commanded.append(gait.angles(data.time))
        x_axis = data.xmat[root_body].reshape(3, 3)[:, 0]
        snouts.append((plane @ (data.xpos[root_body] + head_half * x_axis))[:2])

    record()
    for k in range(1, n_samples + 1):
        advance(k * sample_dt - data.time)
        record()
    wall = _time.perf_counter() - t_wall

    return _measure(np.array(times), np.array(coms), np.array(yaws), np.array(joints),
                    np.array(commanded), np.array(snouts), spec, gait, transient_cycles, wall,
                    stepper.steps,
                    _params(body, med, gait.a_over_lambda, gait.frequency, gait.xi, cycles,
                            transient_cycles, build_kw, spec, depth, dt, v_eps, seed, "mujoco",
                            True, float(dive_angle_deg), hsf))


def _measure(times, coms, head_yaw, joints, commanded, snouts, spec, gait, transient_cycles,
             wall, steps, params) -> SwimResult:
    period = 1.0 / gait.frequency
    lengths = np.asarray(spec.segment_lengths, dtype=float)
    t0 = times[0] + transient_cycles * period
    window = times >= t0 - 1e-9
    tw, cw = times[window], coms[window]
    heading = _mean_axis_angle(head_yaw, joints, lengths)
    # forward = the mean heading over the window (world +x for a body that does not turn)
    mean_heading = float(np.mean(heading[window]))
    forward = np.array([math.cos(mean_heading), math.sin(mean_heading)])
    v_x = float((cw[-1, :2] - cw[0, :2]) @ forward / (tw[-1] - tw[0]))
    wavelength, amplitude, xi_fit = _midline_fit(joints[window], lengths)
    eta = v_x / (gait.frequency * wavelength)
    track = np.degrees(np.sqrt(np.mean((joints[window] - commanded[window]) ** 2)))
    return SwimResult(
        time=times, com=coms, heading=heading, joint_angles=joints, snout=snouts,
        window=(float(tw[0]), float(tw[-1])), v_x=v_x, wavelength=wavelength,
        amplitude=amplitude, xi_fitted=xi_fit, eta=float(eta),
        speed_per_cycle=v_x / (gait.frequency * float(np.sum(lengths))),
        yaw_amplitude_deg=float(np.degrees(0.5 * np.ptp(heading[window]))),
        lateral_amplitude=_lateral_amplitude(tw, cw[:, 1]),
        tracking_error_rms_deg=float(track), wall_time_s=float(wall), steps=int(steps),
        parameters=params, segment_lengths=lengths)


def simulate_inertia_free(body: str = "sandfish", medium="glass-3mm-lp",
                          a_over_lambda: float = 0.22, frequency: float = 2.0, xi: float = 1.0,
                          cycles: float = 2.0, shape: str | None = None,
                          n_segments: int | None = None, depth: float | None = None,
                          v_eps: float = DEFAULT_V_EPS, recoil: bool = True,
                          steps_per_cycle: int = 240, seed: int = 0) -> SwimResult:
    """The same run through the inertia-free swimmer (zero net force and torque at every instant).

    ``recoil=False`` holds yaw and lateral motion, as the paper's RFT assumes. The body follows
    the commanded shape exactly (no servo tracking error); the wavelength is fitted to that
    shape's midline as in :func:`simulate`. Other arguments as in :func:`simulate`.
    """
    med, spec, build_kw, gait, depth = _resolve(body, medium, a_over_lambda, frequency, xi,
                                                cycles, 0.0, shape, n_segments, depth,
                                                DEFAULT_DT, v_eps)
    if steps_per_cycle % _SAMPLES_PER_CYCLE:
        raise ValueError(f"steps_per_cycle must be a multiple of {_SAMPLES_PER_CYCLE}, "
                         f"got {steps_per_cycle}")
    t_wall = _time.perf_counter()
    planar = PlanarBody.from_spec(spec)
    period = 1.0 / gait.frequency
    n_samples = int(round(cycles * _SAMPLES_PER_CYCLE))
    sample_t = np.arange(n_samples + 1) * (period / _SAMPLES_PER_CYCLE)
    joints = gait.angles(sample_t)
    wavelength, _, _ = _midline_fit(joints, planar.lengths)
    run = _inertia_free_swim(planar, gait.angles, gait.frequency, wavelength, med, cycles=cycles,
                             steps_per_cycle=steps_per_cycle, depth=depth, v_eps=v_eps,
                             recoil=recoil)
    wall = _time.perf_counter() - t_wall
    idx = np.arange(0, run.time.size, steps_per_cycle // _SAMPLES_PER_CYCLE)
    joints = gait.angles(run.time[idx])
    com = np.concatenate([run.com[idx], np.zeros((idx.size, 1))], axis=1)
    # run.heading is the mean-axis yaw; _measure adds the mean hinge offset to a head yaw
    head_yaw = run.heading[idx] - _mean_axis_angle(np.zeros(idx.size), joints, planar.lengths)
    snout_shape = np.array([planar_shape(planar, q)[2][0] for q in joints])
    c, s = np.cos(run.heading[idx]), np.sin(run.heading[idx])
    snouts = com[:, :2] + np.stack([c * snout_shape[:, 0] - s * snout_shape[:, 1],
                                    s * snout_shape[:, 0] + c * snout_shape[:, 1]], axis=-1)
    return _measure(run.time[idx], com, head_yaw, joints, joints, snouts, spec, gait, 0.0, wall,
                    int(run.time.size), _params(body, med, gait.a_over_lambda, gait.frequency,
                                                gait.xi, cycles, 0.0, build_kw, spec, depth,
                                                0.0, v_eps, seed, "inertia_free", recoil))
