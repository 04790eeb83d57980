"""The sweeps behind each of the paper's figures, and building a figure (PNG + CSV) from them.

:data:`FIGURES` maps a figure name (fig1d ... fig7d, dive) to the sweeps it needs (a function of
``quick``) and its panel (:mod:`sandfish.experiments.panels`). :func:`build_figure` runs the
sweeps through the store (a second call computes nothing), draws the panel and writes
``<out>/<name>.png`` and ``<out>/<name>.csv`` (every row of every sweep, with a ``sweep``
column). A sweep whose kind cannot run here (``simulate`` before ``sandfish.swim`` exists, or a
parameter this ``simulate`` does not take) is skipped and reported as missing, and so is a point
whose model raised: the panel is drawn without them.

Grids follow the paper's figures: frequencies, A/lambda, N and xi as in their captions.
``quick`` grids are coarser (the whole set of figures in minutes on 2 cores).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sandfish.experiments.config import config_from_dict
from sandfish.experiments.runner import KindUnavailable, run_sweep
from sandfish.experiments.store import write_table
from sandfish.targets import target

__all__ = ["FIGURES", "FIGURE_NAMES", "FigureSpec", "FigureResult", "build_figure",
           "figure_sweeps"]

# The paper's conditions, from sandfish/data/paper_targets.toml (each entry names its source).
# Section 3 and figure 1: the animal's kinematics used by the RFT and the simulation.
ANIMAL_A_OVER_LAMBDA = target("rft.a_over_lambda").value
# Figure 5: the robot at A/lambda = 0.2; figure 5b at f = 2 Hz; figures 6b/7b/7d at f = 0.5 Hz;
# figures 7c/d at A/lambda = 0.22 with f = 2 Hz (sandfish, figure 7a's), 0.5 Hz (robot).
ROBOT_A_OVER_LAMBDA = target("robot.a_over_lambda").value
ROBOT_FREQUENCY = target("robot.frequency").value
ROBOT_N_FREQUENCY = target("robot.n_sweep_frequency").value
SANDFISH_FREQUENCY = target("sim.frequency").value
XI_SWEEP_A_OVER_LAMBDA = target("robot.xi_sweep_a_over_lambda").value
# Ref: figure 6a caption: simulation at f = 4 Hz.
# Figures 1e/6a/7a: RFT band between flat head (1) and 30 % of the maximum head drag.
HEAD_DRAGS = (1.0, target("rft.head_drag_reduced").value)
# Sections 5, 7 / figure 6a: the net force on each body element scaled by 0.5.
THRUST_SCALE = target("rft.thrust_scale").value
# Section 7: head stress 1.5 x that on the body at a 22 degree dive.
DIVE_ANGLE_DEG = target("rft.dive_angle").value
DIVE_HEAD_STRESS = target("rft.dive_head_stress").value
TAPERED_DIVE = round(HEAD_DRAGS[1] * DIVE_HEAD_STRESS, 12)  # the tapered head's drag, 1.5 x
# Ref: section 4.2: 7 segments 4 x 3 x 3.7 cm; the continuous robot for the RFT (figure 5b).
ROBOT_RFT_BODY = {"body_length": 0.28, "body_height": 0.037, "body_width": 0.03}

RFT_A_GRID = tuple(round(x, 3) for x in np.linspace(0.01, 0.6, 60))


def _grid(quick: bool, quick_values, full_values) -> list[float]:
    """The quick grid, or the full one (which contains the quick one, so that a full run after
    a quick one reuses its points)."""
    return list(quick_values) if quick else sorted(set(quick_values) | set(full_values))


def _a_grid(quick: bool) -> list[float]:
    # Ref: table S1: the simulation spanned A/lambda 0.06 - 0.53.
    return _grid(quick, (0.1, 0.15, 0.2, 0.25, 0.3, 0.4),
                 (0.06, 0.1, 0.13, 0.16, 0.19, 0.21, 0.23, 0.25, 0.27, 0.3, 0.35, 0.4, 0.45,
                  0.53))


def _xi_grid(quick: bool) -> list[float]:
    # Ref: section 6: 0.3 < xi < 1.6.
    return _grid(quick, (0.5, 0.75, 1.0, 1.25, 1.5),
                 (0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6))


def _sim(name, quick, base, grid, cycles=2.0):
    """A simulate sweep and its inertia-free twin (the same body, gait and force law)."""
    sim_base = {"kind": "simulate", "cycles": cycles, "transient_cycles": 1.0, **base}
    if_base = {"kind": "inertia_free", "cycles": 1.0, **base}
    return [{"name": f"{name}-sim", "base": sim_base, "grid": grid},
            {"name": f"{name}-if", "base": if_base, "grid": grid}]


def _rft_eta_curves(medium="glass-3mm-lp"):
    tag = medium.replace("glass-3mm-", "").replace("plastic-", "")
    return [
        {"name": f"rft-{tag}-band", "base": {"kind": "rft", "medium": medium},
         "grid": {"head_drag": list(HEAD_DRAGS), "a_over_lambda": list(RFT_A_GRID)}},
        {"name": f"rft-{tag}-half", "base": {"kind": "rft", "medium": medium, "head_drag": 1.0,
                                             "thrust_scale": THRUST_SCALE},
         "grid": {"a_over_lambda": list(RFT_A_GRID)}},
    ]


def _fig1(quick):
    f = _grid(quick, (1.0, 2.0, 3.0, 4.0), (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0))
    return [{"name": "rft-animal", "base": {"kind": "rft", "a_over_lambda": ANIMAL_A_OVER_LAMBDA},
             "grid": {"medium": ["glass-3mm-lp", "glass-3mm-cp"],
                      "head_drag": list(HEAD_DRAGS)}},
            *_sim("sandfish-f", quick, {"body": "sandfish", "a_over_lambda": ANIMAL_A_OVER_LAMBDA},
                  {"shape": ["tapered", "uniform"], "frequency": f})]


def _fig5a(quick):
    f = _grid(quick, (0.25, 0.5, 1.0), (0.25, 0.5, 0.75, 1.0, 1.25, 1.5))
    return _sim("robot-f", quick, {"body": "robot", "a_over_lambda": ROBOT_A_OVER_LAMBDA},
                {"frequency": f})


def _fig5b(quick):
    n = _grid(quick, (5, 7, 15, 48), (3, 4, 5, 7, 10, 15, 20, 30, 48))
    return [{"name": "rft-robot-continuous",
             "base": {"kind": "rft", "medium": "plastic-6mm", "head_drag": 1.0,
                      **ROBOT_RFT_BODY},
             "grid": {"a_over_lambda": [ROBOT_A_OVER_LAMBDA]}},
            *_sim("robot-n", quick, {"body": "robot", "a_over_lambda": ROBOT_A_OVER_LAMBDA,
                                     "frequency": ROBOT_N_FREQUENCY}, {"n_segments": n})]


def _fig6a(quick):
    return [*_rft_eta_curves(),
            *_sim("sandfish-a-4hz", quick, {"body": "sandfish", "frequency": 4.0},
                  {"shape": ["tapered", "uniform"], "a_over_lambda": _a_grid(quick)})]


def _robot_a(quick):
    a = _grid(quick, (0.1, 0.15, 0.2, 0.25, 0.3, 0.35),
              (0.05, 0.1, 0.15, 0.18, 0.2, 0.22, 0.24, 0.26, 0.28, 0.3, 0.35, 0.4, 0.45))
    return _sim("robot-a", quick, {"body": "robot", "frequency": ROBOT_FREQUENCY},
                {"a_over_lambda": a})


def _fig7a(quick):
    return [*_rft_eta_curves(),
            *_sim("sandfish-a-2hz", quick, {"body": "sandfish", "frequency": SANDFISH_FREQUENCY},
                  {"shape": ["tapered", "uniform"], "a_over_lambda": _a_grid(quick)})]


def _fig7c(quick):
    return _sim("sandfish-xi", quick, {"body": "sandfish", "frequency": SANDFISH_FREQUENCY,
                                       "a_over_lambda": XI_SWEEP_A_OVER_LAMBDA},
                {"xi": _xi_grid(quick)})


def _fig7d(quick):
    return _sim("robot-xi", quick, {"body": "robot", "frequency": ROBOT_FREQUENCY,
                                    "a_over_lambda": XI_SWEEP_A_OVER_LAMBDA},
                {"xi": _xi_grid(quick)})


def _dive(quick):
    level = {"dive_angle_deg": 0.0, "head_stress_factor": 1.0}
    dive = {"dive_angle_deg": DIVE_ANGLE_DEG, "head_stress_factor": DIVE_HEAD_STRESS}
    a = ANIMAL_A_OVER_LAMBDA
    return [
        {"name": "dive-rft", "base": {"kind": "rft", "a_over_lambda": a},
         "grid": {"head_drag": [1.0, DIVE_HEAD_STRESS, HEAD_DRAGS[1], TAPERED_DIVE]}},
        {"name": "dive-if", "base": {"kind": "inertia_free", "body": "sandfish",
                                     "a_over_lambda": a, "frequency": SANDFISH_FREQUENCY},
         "grid": {"shape": ["tapered", "uniform"],
                  "head_drag": [HEAD_DRAGS[1], TAPERED_DIVE, 1.0, DIVE_HEAD_STRESS]}},
        *[{"name": f"dive-sim-{tag}",
           "base": {"kind": "simulate", "body": "sandfish", "a_over_lambda": a,
                    "frequency": SANDFISH_FREQUENCY, "cycles": 2.0, "transient_cycles": 1.0,
                    **cond},
           "grid": {"shape": ["tapered", "uniform"]}}
          for tag, cond in (("level", level), ("22deg", dive))],
    ]


@dataclasses.dataclass(frozen=True)
class FigureSpec:
    """A figure: its title, the sweeps it needs (``quick -> [config dict]``) and its panel
    (``(data, quick) -> matplotlib Figure``, ``data`` = sweep name -> rows)."""

    name: str
    title: str
    sweeps: Callable[[bool], list[dict]]
    panel: str  # function name in sandfish.experiments.panels


FIGURES: dict[str, FigureSpec] = {s.name: s for s in (
    FigureSpec("fig1d", "v_x / lambda vs f, sandfish, 3 mm glass", _fig1, "fig1d"),
    FigureSpec("fig1e", "wave efficiency: RFT, simulation, animal", _fig1, "fig1e"),
    FigureSpec("fig5a", "robot v_x vs f, 6 mm plastic", _fig5a, "fig5a"),
    FigureSpec("fig5b", "robot eta vs segments N", _fig5b, "fig5b"),
    FigureSpec("fig6a", "eta vs A/lambda, sandfish", _fig6a, "fig6a"),
    FigureSpec("fig6b", "eta vs A/lambda, robot", _robot_a, "fig6b"),
    FigureSpec("fig7a", "speed per cycle vs A/lambda, sandfish", _fig7a, "fig7a"),
    FigureSpec("fig7b", "speed per cycle vs A/lambda, robot", _robot_a, "fig7b"),
    FigureSpec("fig7c", "speed per cycle vs xi, sandfish", _fig7c, "fig7c"),
    FigureSpec("fig7d", "speed per cycle vs xi, robot", _fig7d, "fig7d"),
    FigureSpec("dive", "22 degree dive, head stress 1.5 x (section 7)", _dive, "dive"),
)}
FIGURE_NAMES = tuple(FIGURES)


def figure_sweeps(name: str, quick: bool):
    """The validated sweep configs of figure ``name``."""
    if name not in FIGURES:
        raise ValueError(f"figure must be one of {', '.join(FIGURE_NAMES)}, got {name!r}")
    return [config_from_dict(d) for d in FIGURES[name].sweeps(quick)]


@dataclasses.dataclass
class FigureResult:
    """A built figure: its files, its data (sweep name -> rows), the sweeps that could not run
    here (name -> reason), points computed in this call, and the wall time (s)."""

    name: str
    png: Path
    csv: Path
    data: dict[str, list[dict]]
    missing: dict[str, str]
    computed: int
    wall_s: float


def run_figure_sweeps(name: str, quick: bool, store, executor=None, progress=True):
    """Run figure ``name``'s sweeps; returns (data, missing, computed)."""
    data, missing, computed = {}, {}, 0
    for config in figure_sweeps(name, quick):
        try:
            res = run_sweep(config, store, executor=executor, progress=progress,
                            allow_failures=True)
        except KindUnavailable as err:
            missing[config.name] = str(err)
            continue
        data[config.name] = res.rows
        computed += res.computed
        for params, err in res.failures:
            grid = {k: params[k] for k in config.grid}
            missing[f"{config.name} {grid}"] = "point failed: " + " ".join(err.split())
    return data, missing, computed


def build_figure(name: str, *, quick: bool = False, store="out/store",
                 out="docs/figures", executor=None, progress: bool = True) -> FigureResult:
    """Run figure ``name``'s sweeps (through the store) and write ``out/name.png`` + ``.csv``."""
    from sandfish.experiments import panels

    t0 = time.perf_counter()
    spec = FIGURES.get(name)
    figure_sweeps(name, quick)  # validates the name and every sweep before any work
    data, missing, computed = run_figure_sweeps(name, quick, store, executor, progress)
    fig = getattr(panels, spec.panel)(data, quick)
    out = Path(out)
    png, csv = out / f"{name}.png", out / f"{name}.csv"
    panels.save(fig, png)
    rows = [{"sweep": sweep, **row} for sweep, rs in data.items() for row in rs]
    write_table(rows, csv)
    return FigureResult(name, png, csv, data, missing, computed, time.perf_counter() - t0)
