"""The paper's panels drawn from sweep rows (matplotlib, Agg), styled like its figures.

Each panel function takes ``data`` (sweep name -> rows, see :mod:`~sandfish.experiments.figures`)
and ``quick`` and returns a matplotlib Figure. A sweep that is absent (its model could not run)
is simply not drawn. Colours follow the paper: RFT band pink, RFT x 0.5 red, analytic regions
grey, tapered simulation dark blue, uniform cyan (dashed, triangles), robot simulation blue,
animal measurements black (the paper's numbers, drawn as references, labelled "paper").
The inertia-free swimmer (RFT forces with recoil and yaw) is drawn dotted with open squares.
"""

from __future__ import annotations

import matplotlib
import matplotlib.ticker

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from sandfish import rft  # noqa: E402
from sandfish.experiments import analysis  # noqa: E402
from sandfish.experiments.figures import (  # noqa: E402
    ANIMAL_A_OVER_LAMBDA,
    DIVE_ANGLE_DEG,
    DIVE_HEAD_STRESS,
    HEAD_DRAGS,
    ROBOT_A_OVER_LAMBDA,
    ROBOT_FREQUENCY,
    ROBOT_N_FREQUENCY,
    SANDFISH_FREQUENCY,
    THRUST_SCALE,
    XI_SWEEP_A_OVER_LAMBDA,
)
from sandfish.media import TABLE_S2  # noqa: E402
from sandfish.plots import save_figure  # noqa: E402
from sandfish.targets import target  # noqa: E402

__all__ = ["save", "fig1d", "fig1e", "fig5a", "fig5b", "fig6a", "fig6b", "fig7a", "fig7b",
           "fig7c", "fig7d", "dive"]

SHAPE_COLOURS = {"tapered": "darkblue", "uniform": "darkturquoise"}
ROBOT_COLOUR = "royalblue"
# The paper's reference values (value, error), from sandfish/data/paper_targets.toml: the
# animal (section 2, figures 1e, 6a, 7a) and the robot (figure 5a).
ANIMAL = {name: (target(key).value, target(key).error) for name, key in (
    ("a", "animal.a_over_lambda"), ("eta_6a", "animal.eta_fig6a"), ("eta", "animal.eta"),
    ("speed", "animal.speed_per_cycle"))}
ROBOT_PAPER = {"experiment": (target("robot.eta_experiment").value,
                              target("robot.eta_experiment").error),
               "simulation": (target("robot.eta_simulation").value,
                              target("robot.eta_simulation").error)}


def save(fig, path) -> None:
    """PNG, atomically (see :func:`sandfish.plots.save_figure`)."""
    save_figure(fig, path)


def _rows(data, name):
    return data.get(name, [])


def _model_lines(ax, data, prefix, x, y, *, where_sets, quick, label_fmt, colours):
    """Simulation (dashed, triangles) and inertia-free (dotted, open squares) series."""
    for tag, style in (("sim", dict(ls="--", marker="^", mfc=None)),
                       ("if", dict(ls=":", marker="s", mfc="none"))):
        rows = _rows(data, f"{prefix}-{tag}")
        if not rows:
            continue
        model = "simulation" if tag == "sim" else "inertia-free"
        for where, key in where_sets:
            xs, ys = analysis.series(rows, x, y, **where)
            if xs.size:
                ax.plot(xs, ys, color=colours[key], lw=1.2, ms=5,
                        label=label_fmt.format(model=model, key=key), **style)


def _finish(fig, ax, title, quick, legend_loc="best"):
    ax.set_title(title + (" [quick grid]" if quick else ""), fontsize=9)
    ax.legend(fontsize=7, loc=legend_loc, frameon=False)
    fig.tight_layout()
    return fig


