"""Our numbers beside the paper's: one :class:`Line` per target of REPRODUCTION.md.

:func:`judge` takes the numbers :func:`sandfish.experiments.results.compute` measured and the
paper's (:mod:`sandfish.targets`) and gives the rows of REPRODUCTION.md: the paper's value and
error, ours, the model that gave it, whether ours lies within the paper's error, and for a miss
a note with the measurement that explains it. A target whose model could not run is "not yet
measured". :func:`sandfish.experiments.reproduction.render` writes them as Markdown.

Tolerances: where the paper gives an error (``0.57 +- 0.01``) ours must lie within it. Where it
gives a bare number (``0.66``) ours must round to it: within half a unit of its last digit.
Where a line needs another tolerance its note says why.
"""

from __future__ import annotations

import dataclasses
import math

from sandfish.experiments.figures import (
    ANIMAL_A_OVER_LAMBDA,
    DIVE_ANGLE_DEG,
    DIVE_HEAD_STRESS,
    HEAD_DRAGS,
    ROBOT_A_OVER_LAMBDA,
    ROBOT_FREQUENCY,
    ROBOT_RFT_BODY,
    SANDFISH_FREQUENCY,
    THRUST_SCALE,
    XI_SWEEP_A_OVER_LAMBDA,
)
from sandfish.experiments.results import MODELS
from sandfish.media import REFERENCE_DEPTH_M
from sandfish.models.constants import ROBOT_SEGMENTS
from sandfish.targets import target

__all__ = ["Line", "NOT_YET", "SPEED_RISE_BOUND", "RESTITUTION_TOLERANCE", "judge",
           "dem_lines", "within"]

NOT_YET = "not yet measured"
FLAT, REDUCED = HEAD_DRAGS

# Speed independence (section 5.1): a rise of the drag force between two drag speeds below
# twice the paper's 5 % mean deviation of its DEM drag from experiment (section 3) reads as
# independent: each of the two forces may carry that deviation.
SPEED_RISE_BOUND = 2 * target("dem.validation_deviation").value / 100
# Restitution (table S1, e = 0.88 with no error): the contact law itself gives e = 0.864-0.886
# over the presets' diameters (exact ODE solution, tests/test_dem_engine.py), plus the O(dt)
# error of reading the rebound at the preset dt.
RESTITUTION_TOLERANCE = 0.02


@dataclasses.dataclass
class Line:
    """One row of REPRODUCTION.md."""

    section: str
    quantity: str
    paper: str
    ours: str
    model: str
    verdict: str  # "yes", "no", "input", "-" (no number to compare), or NOT_YET
    note: str = ""


def within(ours: float, value: float, error: float | None, digits: int | None = None) -> bool:
    """|ours - value| <= error, or (no error) ours rounds to ``value`` at ``digits`` decimals."""
    if ours is None or not math.isfinite(ours):
        return False
    if error is None:
        error = 0.5 * 10.0 ** (-digits)
    return abs(ours - value) <= error + 1e-12


def _fmt(x, digits=3):
    return "-" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _val(x):
    return NOT_YET if x is None else _fmt(x)


def _missing(ours) -> bool:
    return ours is None or (isinstance(ours, float) and not math.isfinite(ours))


class _Lines(list):
    def compare(self, section, quantity, paper_text, value, error, ours, model, note="",
                digits=None, fmt=3, explain_miss=""):
        if _missing(ours):
            self.append(Line(section, quantity, paper_text, NOT_YET, model, NOT_YET, note))
            return
        ok = within(ours, value, error, digits)
        text = note if ok or not explain_miss else (note + " " + explain_miss).strip()
        self.append(Line(section, quantity, paper_text, _fmt(ours, fmt), model,
                         "yes" if ok else "no", text))

    def paper(self, section, quantity, key, ours, model, note="", fmt=3, explain_miss="",
              digits=2):
        """Compare with target ``key``: within its error, or rounding to it (``digits``)."""
        t = target(key)
        self.compare(section, quantity, t.quote(), t.value, t.error, ours, model, note,
                     digits=None if t.error is not None else digits, fmt=fmt,
                     explain_miss=explain_miss)

    def at_least(self, section, quantity, paper_text, bound, ours, model, note="", fmt=1,
                 explain_miss=""):
        if _missing(ours):
            self.append(Line(section, quantity, paper_text, NOT_YET, model, NOT_YET, note))
            return
        ok = ours >= bound
        text = note if ok or not explain_miss else (note + " " + explain_miss).strip()
        self.append(Line(section, quantity, paper_text, _fmt(ours, fmt), model,
                         "yes" if ok else "no", text))

    def info(self, section, quantity, paper_text, ours, model, verdict, note=""):
        self.append(Line(section, quantity, paper_text, ours, model, verdict, note))


