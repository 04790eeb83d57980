"""Every number REPRODUCTION.md reports, computed from the figures' rows and the models.

:func:`compute` takes the rows of all figures (sweep name -> rows, with :data:`EXTRA_SWEEPS`)
and the DEM summary (``docs/dem/summary.json``, :func:`load_dem_summary`) and returns plain
numbers in nested dicts: peak fits, slopes, R^2, the RFT's optima, the head drags at which our
RFT meets the paper's numbers (root-finding), the kinematic form deviation, the DEM summary's
derived ratios. A number whose sweep is absent (its model could not run) is ``None``.
:mod:`sandfish.experiments.verdicts` compares them with the paper's; nothing here formats text.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy import optimize

from sandfish import kinematics, rft
from sandfish.experiments import analysis
from sandfish.experiments.figures import (
    ANIMAL_A_OVER_LAMBDA,
    HEAD_DRAGS,
    ROBOT_A_OVER_LAMBDA,
    ROBOT_FREQUENCY,
    ROBOT_RFT_BODY,
    SANDFISH_FREQUENCY,
    THRUST_SCALE,
)
from sandfish.experiments.panels import dive_values
from sandfish.media import REFERENCE_DEPTH_M, TABLE_S2, ForceFit
from sandfish.models.constants import ROBOT_SEGMENTS, SANDFISH_LENGTH
from sandfish.targets import target

__all__ = ["EXTRA_SWEEPS", "MODELS", "DEM_SUMMARY", "compute", "dem_results",
           "load_dem_summary"]

# The DEM summary `make reproduce-dem` writes, relative to the repository root.
DEM_SUMMARY = Path("docs") / "dem" / "summary.json"

# The two swimmers every model target is measured with: sweep-name tag -> model label.
MODELS = (("sim", "MuJoCo simulation"), ("if", "inertia-free (RFT forces + recoil)"))

FLAT, REDUCED = HEAD_DRAGS  # flat head (1) and 30 % of its drag (figures 1e, 6a, 7a)
SHAPE_HEAD_DRAG = {"tapered": REDUCED, "uniform": FLAT}

# Sweeps no figure draws but the explanations of misses measure: the RFT's assumptions one at a
# time (recoil off in the inertia-free swimmer; the paper's body force x 0.5).
EXTRA_SWEEPS = [
    {"name": "explain-norecoil-if",
     "base": {"kind": "inertia_free", "body": "sandfish", "a_over_lambda": ANIMAL_A_OVER_LAMBDA,
              "frequency": SANDFISH_FREQUENCY, "recoil": False},
     "grid": {"shape": ["tapered", "uniform"]}},
    {"name": "explain-robot-norecoil-if",
     "base": {"kind": "inertia_free", "body": "robot", "a_over_lambda": ROBOT_A_OVER_LAMBDA,
              "frequency": ROBOT_FREQUENCY, "recoil": False},
     "grid": {"n_segments": [ROBOT_SEGMENTS]}},
    {"name": "explain-rft-half",
     "base": {"kind": "rft", "a_over_lambda": ANIMAL_A_OVER_LAMBDA, "thrust_scale": THRUST_SCALE},
     "grid": {"head_drag": list(HEAD_DRAGS)}},
]


def _rows(data, name):
    return data.get(name, [])


def _at(rows, **where):
    sel = analysis.select(rows, **where)
    return sel[0] if sel else None


def _eta(row):
    return row["eta"] if row else None


def _slope_eta(rows, **where):
    """eta as the paper measured it: the slope of v_x / lambda against f (through 0)."""
    f, vx = analysis.series(rows, "frequency", "v_x", **where)
    if f.size == 0:
        return None
    _, lam = analysis.series(rows, "frequency", "wavelength", **where)
    return analysis.slope_through_origin(f, vx / lam)


def _peak(rows, x="a_over_lambda", **where):
    """(x, speed per cycle) of the cubic fit's maximum (figure 7a, b captions), or Nones."""
    xs, ys = analysis.series(rows, x, "speed_per_cycle", **where)
    if xs.size < 4:
        return None, None
    return analysis.cubic_peak(xs, ys)


def _r2(rows, **where):
    f, vx = analysis.series(rows, "frequency", "v_x", **where)
    return analysis.linear_r2(f, vx) if f.size >= 3 else None


def _fastest_xi(rows, default_step, step=np.min):
    """(fastest xi on the grid, the grid's step there) of an xi sweep."""
    xs, ys = analysis.series(rows, "xi", "speed_per_cycle")
    best = float(xs[int(np.argmax(ys))]) if xs.size else None
    return best, (float(step(np.diff(xs))) if xs.size > 1 else default_step)