def _rft_band(ax, data, key, medium_tag="lp"):
    band = _rows(data, f"rft-{medium_tag}-band")
    if band:
        a, lo = analysis.series(band, "a_over_lambda", key, head_drag=HEAD_DRAGS[0])
        _, hi = analysis.series(band, "a_over_lambda", key, head_drag=HEAD_DRAGS[1])
        ax.fill_between(a, lo, hi, color="pink", alpha=0.7,
                        label=f"RFT: flat head .. {100 * HEAD_DRAGS[1]:.0f}% head drag")
    half = _rows(data, f"rft-{medium_tag}-half")
    if half:
        a, v = analysis.series(half, "a_over_lambda", key)
        ax.plot(a, v, color="red", lw=1.5, label=f"RFT, body force x {THRUST_SCALE:g}")


def _animal_cross(ax, y_key):
    a, da = ANIMAL["a"]
    y, dy = ANIMAL[y_key]
    ax.errorbar([a], [y], xerr=[da], yerr=[dy], color="k", capsize=3, lw=1,
                label="animal (paper)")


# --- figure 1 -------------------------------------------------------------------------------

def fig1d(data, quick):
    fig, ax = plt.subplots(figsize=(5, 4))
    f = np.linspace(0.0, 4.5, 10)
    for row in _rows(data, "rft-animal"):
        if row["head_drag"] == 1.0:
            colour = "tab:blue" if row["medium"].endswith("lp") else "tab:red"
            ax.plot(f, row["eta"] * f, color=colour, lw=1.2,
                    label=f"RFT flat head, {row['medium'][-2:].upper()} (eta {row['eta']:.2f})")
    eta, deta = ANIMAL["eta"]
    ax.fill_between(f, (eta - deta) * f, (eta + deta) * f, color="0.85",
                    label=f"animal slope (paper): {target('animal.eta').quote()}")
    for tag, style in (("sim", dict(ls="--", marker="^")), ("if", dict(ls=":", marker="s",
                                                                        mfc="none"))):
        rows = _rows(data, f"sandfish-f-{tag}")
        for shape, colour in SHAPE_COLOURS.items():
            fx, vx = analysis.series(rows, "frequency", "v_x", shape=shape)
            if not fx.size:
                continue
            _, lam = analysis.series(rows, "frequency", "wavelength", shape=shape)
            y = vx / lam
            k = analysis.slope_through_origin(fx, y)
            model = "simulation" if tag == "sim" else "inertia-free"
            ax.plot(fx, y, color=colour, ms=5, lw=1.2, **style,
                    label=f"{model}, {shape} (slope {k:.2f})")
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel(r"$v_x/\lambda$ (1/s)")
    ax.set_xlim(0, 4.5)
    ax.set_ylim(0, None)
    return _finish(fig, ax, f"figure 1d: 3 mm glass, A/lambda = {ANIMAL_A_OVER_LAMBDA:g}",
                   quick, "upper left")


def fig1e_values(data):
    """The bars of figure 1e: label -> (low, high) eta (a point where low == high)."""
    bars = {}
    rft_rows = _rows(data, "rft-animal")
    for medium in ("glass-3mm-lp", "glass-3mm-cp"):
        sel = analysis.select(rft_rows, medium=medium)
        if sel:
            vals = [r["eta"] for r in sel]
            bars[f"RFT {medium[-2:].upper()}"] = (min(vals), max(vals))
    for tag, model in (("sim", "simulation"), ("if", "inertia-free")):
        rows = _rows(data, f"sandfish-f-{tag}")
        for shape in ("uniform", "tapered"):
            fx, vx = analysis.series(rows, "frequency", "v_x", shape=shape)
            if fx.size:
                _, lam = analysis.series(rows, "frequency", "wavelength", shape=shape)
                k = analysis.slope_through_origin(fx, vx / lam)
                bars[f"{model} {shape}"] = (k, k)
    return bars


