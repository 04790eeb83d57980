"""The rod law measured on a body swimming in the DEM: eq. 20 refitted to its own segments.

Resistive force theory (section 3) gives each body element the force of the lone rod of
table S3 at the element's angle psi between velocity and axis, scaled by its area and depth.
A body swimming in the DEM (:mod:`sandfish.dem.coupled`) records, per sampled exchange and
segment, the DEM's force, velocity, axis and depth (:meth:`DemSwim.segment_records`), and its
poses (:class:`sandfish.swim.PoseRecorder`). From these, :func:`states_of_records` rebuilds the
body's MuJoCo state at every record (joint angles and yaw from the poses, the root from the
snout, the velocities from the segments' recorded velocities by least squares), and
:func:`rft_at_records` evaluates the project's RFT force (:class:`sandfish.granular.force.
GranularForce`, the force the MuJoCo-RFT swimmer feels) there: the DEM and the RFT, per segment
in the same state.

:func:`fit_swim_law` then refits the law to the DEM:

* the side law (eq. 20: C_S, C_F, C_L, gamma; :func:`sandfish.media.fit_force_law`) to the
  segments where the RFT puts no end-cap force. Each record in the segment's own frame: the
  axis a (v . a >= 0) and the in-plane normal w (v . w >= 0); F_par = -F . a and
  F_perp = -F . w, divided by what the RFT multiplies the rod's law by there (its side force
  over the rod law's: area, depth and rate factor), so that the numbers are the rod's (N);
* one factor on the medium's end-cap law (every exposed leading face, the head's above all):
  least squares of the RFT's cap force against what the DEM puts on those segments beyond
  their sides' share under the refitted side law.

The result is a :class:`sandfish.media.Medium`, usable wherever a medium is
(``Scenario(medium=...)``, ``sandfish swim --medium-file``): the RFT at its own cost with the
force law the swimming body met in the DEM instead of the lone rod's. If the RFT's locality
held, that medium would swim other gaits and bodies in the same bed as the DEM does
(:mod:`sandfish.experiments.dem_swim_report` checks it on runs it was not fitted to).

Two corrections of table S3's law, at the same cost, are fitted to a run's DEM eta instead of
its forces: one factor on the sides' law, the head's kept (:func:`fit_body_scale`, the form of
the paper's own, section 5), and, the sides halved, one factor on the end-cap law of every
leading face in place of the model's head drag (:func:`fit_face_factor`,
:func:`face_corrected`), the one that carries over between the sandfish's two heads.

Frames and units: MuJoCo's world frame of the coupled run (body mid-plane at z = 0, the free
surface at z = depth), SI; angles in rad.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np

from sandfish.granular.force import GranularForce
from sandfish.media import FitReport, ForceFit, Medium, fit_force_law
from sandfish.scenario import Scenario

__all__ = ["RecordStates", "states_of_records", "RftAtRecords", "rft_at_records", "SwimLaw",
           "fit_swim_law", "PAPER_BODY_SCALE", "body_scaled", "fit_body_scale",
           "COMPARISON_PSI", "side_law_ratios", "face_corrected", "face_factor_medium",
           "fit_face_factor"]

_RECORD_KEYS = ("time", "depth", "velocity", "force", "axis")
_POSE_KEYS = ("time", "head_yaw", "joint_angles", "snout")


@dataclasses.dataclass(frozen=True)
class RecordStates:
    """The MuJoCo state of the body at every record: ``qpos`` (T, nq), ``qvel`` (T, nv), and
    ``velocity_error`` (m/s), the largest difference between the rebuilt and the recorded
    segment velocities (zero up to round-off when the records are consistent)."""

    qpos: np.ndarray
    qvel: np.ndarray
    velocity_error: float


def _body_model(scenario: Scenario):
    from sandfish.swim import bare_body  # (sandfish.swim imports the DEM lazily)

    return bare_body(scenario)


def _check(records: dict, poses: dict) -> None:
    missing = [f"records[{k!r}]" for k in _RECORD_KEYS if k not in records] + [
        f"poses[{k!r}]" for k in _POSE_KEYS if k not in poses]
    if missing:
        raise ValueError(f"{', '.join(missing)} missing (DemSwim.segment_records and the "
                         "run's pose records; runs written before the segment axis was "
                         "recorded cannot be refitted)")


def states_of_records(records: dict, poses: dict, scenario: Scenario) -> RecordStates:
    """Rebuild the body's state at every record (module docstring). ``poses``: the run's pose
    records (``time``, ``head_yaw``, ``joint_angles``, ``snout``), one of which is taken at
    each record's time. Raises ValueError if a record has no pose at its time."""
    _check(records, poses)
    model = _body_model(scenario)
    data = mujoco.MjData(model)
    t_rec = np.asarray(records["time"], dtype=float)
    t_pose = np.asarray(poses["time"], dtype=float)
    velocity = np.asarray(records["velocity"], dtype=float)
    m = velocity.shape[1]
    geoms = np.array([model.geom(f"segment_{i}").id for i in range(m)])
    bodies = model.geom_bodyid[geoms]
    slide = [model.jnt_qposadr[model.joint(n).id] for n in ("root_x", "root_y")]
    yaw = model.jnt_qposadr[model.joint("root_yaw").id]
    hinges = np.array([model.jnt_qposadr[model.joint(f"joint_{i}").id] for i in range(m - 1)])
    head_half = 0.5 * float(scenario.spec.segment_lengths[0])
    qpos = np.zeros((t_rec.size, model.nq))
    qvel = np.zeros((t_rec.size, model.nv))
    jacp = np.zeros((3, model.nv))
    error = 0.0
    spacing = float(np.min(np.diff(t_pose))) if t_pose.size > 1 else math.inf
    for k, t in enumerate(t_rec):
        # the pose at the record's time (runs before the records carried their state's time
        # stamped them one exchange later: the last pose before, well within a sample)
        j = int(np.searchsorted(t_pose, t + 1e-9)) - 1
        if j < 0 or t - t_pose[j] > 0.25 * spacing:
            raise ValueError(f"record {k} at t = {t!r} s has no pose at its time")
        data.qpos[:] = model.qpos0
        data.qpos[yaw] = poses["head_yaw"][j]
        data.qpos[hinges] = poses["joint_angles"][j]
        mujoco.mj_kinematics(model, data)
        root = model.body("segment_0").id
        heading = data.xmat[root].reshape(3, 3)[:2, 0]
        target = np.asarray(poses["snout"][j], dtype=float) - head_half * heading
        data.qpos[slide] += target - data.xpos[root, :2]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        rows = np.zeros((2 * m, model.nv))
        for i in range(m):
            mujoco.mj_jac(model, data, jacp, None, data.geom_xpos[geoms[i]], int(bodies[i]))
            rows[2 * i:2 * i + 2] = jacp[:2]
        v = velocity[k, :, :2].reshape(-1)
        sol = np.linalg.lstsq(rows, v, rcond=None)[0]
        error = max(error, float(np.max(np.abs(rows @ sol - v))))
        qpos[k] = data.qpos
        qvel[k] = sol
    return RecordStates(qpos=qpos, qvel=qvel, velocity_error=error)