def _root(f, lo, hi):
    """The root of ``f`` in [lo, hi] (brentq), NaN where ``f`` does not change sign there."""
    return optimize.brentq(f, lo, hi) if f(lo) > 0 > f(hi) else math.nan


def _animal(data) -> dict:
    out = {}
    a_animal = target("animal.a_over_lambda").value
    for tag, _ in MODELS:
        a_opt, _ = _peak(_rows(data, f"sandfish-a-2hz-{tag}"), shape="tapered")
        row = _at(_rows(data, f"sandfish-f-{tag}"), shape="tapered",
                  frequency=SANDFISH_FREQUENCY)
        xi, step = _fastest_xi(_rows(data, f"sandfish-xi-{tag}"), 0.1)
        at_animal = _at(_rows(data, f"sandfish-a-2hz-{tag}"), shape="tapered",
                        a_over_lambda=a_animal)
        out[tag] = {
            "a_opt_tapered": a_opt,
            "amplitude_bl": (row["a_over_lambda_fitted"] * row["wavelength"] / SANDFISH_LENGTH
                             if row else None),
            "wavelength_bl": row["wavelength"] / SANDFISH_LENGTH if row else None,
            "fastest_xi": xi, "xi_step": step,
            "eta_tapered": _slope_eta(_rows(data, f"sandfish-f-{tag}"), shape="tapered"),
            "speed_at_animal_a": at_animal["speed_per_cycle"] if at_animal else None,
        }
    try:
        from sandfish import models

        spec = models.body_spec("sandfish", shape="tapered")
        out["body"] = {"length_m": spec.length, "mass_kg": spec.mass,
                       "max_width_m": float(np.max(spec.segment_widths))}
    except ImportError:
        out["body"] = None
    return out


def _rft(data) -> dict:
    a = ANIMAL_A_OVER_LAMBDA
    band = _rows(data, "rft-animal")
    out = {"flat": {}, "band": None}
    for medium, key in (("glass-3mm-lp", "rft.eta_lp_flat"), ("glass-3mm-cp", "rft.eta_cp_flat")):
        paper = target(key).value

        def gap(h, medium=medium, paper=paper):
            return rft.wave_efficiency(a, medium, head_drag=h) - paper

        out["flat"][medium] = {"eta": _eta(_at(band, medium=medium, head_drag=FLAT)),
                               "head_drag_for_paper": _root(gap, 0.0, 10.0)}
    paper = target("rft.eta_reduced_head").value
    out["reduced"] = {
        "eta": _eta(_at(band, medium="glass-3mm-lp", head_drag=REDUCED)),
        "head_drag_for_paper": optimize.brentq(
            lambda h: rft.wave_efficiency(a, head_drag=h) - paper, 0.0, 1.0)}
    lp = _rows(data, "rft-lp-band")
    grid, flat = analysis.series(lp, "a_over_lambda", "eta", head_drag=FLAT)
    _, tap = analysis.series(lp, "a_over_lambda", "eta", head_drag=REDUCED)
    if grid.size:
        out["band"] = {"ordered_fraction": float(np.mean(tap >= flat)),
                       "monotonic": bool(np.all(np.diff(flat) > 0) and np.all(np.diff(tap) > 0)),
                       "points": int(grid.size), "a_min": float(grid[0]),
                       "a_max": float(grid[-1])}
    out["optima"] = {}
    for h, key in ((FLAT, "rft.a_opt_flat"), (REDUCED, "rft.a_opt_reduced_head")):
        a_opt, spc = rft.optimal_a_over_lambda(head_drag=h)
        out["optima"][h] = {"a_opt": a_opt, "speed": spc, "speed_at_paper_a":
                            rft.speed_per_cycle(target(key).value, head_drag=h)}
    out["a_opt_half_thrust"], _ = rft.optimal_a_over_lambda(head_drag=FLAT,
                                                            thrust_scale=THRUST_SCALE)
    out["a_opt_uniform"] = {tag: _peak(_rows(data, f"sandfish-a-2hz-{tag}"), shape="uniform")[0]
                            for tag, _ in MODELS}
    # analytic regions vs the numerical RFT without head drag (as the analysis assumes)
    out["regions"] = {}
    for region, (lo, hi) in rft.REGION_BOUNDS.items():
        aa = np.linspace(max(lo, 0.01), hi, 12)
        num = np.asarray(rft.wave_efficiency(aa, head_drag=0.0))
        ana = np.asarray(rft.analytic_wave_efficiency(aa, region, TABLE_S2))
        out["regions"][region] = float(np.max(np.abs(ana - num)))
    # eq. 5.4 reaches eta = 1 where C_S|| = 4 C_S_perp A/lambda
    out["region_2_eta_one"] = TABLE_S2[2].cs_par / (4 * TABLE_S2[2].cs_perp)
    cont = _rows(data, "rft-robot-continuous")
    a_robot, paper = ROBOT_A_OVER_LAMBDA, target("rft.eta_robot_continuous").value

    def miss(h):
        return rft.wave_efficiency(a_robot, "plastic-6mm", head_drag=h, **ROBOT_RFT_BODY) - paper

    out["robot_continuous"] = {
        "eta": cont[0]["eta"] if cont else None,
        "eta_no_head": rft.wave_efficiency(a_robot, "plastic-6mm", head_drag=0.0,
                                           **ROBOT_RFT_BODY),
        "head_drag_for_paper": optimize.brentq(miss, 1.0, 50.0) if miss(50.0) < 0 else math.nan}
    return out