def fig1e(data, quick):
    fig, ax = plt.subplots(figsize=(6, 4))
    eta, deta = ANIMAL["eta"]
    labels, x = ["animal (paper)"], [0]
    ax.bar([0], [eta], yerr=[deta], color="0.6", capsize=3)
    colours = {"RFT LP": "cyan", "RFT CP": "orange", "simulation uniform": "darkturquoise",
               "simulation tapered": "darkblue", "inertia-free uniform": "darkturquoise",
               "inertia-free tapered": "darkblue"}
    for i, (label, (lo, hi)) in enumerate(fig1e_values(data).items(), start=1):
        hatch = "//" if label.startswith("simulation") else (
            ".." if label.startswith("inertia") else None)
        if lo == hi:
            ax.bar([i], [hi], color="white", edgecolor=colours[label], hatch=hatch, lw=1.5)
        else:  # RFT: a floating bar from flat head (low) to 30 % head drag (high)
            ax.bar([i], [hi - lo], bottom=[lo], color=colours[label])
        ax.text(i, hi + 0.01, f"{hi:.2f}" if lo == hi else f"{lo:.2f}-{hi:.2f}",
                ha="center", fontsize=7)
        labels.append(label)
        x.append(i)
    ax.set_xticks(x, labels, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel(r"wave efficiency $\eta$")
    ax.set_ylim(0, 1)
    ax.set_title(f"figure 1e: 3 mm glass, A/lambda = {ANIMAL_A_OVER_LAMBDA:g}"
                 + (" [quick grid]" if quick else ""),
                 fontsize=9)
    fig.tight_layout()
    return fig


# --- figure 5 -------------------------------------------------------------------------------

def fig5a(data, quick):
    fig, ax = plt.subplots(figsize=(5, 4))
    _model_lines(ax, data, "robot-f", "frequency", "v_x", where_sets=[({}, "robot")],
                 quick=quick, label_fmt="robot {model}", colours={"robot": ROBOT_COLOUR})
    sim = _rows(data, "robot-f-sim") or _rows(data, "robot-f-if")
    if sim:
        lam = float(np.mean([r["wavelength"] for r in sim]))
        f = np.linspace(0, max(r["frequency"] for r in sim), 10)
        for (name, (eta, _)), colour in zip(ROBOT_PAPER.items(), ("green", "0.5"), strict=True):
            ax.plot(f, eta * f * lam, color=colour, lw=1,
                    label=f"paper {name}: eta = {eta} (our lambda)")
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel(r"$v_x$ (m/s)")
    ax.set_ylim(0, None)
    return _finish(fig, ax, f"figure 5a: robot, 6 mm plastic, A/lambda = {ROBOT_A_OVER_LAMBDA:g}",
                   quick, "upper left")


def fig5b(data, quick):
    fig, ax = plt.subplots(figsize=(5, 4))
    _model_lines(ax, data, "robot-n", "n_segments", "eta", where_sets=[({}, "robot")],
                 quick=quick, label_fmt="robot {model}", colours={"robot": ROBOT_COLOUR})
    cont = _rows(data, "rft-robot-continuous")
    if cont:
        ax.axhline(cont[0]["eta"], color="k", lw=1.5,
                   label=f"RFT continuous body: {cont[0]['eta']:.2f} "
                         f"(paper {target('rft.eta_robot_continuous').quote()})")
    eta, deta = ROBOT_PAPER["experiment"]
    ax.add_patch(plt.Rectangle((6.5, eta - deta), 1.0, 2 * deta, color="green", alpha=0.5,
                               label="robot experiment, N = 7 (paper)"))
    ax.set_xscale("log")
    # whole segment counts as tick labels (log-axis minor labels overlap at N = 3, 4)
    ticks = sorted({int(r["n_segments"]) for r in _rows(data, "robot-n-sim")}) or [7]
    ax.xaxis.set_major_locator(matplotlib.ticker.FixedLocator(ticks))
    ax.xaxis.set_minor_locator(matplotlib.ticker.NullLocator())
    ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%d"))
    ax.set_xlabel("segments N (fixed length)")
    ax.set_ylabel(r"wave efficiency $\eta$")
    ax.set_ylim(0, 1)
    title = (f"figure 5b: robot at f = {ROBOT_N_FREQUENCY:g} Hz, "
             f"A/lambda = {ROBOT_A_OVER_LAMBDA:g}")
    return _finish(fig, ax, title, quick, "lower right")


# --- figure 6 -------------------------------------------------------------------------------

def fig6a(data, quick):
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    _rft_band(ax, data, "eta")
    for region, (lo, hi) in rft.REGION_BOUNDS.items():
        aa = np.linspace(max(lo, 1e-3), hi, 40)
        eta = np.asarray(rft.analytic_wave_efficiency(aa, region, TABLE_S2))
        ok = (eta > 0) & (eta < 1.2)
        ax.plot(aa[ok], eta[ok], color="grey", lw=1.5,
                label="analytic regions 1-3 (eqs. 5.2-5.6)" if region == 1 else None)
        if region < 3:
            ax.axvline(hi, color="k", ls="--", lw=0.6)
    _model_lines(ax, data, "sandfish-a-4hz", "a_over_lambda", "eta",
                 where_sets=[({"shape": s}, s) for s in SHAPE_COLOURS], quick=quick,
                 label_fmt="{model}, {key}", colours=SHAPE_COLOURS)
    _animal_cross(ax, "eta_6a")
    ax.set_xlabel(r"$A/\lambda$")
    ax.set_ylabel(r"wave efficiency $\eta$")
    ax.set_xlim(0, 0.6)
    ax.set_ylim(0, 1)
    return _finish(fig, ax, "figure 6a: sandfish, 3 mm glass LP, simulation at f = 4 Hz", quick,
                   "lower right")


def _robot_a_panel(data, quick, key, ylabel, title):
    fig, ax = plt.subplots(figsize=(5, 4))
    _model_lines(ax, data, "robot-a", "a_over_lambda", key, where_sets=[({}, "robot")],
                 quick=quick, label_fmt="robot {model}", colours={"robot": ROBOT_COLOUR})
    ax.set_xlabel(r"$A/\lambda$")
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, None)
    return fig, ax, title