@dataclasses.dataclass(frozen=True)
class RftAtRecords:
    """The RFT force at every record's state (T, M, 3 each; N, world frame): ``side`` (the
    side law at the geom centre), ``cap`` (the exposed leading faces), ``psi`` (T, M) and the
    segments' ``velocity`` (T, M, 3) as the force saw them."""

    side: np.ndarray
    cap: np.ndarray
    psi: np.ndarray
    velocity: np.ndarray


def rft_at_records(states: RecordStates, scenario: Scenario,
                   medium: Medium | None = None) -> RftAtRecords:
    """The project's RFT force (:class:`GranularForce` of ``medium``, default the scenario's,
    with the scenario's head drag and depth) at every state of ``states``."""
    model = _body_model(scenario)
    data = mujoco.MjData(model)
    force = GranularForce(model, medium or scenario.medium, z_surface=scenario.depth,
                          v_eps=scenario.v_eps, head_drag=scenario.effective_head_drag)
    order = np.array([model.geom(f"segment_{i}").id for i in range(force.n)])
    if not np.array_equal(order, force.geom_ids):
        raise ValueError("the body's segments are not in the force's order")
    t = states.qpos.shape[0]
    side = np.zeros((t, force.n, 3))
    cap = np.zeros((t, force.n, 3))
    psi = np.zeros((t, force.n))
    velocity = np.zeros((t, force.n, 3))
    for k in range(t):
        data.qpos[:] = states.qpos[k]
        data.qvel[:] = states.qvel[k]
        sf = force.forces(data)
        side[k], cap[k], psi[k], velocity[k] = sf.side, sf.cap, sf.psi, sf.velocity
    return RftAtRecords(side=side, cap=cap, psi=psi, velocity=velocity)