def _dive(data) -> dict:
    """label -> eta level, eta at the 22 degree dive, and the reduction in % (section 7)."""
    return {label: {"level": lvl, "dive": dv, "reduction": 100 * (1 - dv / lvl)}
            for label, lvl, dv in dive_values(data)}


def _sandfish(data) -> dict:
    out = {}
    for tag, _ in MODELS:
        rows = _rows(data, f"sandfish-f-{tag}")
        a_rows = _rows(data, f"sandfish-a-2hz-{tag}")
        a_opt, spc = _peak(a_rows, shape="tapered")
        a_t, y_t = analysis.series(a_rows, "a_over_lambda", "speed_per_cycle", shape="tapered")
        a_u, y_u = analysis.series(a_rows, "a_over_lambda", "speed_per_cycle", shape="uniform")
        same_grid = bool(a_t.size and a_u.size and np.array_equal(a_t, a_u))
        out[tag] = {
            "eta_uniform": _eta(_at(rows, shape="uniform", frequency=SANDFISH_FREQUENCY)),
            "eta_tapered": _slope_eta(rows, shape="tapered"),
            "r2_tapered": _r2(rows, shape="tapered"),
            "a_opt": a_opt, "speed_max": spc,
            "faster_fraction": float(np.mean(y_t > y_u)) if same_grid else None,
            "faster_points": int(a_t.size) if same_grid else None,
            "a_opt_uniform": _peak(a_rows, shape="uniform")[0] if same_grid else None,
        }
    return out


def _robot(data) -> dict:
    out = {}
    yaw_xi = target("robot.yaw_xi").value
    for tag, _ in MODELS:
        rows = _rows(data, f"robot-f-{tag}")
        n, eta = analysis.series(_rows(data, f"robot-n-{tag}"), "n_segments", "eta")
        a_opt, spc = _peak(_rows(data, f"robot-a-{tag}"))
        xi_rows = _rows(data, f"robot-xi-{tag}")
        xi, step = _fastest_xi(xi_rows, 0.25, np.max)
        yaw = _at(xi_rows, xi=yaw_xi)
        out[tag] = {
            "eta": _slope_eta(rows), "r2": _r2(rows),
            "plateau_onset": analysis.plateau_onset(n, eta) if n.size else None,
            "eta_plateau": float(eta[-1]) if n.size else None,
            "n_max": int(n[-1]) if n.size else None,
            "a_opt": a_opt, "speed_max": spc, "fastest_xi": xi, "xi_step": step,
            "yaw_deg": yaw["yaw_amplitude_deg"] if yaw else None,
        }
    a, xi, n_seg = ROBOT_A_OVER_LAMBDA, target("robot.xi").value, ROBOT_SEGMENTS
    dev = kinematics.robot_form_deviation(a, xi, n_seg)
    q41 = kinematics.sandfish_joint_angles(np.arange(64) / 64.0, a, xi, n_seg)
    fit41 = kinematics.fit_cycle(q41, np.ones(n_seg))
    out["form_deviation"] = dev["max_relative_deviation"]
    out["eq41_deviation"] = float(np.max(np.abs(fit41.a_over_lambda / a - 1.0)))
    return out


