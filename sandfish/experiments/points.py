"""Point kinds: what one sweep point computes, its parameters, and how it is evaluated.

Three kinds are registered:

* ``rft``: :func:`sandfish.rft.solve` (eq. 3.5; xi = 1, no recoil). Milliseconds.
* ``inertia_free``: :func:`sandfish.inertia_free.swim` on the segment chains of
  :mod:`sandfish.experiments.bodies` (RFT forces on every segment, zero net force and torque at
  every instant: lateral recoil and yaw included unless ``recoil = false``). About a second.
* ``simulate``: :func:`sandfish.swim.simulate`, the MuJoCo swimmer, imported when a point runs.

:func:`evaluate` is the function the executors run; it takes and returns plain data (picklable,
JSON-able), so it runs the same in this process, a process pool or a Dask worker.
"""

from __future__ import annotations

import dataclasses
import hashlib
import importlib
import importlib.util
import time
from collections.abc import Callable
from functools import cache
from pathlib import Path

import numpy as np

from sandfish.experiments.params import Param
from sandfish.media import medium_names

__all__ = ["Kind", "KINDS", "get_kind", "evaluate", "kind_available", "code_fingerprint",
           "UnsupportedParameter"]

_MEDIA = tuple(medium_names())
_BODIES = ("sandfish", "robot")
_SHAPES = ("tapered", "uniform")


class UnsupportedParameter(ValueError):
    """A parameter the installed model does not take was set away from its default."""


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


# --- inertia_free ---------------------------------------------------------------------------

_SWIM_COMMON = {
    "body": Param("str", "sandfish", choices=_BODIES),
    "medium": Param("str", None, choices=_MEDIA, optional=True,
                    doc="default glass-3mm-lp (sandfish), plastic-6mm (robot)"),
    "a_over_lambda": Param("float", 0.22, 0.0, 0.6, lo_open=True),
    "frequency": Param("float", 2.0, 0.0, 50.0, lo_open=True, unit="Hz"),
    "xi": Param("float", 1.0, 0.0, 3.0, lo_open=True, doc="periods on the body"),
    "shape": Param("str", None, choices=_SHAPES, optional=True,
                   doc="default tapered (sandfish), uniform (robot)"),
    "n_segments": Param("int", None, 3, 200, optional=True, doc="default 50 / 7"),
    "depth": Param("float", None, 0.0, 1.0, lo_open=True, optional=True, unit="m"),
    "recoil": Param("bool", True),
}

_INERTIA_FREE_PARAMS = {
    **_SWIM_COMMON,
    "cycles": Param("float", 1.0, 0.0, 20.0, lo_open=True),
    "steps_per_cycle": Param("int", 100, 16, 4000),
    "head_drag": Param("float", None, 0.0, 10.0, optional=True,
                       doc="cap-law factor of leading faces; default the model's "
                           "(0.3 tapered, 1 uniform)"),
}


def _resolve_body_defaults(p: dict) -> dict:
    robot = p["body"] == "robot"
    if p.get("medium") is None:
        p["medium"] = "plastic-6mm" if robot else "glass-3mm-lp"
    if p.get("shape") is None:
        p["shape"] = "uniform" if robot else "tapered"
    if p.get("n_segments") is None:
        p["n_segments"] = 7 if robot else 50
    return p


# inertia_free.swim starts its zero-force solve from a forward speed of half the wave speed it is
# given; where that start does not converge (strong yaw at small xi) the swim is repeated with
# the start scaled down. The wavelength only enters the start and eta, which is recomputed here.
_START_SCALES = (1.0, 0.5, 0.25, 0.1)


def _run_inertia_free(p: dict, seed: int) -> dict:
    from sandfish import inertia_free, rft
    from sandfish.experiments import bodies

    planar = bodies.planar_body(p["body"], p["shape"], p["n_segments"], p["head_drag"])
    angles = bodies.gait(p["body"], p["a_over_lambda"], p["frequency"], p["xi"],
                         p["n_segments"])
    wavelength, a_fit = bodies.fitted_shape(planar, angles, p["frequency"])
    for scale in _START_SCALES:
        try:
            res = inertia_free.swim(planar, angles, p["frequency"], wavelength * scale,
                                    p["medium"], cycles=p["cycles"],
                                    steps_per_cycle=p["steps_per_cycle"], depth=p["depth"],
                                    recoil=p["recoil"])
            break
        except RuntimeError:
            if scale == _START_SCALES[-1]:
                raise
    # the commanded wave: xi periods of A/lambda on the body's arc length
    commanded = planar.length / (p["xi"] * float(rft.arc_length_ratio(p["a_over_lambda"])))
    f = p["frequency"]
    # the head segment's yaw: the shape frame's heading plus segment 0's angle in that frame
    head = res.heading + np.array([inertia_free.planar_shape(planar, angles(t))[1][0]
                                   for t in res.time])
    return {"eta": res.v_x / (f * wavelength), "v_x": res.v_x,
            "head_yaw_amplitude_deg": float(np.degrees(0.5 * np.ptp(head))),
            "speed_per_cycle": res.speed_per_cycle, "wavelength": wavelength,
            "a_over_lambda_fitted": a_fit, "wavelength_commanded": commanded,
            "eta_commanded": res.v_x / (f * commanded),
            "yaw_amplitude_deg": res.yaw_amplitude_deg,
            "lateral_amplitude": res.lateral_amplitude, "body_length": planar.length,
            "start_scale": scale}