def _frame(velocity: np.ndarray, axis: np.ndarray):
    """Unit axis a with v . a >= 0, unit in-plane normal w with v . w >= 0, speed, psi."""
    v = velocity[..., :2]
    speed = np.linalg.norm(v, axis=-1)
    along = np.sum(v * axis, axis=-1)
    a_hat = axis * np.where(along < 0.0, -1.0, 1.0)[..., None]
    normal = v - np.abs(along)[..., None] * a_hat
    w_hat = normal / np.maximum(np.linalg.norm(normal, axis=-1), 1e-300)[..., None]
    psi = np.arccos(np.clip(np.abs(along) / np.maximum(speed, 1e-300), 0.0, 1.0))
    return a_hat, w_hat, speed, psi


@dataclasses.dataclass(frozen=True)
class SwimLaw:
    """Eq. 20 refitted to a DEM swim (:func:`fit_swim_law`).

    Attributes:
      medium: the scenario's medium with the refitted side law and the scaled cap law.
      side: the side fit (constants, RMS residual in N, R^2) over ``side_samples`` records.
      cap_factor: the factor on the medium's end-cap law (least squares over
        ``cap_samples`` records of segments with a leading face).
      perp_ratio, par_ratio: mean refitted F_perp, F_par over the medium's own on psi in
        [5, 90] deg (:func:`side_law_ratios`).
      magnitude_ratio: (M,) per segment, mean |F_DEM| over mean |F_RFT| (horizontal, table
        S3's law at the same states), head first.
      angle_dem, angle_rft: (M,) per segment, the mean angle (rad) between the force and -v
        (0: pure drag; above pi/2: a push along the motion), DEM and RFT.
    """

    medium: Medium
    side: FitReport
    cap_factor: float
    side_samples: int
    cap_samples: int
    perp_ratio: float
    par_ratio: float
    magnitude_ratio: np.ndarray
    angle_dem: np.ndarray
    angle_rft: np.ndarray

    def as_dict(self) -> dict:
        constants = dict(zip(("c_s", "c_f", "c_l", "gamma"), self.side.fit.as_tuple(),
                             strict=True))
        return {"medium": self.medium.name, "side": constants,
                "side_rms_N": self.side.rms_residual, "side_r_squared": self.side.r_squared,
                "cap_factor": self.cap_factor, "side_samples": self.side_samples,
                "cap_samples": self.cap_samples, "perp_ratio": self.perp_ratio,
                "par_ratio": self.par_ratio,
                **{key: [None if not math.isfinite(x) else float(x)
                         for x in getattr(self, key)]
                   for key in ("magnitude_ratio", "angle_dem", "angle_rft")}}


