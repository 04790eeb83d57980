"""The DEM-swimming coupling's cost (:mod:`sandfish.dem.coupled`) against the bare DEM.

The 7-segment robot swims on its gait at 1 Hz in the tiny 6 mm plastic bed (poured once and
cached, as :mod:`sandfish.bench.dem` caches its bed). After the insertion, from the same
state, blocks of exchanges are timed in interleaved rounds (best of rounds):

* coupled: :meth:`sandfish.dem.coupled.Coupling.exchange` (the DEM's steps of one exchange,
  :data:`sandfish.dem.coupled.EXCHANGE_DEM_STEPS`, with the body's boxes and knuckles, the
  loads into MuJoCo, MuJoCo's substeps, the poses back);
* the DEM with the body but no MuJoCo (the same calls of an exchange's steps, the boxes moving
  as placed);
* the bare DEM: the same grains with no body, in the same calls and in one call (the hole the
  body leaves falls in: these grains move, and their list is rebuilt more often than a
  settled bed's);
* the settled bed the body was inserted in (its grains before the insertion removed those in
  the body's way), in one call: the bare DEM at rest.

Grain-steps per second of each, the coupling's cost as a ratio to the bare DEM, the wall time
per simulated cycle, and the memory: the DEM's arrays, the body-contact history they hold, and
the buffers the body contacts take while a step runs. Where the cost goes: the neighbour-list
builds of each block (the list is rebuilt once any grain has moved half a skin, and the grains
the body stirs move fastest), one build's time on the bare bed's state, and the share of the
coupled run's extra builds in the cost.
"""

from __future__ import annotations

import copy
import shutil
import tempfile
import time
from pathlib import Path

import mujoco
import numba
import numpy as np

from sandfish.bench import Row
from sandfish.bench.dem import CACHE
from sandfish.dem.bed import load_bed
from sandfish.dem.coupled import Coupling, DemSwim, plan_bed, segment_geoms, taper_wedges
from sandfish.dem.engine import Box, DemSystem
from sandfish.dem.intruders import CONTACTS_PER_GRAIN, bodies_overlap_mask
from sandfish.dem.neighbours import NeighbourList, rebuild_list
from sandfish.scenario import Scenario
from sandfish.swim import bare_body

__all__ = ["coupling_cost", "coupling_cost_of", "wedge_cost", "run"]

_SCENARIO = Scenario("robot", cycles=0.5, transient_cycles=0.0, samples_per_cycle=16,
                     frequency=1.0)


def _cached_bed() -> Path:
    """The cache folder of the tiny robot bed, named by the bed's key: a changed plan (its box,
    grains or contact law) gets a new folder and a new pour instead of a refused checkpoint."""
    return CACHE / f"bench-dem-swim-robot-tiny-{plan_bed(_SCENARIO, 'tiny').key(_SCENARIO.seed)}"


def _inserted_run(folder: Path) -> DemSwim:
    """A fresh run in ``folder`` on the cached bed (poured on first use)."""
    bed = _cached_bed()
    if not (bed / "bed.npz").exists():
        bed.mkdir(parents=True, exist_ok=True)
        DemSwim(_SCENARIO, "tiny", out=bed)  # pours and seals the bed
    for name in ("bed.npz", "bed.npz.json"):
        shutil.copy(bed / name, folder / name)
    return DemSwim(_SCENARIO, "tiny", out=folder)


def coupling_cost(exchanges: int = 40, repeats: int = 3) -> dict:
    """:func:`coupling_cost_of` the tiny robot bed's run (module docstring)."""
    with tempfile.TemporaryDirectory() as tmp:
        run = _inserted_run(Path(tmp))
    settled = load_bed(_cached_bed() / "bed.npz", run.plan.key(run.scenario.seed)).system
    return coupling_cost_of(run, exchanges, repeats, settled)