def fig6b(data, quick):
    fig, ax, title = _robot_a_panel(data, quick, "eta", r"wave efficiency $\eta$",
                                    f"figure 6b: robot, 6 mm plastic, f = {ROBOT_FREQUENCY:g} Hz")
    return _finish(fig, ax, title, quick, "lower right")


# --- figure 7 -------------------------------------------------------------------------------

def _mark_peak(ax, rows, where, colour):
    x, y = analysis.series(rows, "a_over_lambda", "speed_per_cycle", **where)
    if x.size >= 4:
        xp, yp = analysis.cubic_peak(x, y)
        ax.plot([xp], [yp], marker="*", color=colour, ms=10, ls="none")
        ax.annotate(f"{yp:.2f} @ {xp:.3f}", (xp, yp), textcoords="offset points",
                    xytext=(4, 6), fontsize=7, color=colour)


def fig7a(data, quick):
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    _rft_band(ax, data, "speed_per_cycle")
    _model_lines(ax, data, "sandfish-a-2hz", "a_over_lambda", "speed_per_cycle",
                 where_sets=[({"shape": s}, s) for s in SHAPE_COLOURS], quick=quick,
                 label_fmt="{model}, {key}", colours=SHAPE_COLOURS)
    sim = _rows(data, "sandfish-a-2hz-sim")
    if sim:
        _mark_peak(ax, sim, {"shape": "tapered"}, SHAPE_COLOURS["tapered"])
    _animal_cross(ax, "speed")
    ax.set_xlabel(r"$A/\lambda$")
    ax.set_ylabel("speed (bl / cycle)")
    ax.set_xlim(0, 0.6)
    ax.set_ylim(0, None)
    return _finish(fig, ax, "figure 7a: sandfish, 3 mm glass LP, f = 2 Hz", quick,
                   "upper right")


def fig7b(data, quick):
    fig, ax, title = _robot_a_panel(data, quick, "speed_per_cycle", "speed (bl / cycle)",
                                    f"figure 7b: robot, 6 mm plastic, f = {ROBOT_FREQUENCY:g} Hz")
    sim = _rows(data, "robot-a-sim")
    if sim:
        _mark_peak(ax, sim, {}, ROBOT_COLOUR)
    return _finish(fig, ax, title, quick, "upper right")