def fit_swim_law(records: dict, poses: dict, scenario: Scenario, *, min_speed: float = 1e-3,
                 start_time: float | None = None, name: str | None = None) -> SwimLaw:
    """Refit the rod law to a DEM swim's records (module docstring) from ``start_time`` (s;
    default after the scenario's start-up cycles), over segments moving faster than
    ``min_speed`` (m/s). ``scenario``: the run's, at the run's depth (its medium is the
    starting point and keeps its rate law and rod). ``name``: the fitted medium's (default
    ``<medium>-dem-swim``). The side fit is held to resistive constants (C_F >= 0 and C_F + C_L
    >= 0: the DEM's noisy forces can otherwise put a push-back near psi = 90 deg). Raises
    ValueError where too few records move."""
    if not (math.isfinite(min_speed) and min_speed >= 0.0):
        raise ValueError(f"min_speed must be a finite speed >= 0 m/s, got {min_speed!r}")
    if start_time is None:
        start_time = scenario.transient_cycles / scenario.frequency
    t = np.asarray(records["time"], dtype=float) if "time" in records else None
    _check(records, poses)
    window = t >= start_time - 1e-12
    if not window.any():
        raise ValueError(f"no record lies after start_time = {start_time!r} s")
    rec = {k: np.asarray(records[k])[window] for k in _RECORD_KEYS}
    med = scenario.medium
    states = states_of_records(rec, poses, scenario)
    rft = rft_at_records(states, scenario)
    force = np.asarray(rec["force"], dtype=float)[..., :2]
    a_hat, w_hat, speed, psi = _frame(rec["velocity"], np.asarray(rec["axis"], dtype=float))
    # what the RFT multiplies the rod's side law by at each record (area, depth, rate)
    rod_perp, rod_par = med.side_forces(psi)
    rft_perp = -np.sum(rft.side[..., :2] * w_hat, axis=-1)
    rft_par = -np.sum(rft.side[..., :2] * a_hat, axis=-1)
    moving = speed > min_speed
    no_cap = np.all(rft.cap == 0.0, axis=-1)
    perp_scale = np.divide(rft_perp, rod_perp, out=np.zeros_like(rft_perp),
                           where=rod_perp > 1e-9)
    par_scale = np.divide(rft_par, rod_par, out=np.zeros_like(rft_par), where=rod_par > 1e-9)
    use = moving & no_cap & (perp_scale > 0) & (par_scale > 0)
    if use.sum() < 8:
        raise ValueError(f"only {int(use.sum())} side records move faster than {min_speed} "
                         "m/s: need at least 8 to fit eq. 20")
    f_perp = -np.sum(force * w_hat, axis=-1)
    f_par = -np.sum(force * a_hat, axis=-1)
    report = fit_force_law(psi[use], (f_perp / np.where(use, perp_scale, 1.0))[use],
                           (f_par / np.where(use, par_scale, 1.0))[use], "side",
                           initial=med.side, resistive=True)
    fit = report.fit
    # the refitted sides' share on the faced segments, then one factor on the RFT's cap force
    faced = moving & ~no_cap
    cap_factor = 1.0
    if faced.any():
        side_fit = (-(par_scale * fit.parallel(psi))[..., None] * a_hat
                    - (perp_scale * fit.perpendicular(psi))[..., None] * w_hat)
        beyond = (force - side_fit)[faced].reshape(-1)
        model = rft.cap[..., :2][faced].reshape(-1)
        denom = float(model @ model)
        if denom > 0.0:
            cap_factor = max(float(model @ beyond) / denom, 0.0)
    cap = med.cap
    medium = med.with_fits(side=fit, cap=ForceFit(cap.c_s * cap_factor, cap.c_f * cap_factor,
                                                  cap.c_l * cap_factor, cap.gamma),
                           name=name or f"{med.name}-dem-swim")
    perp_ratio, par_ratio = side_law_ratios(medium, med)
    total = np.linalg.norm((rft.side + rft.cap)[..., :2], axis=-1)
    dem = np.linalg.norm(force, axis=-1)
    n = moving.sum(axis=0)
    mean_dem = np.where(moving, dem, 0.0).sum(axis=0)
    mean_rft = np.where(moving, total, 0.0).sum(axis=0)
    ratio = np.divide(mean_dem, mean_rft, out=np.full(n.shape, np.nan), where=mean_rft > 0)
    v_hat = rec["velocity"][..., :2] / np.maximum(speed, 1e-300)[..., None]

    def mean_angle(f):
        along = -np.sum(f * v_hat, axis=-1)
        across = np.abs(v_hat[..., 0] * f[..., 1] - v_hat[..., 1] * f[..., 0])
        angle = np.where(moving, np.arctan2(across, along), 0.0).sum(axis=0)
        return np.divide(angle, n, out=np.full(n.shape, np.nan), where=n > 0)

    return SwimLaw(medium=medium, side=report, cap_factor=cap_factor,
                   side_samples=int(use.sum()), cap_samples=int(faced.sum()),
                   perp_ratio=perp_ratio, par_ratio=par_ratio,
                   magnitude_ratio=ratio, angle_dem=mean_angle(force),
                   angle_rft=mean_angle((rft.side + rft.cap)[..., :2]))