def sandfish_gap(results, shape: str, paper_key: str | None = None) -> str:
    """Measured: where our sandfish models stand between the RFT and the paper's DEM model
    (``paper_key``: the paper's eta for this body, to say how much of the gap recoil closes)."""
    g = results["gaps"][shape]
    closed = ""
    if paper_key is not None and g["no_recoil"] and g["recoil"] and g["rft"]:
        paper = target(paper_key).value
        if g["rft"] > paper:
            frac = (g["no_recoil"] - g["recoil"]) / (g["rft"] - paper)
            closed = (f" Recoil closes {100 * frac:.0f} % of the gap from the RFT to the "
                      f"paper's {paper}.")
    body_below = 100 * (1 - THRUST_SCALE)
    return (f"Measured ({shape}, A/lambda {ANIMAL_A_OVER_LAMBDA:g}, f {SANDFISH_FREQUENCY:g} "
            f"Hz): RFT eq. 3.5 (no recoil, head drag {g['head_drag']:g}) eta {_val(g['rft'])}; "
            f"inertia-free without recoil {_val(g['no_recoil'])}, with recoil "
            f"{_val(g['recoil'])}; MuJoCo {_val(g['sim'])}. Our MuJoCo swimmer applies the RFT "
            "force law to each segment (no DEM), so it follows the inertia-free RFT swimmer; "
            f"recoil and yaw lower eta.{closed} The paper finds the DEM body force about "
            f"{body_below:.0f} % below the RFT's (s. 7): the RFT with body force x "
            f"{THRUST_SCALE:g} gives {_val(g['rft_half'])}.")


def robot_gap(results) -> str:
    """Measured: our robot models against the continuous-body RFT in 6 mm plastic."""
    g = results["gaps"]["robot"]
    cont, sim = g["rft_continuous"], g["sim"]
    ratio = f"{sim / cont:.2f}" if sim and cont else NOT_YET
    p_cont, p_sim = target("rft.eta_robot_continuous"), target("robot.eta_simulation")
    return (f"Measured (A/lambda {ROBOT_A_OVER_LAMBDA:g}, f {ROBOT_FREQUENCY:g} Hz): "
            f"continuous-body RFT eta {_val(cont)} (paper {p_cont.quote()}); "
            f"{ROBOT_SEGMENTS}-segment inertia-free without recoil {_val(g['no_recoil'])}, "
            f"with recoil {_val(g['recoil'])}; MuJoCo {_val(sim)}. Robot over continuous RFT: "
            f"{ratio} (paper {p_sim.value:g} / {p_cont.value:g} = "
            f"{p_sim.value / p_cont.value:.2f}). Our 6 mm force law gives a higher eta than "
            "the paper's throughout (see the RFT row), and the models inherit it.")


def _yaw_note(results) -> str:
    """Measured yaw of the mean axis and of the head segment at xi = 0.5 and 1 (inertia-free)."""
    yaw = results["gaps"]["yaw"]
    if not yaw:
        return "Not explained by a measurement yet."
    xi_half, xi_one = target("robot.yaw_xi").value, target("robot.xi_fastest").value
    bound = target("robot.yaw_min").value
    parts, ratios, heads = [], [], []
    for label, y in yaw.items():
        (mean_half, mean_one), (head_half, head_one) = (y["yaw_amplitude_deg"],
                                                        y["head_yaw_amplitude_deg"])
        parts.append(f"{label}: mean axis {mean_half:.0f} deg at xi {xi_half:g} vs "
                     f"{mean_one:.0f} at xi {xi_one:g}; head segment {head_half:.0f} vs "
                     f"{head_one:.0f}")
        ratios.append(mean_half / mean_one)
        heads.append(min(head_half, head_one))
    head = (f" The head segment yaws more than {bound:g} deg at xi {xi_one:g} as well (the "
            "undulation turns it), so a head yaw would not single out non-integer xi."
            if min(heads) > bound else "")
    return (f"Measured (inertia-free): {'; '.join(parts)}. The mean axis yaws at most "
            f"{max(ratios):.1f} x as much at xi {xi_half:g} as at xi {xi_one:g}.{head} Our "
            "models do not show the paper's large non-integer yaw; not explained further yet.")