def _xi_panel(data, quick, prefix, colour, title):
    fig, (ax, ax_yaw) = plt.subplots(2, 1, figsize=(5, 5.5), sharex=True)
    for key, axis in (("speed_per_cycle", ax), ("yaw_amplitude_deg", ax_yaw)):
        _model_lines(axis, data, prefix, "xi", key, where_sets=[({}, "body")], quick=quick,
                     label_fmt="{model}", colours={"body": colour})
    ax.set_ylabel("speed (bl / cycle)")
    ax.set_ylim(0, None)
    ax_yaw.set_ylabel("yaw amplitude (deg)")
    ax_yaw.set_xlabel(r"periods on the body $\xi$")
    yaw, xi = target("robot.yaw_min"), target("robot.yaw_xi")
    ax_yaw.axhline(yaw.value, color="0.5", lw=0.8, ls="--",
                   label=f"paper: > {yaw.quote()} deg at xi = {xi.quote()}")
    ax_yaw.legend(fontsize=7, frameon=False)
    return _finish(fig, ax, title, quick, "lower center")


def fig7c(data, quick):
    return _xi_panel(data, quick, "sandfish-xi", SHAPE_COLOURS["tapered"],
                     f"figure 7c: sandfish, A/lambda = {XI_SWEEP_A_OVER_LAMBDA:g}, "
                     f"f = {SANDFISH_FREQUENCY:g} Hz")


def fig7d(data, quick):
    return _xi_panel(data, quick, "robot-xi", ROBOT_COLOUR,
                     f"figure 7d: robot, A/lambda = {XI_SWEEP_A_OVER_LAMBDA:g}, "
                     f"f = {ROBOT_FREQUENCY:g} Hz")


# --- section 7: the dive --------------------------------------------------------------------

def dive_values(data):
    """(label, eta level, eta at the 22 degree dive) for every model that ran."""
    out = []
    rows = _rows(data, "dive-rft")
    for h in HEAD_DRAGS:
        lvl = analysis.select(rows, head_drag=h)
        dv = analysis.select(rows, head_drag=round(h * DIVE_HEAD_STRESS, 12))
        if lvl and dv:
            out.append((f"RFT, head drag {h:g}", lvl[0]["eta"], dv[0]["eta"]))
    rows = _rows(data, "dive-if")
    for shape, h in (("tapered", HEAD_DRAGS[1]), ("uniform", HEAD_DRAGS[0])):
        lvl = analysis.select(rows, shape=shape, head_drag=h)
        dv = analysis.select(rows, shape=shape, head_drag=round(h * DIVE_HEAD_STRESS, 12))
        if lvl and dv:
            out.append((f"inertia-free {shape}", lvl[0]["eta"], dv[0]["eta"]))
    level, dive_rows = _rows(data, "dive-sim-level"), _rows(data, "dive-sim-22deg")
    for shape in ("tapered", "uniform"):
        lvl, dv = (analysis.select(level, shape=shape), analysis.select(dive_rows, shape=shape))
        if lvl and dv:
            out.append((f"simulation {shape}", lvl[0]["eta"], dv[0]["eta"]))
    return out


def dive(data, quick):
    fig, ax = plt.subplots(figsize=(6, 4))
    values = dive_values(data)
    x = np.arange(len(values))
    ax.bar(x - 0.2, [v[1] for v in values], 0.4, color="0.7", label="level (0 deg)")
    ax.bar(x + 0.2, [v[2] for v in values], 0.4, color="sienna",
           label=f"{DIVE_ANGLE_DEG:g} deg dive, head stress {DIVE_HEAD_STRESS:g} x")
    for i, (_, lvl, dv) in enumerate(values):
        ax.text(i + 0.2, dv + 0.01, f"-{100 * (1 - dv / lvl):.0f}%", ha="center", fontsize=7)
    ax.set_xticks(x, [v[0] for v in values], rotation=25, ha="right", fontsize=7)
    ax.set_ylabel(r"wave efficiency $\eta$")
    ax.set_ylim(0, 1)
    ax.axhline(0, color="k", lw=0.5)
    title = (f"section 7: paper RFT -{target('rft.dive_eta_reduction').quote()} %, simulation "
             f"-{target('sim.dive_speed_reduction').quote()} % (A/lambda "
             f"{ANIMAL_A_OVER_LAMBDA:g})")
    return _finish(fig, ax, title, quick, "upper right")
