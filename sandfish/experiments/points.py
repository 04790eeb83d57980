"""Point kinds: what one sweep point computes, its parameters, and how it is evaluated.

Four kinds are registered:

* ``rft``: :func:`sandfish.rft.solve` (eq. 3.5; xi = 1, no recoil). Milliseconds.
* ``inertia_free``: :func:`sandfish.swim.simulate_inertia_free` (RFT forces on every segment,
  zero net force and torque at every instant: lateral recoil and yaw included unless
  ``recoil = false``). A few seconds.
* ``simulate``: :func:`sandfish.swim.simulate`, the MuJoCo swimmer, imported when a point runs.
* ``dem_swim``: the scenario's MuJoCo body swimming inside the DEM bed
  (:func:`sandfish.dem.coupled.swim_dem`, ``mode`` tiny/user/paper), beside the same scenario
  at the same depth through :func:`sandfish.swim.simulate` (``rft_eta``). Minutes (tiny) to
  hours. One point is one task for every executor; an interrupted point resumes from its
  checkpoints under :func:`dem_swim_checkpoints` (``$SANDFISH_DEM_SWIM_DIR``, by default
  ``~/.cache/sandfish/dem-swim``), one folder per point.

Both swimming kinds take a :class:`sandfish.scenario.Scenario`'s fields, with its bounds and
body defaults, and are checked by building that Scenario before any point runs.

:func:`evaluate` is the function the executors run; it takes and returns plain data (picklable,
JSON-able), so it runs the same in this process, a process pool or a Dask worker.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import os
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path

from sandfish.experiments.params import Param
from sandfish.media import medium_names
from sandfish.scenario import FIELDS, Scenario, body_defaults

__all__ = ["Kind", "KINDS", "get_kind", "evaluate", "kind_available", "code_fingerprint",
           "dem_swim_checkpoints"]

_MEDIA = tuple(medium_names())


@dataclasses.dataclass(frozen=True)
class Kind:
    """A point kind: its parameters (name -> :class:`Param`), a resolver of defaults that
    depend on other parameters, the function run per point, and whether it takes a seed."""

    name: str
    params: dict[str, Param]
    run: Callable[[dict, int], dict]
    resolve: Callable[[dict], dict] = lambda p: p
    seeded: bool = False
    precheck: Callable[[dict], object] | None = None  # run on every point before any work
    module: str = ""  # imported at run time; the kind is unavailable if the import fails
    sources: tuple[str, ...] = ()  # modules whose code the results depend on (fingerprint)
    doc: str = ""


# --- rft ------------------------------------------------------------------------------------

_RFT_PARAMS = {
    "a_over_lambda": Param("float", 0.22, 0.0, 1.0, lo_open=True, hi_open=True,
                           doc="amplitude over wavelength"),
    "medium": Param("str", "glass-3mm-lp", choices=_MEDIA, doc="medium preset"),
    "head_drag": Param("float", 1.0, 0.0, 10.0,
                       doc="factor on the head (end-cap) force: 1 flat, 0.3 tapered bound"),
    "thrust_scale": Param("float", 1.0, 0.0, 10.0, lo_open=True,
                          doc="factor on the net force of each body element (paper: 0.5)"),
    "body_length": Param("float", 0.12, 0.0, 10.0, lo_open=True, unit="m"),
    "body_height": Param("float", 0.016, 0.0, 1.0, lo_open=True, unit="m"),
    "body_width": Param("float", 0.016, 0.0, 1.0, lo_open=True, unit="m"),
}


def _run_rft(p: dict, seed: int) -> dict:
    from sandfish import rft

    res = rft.solve(p["a_over_lambda"], p["medium"], head_drag=p["head_drag"],
                    thrust_scale=p["thrust_scale"], body_length=p["body_length"],
                    body_height=p["body_height"], body_width=p["body_width"])
    return res.as_dict()


# --- inertia_free and simulate: a sandfish.scenario.Scenario ---------------------------------

# The swimming kinds take the Scenario's own fields and bounds (sandfish.scenario.FIELDS); the
# point's seed is the sweep's, so it is not a parameter.
_SCENARIO_PARAMS = {name: param for name, param in FIELDS.items() if name != "seed"}

_INERTIA_FREE_PARAMS = {
    **{name: _SCENARIO_PARAMS[name] for name in _SCENARIO_PARAMS
       if name not in ("transient_cycles", "dt", "stepper", "dive_angle_deg")},
    "recoil": Param("bool", True, doc="false holds yaw and lateral motion (the RFT assumption)"),
    "steps_per_cycle": Param("int", 240, 24, 2400,
                             doc="zero-force solves per cycle, a multiple of samples_per_cycle"),
}
_SIMULATE_PARAMS = dict(_SCENARIO_PARAMS)
# Metrics that measure the run's cost, not the swimmer: kept out of the rows (they differ from
# run to run); the record's wall_s measures the cost.
_TIMING_METRICS = ("wall_time_s", "wall_s")


def _resolve_body_defaults(p: dict) -> dict:
    """Fill the body-dependent defaults (medium, shape, segments, wave) that a row shows."""
    for key, value in body_defaults(p["body"]).items():
        if key in p and p[key] is None:
            p[key] = value
    return p


def _scenario(p: dict, seed: int = 0) -> Scenario:
    """The point's Scenario (ValueError naming the field: run before any work by precheck)."""
    return Scenario(**{key: p[key] for key in _SCENARIO_PARAMS if key in p}, seed=seed)