def _animal(L, results):
    s = "animal (s. 2)"
    r = results["animal"]
    a = ANIMAL_A_OVER_LAMBDA
    for tag, model in MODELS:
        L.paper(s, "A/lambda (3 mm), vs our optimum A/lambda (tapered)", "animal.a_over_lambda",
                r[tag]["a_opt_tapered"], model,
                "the animal's A/lambda lies near the models' speed optimum (s. 6)")
    for tag, model in MODELS:
        L.paper(s, f"A at A/lambda = {a:g} (bl)", "animal.amplitude", r[tag]["amplitude_bl"],
                model)
        L.paper(s, f"lambda at A/lambda = {a:g} (bl)", "animal.wavelength",
                r[tag]["wavelength_bl"], model)
    xi = target("animal.xi")
    for tag, model in MODELS:
        step = r[tag]["xi_step"]
        L.compare(s, "xi (fastest xi of the model, grid point)", f"about {xi.value:.1f}",
                  xi.value, step, r[tag]["fastest_xi"], model,
                  f"tolerance {step:g}: one step of the xi grid", fmt=2)
    for tag, model in MODELS:
        L.paper(s, "eta, 3 mm (tapered model, slope of v_x/lambda vs f)", "animal.eta",
                r[tag]["eta_tapered"], model, explain_miss=sandfish_gap(results, "tapered"))
    L.info(s, "eta, 0.3 mm", target("animal.eta_03mm").quote(), "-", "-", "-",
           "not modelled: the paper gives no force law for 0.3 mm particles")
    a_animal = target("animal.a_over_lambda").value
    for tag, model in MODELS:
        L.paper(s, f"speed per cycle at A/lambda = {a_animal:g} (bl/cycle)",
                "animal.speed_per_cycle", r[tag]["speed_at_animal_a"], model,
                explain_miss="Speed per cycle is eta lambda / L, so the eta gap carries over. "
                             + sandfish_gap(results, "tapered"))
    body = r["body"]
    dims = (NOT_YET if body is None else
            f"{100 * body['length_m']:.1f} cm, {1000 * body['mass_kg']:.1f} g, "
            f"{100 * body['max_width_m']:.2f} cm")

    def cm_g(prefix):
        return (f"{target(prefix + '.length').quote(100)} cm, "
                f"{target(prefix + '.mass').quote(1000)} g, "
                f"{target(prefix + '.max_width').quote(100)} cm")

    L.info(s, "length, mass, max width", f"{cm_g('animal')} (sim: {cm_g('sim')})", dims,
           "sandfish.models", "input", "the simulation column of table S1, as the paper")