# --- simulate -------------------------------------------------------------------------------

_SIMULATE_PARAMS = {
    **_SWIM_COMMON,
    "xi": Param("float", 1.0, 0.1, 3.0, doc="periods on the body"),
    "frequency": Param("float", 2.0, 0.0, 20.0, lo_open=True, unit="Hz"),
    "cycles": Param("float", 2.0, 0.5, 1000.0, doc="whole cycles averaged over"),
    "transient_cycles": Param("float", 1.0, 0.0, 100.0, doc="start-up cycles not averaged"),
    "dt": Param("float", 1e-4, 1e-7, 1e-3, unit="s"),
    "dive_angle_deg": Param("float", 0.0, -60.0, 60.0, unit="deg"),  # as sandfish.swim
    "head_stress_factor": Param("float", 1.0, 0.0, 10.0),
}
# Metrics that measure the run's cost, not the swimmer: kept out of the rows (they differ from
# run to run); the record's wall_s measures the cost.
_TIMING_METRICS = ("wall_time_s", "wall_s")


def _simulate_kwargs(p: dict) -> dict:
    """The keyword arguments for this ``sandfish.swim.simulate``: a parameter it does not take
    is left out if it has its default value, and is an error otherwise."""
    import inspect

    swim = importlib.import_module("sandfish.swim")
    accepted = inspect.signature(swim.simulate).parameters
    kwargs = {}
    for key, value in p.items():
        if key in accepted:
            kwargs[key] = value
        elif value != _SIMULATE_PARAMS[key].default:
            raise UnsupportedParameter(
                f"{key} = {value!r}: sandfish.swim.simulate here does not take {key}; "
                f"leave it at {_SIMULATE_PARAMS[key].default!r}")
    return kwargs


def _run_simulate(p: dict, seed: int) -> dict:
    swim = importlib.import_module("sandfish.swim")
    res = swim.simulate(seed=seed, **_simulate_kwargs(p))
    metrics = dict(res.metrics())
    if "wavelength" not in metrics and "lambda" in metrics:
        metrics["wavelength"] = metrics.pop("lambda")
    return metrics


KINDS: dict[str, Kind] = {
    "rft": Kind("rft", _RFT_PARAMS, _run_rft, sources=("sandfish.rft", "sandfish.media"),
                doc="sandfish.rft.solve (eq. 3.5)"),
    "inertia_free": Kind("inertia_free", _INERTIA_FREE_PARAMS, _run_inertia_free,
                         _resolve_body_defaults,
                         sources=("sandfish.inertia_free", "sandfish.granular",
                                  "sandfish.kinematics", "sandfish.media",
                                  "sandfish.rft", "sandfish.models", "sandfish.experiments.bodies",
                                  "sandfish.experiments.points"),
                         doc="sandfish.inertia_free.swim: RFT forces, zero net force/torque"),
    "simulate": Kind("simulate", _SIMULATE_PARAMS, _run_simulate, _resolve_body_defaults,
                     seeded=True, module="sandfish.swim", precheck=_simulate_kwargs,
                     sources=("sandfish.swim", "sandfish.models", "sandfish.granular",
                              "sandfish.stepper", "sandfish.kinematics", "sandfish.media",
                              "sandfish.native", "path:plugins/granular",
                              "sandfish.experiments.points"),
                     doc="sandfish.swim.simulate: the MuJoCo swimmer"),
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


_REPO = Path(__file__).resolve().parents[2]
_SOURCE_SUFFIXES = (".py", ".c", ".cc", ".cpp", ".h", ".hpp", ".xml", "CMakeLists.txt")


def _source_files(module: str) -> list[Path]:
    if module.startswith("path:"):  # a folder of the checkout (e.g. native plugin sources)
        root = _REPO / module[5:]
        if not root.is_dir():
            return []
        return sorted(p for p in root.rglob("*") if p.is_file() and p.name.endswith(
            _SOURCE_SUFFIXES))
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