def _swim_metrics(res, scenario: Scenario) -> dict:
    from sandfish import rft

    metrics = dict(res.metrics())
    metrics["wavelength"] = metrics.pop("lambda")
    # the commanded wave: xi periods of A/lambda on the body's arc length
    length = float(scenario.spec.length)
    commanded = length / (scenario.xi * float(rft.arc_length_ratio(scenario.a_over_lambda)))
    metrics.update(wavelength_commanded=commanded,
                   eta_commanded=res.v_x / (scenario.frequency * commanded), body_length=length)
    return metrics


def _run_inertia_free(p: dict, seed: int) -> dict:
    from sandfish import swim

    scenario = _scenario(p, seed)
    res = swim.simulate_inertia_free(scenario, recoil=p["recoil"],
                                     steps_per_cycle=p["steps_per_cycle"])
    return {**_swim_metrics(res, scenario), "start_scale": res.parameters["start_scale"]}


def _run_simulate(p: dict, seed: int) -> dict:
    swim = importlib.import_module("sandfish.swim")
    scenario = _scenario(p, seed)
    return _swim_metrics(swim.simulate(scenario), scenario)


# --- dem_swim: a Scenario swum in the DEM bed ------------------------------------------------

# DEM-swimming points take the Scenario's fields that the coupling uses (no stepper: MuJoCo
# steps the body itself; no dive) and the bed's mode (sandfish.dem.coupled.MODES).
_DEM_SWIM_PARAMS = {
    **{name: _SCENARIO_PARAMS[name] for name in _SCENARIO_PARAMS
       if name not in ("stepper", "dive_angle_deg", "joint_limits")},
    "mode": Param("str", "tiny", choices=("tiny", "user", "paper"),
                  doc="DEM bed size: tiny (tests), user (a laptop), paper (the paper's bed)"),
    "bed_margin": Param("float", 1.0, 1.0, 4.0,
                        doc="the mode's clearances around the body times this (tiny and user; "
                            "sandfish.dem.coupled.plan_bed)"),
}
# what the coupled run reports beside the swimming metrics
_DEM_EXTRA = ("grains", "steps", "exchanges", "momentum_residual", "net_force_jitter",
              "packing_near_body",
              "bed_volume_fraction", "grains_removed", "depth", "dem_dt", "mujoco_dt",
              "exchange_interval", "bed_margin")


def dem_swim_checkpoints() -> Path:
    """Folder of the DEM-swimming points' checkpoints: ``$SANDFISH_DEM_SWIM_DIR``, else
    ``$XDG_CACHE_HOME/sandfish/dem-swim`` (``~/.cache/sandfish/dem-swim``)."""
    env = os.environ.get("SANDFISH_DEM_SWIM_DIR")
    if env:
        return Path(env)
    cache_home = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(cache_home) / "sandfish" / "dem-swim"


def _dem_swim_bed(p: dict) -> object:
    """The point's DEM bed plan (ValueError naming the field, the mode and margin included)."""
    coupled = importlib.import_module("sandfish.dem.coupled")
    return coupled.plan_bed(_scenario(p), p["mode"], margin=p["bed_margin"])