def _rft_section(L, results):
    s = "RFT (s. 3, 5)"
    r = results["rft"]
    a = ANIMAL_A_OVER_LAMBDA
    lp_paper = target("rft.eta_lp_flat")
    for medium, key in (("glass-3mm-lp", "rft.eta_lp_flat"), ("glass-3mm-cp", "rft.eta_cp_flat")):
        m, paper = r["flat"][medium], target(key)
        L.paper(s, f"eta, A/lambda {a:g}, flat head, {medium}", key, m["eta"], "RFT (eq. 3.5)",
                explain_miss=f"Measured: our RFT gives {paper.quote()} at "
                             f"{m['head_drag_for_paper']:.2f} x the table S3 end-cap force: "
                             "the paper's number implies a slightly larger head drag (or a "
                             "different cap-fit reading) in this medium.")
    paper = target("rft.eta_reduced_head")
    L.paper(s, f"eta with reduced head drag ({100 * REDUCED:.0f} % of the flat head's)",
            "rft.eta_reduced_head", r["reduced"]["eta"], "RFT (eq. 3.5)",
            explain_miss=f"Measured: our RFT gives {paper.quote()} at "
                         f"{r['reduced']['head_drag_for_paper']:.2f} x the flat-head drag, not "
                         f"{REDUCED:g} x; eta falls monotonically with head drag (flat head "
                         f"{lp_paper.quote()} matches), so the paper's reduced-drag value "
                         f"implies a larger head force than {100 * REDUCED:.0f} % of ours.")
    band = r["band"]
    if band:
        ordered = band["ordered_fraction"]
        L.info(s, f"band: flat head lower bound, {100 * REDUCED:.0f} % head drag upper bound",
               "lower / upper", f"upper >= lower at {100 * ordered:.0f} % of {band['points']} "
               "A/lambda", "RFT", "yes" if ordered == 1.0 else "no")
        lo, hi = target("rft.monotonic_range").value
        L.info(s, f"eta increases monotonically for {lo:g} < A/lambda < {hi:g}", "monotonic",
               "monotonic" if band["monotonic"] else "not monotonic", "RFT",
               "yes" if band["monotonic"] else "no",
               f"{band['points']} points, {band['a_min']:.2f}..{band['a_max']:.2f}")
    optima = r["optima"]
    p_flat, p_reduced = target("rft.a_opt_flat"), target("rft.a_opt_reduced_head")
    order = (f"flat head below {100 * REDUCED:.0f} % head drag, as the paper"
             if optima[FLAT]["a_opt"] < optima[REDUCED]["a_opt"]
             else f"our order is reversed: flat head {optima[FLAT]['a_opt']:.3f} above "
                  f"{100 * REDUCED:.0f} % head drag {optima[REDUCED]['a_opt']:.3f} (the paper: "
                  f"{p_flat.quote()} below {p_reduced.quote()})")
    for h, paper in ((FLAT, p_flat), (REDUCED, p_reduced)):
        o = optima[h]
        L.paper(s, f"A/lambda of max speed per cycle, head drag {h:g}", paper.key, o["a_opt"],
                "RFT",
                explain_miss=f"Measured: our maximum is {o['speed']:.3f} bl/cycle; at the "
                             f"paper's A/lambda = {paper.quote()} the speed is "
                             f"{o['speed_at_paper_a']:.3f} "
                             f"({100 * (1 - o['speed_at_paper_a'] / o['speed']):.1f} % lower): "
                             "the peak is flat, so its position is sensitive to the force law's "
                             f"details; {order}.")
    half = target("rft.a_opt_half_thrust")
    L.paper(s, f"A/lambda of max speed, body force x {THRUST_SCALE:g}", half.key,
            r["a_opt_half_thrust"], "RFT")
    for tag, model in MODELS:
        L.compare(s, "... matches the non-tapered model's optimum",
                  f"{half.quote()} (RFT x {THRUST_SCALE:g})", r["a_opt_half_thrust"], 0.02,
                  r["a_opt_uniform"][tag], model,
                  "tolerance 0.02: the grid spacing near the peak")
    parts = [f"region {region}: max |analytic - numerical| = {dev:.2f}"
             for region, dev in r["regions"].items()]
    L.info(s, "analytic regions (eqs. 5.2, 5.4, 5.6, table S2)", "qualitative agreement",
           "; ".join(parts), "RFT, head drag 0", "-",
           f"eq. 5.4 with table S2 reaches eta = 1 at A/lambda = {r['region_2_eta_one']:.3f} "
           "(C_S|| = 4 C_S_perp A/lambda), inside region 2")
    c = r["robot_continuous"]
    body = {k: f"{100 * v:g}" for k, v in ROBOT_RFT_BODY.items()}
    head = f"{body['body_width']} x {body['body_height']} cm"
    L.paper(s, f"eta, continuous robot body, 6 mm plastic, A/lambda {ROBOT_A_OVER_LAMBDA:g}",
            "rft.eta_robot_continuous", c["eta"], f"RFT ({body['body_length']} x {head} tube)",
            explain_miss=f"Measured: without any head drag our RFT gives "
                         f"{c['eta_no_head']:.3f}; {target('rft.eta_robot_continuous').quote()} "
                         f"needs {c['head_drag_for_paper']:.1f} x the table S3 end-cap force on "
                         f"the {head} head. The 6 mm end-cap fit (C_S = 0.73 N vs 3.21 N on "
                         "the sides) makes the head drag small in our reading.")
    _dive_lines(L, results, s)