def coupling_cost_of(run: DemSwim, exchanges: int = 40, repeats: int = 3,
                     settled: DemSystem | None = None) -> dict:
    """Seconds per exchange of each variant (module docstring) from ``run``'s present state
    (a fresh insertion, or a run resumed from its checkpoint in any bed), grains, DEM steps per
    exchange, exchanges per simulated cycle and the bytes of the DEM's arrays with and without
    the body. ``settled``: the bed before the insertion (:func:`sandfish.dem.bed.load_bed` of
    the run's ``bed.npz``), timed in one call as well (``settled_one_call``, seconds per
    exchange's steps of its own ``settled_grains``). One thread."""
    numba.set_num_threads(1)
    coupling = run.coupling
    control = run.control  # the gait's servo targets
    coupling.exchange(control)  # compiled, lists warm
    start_dem = copy.deepcopy(coupling.system)
    # every round starts from this MuJoCo state, its time included (the gait's targets follow
    # data.time: with qpos and qvel alone reset, the servos jumped to a later phase)
    full = mujoco.mjtState.mjSTATE_INTEGRATION
    start_state = np.zeros(mujoco.mj_stateSize(run.model, full))
    mujoco.mj_getState(run.model, run.data, start_state, full)
    bare = copy.deepcopy(start_dem)
    bare.set_bodies(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)),
                    np.zeros((0, 3)), np.zeros((0, 3)))
    bare.step(coupling.dem_steps, keep_list=True)
    steps = coupling.dem_steps

    builds: dict[str, int] = {}

    def coupled():
        coupling.system = copy.deepcopy(start_dem)
        mujoco.mj_setState(run.model, run.data, start_state, full)
        mujoco.mj_forward(run.model, run.data)
        t0 = time.perf_counter()
        for _ in range(exchanges):
            coupling.exchange(control)
        seconds = (time.perf_counter() - t0) / exchanges
        builds["coupled"] = coupling.system.list_builds - start_dem.list_builds
        return seconds

    def exchange_calls(name, start):
        system = copy.deepcopy(start)
        t0 = time.perf_counter()
        for _ in range(exchanges):
            system.step(steps, keep_list=True)
        seconds = (time.perf_counter() - t0) / exchanges
        builds[name] = system.list_builds - start.list_builds
        return seconds

    def one_call(name, start):
        system = copy.deepcopy(start)
        t0 = time.perf_counter()
        system.step(steps * exchanges)
        seconds = (time.perf_counter() - t0) / exchanges
        builds[name] = system.list_builds - start.list_builds
        return seconds

    def one_build():
        old = NeighbourList(bare.nstart, bare.nidx, bare.shear)
        lo, hi = np.asarray(bare.box.lo, float), np.asarray(bare.box.hi, float)
        t0 = time.perf_counter()
        rebuild_list(bare.pos, bare.rad, lo, hi, float(bare.preset.skin), old, True)
        return time.perf_counter() - t0

    best: dict[str, float] = {}
    for _ in range(repeats):
        for name, block in (("coupled", coupled),
                            ("dem_with_body", lambda: exchange_calls("dem_with_body", start_dem)),
                            ("bare_calls", lambda: exchange_calls("bare_calls", bare)),
                            ("bare_one_call", lambda: one_call("bare_one_call", bare)),
                            ("list_build", one_build),
                            *((("settled_one_call", lambda: one_call("settled_one_call", settled)),)
                              if settled else ())):
            best[name] = min(best.get(name, np.inf), block())
    n = start_dem.n
    bodies = start_dem.bodies
    reach = bodies.bounding_radius[:, None]
    lo = (bodies.center - reach).min(axis=0)
    hi = (bodies.center + reach).max(axis=0)
    rad = start_dem.rad[:, None]
    candidates = int(np.all((start_dem.pos + rad >= lo) & (start_dem.pos - rad <= hi),
                            axis=1).sum())
    return {**best, "grains": n, "dem_steps": steps, "candidates": candidates,
            # neighbour-list builds over the block's exchanges x dem_steps steps (the same in
            # every round: each starts from the same state)
            "list_builds": builds,
            "exchanges_per_cycle": 1.0 / (run.scenario.frequency * coupling.interval),
            "bytes_bare": bare.state_nbytes(),
            "bytes_history": start_dem.slot_body.nbytes + start_dem.shear_body.nbytes,
            # bodies_forces' per-call buffers: a flag per grain; per grain inside the boxes'
            # bounding box its index, a box index and 6 loads per contact, a count
            "bytes_scratch": n + candidates * (8 + CONTACTS_PER_GRAIN * (8 + 6 * 8) + 8),
            "bodies": int(start_dem.bodies.center.shape[0]), "exchanges": exchanges,
            **({"settled_grains": settled.n} if settled else {})}