#: The angles (rad) over which one sides' law is compared with another: psi in [5, 90] deg.
COMPARISON_PSI = np.radians(np.linspace(5.0, 90.0, 18))


def side_law_ratios(medium: Medium, reference: Medium) -> tuple[float, float]:
    """How strong ``medium``'s sides' law is against ``reference``'s: its mean F_perp and its
    mean F_par over :data:`COMPARISON_PSI`, each over the reference's, as stresses per unit
    depth (Pa/m: the rod law is linear in depth and acts per unit of the rod's side area), so
    that laws measured on other rods or at other depths compare."""
    (mp, ma), (rp, ra) = (np.asarray(m.side_stresses(COMPARISON_PSI)) / m.reference_depth
                          for m in (medium, reference))
    return float(np.mean(mp) / np.mean(rp)), float(np.mean(ma) / np.mean(ra))


# Ref: section 5 and figure 6a: the RFT with "the net force on each element (excluding the
# head) scaled by a factor of 0.5" matched the non-tapered DEM-coupled simulation.
PAPER_BODY_SCALE = 0.5


def body_scaled(medium: Medium, factor: float = PAPER_BODY_SCALE) -> Medium:
    """``medium`` with its side law (every element but the leading faces) times ``factor`` in
    (0, 10]: the paper's own correction of the RFT (section 5, figure 6a) at 0.5; above 1 the
    head weakens against the body."""
    if not (isinstance(factor, (int, float)) and not isinstance(factor, bool)
            and 0.0 < factor <= 10.0):
        raise ValueError(f"factor must be a number in (0, 10], got {factor!r}")
    side = medium.side
    return medium.with_fits(side=ForceFit(side.c_s * factor, side.c_f * factor,
                                          side.c_l * factor, side.gamma),
                            name=f"{medium.name}-body-x{factor:g}")


def fit_body_scale(scenario: Scenario, eta: float, *, lo: float = 0.02, hi: float = 3.0,
                   tol: float = 1e-3) -> float:
    """The side-law factor (:func:`body_scaled`) in [``lo``, ``hi``] at which the MuJoCo-RFT
    swims ``scenario`` with wave efficiency ``eta`` (a DEM swim's): bisection on
    :func:`sandfish.swim.simulate`, eta rising with the factor (a weaker body against the same
    head drags less) up to ``hi`` (measured to 3 on the sandfish at 4 Hz; at 10 its servos
    stall against the stronger body and eta falls to 0.015). ``tol``: on the factor. Raises
    ValueError if ``eta`` lies outside what the factors in [lo, hi] give."""
    if not lo > 0.0:
        raise ValueError(f"need 0 < lo < hi <= 10, got lo={lo!r}, hi={hi!r}")
    return _factor_at_eta(lambda f: scenario.replace(medium=body_scaled(scenario.medium, f)),
                          eta, lo, hi, tol, "side")