def _dive_lines(L, results, s_rft):
    reductions = results["dive"]
    dive = f"{DIVE_ANGLE_DEG:g} deg dive"
    p_rft, p_sim = target("rft.dive_eta_reduction"), target("sim.dive_speed_reduction")
    for h in HEAD_DRAGS:
        label = f"RFT, head drag {h:g}"
        if label in reductions:
            L.compare(s_rft, f"{dive} (head stress {DIVE_HEAD_STRESS:g} x): eta reduction, "
                      f"{label[5:]}", f"about {p_rft.quote()} %", p_rft.value, 2.5,
                      reductions[label]["reduction"], "RFT",
                      "tolerance 2.5 points: 'approximately 15 per cent'", fmt=1,
                      explain_miss=f"Measured: with the tapered head's smaller drag, "
                                   f"{DIVE_HEAD_STRESS:g} x of it costs less thrust; the "
                                   f"paper's {p_rft.quote()} % matches the flat head.")
    s = "numerical sandfish (s. 7)"
    for label, model in (("simulation tapered", MODELS[0][1]),
                         ("inertia-free tapered", MODELS[1][1])):
        red = reductions[label]["reduction"] if label in reductions else None
        L.compare(s, f"{dive}: speed reduction (tapered)", f"about {p_sim.quote()} %",
                  p_sim.value, 2.5, red, model,
                  "tolerance 2.5 points" if red is not None else
                  "needs simulate(dive_angle_deg=, head_stress_factor=)", fmt=1,
                  explain_miss=f"Measured: the tapered head carries little of the drag, so "
                               f"{DIVE_HEAD_STRESS:g} x head stress changes the speed little.")


def _sandfish_section(L, results):
    s = "numerical sandfish (s. 4.1)"
    a = ANIMAL_A_OVER_LAMBDA
    for tag, model in MODELS:
        r = results["sandfish"][tag]
        L.paper(s, f"flat head, square tube, LP, A/lambda {a:g}: eta (f = "
                f"{SANDFISH_FREQUENCY:g} Hz)", "sim.eta_flat_head", r["eta_uniform"], model,
                explain_miss=sandfish_gap(results, "uniform", "sim.eta_flat_head"))
        L.paper(s, "tapered, LP: eta (slope of v_x/lambda vs f)", "sim.eta_tapered",
                r["eta_tapered"], model,
                explain_miss=sandfish_gap(results, "tapered", "sim.eta_tapered"))
        L.compare(s, "tapered: v_x linear in f (R^2 of a line)", "linear", 1.0, 0.01,
                  r["r2_tapered"], model, "yes if R^2 >= 0.99", fmt=4)
    for tag, model in MODELS:
        r = results["sandfish"][tag]
        L.paper(s, "tapered: max speed per cycle (bl/cycle), cubic fit", "sim.speed_per_cycle_max",
                r["speed_max"], model, explain_miss="Speed per cycle is eta lambda / L. "
                                                    + sandfish_gap(results, "tapered"))
        L.paper(s, "tapered: A/lambda of the max", "sim.a_opt", r["a_opt"], model)
        quantity = "tapered faster than square at every A/lambda; same optimum"
        if r["faster_fraction"] is not None:
            faster = r["faster_fraction"]
            L.info(s, quantity, "always; same", f"faster at {100 * faster:.0f} % of "
                   f"{r['faster_points']}; optima {_fmt(r['a_opt'])} vs "
                   f"{_fmt(r['a_opt_uniform'])}", model, "yes" if faster == 1.0 else "no")
        else:
            L.info(s, quantity, "always; same", NOT_YET, model, NOT_YET)
    head_end, tail_start = target("sim.taper_head_end"), target("sim.taper_tail_start")
    L.info(s, "taper; segments", f"width linear to {head_end.fraction()} bl and from "
           f"{tail_start.fraction()} bl; {target('sim.segments').value} segments",
           "as the paper", "sandfish.models", "input")