def wedge_cost(steps: int = 50, repeats: int = 3) -> dict:
    """The tapered sandfish's body contacts as boxes against wedges (``smooth_taper``): the
    straight body, at rest, in a cubic lattice of 3 mm glass grains 3.2 mm apart (those it
    touches removed), ``steps`` DEM steps timed (best of ``repeats``, from the same state) with
    the 50 segments as boxes and as wedges, knuckles in both, and with no body."""
    scenario = Scenario("sandfish", "glass-3mm-lp", shape="tapered")
    model = bare_body(scenario)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # qpos0: straight, head towards +x, centred on the origin
    geoms = segment_geoms(model)
    box = Box((-0.075, -0.02, -0.02), (0.075, 0.02, 0.02), walls=(True,) * 6)
    axes = [np.arange(lo + 0.0018, hi - 0.0017, 0.0032)
            for lo, hi in zip(box.lo, box.hi, strict=True)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    rad = np.full(len(grid), 0.0015)
    times, grains = {}, {}
    for name, wedges in (("boxes", None), ("wedges", taper_wedges(scenario, model, geoms)),
                         ("none", None)):
        system = DemSystem("glass-3mm", grid, rad, box)
        coupling = Coupling(model, data, system, geoms, np.zeros(3), steps, 1, wedges=wedges)
        if name != "none":
            coupling.place_bodies()
            system.remove_particles(bodies_overlap_mask(system.pos, system.rad,
                                                        system.bodies))
        system.step(1)  # compiled, list built
        best = np.inf
        for _ in range(repeats):
            trial = copy.deepcopy(system)
            t0 = time.perf_counter()
            trial.step(steps)
            best = min(best, time.perf_counter() - t0)
        times[name], grains[name] = best, system.n
    return {"seconds": times, "grains": grains, "steps": steps}


def run(quick: bool) -> list[Row]:
    w = wedge_cost(steps=20 if quick else 50, repeats=2 if quick else 3)
    c = coupling_cost(exchanges=20 if quick else 40, repeats=2 if quick else 3)
    n, steps = c["grains"], c["dem_steps"]
    note = (f"tiny robot bed, {n} grains, {c['bodies']} boxes and knuckles, {steps} DEM steps "
            f"per exchange, 1 thread, best of rounds")

    def rate(key, grains=n):
        return grains * steps / c[key]

    block_steps = c["exchanges"] * steps
    bare_step = c["bare_calls"] / steps
    extra_builds = c["list_builds"]["coupled"] - c["list_builds"]["bare_calls"]
    built_note = f"over {block_steps} DEM steps from the same state"

    return [
        Row("dem_swim", "coupled exchange (DEM + body + MuJoCo)", rate("coupled"),
            "grain-steps/s", note),
        Row("dem_swim", "DEM with the body, no MuJoCo", rate("dem_with_body"),
            "grain-steps/s", note),
        Row("dem_swim", "bare DEM, same calls as an exchange's", rate("bare_calls"),
            "grain-steps/s", note),
        Row("dem_swim", "bare DEM, one call", rate("bare_one_call"), "grain-steps/s", note),
        Row("dem_swim", "settled bed before the insertion, one call",
            c["settled_grains"] * steps / c["settled_one_call"], "grain-steps/s",
            f"{c['settled_grains']} grains, {c['list_builds']['settled_one_call']} list builds "
            f"in {block_steps} steps"),
        Row("dem_swim", "coupling cost: coupled / bare DEM (one call)",
            c["coupled"] / c["bare_one_call"], "x", "goal <= 1.15"),
        Row("dem_swim", "coupling cost per grain-step: coupled / settled bed (one call)",
            rate("settled_one_call", c["settled_grains"]) / rate("coupled"), "x",
            "the bed at rest, without the body's hole falling in"),
        Row("dem_swim", "of which the body's grain contacts: DEM with body / bare (calls)",
            c["dem_with_body"] / c["bare_calls"], "x",
            "the contacts and the neighbour-list rebuilds of the grains the body stirs"),
        Row("dem_swim", "neighbour-list builds per 100 DEM steps: coupled",
            100 * c["list_builds"]["coupled"] / block_steps, "builds", built_note),
        Row("dem_swim", "neighbour-list builds per 100 DEM steps: bare DEM (calls)",
            100 * c["list_builds"]["bare_calls"] / block_steps, "builds", built_note),
        Row("dem_swim", "one neighbour-list build, in bare DEM steps",
            c["list_build"] / bare_step, "steps", "rebuild_list on the bare bed's state"),
        Row("dem_swim", "of the coupling's cost, the extra builds: their time / bare (calls)",
            extra_builds * c["list_build"] / (block_steps * bare_step), "x",
            "the list is rebuilt once any grain moves half a skin: the stirred grains"),
        Row("dem_swim", "the exchange itself: coupled / DEM with body (calls)",
            c["coupled"] / c["dem_with_body"], "x", "MuJoCo, the loads in, the poses out"),
        Row("dem_swim", "wall time per simulated cycle at 1 Hz", c["coupled"]
            * c["exchanges_per_cycle"], "s", f"{c['exchanges_per_cycle']:.0f} exchanges"),
        Row("dem_swim", "memory: the DEM's arrays", c["bytes_bare"] / n, "bytes per grain",
            "grain state, neighbour list, contact histories"),
        Row("dem_swim", "memory: of which the body-contact history slots",
            c["bytes_history"] / n, "bytes per grain", "held with or without a body"),
        Row("dem_swim", "memory: body-contact buffers while a step runs", c["bytes_scratch"] / n,
            "bytes per grain", f"allocated per bodies_forces call; {c['candidates']} grains "
            "inside the boxes' bounding box"),
        *(Row("dem_swim", f"tapered sandfish at rest, segments as {name}",
              w["grains"][name] * w["steps"] / w["seconds"][name], "grain-steps/s",
              f"{w['grains'][name]} grains on a lattice, {w['steps']} steps, 1 thread")
          for name in ("boxes", "wedges")),
        Row("dem_swim", "smooth taper's cost: wedges / boxes, per step",
            w["seconds"]["wedges"] / w["seconds"]["boxes"], "x",
            "the same body and lattice (sandfish dem swim --smooth-taper)"),
        Row("dem_swim", "of a step, the body's contacts: boxes / no body",
            w["seconds"]["boxes"] / w["seconds"]["none"], "x", "the same lattice, no body"),
    ]
