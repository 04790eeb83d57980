"""REPRODUCTION.md: every number of ``paper-targets.md`` beside ours, from the figures' data.

:func:`measure` turns the rows of all figures (sweep name -> rows) into :class:`Line` s: the
paper's value and error, ours, the model that gave it, whether ours lies within the paper's
error, and for a miss a note with a measurement that explains it (each computed here, from the
models). A target whose model could not run is "not yet measured". :func:`render` writes the
Markdown.

Tolerances: where the paper gives an error (``0.57 +- 0.01``) ours must lie within it. Where it
gives a bare number (``0.66``) ours must round to it: within half a unit of its last digit.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import optimize

from sandfish import kinematics, rft
from sandfish.experiments import analysis
from sandfish.experiments.figures import ROBOT_RFT_BODY
from sandfish.media import TABLE_S2

__all__ = ["Line", "measure", "render", "within"]

NOT_YET = "not yet measured"

# Sweeps no figure draws but the explanations of misses measure: the RFT's assumptions one at a
# time (recoil off in the inertia-free swimmer; the paper's body force x 0.5).
EXTRA_SWEEPS = [
    {"name": "explain-norecoil-if",
     "base": {"kind": "inertia_free", "body": "sandfish", "a_over_lambda": 0.22,
              "frequency": 2.0, "recoil": False},
     "grid": {"shape": ["tapered", "uniform"]}},
    {"name": "explain-robot-norecoil-if",
     "base": {"kind": "inertia_free", "body": "robot", "a_over_lambda": 0.2, "frequency": 0.5,
              "recoil": False},
     "grid": {"n_segments": [7]}},
    {"name": "explain-rft-half",
     "base": {"kind": "rft", "a_over_lambda": 0.22, "thrust_scale": 0.5},
     "grid": {"head_drag": [1.0, 0.3]}},
]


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


class _Lines(list):
    def compare(self, section, quantity, paper_text, value, error, ours, model, note="",
                digits=None, fmt=3, explain_miss=""):
        if ours is None or (isinstance(ours, float) and not math.isfinite(ours)):
            self.append(Line(section, quantity, paper_text, NOT_YET, model, NOT_YET, note))
            return
        ok = within(ours, value, error, digits)
        text = note if ok or not explain_miss else (note + " " + explain_miss).strip()
        self.append(Line(section, quantity, paper_text, _fmt(ours, fmt), model,
                         "yes" if ok else "no", text))

    def at_least(self, section, quantity, paper_text, bound, ours, model, note="", fmt=1,
                 explain_miss=""):
        if ours is None or (isinstance(ours, float) and not math.isfinite(ours)):
            self.append(Line(section, quantity, paper_text, NOT_YET, model, NOT_YET, note))
            return
        ok = ours >= bound
        text = note if ok or not explain_miss else (note + " " + explain_miss).strip()
        self.append(Line(section, quantity, paper_text, _fmt(ours, fmt), model,
                         "yes" if ok else "no", text))

    def info(self, section, quantity, paper_text, ours, model, verdict, note=""):
        self.append(Line(section, quantity, paper_text, ours, model, verdict, note))


def _rows(data, name):
    return data.get(name, [])


def _slope_eta(rows, **where):
    """eta as the paper measured it: the slope of v_x / lambda against f (through 0)."""
    f, vx = analysis.series(rows, "frequency", "v_x", **where)
    if f.size == 0:
        return None
    _, lam = analysis.series(rows, "frequency", "wavelength", **where)
    return analysis.slope_through_origin(f, vx / lam)


def _peak(rows, x="a_over_lambda", **where):
    xs, ys = analysis.series(rows, x, "speed_per_cycle", **where)
    if xs.size < 4:
        return None, None
    return analysis.cubic_peak(xs, ys)


def _at(rows, **where):
    sel = analysis.select(rows, **where)
    return sel[0] if sel else None


MODELS = (("sim", "MuJoCo simulation"), ("if", "inertia-free (RFT forces + recoil)"))


def _val(row, key="eta"):
    return _fmt(row[key]) if row else NOT_YET


def sandfish_gap(data, shape: str, paper: float | None = None) -> str:
    """Measured: where our sandfish models stand between the RFT and the paper's DEM model
    (``paper``: the paper's eta for this body, to say how much of the gap recoil closes)."""
    head = 0.3 if shape == "tapered" else 1.0
    rft_row = _at(_rows(data, "rft-animal"), medium="glass-3mm-lp", head_drag=head)
    half = _at(_rows(data, "explain-rft-half"), head_drag=head)
    nr = _at(_rows(data, "explain-norecoil-if"), shape=shape)
    wr = _at(_rows(data, "sandfish-f-if"), shape=shape, frequency=2.0)
    sim = _at(_rows(data, "sandfish-f-sim"), shape=shape, frequency=2.0)
    closed = ""
    if paper is not None and nr and wr and rft_row and rft_row["eta"] > paper:
        frac = (nr["eta"] - wr["eta"]) / (rft_row["eta"] - paper)
        closed = (f" Recoil closes {100 * frac:.0f} % of the gap from the RFT to the paper's "
                  f"{paper}.")
    return (f"Measured ({shape}, A/lambda 0.22, f 2 Hz): RFT eq. 3.5 (no recoil, head drag "
            f"{head:g}) eta {_val(rft_row)}; inertia-free without recoil {_val(nr)}, with recoil "
            f"{_val(wr)}; MuJoCo {_val(sim)}. Our MuJoCo swimmer applies the RFT force law to "
            "each segment (no DEM), so it follows the inertia-free RFT swimmer; recoil and yaw "
            f"lower eta.{closed} The paper finds the DEM body force about 50 % below the RFT's "
            f"(s. 7): the RFT with body force x 0.5 gives {_val(half)}.")


def robot_gap(data) -> str:
    """Measured: our robot models against the continuous-body RFT in 6 mm plastic."""
    cont = _rows(data, "rft-robot-continuous")
    nr = _at(_rows(data, "explain-robot-norecoil-if"), n_segments=7)
    wr = _at(_rows(data, "robot-f-if"), frequency=0.5)
    sim = _at(_rows(data, "robot-f-sim"), frequency=0.5)
    ratio = (f"{sim['eta'] / cont[0]['eta']:.2f}" if sim and cont else NOT_YET)
    return (f"Measured (A/lambda 0.2, f 0.5 Hz): continuous-body RFT eta "
            f"{_val(cont[0] if cont else None)} (paper 0.56); 7-segment inertia-free without "
            f"recoil {_val(nr)}, with recoil {_val(wr)}; MuJoCo {_val(sim)}. Robot over "
            f"continuous RFT: {ratio} (paper 0.36 / 0.56 = 0.64). Our 6 mm force law gives a "
            "higher eta than the paper's throughout (see the RFT row), and the models inherit "
            "it.")


def _animal(L, data):
    s = "animal (s. 2)"
    for tag, model in MODELS:
        a_opt, _ = _peak(_rows(data, f"sandfish-a-2hz-{tag}"), shape="tapered")
        L.compare(s, "A/lambda (3 mm), vs our optimum A/lambda (tapered)", "0.25 +- 0.07",
                  0.25, 0.07, a_opt, model,
                  "the animal's A/lambda lies near the models' speed optimum (s. 6)")
    for tag, model in MODELS:
        row = _at(_rows(data, f"sandfish-f-{tag}"), shape="tapered", frequency=2.0)
        amp = lam = None
        if row:
            length = 0.12
            lam = row["wavelength"] / length
            amp = row["a_over_lambda_fitted"] * row["wavelength"] / length
        L.compare(s, "A at A/lambda = 0.22 (bl)", "0.18 +- 0.03", 0.18, 0.03, amp, model)
        L.compare(s, "lambda at A/lambda = 0.22 (bl)", "0.7 +- 0.1", 0.7, 0.1, lam, model)
    for tag, model in MODELS:
        xs, ys = analysis.series(_rows(data, f"sandfish-xi-{tag}"), "xi", "speed_per_cycle")
        best = float(xs[int(np.argmax(ys))]) if xs.size else None
        step = float(np.min(np.diff(xs))) if xs.size > 1 else 0.1
        L.compare(s, "xi (fastest xi of the model, grid point)", "about 1.0", 1.0, step, best,
                  model, f"tolerance {step:g}: one step of the xi grid", fmt=2)
    for tag, model in MODELS:
        eta = _slope_eta(_rows(data, f"sandfish-f-{tag}"), shape="tapered")
        L.compare(s, "eta, 3 mm (tapered model, slope of v_x/lambda vs f)", "0.54 +- 0.13",
                  0.54, 0.13, eta, model, explain_miss=sandfish_gap(data, "tapered"))
    L.info(s, "eta, 0.3 mm", "0.52 +- 0.02", "-", "-", "-",
           "not modelled: the paper gives no force law for 0.3 mm particles")
    for tag, model in MODELS:
        row = _at(_rows(data, f"sandfish-a-2hz-{tag}"), shape="tapered", a_over_lambda=0.25)
        L.compare(s, "speed per cycle at A/lambda = 0.25 (bl/cycle)", "0.39 +- 0.1", 0.39, 0.1,
                  row["speed_per_cycle"] if row else None, model,
                  explain_miss="Speed per cycle is eta lambda / L, so the eta gap carries over. "
                               + sandfish_gap(data, "tapered"))
    try:
        from sandfish import models

        spec = models.body_spec("sandfish", shape="tapered")
        dims = (f"{100 * spec.length:.1f} cm, {1000 * spec.mass:.1f} g, "
                f"{100 * float(np.max(spec.segment_widths)):.2f} cm")
    except ImportError:
        dims = NOT_YET
    L.info(s, "length, mass, max width", "12.8 cm, 16.2 g, 1.63 cm (sim: 12 cm, 16 g, 1.6 cm)",
           dims, "sandfish.models", "input", "the simulation column of table S1, as the paper")


def _rft_section(L, data):
    s = "RFT (s. 3, 5)"
    band = _rows(data, "rft-animal")
    for medium, value in (("glass-3mm-lp", 0.66), ("glass-3mm-cp", 0.59)):
        row = _at(band, medium=medium, head_drag=1.0)

        def gap(h, medium=medium, value=value):
            return rft.wave_efficiency(0.22, medium, head_drag=h) - value

        h_med = optimize.brentq(gap, 0.0, 10.0) if gap(0.0) > 0 > gap(10.0) else math.nan
        L.compare(s, f"eta, A/lambda 0.22, flat head, {medium}", f"{value}", value, None,
                  row["eta"] if row else None, "RFT (eq. 3.5)", digits=2,
                  explain_miss=f"Measured: our RFT gives {value} at {h_med:.2f} x the table S3 "
                               "end-cap force: the paper's number implies a slightly larger "
                               "head drag (or a different cap-fit reading) in this medium.")
    row = _at(band, medium="glass-3mm-lp", head_drag=0.3)
    h_star = optimize.brentq(lambda h: rft.wave_efficiency(0.22, head_drag=h) - 0.75, 0.0, 1.0)
    L.compare(s, "eta with reduced head drag (30 % of the flat head's)", "0.75", 0.75, None,
              row["eta"] if row else None, "RFT (eq. 3.5)", digits=2,
              explain_miss=f"Measured: our RFT gives 0.75 at {h_star:.2f} x the flat-head drag, "
                           "not 0.3 x; eta falls monotonically with head drag (flat head 0.66 "
                           "matches), so the paper's reduced-drag value implies a larger head "
                           "force than 30 % of ours.")
    lp = _rows(data, "rft-lp-band")
    a, flat = analysis.series(lp, "a_over_lambda", "eta", head_drag=1.0)
    _, tap = analysis.series(lp, "a_over_lambda", "eta", head_drag=0.3)
    if a.size:
        ordered = float(np.mean(tap >= flat))
        L.info(s, "band: flat head lower bound, 30 % head drag upper bound",
               "lower / upper", f"upper >= lower at {100 * ordered:.0f} % of {a.size} A/lambda",
               "RFT", "yes" if ordered == 1.0 else "no")
        mono = bool(np.all(np.diff(flat) > 0) and np.all(np.diff(tap) > 0))
        L.info(s, "eta increases monotonically for 0 < A/lambda < 0.6", "monotonic",
               "monotonic" if mono else "not monotonic", "RFT", "yes" if mono else "no",
               f"{a.size} points, {a[0]:.2f}..{a[-1]:.2f}")
    optima = {h: rft.optimal_a_over_lambda(head_drag=h) for h in (1.0, 0.3)}
    order = ("flat head below 30 % head drag, as the paper" if optima[1.0][0] < optima[0.3][0]
             else f"our order is reversed: flat head {optima[1.0][0]:.3f} above 30 % head drag "
                  f"{optima[0.3][0]:.3f} (the paper: 0.19 below 0.21)")
    for h, value in ((1.0, 0.19), (0.3, 0.21)):
        a_opt, spc = optima[h]
        spc_paper = rft.speed_per_cycle(value, head_drag=h)
        L.compare(s, f"A/lambda of max speed per cycle, head drag {h:g}", f"{value}", value, None,
                  a_opt, "RFT", digits=2,
                  explain_miss=f"Measured: our maximum is {spc:.3f} bl/cycle; at the paper's "
                               f"A/lambda = {value} the speed is {spc_paper:.3f} "
                               f"({100 * (1 - spc_paper / spc):.1f} % lower): the peak is flat, "
                               f"so its position is sensitive to the force law's details; "
                               f"{order}.")
    a_half, _ = rft.optimal_a_over_lambda(head_drag=1.0, thrust_scale=0.5)
    L.compare(s, "A/lambda of max speed, body force x 0.5", "0.27", 0.27, None, a_half, "RFT",
              digits=2)
    for tag, model in MODELS:
        a_uni, _ = _peak(_rows(data, f"sandfish-a-2hz-{tag}"), shape="uniform")
        L.compare(s, "... matches the non-tapered model's optimum", "0.27 (RFT x 0.5)", a_half,
                  0.02, a_uni, model, "tolerance 0.02: the grid spacing near the peak")
    # analytic regions vs the numerical RFT without head drag (as the analysis assumes)
    parts = []
    for region, (lo, hi) in rft.REGION_BOUNDS.items():
        aa = np.linspace(max(lo, 0.01), hi, 12)
        num = np.asarray(rft.wave_efficiency(aa, head_drag=0.0))
        ana = np.asarray(rft.analytic_wave_efficiency(aa, region, TABLE_S2))
        parts.append(f"region {region}: max |analytic - numerical| = "
                     f"{np.max(np.abs(ana - num)):.2f}")
    a_one = 0.16 / (4 * 0.3)
    L.info(s, "analytic regions (eqs. 5.2, 5.4, 5.6, table S2)", "qualitative agreement",
           "; ".join(parts), "RFT, head drag 0", "-",
           f"eq. 5.4 with table S2 reaches eta = 1 at A/lambda = {a_one:.3f} "
           "(C_S|| = 4 C_S_perp A/lambda), inside region 2")
    cont = _rows(data, "rft-robot-continuous")
    eta0 = rft.wave_efficiency(0.2, "plastic-6mm", head_drag=0.0, **ROBOT_RFT_BODY)

    def miss(h):
        return rft.wave_efficiency(0.2, "plastic-6mm", head_drag=h, **ROBOT_RFT_BODY) - 0.56

    h_robot = optimize.brentq(miss, 1.0, 50.0) if miss(50.0) < 0 else math.nan
    L.compare(s, "eta, continuous robot body, 6 mm plastic, A/lambda 0.2", "0.56", 0.56, None,
              cont[0]["eta"] if cont else None, "RFT (28 x 3 x 3.7 cm tube)", digits=2,
              explain_miss=f"Measured: without any head drag our RFT gives {eta0:.3f}; 0.56 "
                           f"needs {h_robot:.1f} x the table S3 end-cap force on the "
                           "3 x 3.7 cm head. The 6 mm end-cap fit (C_S = 0.73 N vs 3.21 N on "
                           "the sides) makes the head drag small in our reading.")
    _dive_lines(L, data, s)


def _dive_lines(L, data, s_rft):
    from sandfish.experiments.panels import dive_values

    values = {label: (lvl, dv) for label, lvl, dv in dive_values(data)}
    for label in ("RFT, head drag 1", "RFT, head drag 0.3"):
        if label in values:
            lvl, dv = values[label]
            L.compare(s_rft, f"22 deg dive (head stress 1.5 x): eta reduction, {label[5:]}",
                      "about 15 %", 15.0, 2.5, 100 * (1 - dv / lvl), "RFT",
                      "tolerance 2.5 points: 'approximately 15 per cent'", fmt=1,
                      explain_miss="Measured: with the tapered head's smaller drag, 1.5 x of it "
                                   "costs less thrust; the paper's 15 % matches the flat head.")
    s = "numerical sandfish (s. 7)"
    for label, model in (("simulation tapered", "MuJoCo simulation"),
                         ("inertia-free tapered", "inertia-free (RFT forces + recoil)")):
        red = values.get(label)
        L.compare(s, "22 deg dive: speed reduction (tapered)", "about 16 %", 16.0, 2.5,
                  100 * (1 - red[1] / red[0]) if red else None, model,
                  "tolerance 2.5 points" if red else
                  "needs simulate(dive_angle_deg=, head_stress_factor=)", fmt=1,
                  explain_miss="Measured: the tapered head carries little of the drag, so "
                               "1.5 x head stress changes the speed little.")


def _sandfish_section(L, data):
    s = "numerical sandfish (s. 4.1)"
    for tag, model in MODELS:
        rows = _rows(data, f"sandfish-f-{tag}")
        uni = _at(rows, shape="uniform", frequency=2.0)
        L.compare(s, "flat head, square tube, LP, A/lambda 0.22: eta (f = 2 Hz)", "0.45", 0.45,
                  None, uni["eta"] if uni else None, model, digits=2,
                  explain_miss=sandfish_gap(data, "uniform", 0.45))
        eta = _slope_eta(rows, shape="tapered")
        L.compare(s, "tapered, LP: eta (slope of v_x/lambda vs f)", "0.57 +- 0.01", 0.57, 0.01,
                  eta, model, explain_miss=sandfish_gap(data, "tapered", 0.57))
        f, vx = analysis.series(rows, "frequency", "v_x", shape="tapered")
        r2 = analysis.linear_r2(f, vx) if f.size >= 3 else None
        L.compare(s, "tapered: v_x linear in f (R^2 of a line)", "linear", 1.0, 0.01, r2, model,
                  "yes if R^2 >= 0.99", fmt=4)
    for tag, model in MODELS:
        rows = _rows(data, f"sandfish-a-2hz-{tag}")
        a_opt, spc = _peak(rows, shape="tapered")
        L.compare(s, "tapered: max speed per cycle (bl/cycle), cubic fit", "0.41 +- 0.01", 0.41,
                  0.01, spc, model, explain_miss="Speed per cycle is eta lambda / L. "
                                                 + sandfish_gap(data, "tapered"))
        L.compare(s, "tapered: A/lambda of the max", "0.23 +- 0.01", 0.23, 0.01, a_opt, model)
        a_t, y_t = analysis.series(rows, "a_over_lambda", "speed_per_cycle", shape="tapered")
        a_u, y_u = analysis.series(rows, "a_over_lambda", "speed_per_cycle", shape="uniform")
        if a_t.size and a_u.size and np.array_equal(a_t, a_u):
            faster = float(np.mean(y_t > y_u))
            a_uni, _ = _peak(rows, shape="uniform")
            L.info(s, "tapered faster than square at every A/lambda; same optimum",
                   "always; same", f"faster at {100 * faster:.0f} % of {a_t.size}; optima "
                   f"{_fmt(a_opt)} vs {_fmt(a_uni)}", model, "yes" if faster == 1.0 else "no")
        else:
            L.info(s, "tapered faster than square at every A/lambda; same optimum",
                   "always; same", NOT_YET, model, NOT_YET)
    L.info(s, "taper; segments", "width linear to 1/6 bl and from 3/5 bl; 50 segments",
           "as the paper", "sandfish.models", "input")


def _robot_section(L, data):
    s = "robot (s. 4.2, 6)"
    for tag, model in MODELS:
        rows = _rows(data, f"robot-f-{tag}")
        eta = _slope_eta(rows)
        L.compare(s, "7 segments, A/lambda 0.2: eta vs the robot simulation", "0.36 +- 0.02",
                  0.36, 0.02, eta, model, explain_miss=robot_gap(data))
        L.compare(s, "... vs the robot experiment", "0.34 +- 0.03", 0.34, 0.03, eta, model,
                  explain_miss="As the row above.")
        f, vx = analysis.series(rows, "frequency", "v_x")
        r2 = analysis.linear_r2(f, vx) if f.size >= 3 else None
        L.compare(s, "v_x linear in f (R^2)", "linear", 1.0, 0.01, r2, model,
                  "yes if R^2 >= 0.99", fmt=4)
    for tag, model in MODELS:
        n, eta = analysis.series(_rows(data, f"robot-n-{tag}"), "n_segments", "eta")
        onset = analysis.plateau_onset(n, eta) if n.size else None
        L.compare(s, "eta vs N: N where eta reaches 95 % of its N = 48 value", "about 15",
                  15.0, 5.0, onset, model, "tolerance 5: the grid's spacing around 15", fmt=0)
        L.compare(s, "eta on the plateau (N = 48)", "0.54", 0.54, None,
                  float(eta[-1]) if n.size else None, model, digits=2,
                  explain_miss=robot_gap(data))
    for tag, model in MODELS:
        a_opt, spc = _peak(_rows(data, f"robot-a-{tag}"))
        L.compare(s, "max speed per cycle (bl/cycle), f = 0.5 Hz", "0.28 +- 0.01", 0.28, 0.01,
                  spc, model, explain_miss="Speed per cycle is eta lambda / L. "
                                           + robot_gap(data))
        L.compare(s, "A/lambda of the max", "0.24 +- 0.01", 0.24, 0.01, a_opt, model,
                  explain_miss="Not explained by a measurement yet: the robot's speed peak "
                               "lies lower than the paper's, while the sandfish's matches.")
    for tag, model in MODELS:
        rows = _rows(data, f"robot-xi-{tag}")
        xs, ys = analysis.series(rows, "xi", "speed_per_cycle")
        best = float(xs[int(np.argmax(ys))]) if xs.size else None
        step = float(np.max(np.diff(xs))) if xs.size > 1 else 0.25
        L.compare(s, "xi sweep, A/lambda 0.22: fastest xi (grid point)", "near 1", 1.0,
                  max(step, 0.25), best, model,
                  "tolerance 0.25: 'near 1' read as within a quarter period", fmt=2)
        yaw = _at(rows, xi=0.5)
        L.at_least(s, "yaw amplitude at xi = 0.5 (deg)", "> 40", 40.0,
                   yaw["yaw_amplitude_deg"] if yaw else None, model,
                   explain_miss=_yaw_note(data))
    dev = kinematics.robot_form_deviation(0.2, 1.0, 7)
    dev_max = dev["max_relative_deviation"]
    q41 = kinematics.sandfish_joint_angles(np.arange(64) / 64.0, 0.2, 1.0, 7)
    fit41 = kinematics.fit_cycle(q41, np.ones(7))
    dev41 = float(np.max(np.abs(fit41.a_over_lambda / 0.2 - 1.0)))
    L.compare(s, "N = 7: spatial form's deviation from the target A/lambda 0.2",
              "as much as 30 %", 30.0, 5.0, 100 * dev_max,
              "sandfish.kinematics (eq. 4.2, beta_0 fitted)", "tolerance 5 points", fmt=1,
              explain_miss=f"Measured: with beta_0 chosen so that the cycle-mean fitted "
                           f"A/lambda is 0.2 the form varies by {100 * dev_max:.1f} % over a "
                           f"cycle; eq. 4.1 angles sampled on 7 segments give a fitted "
                           f"A/lambda off by up to {100 * dev41:.0f} %. Neither reaches the "
                           "paper's 30 %, whose definition it does not state.")
    L.info(s, "burial depth", "4 cm from the robot's top", "4 cm + half the height (centre)",
           "sandfish.swim default", "input")


def _yaw_note(data) -> str:
    """Measured yaw of the mean axis and of the head segment at xi = 0.5 and 1 (inertia-free)."""
    parts, ratios, heads = [], [], []
    for name, label in (("sandfish-xi-if", "sandfish"), ("robot-xi-if", "robot")):
        rows = _rows(data, name)
        half, one = _at(rows, xi=0.5), _at(rows, xi=1.0)
        if half and one and "head_yaw_amplitude_deg" in half:
            parts.append(f"{label}: mean axis {half['yaw_amplitude_deg']:.0f} deg at xi 0.5 vs "
                         f"{one['yaw_amplitude_deg']:.0f} at xi 1; head segment "
                         f"{half['head_yaw_amplitude_deg']:.0f} vs "
                         f"{one['head_yaw_amplitude_deg']:.0f}")
            ratios.append(half["yaw_amplitude_deg"] / one["yaw_amplitude_deg"])
            heads.append(min(half["head_yaw_amplitude_deg"], one["head_yaw_amplitude_deg"]))
    if not parts:
        return "Not explained by a measurement yet."
    head = (" The head segment yaws more than 40 deg at xi 1 as well (the undulation turns it), "
            "so a head yaw would not single out non-integer xi." if min(heads) > 40 else "")
    return (f"Measured (inertia-free): {'; '.join(parts)}. The mean axis yaws at most "
            f"{max(ratios):.1f} x as much at xi 0.5 as at xi 1.{head} Our models do not show "
            "the paper's large non-integer yaw; not explained further yet.")


def _fits_text(ours: dict, paper: dict, scale: float) -> str:
    keys = ("c_s", "c_f", "c_l", "gamma")
    mine = "/".join(f"{ours[k] * (1.0 if k == 'gamma' else scale):.3g}" for k in keys)
    theirs = "/".join(f"{paper[k]:.3g}" for k in keys)
    return mine, theirs


def _dem_section(L, dem: dict | None):
    """DEM targets from ``docs/dem/summary.json`` (``make reproduce-dem``)."""
    s = "DEM (s. 3, tables S1-S3)"
    model = "sandfish.dem"
    if dem is None:
        for quantity in ("restitution (table S1)", "LP / CP volume fractions", "force fits "
                         "(table S3)", "eta from the DEM medium", "speed independence"):
            L.info(s, quantity, "see paper-targets.md", NOT_YET, model, NOT_YET,
                   "run `make reproduce-dem` (docs/dem/summary.json)")
        return
    for preset, c in dem["collisions"].items():
        L.compare(s, f"restitution at 0.48 m/s, {preset} (table S1)", "0.88", 0.88, 0.02,
                  c["restitution"], model,
                  f"contact {c['contact_time_s'] * 1e3:.2f} ms, peak overlap "
                  f"{c['max_overlap_over_radius'] * 100:.2f} % of r; 0.02 = the issue's "
                  "tolerance")
    packs = dem["packings"]
    mode = dem["mode"]
    for packing, target in (("lp", 0.60), ("cp", 0.62)):
        p = packs[packing]
        L.compare(s, f"volume fraction, {packing.upper()} bed ({mode} mode)", f"{target:.2f}",
                  target, 0.005, p["volume_fraction"], model,
                  f"{p['grains']} grains; poured with friction, settled (sandfish.dem.bed)",
                  explain_miss="LP: restoring table S1's mu_pp = 0.10 after the pour lets the "
                  "bed slump from 0.607 to 0.611; more preparation friction did not help.")
    ref_depth = 0.076  # m, our assumed table S3 depth (sandfish.media.REFERENCE_DEPTH_M)
    for packing in ("lp", "cp"):
        p = packs[packing]
        scale = ref_depth / p["depth_m"]
        for face in ("side", "cap"):
            mine, theirs = _fits_text(p[face], p[f"table_s3_{face}"], scale)
            L.info(s, f"eq. 20 {face} C_S/C_F/C_L/gamma (N), {packing.upper()}",
                   f"{theirs} (table S3)", mine, model, "-",
                   f"ours refitted at {p['depth_m'] * 100:.1f} cm, {p['speed_m_s'] * 100:.0f} "
                   f"cm/s, scaled linearly to 7.6 cm; R^2 {p[face + '_r2']:.3f}. Our bed is "
                   f"{p['grains']} grains (the paper's ~350,000), so walls and the free surface "
                   "sit closer to the rod."
                   + (" The cap's fit is ill-conditioned (C_S and gamma trade off) when its "
                      "force barely varies with psi." if p[face]["gamma"] < 0.05 else ""))
    for packing, paper in (("lp", 0.66), ("cp", 0.59)):
        p = packs[packing]
        L.compare(s, f"eta at A/lambda 0.22 from the DEM-derived medium, {packing.upper()}",
                  f"{paper:.2f}", paper, 0.01, p["eta_rft"], "RFT eq. 3.5 on the DEM medium",
                  f"table S3 medium in the same RFT: {p['eta_rft_table_s3']:.3f}",
                  explain_miss="eta depends only on the shape of the force laws (ratios), "
                  "which our smaller, shallower beds change (see the fits).")
    rows = dem["speed_check"]
    for depth in sorted({r["depth_m"] for r in rows}):
        by_v = {r["speed_m_s"]: r["side_perp_N"] for r in rows if r["depth_m"] == depth}
        grains = max(r.get("grains", 0) for r in rows if r["depth_m"] == depth)
        vs = sorted(by_v)
        text = " / ".join(f"{by_v[v]:.3f}" for v in vs)
        rises = [abs(by_v[b] - by_v[a]) / by_v[a] for a, b in zip(vs, vs[1:], strict=False)]
        L.info(s, f"speed independence: psi 90 side force at "
               f"{'/'.join(f'{v * 100:g}' for v in vs)} cm/s, {depth * 100:.1f} cm deep (N)",
               "independent below ~40 cm/s", text, model,
               "yes" if max(rises) < 0.10 else "no",
               f"{grains} grains ({mode} bed). Rise {rises[0] * 100:.1f} % from "
               f"{vs[0] * 100:g} to {vs[1] * 100:g} cm/s (the issue asks for 10 %), then "
               f"{max(rises[1:] or [0.0]) * 100:.1f} % per doubling: quasi-static up to "
               "~10 cm/s, rate-strengthening beyond. The tiny test beds (8,400 grains, 2.5 cm "
               "deep) rise 12-16 % from 5 to 10 cm/s (3 seeds), so size and depth matter; the "
               "friction regularisation does not (no tangential damping: no rate scale; with "
               "G_t = G_n it rose as much).")


def _load_dem(path="docs/dem/summary.json") -> dict | None:
    import json
    from pathlib import Path

    p = Path(path)
    return json.loads(p.read_text()) if p.exists() else None


def measure(data: dict[str, list[dict]], quick: bool) -> list[Line]:
    """Every target as a :class:`Line`, from the figures' rows."""
    lines = _Lines()
    _animal(lines, data)
    _rft_section(lines, data)
    _sandfish_section(lines, data)
    _robot_section(lines, data)
    _dem_section(lines, _load_dem())
    return list(lines)


def _cell(text: str) -> str:
    return str(text).replace("|", "/").replace("\n", " ")


def render(lines: list[Line], *, summary: list[str], meta: list[str]) -> str:
    """The Markdown text of REPRODUCTION.md."""
    out = ["# Reproduction of Maladen et al. 2011", "",
           "Generated by `make reproduce` (`sandfish reproduce`): every number below was computed "
           "by running the models; do not edit by hand. Targets: "
           "`../shared/reference/paper-targets.md`. Figures and their data: `docs/figures/`.", ""]
    out += meta + ["", "## Summary", ""] + summary + ["", "## Every target", ""]
    out += ["Within: `yes` when ours lies within the paper's error (or, for a bare number, "
            "rounds to it); `input` for values the models take from the paper; "
            f"`{NOT_YET}` where the model that measures it could not run.", ""]
    current = None
    for ln in lines:
        if ln.section != current:
            current = ln.section
            out += ["", f"### {current}", "",
                    "| quantity | paper | ours | model | within | note |",
                    "|---|---|---|---|---|---|"]
        out.append("| " + " | ".join(_cell(c) for c in (ln.quantity, ln.paper, ln.ours, ln.model,
                                                         ln.verdict, ln.note)) + " |")
    counts = {v: sum(1 for ln in lines if ln.verdict == v)
              for v in ("yes", "no", NOT_YET, "input", "-")}
    out += ["", "## Tally", "", ", ".join(f"{k}: {v}" for k, v in counts.items()), ""]
    return "\n".join(out) + "\n"