def _robot_section(L, results):
    s = "robot (s. 4.2, 6)"
    n_seg = ROBOT_SEGMENTS
    for tag, model in MODELS:
        r = results["robot"][tag]
        L.paper(s, f"{n_seg} segments, A/lambda {ROBOT_A_OVER_LAMBDA:g}: eta vs the robot "
                "simulation", "robot.eta_simulation", r["eta"], model,
                explain_miss=robot_gap(results))
        L.paper(s, "... vs the robot experiment", "robot.eta_experiment", r["eta"], model,
                explain_miss="As the row above.")
        L.compare(s, "v_x linear in f (R^2)", "linear", 1.0, 0.01, r["r2"], model,
                  "yes if R^2 >= 0.99", fmt=4)
    onset = target("robot.plateau_segments")
    for tag, model in MODELS:
        r = results["robot"][tag]
        n_max = r["n_max"] if r["n_max"] is not None else "max"
        L.compare(s, f"eta vs N: N where eta reaches 95 % of its N = {n_max} value",
                  f"about {onset.quote()}", onset.value, 5.0, r["plateau_onset"], model,
                  "tolerance 5: the grid's spacing around 15", fmt=0)
        L.paper(s, f"eta on the plateau (N = {n_max})", "robot.eta_plateau", r["eta_plateau"],
                model, explain_miss=robot_gap(results))
    for tag, model in MODELS:
        r = results["robot"][tag]
        L.paper(s, f"max speed per cycle (bl/cycle), f = {ROBOT_FREQUENCY:g} Hz",
                "robot.speed_per_cycle_max", r["speed_max"], model,
                explain_miss="Speed per cycle is eta lambda / L. " + robot_gap(results))
        L.paper(s, "A/lambda of the max", "robot.a_opt", r["a_opt"], model,
                explain_miss="Not explained by a measurement yet: the robot's speed peak "
                             "lies lower than the paper's, while the sandfish's matches.")
    xi, yaw_xi, yaw_min = (target("robot.xi_fastest"), target("robot.yaw_xi"),
                           target("robot.yaw_min"))
    for tag, model in MODELS:
        r = results["robot"][tag]
        L.compare(s, f"xi sweep, A/lambda {XI_SWEEP_A_OVER_LAMBDA:g}: fastest xi (grid point)",
                  f"near {xi.quote()}", xi.value, max(r["xi_step"], 0.25), r["fastest_xi"],
                  model, "tolerance 0.25: 'near 1' read as within a quarter period", fmt=2)
        L.at_least(s, f"yaw amplitude at xi = {yaw_xi.quote()} (deg)", f"> {yaw_min.quote()}",
                   yaw_min.value, r["yaw_deg"], model, explain_miss=_yaw_note(results))
    dev, dev41 = results["robot"]["form_deviation"], results["robot"]["eq41_deviation"]
    paper = target("robot.form_deviation")
    L.compare(s, f"N = {n_seg}: spatial form's deviation from the target A/lambda "
              f"{ROBOT_A_OVER_LAMBDA:g}", f"as much as {paper.quote()} %", paper.value, 5.0,
              100 * dev, "sandfish.kinematics (eq. 4.2, beta_0 fitted)", "tolerance 5 points",
              fmt=1,
              explain_miss=f"Measured: with beta_0 chosen so that the cycle-mean fitted "
                           f"A/lambda is {ROBOT_A_OVER_LAMBDA:g} the form varies by "
                           f"{100 * dev:.1f} % over a cycle; eq. 4.1 angles sampled on {n_seg} "
                           f"segments give a fitted A/lambda off by up to {100 * dev41:.0f} %. "
                           f"Neither reaches the paper's {paper.quote()} %, whose definition it "
                           "does not state.")
    depth = target("robot.burial_depth").quote(100)
    L.info(s, "burial depth", f"{depth} cm from the robot's top",
           f"{depth} cm + half the height (centre)", "sandfish.swim default", "input")


def _fits_text(ours: dict, paper: dict, scale: float):
    keys = ("c_s", "c_f", "c_l", "gamma")
    mine = "/".join(f"{ours[k] * (1.0 if k == 'gamma' else scale):.3g}" for k in keys)
    theirs = "/".join(f"{paper[k]:.3g}" for k in keys)
    return mine, theirs