def _run_dem_swim(p: dict, seed: int) -> dict:
    coupled = importlib.import_module("sandfish.dem.coupled")
    scenario = _scenario(p, seed)
    point = hashlib.sha256(repr((sorted(p.items()), seed, code_fingerprint("dem_swim")))
                           .encode()).hexdigest()[:16]
    run = coupled.DemSwim(scenario, p["mode"], margin=p["bed_margin"],
                          out=dem_swim_checkpoints() / point)
    run.run()
    res, extra = run.result()
    rft = run.rft_twin()
    return {**_swim_metrics(res, run.scenario), **{k: extra[k] for k in _DEM_EXTRA},
            "rft_eta": rft.eta, "rft_v_x": rft.v_x}


# A Kind.sources entry naming the native plugin's C sources (wherever the package keeps them).
PLUGIN_SOURCES = "native-plugin-sources"


# modules a swimming point's results depend on (the store recomputes a point when they change)
_SWIM_SOURCES = ("sandfish.scenario", "sandfish.measurement", "sandfish.swim", "sandfish.models",
                 "sandfish.granular", "sandfish.kinematics", "sandfish.media", "sandfish.motors",
                 "sandfish.experiments.points")

KINDS: dict[str, Kind] = {
    "rft": Kind("rft", _RFT_PARAMS, _run_rft, sources=("sandfish.rft", "sandfish.media"),
                doc="sandfish.rft.solve (eq. 3.5)"),
    "inertia_free": Kind("inertia_free", _INERTIA_FREE_PARAMS, _run_inertia_free,
                         _resolve_body_defaults, precheck=_scenario,
                         sources=_SWIM_SOURCES + ("sandfish.inertia_free", "sandfish.rft"),
                         doc="sandfish.swim.simulate_inertia_free: RFT forces, zero net "
                             "force/torque"),
    "simulate": Kind("simulate", _SIMULATE_PARAMS, _run_simulate, _resolve_body_defaults,
                     seeded=True, module="sandfish.swim", precheck=_scenario,
                     sources=_SWIM_SOURCES + ("sandfish.stepper", "sandfish.native",
                                              PLUGIN_SOURCES, "sandfish.rft"),
                     doc="sandfish.swim.simulate: the MuJoCo swimmer"),
    "dem_swim": Kind("dem_swim", _DEM_SWIM_PARAMS, _run_dem_swim, _resolve_body_defaults,
                     seeded=True, module="sandfish.dem.coupled", precheck=_dem_swim_bed,
                     sources=_SWIM_SOURCES + ("sandfish.stepper", "sandfish.native",
                                              PLUGIN_SOURCES, "sandfish.rft", "sandfish.dem"),
                     doc="sandfish.dem.coupled.swim_dem: the body in the DEM bed, beside "
                         "simulate's RFT eta"),
}


def get_kind(name) -> Kind:
    """The registered kind ``name``; ValueError naming the key ``kind`` otherwise."""
    if name not in KINDS:
        raise ValueError(f"kind must be one of {', '.join(KINDS)}, got {name!r}")
    return KINDS[name]


def kind_available(name: str) -> bool:
    """Whether the kind's model can be imported here (``simulate`` needs ``sandfish.swim``)."""
    kind = get_kind(name)
    if not kind.module:
        return True
    try:
        importlib.import_module(kind.module)
    except ImportError:
        return False
    return True


def _source_files(module: str) -> list[Path]:
    if module == PLUGIN_SOURCES:
        from sandfish.native import plugin_sources

        return sorted(plugin_sources())
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        return []
    origin = Path(spec.origin)
    if spec.submodule_search_locations:  # a package: every .py file in it
        return sorted(origin.parent.rglob("*.py"))
    return [origin]


@cache
def code_fingerprint(kind: str) -> str:
    """12 hex digits of SHA-256 over the source of the modules a kind's results depend on.

    It is part of every point's key, so that changing the model's code makes the store compute
    the points again instead of reusing results of the old code.
    """
    h = hashlib.sha256()
    for module in get_kind(kind).sources:
        for path in _source_files(module):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:12]


def evaluate(kind: str, params: dict, seed: int) -> dict:
    """Run one point: ``{"metrics": {...}, "wall_s": seconds}``. Runs in a worker process."""
    t0 = time.perf_counter()
    metrics = get_kind(kind).run(dict(params), seed)
    clean = {}
    for key, value in metrics.items():
        if key in _TIMING_METRICS:
            continue
        if hasattr(value, "item"):  # numpy scalar -> Python scalar (exact)
            value = value.item()
        clean[key] = value
    return {"metrics": clean, "wall_s": time.perf_counter() - t0}