def _factor_at_eta(scenario_at, eta: float, lo: float, hi: float, tol: float,
                   what: str) -> float:
    """Bisection in [lo, hi] (within 0 and 10) for the factor f at which the MuJoCo-RFT swims
    ``scenario_at(f)`` with wave efficiency ``eta``, eta monotonic in f either way."""
    from sandfish.swim import simulate

    if not (math.isfinite(eta) and 0.0 < eta < 1.0):
        raise ValueError(f"eta must be a wave efficiency in (0, 1), got {eta!r}")
    if not (0.0 <= lo < hi <= 10.0):
        raise ValueError(f"need 0 <= lo < hi <= 10, got lo={lo!r}, hi={hi!r}")

    def eta_at(factor: float) -> float:
        return float(simulate(scenario_at(factor)).eta)

    e_lo, e_hi = eta_at(lo), eta_at(hi)
    rising = e_hi >= e_lo
    if not (min(e_lo, e_hi) <= eta <= max(e_lo, e_hi)):
        raise ValueError(f"eta = {eta:.4g} lies outside [{min(e_lo, e_hi):.4g}, "
                         f"{max(e_lo, e_hi):.4g}], what {what} factors in [{lo:g}, {hi:g}] "
                         "give for this scenario")
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if (eta_at(mid) < eta) == rising:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def face_corrected(scenario: Scenario, face_factor: float,
                   side_factor: float = PAPER_BODY_SCALE) -> Scenario:
    """``scenario`` with its medium's sides' law times ``side_factor`` (:func:`body_scaled`)
    and every leading face at ``face_factor`` times the medium's end-cap law per unit of its
    area, in place of the model's head drag: the flat head's face and, on the tapered sandfish,
    the tip and every shoulder that widens towards the tail alike (the model's 0.3 there is the
    paper's estimate of the taper's head-drag reduction, section 4.1, not used). A correction
    of the RFT whose one number (``face_factor``, in [0, 10]) does not depend on the head's
    shape; MuJoCo-RFT cost: ``sandfish swim --medium-file <face-factor medium> --head-drag 1``
    (:func:`face_factor_medium`). The body's mass and servos see the forces' scale, so eta
    depends on ``face_factor / side_factor`` nearly alone (measured on the tapered sandfish in
    LP at 4 Hz: (0.30, 0.232), (0.494, 0.380) and (1, 0.77) swim at 0.507, 0.510 and 0.511)."""
    if not (isinstance(face_factor, (int, float)) and not isinstance(face_factor, bool)
            and 0.0 <= face_factor <= 10.0):
        raise ValueError(f"face_factor must be a number in [0, 10], got {face_factor!r}")
    return scenario.replace(medium=body_scaled(scenario.medium, side_factor),
                            head_drag=float(face_factor))


def face_factor_medium(medium: Medium, face_factor: float,
                       side_factor: float = PAPER_BODY_SCALE) -> Medium:
    """The medium of :func:`face_corrected` as one file's worth: its sides' law times
    ``side_factor`` and its end-cap law times ``face_factor``, for a body swum with head drag 1
    (``sandfish swim --medium-file ... --head-drag 1``)."""
    if not (isinstance(face_factor, (int, float)) and not isinstance(face_factor, bool)
            and 0.0 < face_factor <= 10.0):
        raise ValueError(f"face_factor must be a number in (0, 10], got {face_factor!r}")
    cap = medium.cap
    scaled = body_scaled(medium, side_factor)
    return scaled.with_fits(cap=ForceFit(cap.c_s * face_factor, cap.c_f * face_factor,
                                         cap.c_l * face_factor, cap.gamma),
                            name=f"{medium.name}-body-x{side_factor:g}-faces-x{face_factor:g}")


def fit_face_factor(scenario: Scenario, eta: float, *, side_factor: float = PAPER_BODY_SCALE,
                    lo: float = 0.0, hi: float = 3.0, tol: float = 1e-3) -> float:
    """The leading faces' factor (:func:`face_corrected`, the sides at ``side_factor``) in
    [``lo``, ``hi``] at which the MuJoCo-RFT swims ``scenario`` with wave efficiency ``eta``
    (a DEM swim's): bisection on :func:`sandfish.swim.simulate`, eta falling as the faces drag
    more. ``tol``: on the factor. Raises ValueError if ``eta`` lies outside what the factors in
    [lo, hi] give."""
    return _factor_at_eta(lambda f: face_corrected(scenario, f, side_factor), eta, lo, hi,
                          tol, "face")