def _plastic_lines(L: _Lines, s: str, model: str, p: dict | None,
                   glass_lp_phi: float) -> None:
    """Figure S4's rod in our 6 mm plastic bed: table S3's 6 mm rows are the paper's own DEM
    of that rod, so these lines compare our medium with theirs where the robot swims."""
    if p is None:
        L.info(s, "eq. 20 fits, 6 mm plastic (figure S4 rod)", "table S3", NOT_YET, model,
               NOT_YET, "run `make reproduce-dem` (docs/dem/summary.json)")
        return
    where = (f"ours refitted at {p['depth_m'] * 100:.1f} cm, {p['speed_m_s'] * 100:.0f} cm/s"
             + ("" if abs(p["depth_scale"] - 1.0) < 1e-9 else
                f", scaled linearly to {100 * REFERENCE_DEPTH_M:g} cm")
             + f"; {p['grains']} grains")
    L.info(s, "volume fraction, 6 mm plastic LP bed (user mode)", "'loosely packed' (figure "
           "S4), no number", f"{p['volume_fraction']:.3f}", model, "-",
           f"{p['grains']} grains; poured and settled as the glass LP bed (sandfish.dem.bed), "
           f"which settles at {glass_lp_phi:.3f}: table S1's grain friction is 0.08 here, "
           "0.10 in glass")
    for face in ("side", "cap"):
        mine, theirs = _fits_text(p[face], p[f"table_s3_{face}"], p["depth_scale"])
        extra = ""
        if face == "side":
            extra = (f". Shape: F_perp(psi) / F_perp(90 deg) within "
                     f"{p['side_perp_shape_gap']:.3f} of table S3's, but "
                     f"the sides' largest F_par / F_perp(90 deg) is {p['side_par_share']:.3f} "
                     f"against table S3's {p['table_s3_side_par_share']:.3f}: against being "
                     "pushed across it, our grains resist sliding along the rod "
                     f"{p['side_par_share'] / p['table_s3_side_par_share']:.2f} times as much "
                     "as the paper's")
        L.info(s, f"eq. 20 {face} C_S/C_F/C_L/gamma (N), 6 mm plastic LP (figure S4 rod)",
               f"{theirs} (table S3)", mine, model, "-",
               f"{where}; R^2 {p[face + '_r2']:.3f}{extra}.")
    paper = target("rft.eta_robot_continuous")
    L.compare(s, f"eta of the continuous robot body, A/lambda {ROBOT_A_OVER_LAMBDA:g}, from the "
              "DEM-derived 6 mm medium", f"{paper.value:.2f}", paper.value, 0.01,
              p["eta_rft_robot"], "RFT eq. 3.5 on the DEM medium",
              f"table S3 medium in the same RFT: {p['eta_rft_robot_table_s3']:.3f}.",
              explain_miss="our weaker F_par raises eta, our stronger end cap lowers it; "
              "neither law reaches the paper's 0.56 on this body (see the robot's RFT row).")