def _gaps(data) -> dict:
    """The models between the RFT and the paper: the numbers the notes of misses quote."""
    out = {}
    for shape, head in SHAPE_HEAD_DRAG.items():
        out[shape] = {
            "head_drag": head,
            "rft": _eta(_at(_rows(data, "rft-animal"), medium="glass-3mm-lp", head_drag=head)),
            "rft_half": _eta(_at(_rows(data, "explain-rft-half"), head_drag=head)),
            "no_recoil": _eta(_at(_rows(data, "explain-norecoil-if"), shape=shape)),
            "recoil": _eta(_at(_rows(data, "sandfish-f-if"), shape=shape,
                               frequency=SANDFISH_FREQUENCY)),
            "sim": _eta(_at(_rows(data, "sandfish-f-sim"), shape=shape,
                            frequency=SANDFISH_FREQUENCY)),
        }
    cont = _rows(data, "rft-robot-continuous")
    out["robot"] = {
        "rft_continuous": cont[0]["eta"] if cont else None,
        "no_recoil": _eta(_at(_rows(data, "explain-robot-norecoil-if"),
                              n_segments=ROBOT_SEGMENTS)),
        "recoil": _eta(_at(_rows(data, "robot-f-if"), frequency=ROBOT_FREQUENCY)),
        "sim": _eta(_at(_rows(data, "robot-f-sim"), frequency=ROBOT_FREQUENCY)),
    }
    yaw_xi, one = target("robot.yaw_xi").value, target("robot.xi_fastest").value
    out["yaw"] = {}
    for name, label in (("sandfish-xi-if", "sandfish"), ("robot-xi-if", "robot")):
        rows = _rows(data, name)
        half, at_one = _at(rows, xi=yaw_xi), _at(rows, xi=one)
        if half and at_one and "head_yaw_amplitude_deg" in half:
            out["yaw"][label] = {key: (half[key], at_one[key])
                                 for key in ("yaw_amplitude_deg", "head_yaw_amplitude_deg")}
    return out


def dem_results(summary: dict | None) -> dict | None:
    """The DEM summary (``make reproduce-dem``) with the ratios REPRODUCTION.md reports: fits
    scaled linearly from the drag depth to table S3's reference depth, and the rise of the side
    force from one drag speed to the next."""
    if summary is None:
        return None
    packings = {}
    for name, p in summary["packings"].items():
        packings[name] = dict(p, depth_scale=REFERENCE_DEPTH_M / p["depth_m"])
    speed = []
    rows = summary["speed_check"]
    for depth in sorted({r["depth_m"] for r in rows}):
        by_v = {r["speed_m_s"]: r["side_perp_N"] for r in rows if r["depth_m"] == depth}
        vs = sorted(by_v)
        speed.append({
            "depth_m": depth, "speeds_m_s": vs, "forces_N": [by_v[v] for v in vs],
            "grains": max(r.get("grains", 0) for r in rows if r["depth_m"] == depth),
            "rises": [abs(by_v[b] - by_v[a]) / by_v[a] for a, b in zip(vs, vs[1:],
                                                                        strict=False)]})
    plastic = summary.get("plastic")
    if plastic is not None:
        plastic = dict(plastic, depth_scale=REFERENCE_DEPTH_M / plastic["depth_m"],
                       side_par_share=_par_share(plastic["side"]),
                       table_s3_side_par_share=_par_share(plastic["table_s3_side"]),
                       side_perp_shape_gap=_perp_shape_gap(plastic["side"],
                                                           plastic["table_s3_side"]))
    return {"mode": summary["mode"], "collisions": summary["collisions"], "packings": packings,
            "speed_check": speed, "plastic": plastic}


def _fit(side: dict) -> ForceFit:
    return ForceFit(side["c_s"], side["c_f"], side["c_l"], side["gamma"])


_PSI = np.linspace(0.0, 0.5 * np.pi, 181)


def _perp_shape_gap(side: dict, other: dict) -> float:
    """The largest difference over psi of F_perp(psi) / F_perp(90 deg) between two eq. 20
    sides' laws."""
    a, b = _fit(side), _fit(other)
    return float(np.max(np.abs(a.perpendicular(_PSI) / a.perpendicular(0.5 * np.pi)
                               - b.perpendicular(_PSI) / b.perpendicular(0.5 * np.pi))))


def _par_share(side: dict) -> float:
    """The largest eq. 20 sides' F_par over psi in [0, 90 deg], over F_perp at 90 deg: how much
    the rod's sides resist sliding along the axis against being pushed across it (the ratio
    that sets eta, section 5)."""
    fit = _fit(side)
    return float(np.max(fit.parallel(_PSI)) / fit.perpendicular(0.5 * np.pi))


def load_dem_summary(path) -> dict | None:
    """The DEM summary at ``path`` (see :data:`DEM_SUMMARY`), or None where there is none."""
    p = Path(path)
    return json.loads(p.read_text()) if p.is_file() else None


def compute(data: dict[str, list[dict]], dem_summary: dict | None = None) -> dict:
    """Every number of REPRODUCTION.md from the figures' rows (and the DEM summary)."""
    return {"animal": _animal(data), "rft": _rft(data), "dive": _dive(data),
            "sandfish": _sandfish(data), "robot": _robot(data), "gaps": _gaps(data),
            "dem": dem_results(dem_summary)}
