"""The rod law measured on a body swimming in the DEM: eq. 20 refitted to its own segments.

Resistive force theory (section 3) gives each body element the force of the lone rod of
table S3 at the element's angle psi between velocity and axis, scaled by its area and depth.
A body swimming in the DEM (:mod:`sandfish.dem.coupled`) records, per sampled exchange and
segment, the DEM's force, velocity, axis and depth (:meth:`DemSwim.segment_records`). Here each
record is turned back into the rod law's terms, in the segment's own frame:

* the axis direction a (sign chosen so that v . a >= 0) and the in-plane normal w (v . w >= 0);
* F_par = -F . a and F_perp = -F . w, the forces the law calls resistive when positive;
* divided by what the force would multiply the rod's law by (:mod:`sandfish.granular.law`):
  side area over the rod's side area, depth over the reference depth, and for F_perp the
  medium's rate factor at the lateral speed |v| sin psi, so that the numbers are the rod's at
  the reference depth and at vanishing speed (N).

:func:`fit_swim_law` fits eq. 20 (C_S, C_F, C_L, gamma: :func:`sandfish.media.fit_force_law`)
to the sides of every segment behind the head over the measured cycles, and one factor on the
medium's end-cap law to what the head feels beyond its sides' share. The result is a
:class:`sandfish.media.Medium`, usable wherever a medium is (``Scenario(medium=...)``): the RFT
at its own cost with the force law the swimming body met in the DEM instead of the lone rod's.
If the RFT's locality holds, that medium swims other gaits and bodies in the same bed as the
DEM does (:mod:`sandfish.experiments.dem_swim_report` checks it on runs it was not fitted to).

Frames and units: world frame, z up, SI; angles in rad.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from sandfish.media import FitReport, ForceFit, Medium, fit_force_law
from sandfish.scenario import Scenario

__all__ = ["RodTerms", "rod_terms", "SwimLaw", "fit_swim_law", "law_records",
           "body_scaled", "PAPER_BODY_SCALE"]


@dataclasses.dataclass(frozen=True)
class RodTerms:
    """The records of moving segments in the rod law's terms (flattened over time, segment).

    Attributes:
      segment: (K,) segment index, 0 the head.
      time: (K,) s.
      psi: (K,) rad in [0, pi/2], angle between the horizontal velocity and the axis.
      f_perp, f_par: (K,) the DEM's force against the normal and the axial velocity (N, as on
        the reference rod's sides at the reference depth: module docstring).
      speed: (K,) horizontal speed, m/s.
      depth: (K,) m below the surface.
    """

    segment: np.ndarray
    time: np.ndarray
    psi: np.ndarray
    f_perp: np.ndarray
    f_par: np.ndarray
    speed: np.ndarray
    depth: np.ndarray


def _check_records(records: dict) -> tuple[np.ndarray, ...]:
    needed = ("time", "depth", "velocity", "force", "axis")
    missing = [k for k in needed if k not in records]
    if missing:
        raise ValueError(f"records lack {', '.join(missing)} (DemSwim.segment_records; a run "
                         "written before the segment axis was recorded cannot be split)")
    t = np.asarray(records["time"], dtype=float)
    depth = np.asarray(records["depth"], dtype=float)
    vel = np.asarray(records["velocity"], dtype=float)
    force = np.asarray(records["force"], dtype=float)
    axis = np.asarray(records["axis"], dtype=float)
    if (t.ndim != 1 or depth.shape != (t.size, depth.shape[-1]) or vel.shape != (*depth.shape, 3)
            or force.shape != vel.shape or axis.shape != (*depth.shape, 2)):
        raise ValueError(f"records must hold time (T,), depth (T, M), velocity and force "
                         f"(T, M, 3), axis (T, M, 2); got {t.shape}, {depth.shape}, {vel.shape}, "
                         f"{force.shape}, {axis.shape}")
    return t, depth, vel[..., :2], force[..., :2], axis


def rod_terms(records: dict, scenario: Scenario, *, min_speed: float = 1e-3,
              start_time: float | None = None) -> RodTerms:
    """The side terms (module docstring) of every record of a segment moving faster than
    ``min_speed`` (m/s) from ``start_time`` (s; default: after the scenario's start-up cycles).
    The head's (segment 0) are as if it were all side: :func:`fit_swim_law` separates its cap."""
    if not (math.isfinite(min_speed) and min_speed >= 0.0):
        raise ValueError(f"min_speed must be a finite speed >= 0 m/s, got {min_speed!r}")
    t, depth, vel, force, axis = _check_records(records)
    if start_time is None:
        start_time = scenario.transient_cycles / scenario.frequency
    spec, med = scenario.spec, scenario.medium
    m = depth.shape[1]
    if m != scenario.n_segments:
        raise ValueError(f"records hold {m} segments, the scenario {scenario.n_segments}")
    speed = np.linalg.norm(vel, axis=-1)
    along = np.sum(vel * axis, axis=-1)
    a_hat = axis * np.where(along < 0.0, -1.0, 1.0)[..., None]
    normal = vel - np.abs(along)[..., None] * a_hat
    n_len = np.linalg.norm(normal, axis=-1)
    w_hat = normal / np.maximum(n_len, 1e-300)[..., None]
    cos_psi = np.clip(np.abs(along) / np.maximum(speed, 1e-300), 0.0, 1.0)
    psi = np.arccos(cos_psi)
    f_par = -np.sum(force * a_hat, axis=-1)
    f_perp = -np.sum(force * w_hat, axis=-1)
    lengths = np.asarray(spec.segment_lengths, dtype=float)
    heights = np.asarray(spec.segment_heights, dtype=float)
    scale = lengths * heights / med.rod.side_area * med.depth_factor(depth)
    rate = med.rate.factor(speed * np.sin(psi), depth)
    keep = (speed > min_speed) & (t[:, None] >= start_time - 1e-12) & (scale > 0.0)
    seg = np.broadcast_to(np.arange(m), depth.shape)
    tt = np.broadcast_to(t[:, None], depth.shape)
    safe = np.where(keep, scale, 1.0)
    return RodTerms(segment=seg[keep], time=tt[keep], psi=psi[keep],
                    f_perp=(f_perp / (safe * rate))[keep], f_par=(f_par / safe)[keep],
                    speed=speed[keep], depth=depth[keep])


@dataclasses.dataclass(frozen=True)
class SwimLaw:
    """Eq. 20 fitted to a DEM swim (:func:`fit_swim_law`).

    Attributes:
      medium: the scenario's medium with the fitted side law and the scaled cap law.
      side: the side fit (constants, RMS residual in N, R^2) over ``side_samples`` records.
      cap_factor: the factor on the medium's end-cap law that best fits the head's force
        beyond its sides' share (least squares over ``cap_samples`` head records).
      perp_ratio, par_ratio: mean fitted F_perp, F_par over the medium's own on psi in
        [5, 90] deg (how much weaker the swimmer's grains are than the lone rod's).
    """

    medium: Medium
    side: FitReport
    cap_factor: float
    side_samples: int
    cap_samples: int
    perp_ratio: float
    par_ratio: float

    def as_dict(self) -> dict:
        constants = dict(zip(("c_s", "c_f", "c_l", "gamma"), self.side.fit.as_tuple(),
                             strict=True))
        return {"medium": self.medium.name, "side": constants,
                "side_rms_N": self.side.rms_residual, "side_r_squared": self.side.r_squared,
                "cap_factor": self.cap_factor, "side_samples": self.side_samples,
                "cap_samples": self.cap_samples, "perp_ratio": self.perp_ratio,
                "par_ratio": self.par_ratio}


def fit_swim_law(records: dict, scenario: Scenario, *, min_speed: float = 1e-3,
                 start_time: float | None = None, name: str | None = None) -> SwimLaw:
    """Fit the rod law to a DEM swim's segment records (module docstring). ``scenario``: the
    run's (its medium is the starting point and keeps its rate law and rod). ``name``: the
    fitted medium's (default ``<medium>-dem-swim``). Raises ValueError where too few records
    move or the fitted law is not resistive (:class:`sandfish.media.Medium` says why)."""
    terms = rod_terms(records, scenario, min_speed=min_speed, start_time=start_time)
    med = scenario.medium
    side = terms.segment > 0
    if side.sum() < 8:
        raise ValueError(f"only {int(side.sum())} side records move faster than {min_speed} "
                         "m/s: need at least 8 to fit eq. 20")
    report = fit_force_law(terms.psi[side], terms.f_perp[side], terms.f_par[side], "side",
                           initial=med.side)
    fit = report.fit
    head = ~side
    spec = scenario.spec
    cap_factor = 1.0
    if head.sum() > 0:
        # the head's force beyond its sides' share, against the medium's cap law there
        psi_h, depth_h, speed_h = terms.psi[head], terms.depth[head], terms.speed[head]
        scale_side = spec.segment_lengths[0] * spec.segment_heights[0] / med.rod.side_area
        scale_cap = (spec.segment_widths[0] * spec.segment_heights[0] / med.rod.cap_area
                     * scenario.effective_head_drag)
        rate_side = med.rate.factor(speed_h * np.sin(psi_h), depth_h)
        # terms hold the head's force as if it were all side: back to newtons per depth factor
        f_perp = terms.f_perp[head] * rate_side * scale_side
        f_par = terms.f_par[head] * scale_side
        beyond_perp = f_perp - scale_side * rate_side * fit.perpendicular(psi_h)
        beyond_par = f_par - scale_side * fit.parallel(psi_h)
        normal, shear = med.cap_forces(psi_h)
        normal = normal * med.rate.factor(speed_h * np.cos(psi_h), depth_h)
        # the cap's normal force acts against the axial velocity, its shear against the normal
        model = np.concatenate([scale_cap * normal, scale_cap * shear])
        data = np.concatenate([beyond_par, beyond_perp])
        denom = float(model @ model)
        if denom > 0.0:
            cap_factor = max(float(model @ data) / denom, 0.0)
    cap = med.cap
    cap_fit = ForceFit(cap.c_s * cap_factor, cap.c_f * cap_factor, cap.c_l * cap_factor,
                       cap.gamma)
    medium = med.with_fits(side=fit, cap=cap_fit, name=name or f"{med.name}-dem-swim")
    grid = np.radians(np.linspace(5.0, 90.0, 18))
    own_perp, own_par = med.side_forces(grid)
    return SwimLaw(medium=medium, side=report, cap_factor=cap_factor,
                   side_samples=int(side.sum()), cap_samples=int(head.sum()),
                   perp_ratio=float(np.mean(fit.perpendicular(grid)) / np.mean(own_perp)),
                   par_ratio=float(np.mean(fit.parallel(grid)) / np.mean(own_par)))


def law_records(scenario: Scenario, time, axis, velocity, depth, *,
                side: ForceFit | None = None, cap_factor: float = 1.0) -> dict:
    """The segment records a body would log if the grains followed a local law exactly: the
    inverse of :func:`rod_terms`, to test the split and the fits against a known answer.

    ``time`` (T,) s; ``axis`` (T, M, 2) unit horizontal axes; ``velocity`` (T, M, 3) m/s;
    ``depth`` (T, M) m. The law: ``side`` (default the scenario medium's) on every segment's
    sides, and on the head the medium's cap law times ``cap_factor`` (and the scenario's head
    drag), each scaled as the RFT force scales it. Returns the records'
    dict (:meth:`sandfish.dem.coupled.DemSwim.segment_records` keys)."""
    med, spec = scenario.medium, scenario.spec
    side = med.side if side is None else side
    t = np.asarray(time, dtype=float)
    axis = np.asarray(axis, dtype=float)
    vel = np.asarray(velocity, dtype=float)
    depth = np.asarray(depth, dtype=float)
    v = vel[..., :2]
    speed = np.linalg.norm(v, axis=-1)
    along = np.sum(v * axis, axis=-1)
    a_hat = axis * np.where(along < 0.0, -1.0, 1.0)[..., None]
    normal = v - np.abs(along)[..., None] * a_hat
    w_hat = normal / np.maximum(np.linalg.norm(normal, axis=-1), 1e-300)[..., None]
    psi = np.arccos(np.clip(np.abs(along) / np.maximum(speed, 1e-300), 0.0, 1.0))
    scale = (np.asarray(spec.segment_lengths) * np.asarray(spec.segment_heights)
             / med.rod.side_area * med.depth_factor(depth))
    perp = side.perpendicular(psi) * scale * med.rate.factor(speed * np.sin(psi), depth)
    par = side.parallel(psi) * scale
    cap_n, cap_s = med.cap_forces(psi[:, 0])
    cap_scale = (spec.segment_widths[0] * spec.segment_heights[0] / med.rod.cap_area
                 * scenario.effective_head_drag * med.depth_factor(depth[:, 0]) * cap_factor)
    par[:, 0] += cap_scale * cap_n * med.rate.factor(speed[:, 0] * np.cos(psi[:, 0]),
                                                     depth[:, 0])
    perp[:, 0] += cap_scale * cap_s
    force = np.zeros_like(vel)
    force[..., :2] = -par[..., None] * a_hat - perp[..., None] * w_hat
    return {"time": t, "psi": psi, "depth": depth, "velocity": vel, "force": force,
            "axis": axis}


# Ref: section 5 and figure 6a: the RFT with "the net force on each element (excluding the
# head) scaled by a factor of 0.5" matched the non-tapered DEM-coupled simulation.
PAPER_BODY_SCALE = 0.5


def body_scaled(medium: Medium, factor: float = PAPER_BODY_SCALE) -> Medium:
    """``medium`` with its side law (every element but the leading cap) times ``factor`` in
    (0, 1]: the paper's own correction of the RFT (section 5, figure 6a) at 0.5."""
    if not (isinstance(factor, (int, float)) and not isinstance(factor, bool)
            and 0.0 < factor <= 1.0):
        raise ValueError(f"factor must be a number in (0, 1], got {factor!r}")
    side = medium.side
    return medium.with_fits(side=ForceFit(side.c_s * factor, side.c_f * factor,
                                          side.c_l * factor, side.gamma),
                            name=f"{medium.name}-body-x{factor:g}")