def dem_lines(dem: dict | None) -> list[Line]:
    """The DEM targets from :func:`sandfish.experiments.results.dem_results` (None: the DEM
    summary is absent, every line "not yet measured")."""
    L = _Lines()
    s = "DEM (s. 3, tables S1-S3)"
    model = "sandfish.dem"
    if dem is None:
        for quantity in ("restitution (table S1)", "LP / CP volume fractions", "force fits "
                         "(table S3)", "eta from the DEM medium", "speed independence"):
            L.info(s, quantity, "see sandfish/data/paper_targets.toml", NOT_YET, model, NOT_YET,
                   "run `make reproduce-dem` (docs/dem/summary.json)")
        return list(L)
    for preset, c in dem["collisions"].items():
        e = target(f"dem.{preset.split('-')[0]}.restitution").value
        L.compare(s, f"restitution at 0.48 m/s, {preset} (table S1)", f"{e:.2f}", e,
                  RESTITUTION_TOLERANCE, c["restitution"], model,
                  f"contact {c['contact_time_s'] * 1e3:.2f} ms, peak overlap "
                  f"{c['max_overlap_over_radius'] * 100:.2f} % of r; tolerance "
                  f"{RESTITUTION_TOLERANCE:g}: the contact law's own spread over the grain "
                  "sizes, e = 0.864-0.886 (tests/test_dem_engine.py)")
    packs = dem["packings"]
    mode = dem["mode"]
    mu_pp = target("dem.glass.mu_pp").value
    for packing in ("lp", "cp"):
        p, phi = packs[packing], target(f"dem.volume_fraction_{packing}").value
        L.compare(s, f"volume fraction, {packing.upper()} bed ({mode} mode)", f"{phi:.2f}",
                  phi, 0.005, p["volume_fraction"], model,
                  f"{p['grains']} grains; poured with friction, settled (sandfish.dem.bed)",
                  explain_miss=f"LP: restoring table S1's mu_pp = {mu_pp:.2f} after the pour "
                  "lets the bed slump from 0.607 to 0.611; more preparation friction did not "
                  "help.")
    for packing in ("lp", "cp"):
        p = packs[packing]
        for face in ("side", "cap"):
            mine, theirs = _fits_text(p[face], p[f"table_s3_{face}"], p["depth_scale"])
            L.info(s, f"eq. 20 {face} C_S/C_F/C_L/gamma (N), {packing.upper()}",
                   f"{theirs} (table S3)", mine, model, "-",
                   f"ours refitted at {p['depth_m'] * 100:.1f} cm, {p['speed_m_s'] * 100:.0f} "
                   f"cm/s, scaled linearly to {100 * REFERENCE_DEPTH_M:g} cm; R^2 "
                   f"{p[face + '_r2']:.3f}. Our bed is {p['grains']} grains (the paper's "
                   "~350,000), so walls and the free surface sit closer to the rod."
                   + (" The cap's fit is ill-conditioned (C_S and gamma trade off) when its "
                      "force barely varies with psi." if p[face]["gamma"] < 0.05 else ""))
    for packing, key in (("lp", "rft.eta_lp_flat"), ("cp", "rft.eta_cp_flat")):
        p, paper = packs[packing], target(key).value
        L.compare(s, f"eta at A/lambda {ANIMAL_A_OVER_LAMBDA:g} from the DEM-derived medium, "
                  f"{packing.upper()}", f"{paper:.2f}", paper, 0.01, p["eta_rft"],
                  "RFT eq. 3.5 on the DEM medium",
                  f"table S3 medium in the same RFT: {p['eta_rft_table_s3']:.3f}.",
                  explain_miss="eta depends only on the shape of the force laws (ratios), "
                  "which our smaller, shallower beds change (see the fits).")
    _plastic_lines(L, s, model, dem.get("plastic"), packs["lp"]["volume_fraction"])
    below = 100 * target("dem.speed_independent_below").value
    for check in dem["speed_check"]:
        vs, rises = check["speeds_m_s"], check["rises"]
        text = " / ".join(f"{f:.3f}" for f in check["forces_N"])
        L.info(s, f"speed independence: psi 90 side force at "
               f"{'/'.join(f'{v * 100:g}' for v in vs)} cm/s, {check['depth_m'] * 100:.1f} cm "
               "deep (N)", f"independent below ~{below:g} cm/s", text, model,
               "yes" if max(rises) < SPEED_RISE_BOUND else "no",
               f"{check['grains']} grains ({mode} bed). Rise {rises[0] * 100:.1f} % from "
               f"{vs[0] * 100:g} to {vs[1] * 100:g} cm/s (bound {100 * SPEED_RISE_BOUND:g} %: "
               "twice the paper's 5 % DEM-experiment deviation, s. 3), "
               f"then {max(rises[1:] or [0.0]) * 100:.1f} % per doubling: quasi-static up to "
               "~10 cm/s, rate-strengthening beyond. The tiny test beds (8,400 grains, 2.5 cm "
               "deep) rise 12-16 % from 5 to 10 cm/s (3 seeds), so size and depth matter; the "
               "friction regularisation does not (no tangential damping: no rate scale; with "
               "G_t = G_n it rose as much).")
    return list(L)


def judge(results: dict) -> list[Line]:
    """Every target as a :class:`Line`, from :func:`sandfish.experiments.results.compute`."""
    lines = _Lines()
    _animal(lines, results)
    _rft_section(lines, results)
    _sandfish_section(lines, results)
    _robot_section(lines, results)
    lines.extend(dem_lines(results["dem"]))
    return list(lines)
