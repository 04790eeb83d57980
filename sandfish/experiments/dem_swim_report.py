"""The paper's numerical model, measured: REPRODUCTION.md's DEM-swimming section.

``make reproduce-dem-swim`` (``python -m sandfish.experiments.dem_swim_report``) runs every
point of :data:`POINTS` that has no finished run (``sandfish dem swim`` in ``user`` mode, one
folder per point under ``--work``, resumable from its checkpoints; hours each on one core),
copies each finished run's ``result.json`` and ``segments.npz`` into ``docs/dem/swim-runs/``,
and writes ``docs/dem/swim-summary.json`` (:mod:`sandfish.dem.swim_summary`) and
``docs/dem/swim-report.json``. ``--report-only`` skips the runs and reports what is there.

Per run the report holds the DEM eta beside four MuJoCo-RFT etas of the same scenario at the
same depth (:func:`sandfish.swim.simulate`), which split the RFT's overshoot into its causes:

1. ``rft_eta``: table S3's rod law (the paper's RFT); ``rft_body_half_eta``: its sides'
   force halved, the head's kept (the paper's correction, section 5, figure 6a);
2. ``rft_dem_rod_eta``: the law fitted to the project's own DEM rod drags in an undisturbed
   bed (``docs/dem/user-<packing>-medium.json`` for 3 mm glass, ``user-plastic-lp-medium.json``
   for 6 mm plastic): what our medium changes;
3. ``rft_swim_law_eta``: the law refitted to this run's own segment forces
   (:func:`sandfish.dem.swim_law.fit_swim_law`): what a local law can do at best, the grains
   as the swimming body found them; ``swim_law_over_dem_rod``: its sides' F_perp and F_par
   against the DEM rod law's (:func:`sandfish.dem.swim_law.side_law_ratios`), what swimming
   through its own wake changes against a rod in the resting bed;
4. ``body_scale``: the one factor on table S3's sides' law (head kept) that swims the scenario
   at the DEM's eta (:func:`sandfish.dem.swim_law.fit_body_scale`), saved as the run's
   ``sides-factor-medium.json`` (``sandfish swim --medium-file``: the correction at RFT cost);
5. ``face_factor``: with the sides' law halved (the paper's factor), the one factor on the
   end-cap law of every leading face, the tapered head's shoulders as the flat head's face, that
   swims the scenario at the DEM's eta (:func:`sandfish.dem.swim_law.fit_face_factor`), saved as
   ``face-factor-medium.json`` (``sandfish swim --medium-file ... --head-drag 1``): a correction
   whose number does not depend on the head's shape;
6. ``held_out``: the corrections fitted to other runs applied to this one, judged on points
   they were not fitted to: the refitted law from runs in the same medium, the sides' factor
   and the faces' factor from those and from the same body in another medium.

and, per segment, the DEM force against the RFT's in the same state (magnitude ratio, the
angles of both from -v: :class:`sandfish.dem.swim_law.SwimLaw`). The :data:`CHECKS` are runs
of a point with one thing changed (a step halved or doubled, the bed widened, the depth,
another pour of the bed, the DEM step perturbed by 1e-6: the floor of one bed; the tapered
body's segments as wedges of a smooth taper instead of a staircase of boxes), committed in
``docs/dem/swim-checks/`` and reported beside their point's run (:func:`measure_checks`). Where a
body has runs at two frequencies (the sandfish at 2 and 4 Hz, the robot's N = 7 at 0.5 and 1 Hz;
its 2 Hz run asks more than its servos give and is left out), eta also comes from the slope of
v_x / lambda against f, as the paper measured it (section 2, figure 5a: :func:`eta_slopes`).
Where both sandfish heads ran in a medium at a frequency, the tapered head's drag is measured
against the flat head's (:func:`head_drags`, :mod:`sandfish.dem.head_drag`), the smooth-taper
checks' too.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from sandfish.dem.fit import save_medium
from sandfish.dem.head_drag import head_drag_ratio, wedge_drag_ratio
from sandfish.dem.medium_transfer import carried, rod_ratios
from sandfish.dem.swim_law import (
    body_scaled,
    face_corrected,
    face_factor_medium,
    fit_body_scale,
    fit_face_factor,
    fit_swim_law,
    side_law_ratios,
)
from sandfish.dem.swim_summary import collect
from sandfish.io import atomic_path, write_json_atomic
from sandfish.media import medium_from_dict
from sandfish.scenario import Scenario
from sandfish.targets import Target, target

__all__ = ["POINTS", "CHECKS", "SMOOTH_TAPER_CHECKS", "SWIM_REPORT", "SWIM_RUNS", "SWIM_CHECKS",
           "SWIM_SUMMARY", "SWIM_LAW_MEDIUM", "SIDES_FACTOR_MEDIUM", "FACE_FACTOR_MEDIUM",
           "Point", "Check", "paper_target", "run_point", "open_run", "measure",
           "measure_checks", "eta_slopes", "markdown", "load_report", "across_heads",
           "head_drags", "smooth_taper_slopes", "smooth_taper_over_beds", "summary_runs",
           "main"]

#: Relative to the repository root.
SWIM_RUNS = Path("docs") / "dem" / "swim-runs"
SWIM_REPORT = Path("docs") / "dem" / "swim-report.json"
#: The checks' runs (:data:`CHECKS`), apart from the table's.
SWIM_CHECKS = Path("docs") / "dem" / "swim-checks"
SWIM_SUMMARY = Path("docs") / "dem" / "swim-summary.json"
#: Each run folder's refitted medium (:func:`sandfish.dem.fit.save_medium` JSON).
SWIM_LAW_MEDIUM = "swim-law-medium.json"
#: Each run folder's table-S3 medium with its sides' law times the factor fitted to the run's
#: DEM eta (:func:`sandfish.dem.fit.save_medium` JSON as well).
SIDES_FACTOR_MEDIUM = "sides-factor-medium.json"
#: Each run folder's table-S3 medium with its sides halved and its end-cap law times the faces'
#: factor fitted to the run's DEM eta, for a body swum with head drag 1.
FACE_FACTOR_MEDIUM = "face-factor-medium.json"
_DEM_ROD_MEDIA = {"glass-3mm-lp": Path("docs") / "dem" / "user-lp-medium.json",
                  "glass-3mm-cp": Path("docs") / "dem" / "user-cp-medium.json",
                  "plastic-6mm": Path("docs") / "dem" / "user-plastic-lp-medium.json"}


# Each cycle swum lengthens the bed by a wavelength (sandfish.dem.coupled.swim_reach): 1.5
# cycles in user mode hold 132,000 grains around the sandfish, 153,000 around the robot.
START_UP_CYCLES = 0.5
MEASURED_CYCLES = 1.0


@dataclasses.dataclass(frozen=True)
class Point:
    """One DEM-swimming run of the table: a name (its folder) and its scenario's fields.
    Every point swims half a start-up cycle and one measured cycle, 24 samples per cycle, in
    ``user`` mode at the model's burial depth, in a bed long enough for the 1.5 cycles
    (:func:`sandfish.dem.coupled.swim_reach`)."""

    name: str
    body: str
    medium: str
    a_over_lambda: float
    frequency: float
    shape: str | None = None
    n_segments: int | None = None

    def scenario(self) -> Scenario:
        return Scenario(self.body, self.medium, self.a_over_lambda, self.frequency,
                        cycles=MEASURED_CYCLES, transient_cycles=START_UP_CYCLES,
                        shape=self.shape, n_segments=self.n_segments, samples_per_cycle=24)


# Ref: section 4.1 (sandfish: A/lambda 0.22, xi 1, LP and CP, 2 and 4 Hz in the paper's slope)
# and section 4.2 (robot: 6 mm plastic, A/lambda 0.2; N = 7 at 0.5 and 1 Hz for figure 5a's
# slope, N = 7, 15 and 30 at the frequency of the segment-number sweep, figure 5b). At 2 Hz the
# seven-segment gait asks 11.3 rad/s of servos rated 7.48 rad/s (the gait stays below it up to
# 1.32 Hz: models/robot/README.md): that run's servos saturate and it swims another gait, so
# figure 5a's slope takes 0.5 and 1 Hz.
POINTS: tuple[Point, ...] = (
    Point("sandfish-tapered-lp-2hz", "sandfish", "glass-3mm-lp", 0.22, 2.0, "tapered", 50),
    Point("sandfish-tapered-lp-4hz", "sandfish", "glass-3mm-lp", 0.22, 4.0, "tapered", 50),
    Point("sandfish-uniform-lp-2hz", "sandfish", "glass-3mm-lp", 0.22, 2.0, "uniform", 50),
    Point("sandfish-uniform-lp-4hz", "sandfish", "glass-3mm-lp", 0.22, 4.0, "uniform", 50),
    Point("sandfish-tapered-cp-2hz", "sandfish", "glass-3mm-cp", 0.22, 2.0, "tapered", 50),
    Point("sandfish-tapered-cp-4hz", "sandfish", "glass-3mm-cp", 0.22, 4.0, "tapered", 50),
    Point("sandfish-uniform-cp-2hz", "sandfish", "glass-3mm-cp", 0.22, 2.0, "uniform", 50),
    Point("sandfish-uniform-cp-4hz", "sandfish", "glass-3mm-cp", 0.22, 4.0, "uniform", 50),
    Point("robot-n7", "robot", "plastic-6mm", 0.2, 0.5, None, 7),
    Point("robot-n7-1hz", "robot", "plastic-6mm", 0.2, 1.0, None, 7),
    Point("robot-n7-2hz", "robot", "plastic-6mm", 0.2,
          target("robot.n_sweep_frequency").value, None, 7),
    Point("robot-n15", "robot", "plastic-6mm", 0.2, target("robot.n_sweep_frequency").value,
          None, 15),
    Point("robot-n30", "robot", "plastic-6mm", 0.2, target("robot.n_sweep_frequency").value,
          None, 30),
)


@dataclasses.dataclass(frozen=True)
class Check:
    """A run of point ``base`` of :data:`POINTS` with one thing of the coupling or the bed
    changed (``what`` says which): the DEM step or the MuJoCo step (s), the DEM steps per
    exchange (None: the run's default), the bed's clearances times ``bed_margin``, the body's
    ``depth`` (m; None: the model's burial depth), the bed's ``seed`` (another pour of the
    same bed), the grains' friction (``grain_friction``, the medium itself), the bed's
    ``mode`` (the paper's container), or the body's shape in the DEM (``smooth_taper``). Its
    eta against the base run's tells whether the numbers of the table are converged, free of
    the walls, how they depend on depth, how far another bed moves them, and what the
    staircase of the tapered body's boxes costs."""

    name: str
    base: str
    what: str
    dem_dt: float | None = None
    mujoco_dt: float | None = None
    #: DEM steps per exchange (None: the coupling's default)
    exchange_steps: int | None = None
    bed_margin: float = 1.0
    depth: float | None = None
    seed: int = 0
    #: the check whose run this one is compared with (None: the base point's run)
    against: str | None = None
    #: the grains' mu_pp from the body's insertion on (None: table S1's)
    grain_friction: float | None = None
    #: the rod law of the check's medium where it is not the run's (a medium JSON, relative to
    #: the repository): the RFT twin of a changed medium, beside the run's medium's DEM rod law
    rod_law: Path | None = None
    #: the bed's mode (sandfish.dem.coupled.plan_bed): "user" as the table, or "paper" (the
    #: paper's container)
    mode: str = "user"
    #: the tapered sandfish's segments as wedges of the taper's own widths in the DEM
    #: (sandfish.dem.coupled.taper_wedges) instead of boxes of its mean width over each
    smooth_taper: bool = False
    #: False: the grains translate but do not turn from the insertion on (the medium itself)
    grain_rotation: bool = True

    def point(self) -> Point:
        """The base point."""
        return next(p for p in POINTS if p.name == self.base)

    def scenario(self) -> Scenario:
        """The base point's scenario with the check's seed."""
        return self.point().scenario().replace(seed=self.seed)


# Per point of the table: the exchange of the earlier default, 10 DEM steps (on the sandfish it
# rang: sandfish.dem.coupled.EXCHANGE_DEM_STEPS), at the MuJoCo step of the table and at the
# earlier 1e-4 s (the RFT scenes' step; the first table ran at both). The tapered sandfish in
# LP at 4 Hz, the table's cheapest sandfish run, with its exchange halved (2 DEM steps) and
# quartered (1), at 2 steps with its DEM step perturbed (the floor of one bed there), and in a
# bed poured from seeds 2 to 6 at the defaults and at 2 steps; at
# 10-step exchanges with the MuJoCo step halved (2.5e-5 s); and, at 10-step exchanges and the
# MuJoCo step 1e-4 s (measured before either default changed; what they change is compared
# with that run): 5-step exchanges, every clearance of its bed 1.5 times as wide (side walls
# 4.5 cm from the body's sway, 4.5 cm of grains under it), the body at 5 cm instead of 7.6 cm
# below the surface, a bed poured from another seed, and its DEM step perturbed.
_EX10_1E4 = "sandfish-tapered-lp-4hz-exchange-10-mujoco-1e-4"
CHECKS: tuple[Check, ...] = (
    *(check for p in POINTS for check in (
        Check(f"{p.name}-exchange-10", p.name,
              "exchange of 10 DEM steps (the earlier default)", exchange_steps=10),
        Check(f"{p.name}-exchange-10-mujoco-1e-4", p.name,
              "MuJoCo step doubled (1e-4 s), at 10-step exchanges", mujoco_dt=1e-4,
              exchange_steps=10, against=f"{p.name}-exchange-10"))),
    Check("sandfish-tapered-lp-4hz-exchange-half", "sandfish-tapered-lp-4hz",
          "exchange interval halved (2 DEM steps)", exchange_steps=2),
    Check("sandfish-tapered-lp-4hz-exchange-quarter", "sandfish-tapered-lp-4hz",
          "exchange interval quartered (every DEM step)", exchange_steps=1),
    Check("sandfish-tapered-lp-4hz-exchange-half-dem-dt-perturbed", "sandfish-tapered-lp-4hz",
          "DEM step x (1 - 1e-6) at 2-step exchanges: the chaotic spread of one bed there",
          exchange_steps=2, dem_dt=2e-5 * (1 - 1e-6),
          against="sandfish-tapered-lp-4hz-exchange-half"),
    # other pours at the defaults, and the exchange halved in each: the halving over several
    # beds (paired, each against its own bed's run), and the spread between beds at the table's
    # coupling
    *(check for seed in (2, 3, 4, 5, 6) for check in (
        Check(f"sandfish-tapered-lp-4hz-seed-{seed}", "sandfish-tapered-lp-4hz",
              f"another bed: poured from seed {seed} (0 in the table)", seed=seed),
        Check(f"sandfish-tapered-lp-4hz-seed-{seed}-exchange-half", "sandfish-tapered-lp-4hz",
              f"exchange interval halved (2 DEM steps) in the seed-{seed} bed",
              exchange_steps=2, seed=seed, against=f"sandfish-tapered-lp-4hz-seed-{seed}"))),
    Check("sandfish-tapered-lp-4hz-mujoco-half", "sandfish-tapered-lp-4hz",
          "MuJoCo step halved (2.5e-5 s), at 10-step exchanges", mujoco_dt=2.5e-5,
          exchange_steps=10, against="sandfish-tapered-lp-4hz-exchange-10"),
    Check("sandfish-tapered-lp-4hz-exchange-5-mujoco-1e-4", "sandfish-tapered-lp-4hz",
          "exchange of 5 DEM steps instead of 10, at the MuJoCo step 1e-4 s", mujoco_dt=1e-4,
          exchange_steps=5, against=_EX10_1E4),
    Check("sandfish-tapered-lp-4hz-bed-margin-1.5", "sandfish-tapered-lp-4hz",
          "every bed clearance x 1.5 (ahead, behind, sides, floor), at 10-step exchanges and "
          "the MuJoCo step 1e-4 s", mujoco_dt=1e-4, exchange_steps=10, bed_margin=1.5,
          against=_EX10_1E4),
    # the taper smooth (wedges of the taper's widths) instead of the staircase of the segments'
    # boxes (sandfish.dem.head_drag: the staircase's head region drags 0.94-1.00 of the flat
    # head's, a smooth taper's by the rod laws 0.64-0.72), in the table's beds, at the defaults
    *(Check(f"{base}-smooth-taper", base,
            "the taper smooth: each segment a wedge of the taper's widths in the DEM, not a "
            "box of its mean width", smooth_taper=True)
      for base in ("sandfish-tapered-lp-4hz", "sandfish-tapered-cp-4hz",
                   "sandfish-tapered-lp-2hz", "sandfish-tapered-cp-2hz")),
    # the smooth taper's coupling: its exchange and its MuJoCo step halved, in its bed
    Check("sandfish-tapered-lp-4hz-smooth-taper-exchange-half", "sandfish-tapered-lp-4hz",
          "the taper smooth, exchange interval halved (2 DEM steps)", exchange_steps=2,
          smooth_taper=True, against="sandfish-tapered-lp-4hz-smooth-taper"),
    Check("sandfish-tapered-lp-4hz-smooth-taper-mujoco-half", "sandfish-tapered-lp-4hz",
          "the taper smooth, MuJoCo step halved (2e-5 s)", mujoco_dt=2e-5, smooth_taper=True,
          against="sandfish-tapered-lp-4hz-smooth-taper"),
    # the smooth taper in two of the staircase's other beds (the same pours): the spread of its
    # eta over beds, and the taper's change bed by bed
    *(Check(f"sandfish-tapered-lp-4hz-smooth-taper-seed-{seed}", "sandfish-tapered-lp-4hz",
            f"the taper smooth, in the bed poured from seed {seed}", seed=seed,
            smooth_taper=True, against=f"sandfish-tapered-lp-4hz-seed-{seed}")
      for seed in (2, 3)),
    # the paper's container (section 3, table S1: sandfish.dem.coupled's paper mode) instead of
    # the user bed, at the defaults
    Check("sandfish-tapered-lp-4hz-paper", "sandfish-tapered-lp-4hz",
          "the paper's container, 25 x 24 x 17 cm (`paper` mode), at the defaults",
          mode="paper"),
    Check("sandfish-tapered-lp-4hz-depth-5cm", "sandfish-tapered-lp-4hz",
          "body 5 cm below the surface (7.6 cm in the table), at 10-step exchanges and the "
          "MuJoCo step 1e-4 s", mujoco_dt=1e-4, exchange_steps=10, depth=0.05,
          against=_EX10_1E4),
    Check("sandfish-tapered-lp-4hz-seed-1", "sandfish-tapered-lp-4hz",
          "another bed: poured from seed 1 (0 in the table), at 10-step exchanges and the "
          "MuJoCo step 1e-4 s", mujoco_dt=1e-4, exchange_steps=10, seed=1, against=_EX10_1E4),
    # the medium, not the numerics: the robot (N = 7 below its servos' limit, N = 15 on the
    # plateau) in its bed with the grains' friction doubled
    # from the insertion on (the sides' axial drag on figure S4's rod rises from 0.108 to
    # 0.137 of F_perp(90 deg), table S3's 6 mm law: 0.172; examples/dem_rod_friction.py)
    *(Check(f"{base}-mu-pp-0.16", base,
            "grains' friction mu_pp doubled from the insertion on (0.16; table S1: 0.08), in "
            "the same bed", grain_friction=0.16,
            rod_law=Path("docs") / "dem" / "user-plastic-lp-mu-pp-0.16-medium.json")
      for base in ("robot-n7-1hz", "robot-n15")),
    # and the flat-headed sandfish in 3 mm glass with the grains' friction doubled, its rod law
    # measured first and the twins' change written down before the swim ran: a medium change
    # our DEM swimmer makes, against what its RFT twins carry it to
    # (sandfish.dem.medium_transfer; examples/dem_rod_friction.py --preset glass-3mm)
    Check("sandfish-uniform-lp-4hz-mu-pp-0.2", "sandfish-uniform-lp-4hz",
          "grains' friction mu_pp doubled from the insertion on (0.2; table S1: 0.10), in the "
          "same bed", grain_friction=0.2,
          rod_law=Path("docs") / "dem" / "user-lp-mu-pp-0.2-medium.json"),
    # the grains held from turning from the insertion on (sandfish.dem.coupled's
    # grain_rotation): the section 3 rod in that medium meets table S3's forces (docs/dem/
    # user-lp-no-rotation.csv); the flat head and the smooth taper swum in it
    Check("sandfish-uniform-lp-4hz-no-rotation", "sandfish-uniform-lp-4hz",
          "grains do not turn from the insertion on, in the same bed", grain_rotation=False,
          rod_law=Path("docs") / "dem" / "user-lp-no-rotation-medium.json"),
    Check("sandfish-tapered-lp-4hz-smooth-taper-no-rotation", "sandfish-tapered-lp-4hz",
          "the taper smooth, grains do not turn from the insertion on, in the same bed",
          grain_rotation=False, smooth_taper=True,
          rod_law=Path("docs") / "dem" / "user-lp-no-rotation-medium.json",
          against="sandfish-tapered-lp-4hz-smooth-taper"),
    Check("robot-n7-1hz-no-rotation", "robot-n7-1hz",
          "grains do not turn from the insertion on, in the same bed", grain_rotation=False,
          rod_law=Path("docs") / "dem" / "user-plastic-lp-no-rotation-medium.json"),
    Check("sandfish-tapered-lp-4hz-smooth-taper-mu-pp-0.2", "sandfish-tapered-lp-4hz",
          "the taper smooth, grains' friction mu_pp doubled from the insertion on (0.2), in the "
          "same bed", grain_friction=0.2, smooth_taper=True,
          rod_law=Path("docs") / "dem" / "user-lp-mu-pp-0.2-medium.json",
          against="sandfish-tapered-lp-4hz-smooth-taper"),
    # not a halving: the DEM step changed by one part in a million, how far two runs of the same
    # bed drift apart from a round-off-sized difference over the run (the floor under which a
    # check's change is not resolved; examples/dem_swim_convergence.py does the same in tiny)
    Check("sandfish-tapered-lp-4hz-dem-dt-perturbed", "sandfish-tapered-lp-4hz",
          "DEM step x (1 - 1e-6): the chaotic spread of one bed, at 10-step exchanges and the "
          "MuJoCo step 1e-4 s", mujoco_dt=1e-4, exchange_steps=10,
          dem_dt=2e-5 * (1 - 1e-6), against=_EX10_1E4),
)

#: the table's tapered points with the smooth taper, nothing else changed: the head-drag rows,
#: the smooth taper's slopes and the summary take these (not their coupling's checks)
SMOOTH_TAPER_CHECKS: tuple[Check, ...] = tuple(
    c for c in CHECKS if c.smooth_taper and c.against is None)


def paper_target(body: str, shape: str | None, medium: str, n_segments: int) -> Target | None:
    """The paper's DEM-coupled eta for a run of the table (section 4), None where it gives
    none (the sandfish in CP: only the RFT's, table 1)."""
    if body == "robot":
        return target("robot.eta_simulation" if n_segments < target("robot.plateau_segments")
                      .value else "robot.eta_plateau")
    if medium != "glass-3mm-lp":
        return None
    return target("sim.eta_tapered" if shape == "tapered" else "sim.eta_flat_head")


def run_point(point: Point | Check, work: Path, progress: bool = True) -> Path:
    """Run (or resume, or find finished) ``point`` (a point of the table or a check) in
    ``work / point.name``: its folder holds ``result.json`` and ``segments.npz`` as
    ``sandfish dem swim --out`` leaves them."""
    out = Path(work) / point.name
    result = out / "result.json"
    if result.is_file() and json.loads(result.read_text()).get("complete"):
        return out
    out.mkdir(parents=True, exist_ok=True)
    run = open_run(point, out, progress)
    run.run()
    run.write_results()
    return out


def open_run(point: Point | Check, out: Path, progress: bool = False):
    """The :class:`sandfish.dem.coupled.DemSwim` of ``point`` in folder ``out``: resumed from
    its checkpoint there, else from its bed there (or a new pour) at the insertion."""
    from sandfish.dem.coupled import CouplingNumerics, DemSwim, plan_bed
    from sandfish.dem.presets import get_preset

    if isinstance(point, Check):
        interval = None
        if point.exchange_steps is not None:
            preset = plan_bed(point.scenario(), point.mode).preset
            dem_dt = point.dem_dt or get_preset(preset).dt
            interval = point.exchange_steps * dem_dt
        numerics = CouplingNumerics(point.dem_dt, point.mujoco_dt, interval)
        return DemSwim(point.scenario(), point.mode, depth=point.depth, margin=point.bed_margin,
                       numerics=numerics, out=out, progress=progress,
                       grain_friction=point.grain_friction, smooth_taper=point.smooth_taper,
                       grain_rotation=point.grain_rotation)
    return DemSwim(point.scenario(), "user", out=out, progress=progress)


def measure_checks(checks_dir: Path | str = SWIM_CHECKS,
                   runs_dir: Path | str = SWIM_RUNS, root: Path | str = ".") -> list[dict]:
    """Each finished check in ``checks_dir`` beside its base run in ``runs_dir``, or the check
    it is ``against`` in ``checks_dir`` (folders named after them; a run whose ``result.json``
    says it is not complete is left out): both etas (DEM and the RFT twin at the check's
    depth), the relative change, and the beds. ``base`` of a row names the run compared with.
    A check of another medium with its ``rod_law`` (under ``root``) also has ``rod_law_eta``
    and ``base_rod_law_eta``: the twins with that law and with the run's medium's DEM rod
    law."""
    rows = []
    by_name = {c.name: c for c in CHECKS}
    for check in CHECKS:
        path = Path(checks_dir) / check.name / "result.json"
        base_path = (Path(runs_dir) / check.base if check.against is None
                     else Path(checks_dir) / check.against) / "result.json"
        table_run = Path(runs_dir) / check.base / "result.json"
        what = check.what
        if check.against is not None and not base_path.is_file():
            # the table's run instead: the run it is against, or (its coupling another) what
            # is left to compare with, said in the row
            if not _is_table_run(runs_dir, by_name[check.against]):
                what = (f"{what}; {check.against} not run: against the table's run, "
                        "at its coupling")
            base_path = table_run
        if not (path.is_file() and base_path.is_file()):
            continue
        run, base = json.loads(path.read_text()), json.loads(base_path.read_text())
        if not (run.get("complete", True) and base.get("complete", True)):
            continue
        against = None if base_path == table_run else by_name[check.against]
        base_bed = (0, 1.0, None, "user") if against is None else _bed_of(against)
        # another pour of the same plan: another count poured, or another packing measured
        # (a pour's packing is its own to the digit; the grains a body removes are its shape's)
        poured = [(r["grains"] + r.get("grains_removed", 0), r.get("bed_volume_fraction"))
                  for r in (run, base)]
        if poured[0] != poured[1] and _bed_of(check) == base_bed:
            # meant for the same bed, but run in another pour of it (such as a bed planned
            # before its box was rounded to the micrometre, sandfish.dem.coupled.BED_DECIMALS)
            what = (f"{what}; in another pour of the bed ({run['grains']:,} grains against "
                    f"{base['grains']:,}): the spread of beds is in the change")
        rows.append({"name": check.name,
                     "base": check.base if base_path == table_run else (
                         check.against or check.base),
                     "what": what,
                     **{key: run[key] for key in (
                         "eta", "rft_eta", "grains", "footprint_m", "fill_height_m", "depth",
                         "dem_dt", "mujoco_dt", "exchange_interval", "wall_time_s",
                         "momentum_residual", "packing_near_body")},
                     "bed_margin": run.get("bed_margin", 1.0),
                     "exchange_steps": round(run["exchange_interval"] / run["dem_dt"]),
                     "net_force_jitter": run.get("net_force_jitter"),
                     "base_eta": base["eta"], "base_rft_eta": base["rft_eta"],
                     "base_grains": base["grains"],
                     "eta_change": run["eta"] / base["eta"] - 1.0,
                     "rft_eta_change": run["rft_eta"] / base["rft_eta"] - 1.0,
                     **_rod_law_twins(check, run, root)})
    return rows


def _rod_law_twins(check: Check, run: dict, root) -> dict:
    """The RFT twins of a check of another medium (``check.rod_law``) and of its run's medium
    (the DEM rod law of :data:`_DEM_ROD_MEDIA`), at the check's depth; {} without both."""
    sc = check.point().scenario()
    base_law = _DEM_ROD_MEDIA.get(sc.medium_name)
    if check.rod_law is None or base_law is None:
        return {}
    laws = [Path(root) / check.rod_law, Path(root) / base_law]
    if not all(path.is_file() for path in laws):
        return {}
    sc = sc.replace(depth=run["depth"])
    eta, base_eta = (_swim_eta(sc, medium_from_dict(json.loads(path.read_text())))
                     for path in laws)
    return {"rod_law": check.rod_law.as_posix(), "rod_law_eta": eta,
            "base_rod_law_eta": base_eta, "rod_law_eta_change": eta / base_eta - 1.0}


def over_beds(checks: list[dict], runs: list[dict]) -> dict | None:
    """What the beds poured from other seeds say, from the rows of :func:`measure_checks` and
    the table's runs: the exchange halved (2 DEM steps, the rest of the coupling at its
    defaults, the body the table's), each against the run at the defaults in its own bed (same
    grains), as the mean
    change and its standard error over the beds; and the spread of eta at the defaults over
    those beds. None without two such halvings."""
    by_name = {c.name: c for c in CHECKS}
    halved = [row for row in checks if (
        (c := by_name[row["name"]]).exchange_steps == 2 and c.dem_dt is None
        and c.mujoco_dt is None and c.depth is None and c.bed_margin == 1.0
        # (the staircase's beds, table S1's grains)
        and c.grain_friction is None and c.grain_rotation and not c.smooth_taper
        and row["grains"] == row["base_grains"])]
    if len(halved) < 2:
        return None
    changes = np.array([row["eta_change"] for row in halved])
    base = {row["base"] for row in halved}
    table = [e for e in runs if e["name"] in base]
    reseeded = [row for row in checks if (c := by_name[row["name"]]).seed != 0
                and row["name"] in base]
    etas = [e["eta"] for e in table] + [row["eta"] for row in reseeded]
    return {"halved": [row["name"] for row in halved], "changes": changes.tolist(),
            "mean_change": float(changes.mean()),
            "sem_change": float(changes.std(ddof=1) / math.sqrt(len(changes))),
            "beds_eta": etas, "beds_eta_mean": float(np.mean(etas)),
            "beds_eta_sd": float(np.std(etas, ddof=1)) if len(etas) > 1 else None}


def smooth_taper_over_beds(checks: list[dict]) -> dict | None:
    """The smooth taper over beds, from the rows of :func:`measure_checks`: every smooth-taper
    check of one point at the coupling's defaults in a bed of its own (the table's, or another
    seed's), each against the staircase in the same bed (the table's run, or the seed's check):
    its etas, their mean and standard deviation, and the change from the staircase bed by bed.
    None without two such beds."""
    by_name = {c.name: c for c in CHECKS}
    rows = [row for row in checks if (
        (c := by_name[row["name"]]).smooth_taper and c.exchange_steps is None
        and c.dem_dt is None and c.mujoco_dt is None and c.depth is None and c.mode == "user"
        and c.bed_margin == 1.0 and c.grain_friction is None and c.grain_rotation
        # against a staircase run: the table's (not a check) or a check of the staircase
        and not (row["base"] in by_name and by_name[row["base"]].smooth_taper))]
    by_point: dict[str, list[dict]] = {}
    for row in rows:
        by_point.setdefault(by_name[row["name"]].base, []).append(row)
    point, rows = max(by_point.items(), key=lambda kv: len(kv[1]), default=(None, []))
    if len(rows) < 2:
        return None
    etas = np.array([row["eta"] for row in rows])
    changes = np.array([row["eta_change"] for row in rows])
    return {"point": point, "checks": [row["name"] for row in rows], "etas": etas.tolist(),
            "eta_mean": float(etas.mean()), "eta_sd": float(etas.std(ddof=1)),
            "staircase_etas": [row["base_eta"] for row in rows],
            "changes": changes.tolist(), "mean_change": float(changes.mean())}


def _bed_of(check: Check) -> tuple:
    """What a check's bed is poured from: its seed, bed margin, depth and mode (the table's
    runs: 0, 1, None, "user")."""
    return check.seed, check.bed_margin, check.depth, check.mode


def _ran_as(result: dict, check: Check) -> bool:
    """Whether the run of ``result`` (a table run) has the coupling of ``check``: its DEM steps
    per exchange and MuJoCo step (the coupling's defaults where the check gives none), the
    preset's DEM step, the model's depth, bed margin 1 and seed 0."""
    from sandfish.dem.coupled import COUPLING_MUJOCO_DT, EXCHANGE_DEM_STEPS

    steps = check.exchange_steps or EXCHANGE_DEM_STEPS
    mujoco_dt = check.mujoco_dt or COUPLING_MUJOCO_DT
    substeps = math.ceil(steps * result["dem_dt"] / mujoco_dt - 1e-9)
    return (check.dem_dt is None and check.depth is None and check.bed_margin == 1.0
            and check.seed == 0 and check.grain_friction is None and check.grain_rotation
            and check.mode == "user"
            and not check.smooth_taper
            and round(result["exchange_interval"] / result["dem_dt"]) == steps
            and math.isclose(result["mujoco_dt"], result["exchange_interval"] / substeps,
                             rel_tol=1e-9))


def _is_table_run(runs_dir, check: Check) -> bool:
    """Whether the table's run of the check's point (in ``runs_dir``) has the check's coupling
    (:func:`_ran_as`): that run is the check's."""
    path = Path(runs_dir) / check.base / "result.json"
    return path.is_file() and _ran_as(json.loads(path.read_text()), check)


def _point_of(result: dict) -> Point:
    for p in POINTS:
        if (p.body == result["body"] and p.medium == result["medium"]
                and p.frequency == result["frequency"] and p.a_over_lambda
                == result["a_over_lambda"] and p.scenario().n_segments == result["n_segments"]
                and (p.body == "robot" or p.shape == result["shape"])):
            return p
    raise ValueError(f"no point of the table matches the run {result['body']} "
                     f"{result.get('shape')} {result['medium']} {result['frequency']} Hz")


def _load_run(folder: Path) -> tuple[Point, dict, dict, dict]:
    """(point, result, segment records, pose records) of a run folder."""
    result = json.loads((folder / "result.json").read_text())
    with np.load(folder / "segments.npz", allow_pickle=False) as z:
        records = {k: z[k] for k in z.files if not k.startswith("pose_")}
        poses = {k[5:]: z[k] for k in z.files if k.startswith("pose_")}
    return _point_of(result), result, records, poses


def _swim_eta(scenario: Scenario, medium) -> float:
    from sandfish.swim import simulate

    return float(simulate(scenario.replace(medium=medium)).eta)


def _body_scale(scenario: Scenario, eta) -> float | None:
    """The side-law factor that swims ``scenario`` at the DEM's ``eta``, None where none in
    [0.02, 3] does (:func:`sandfish.dem.swim_law.fit_body_scale`)."""
    try:
        return fit_body_scale(scenario, float(eta))
    except ValueError:
        return None


def _face_factor(scenario: Scenario, eta) -> float | None:
    """The leading faces' factor (sides halved) that swims ``scenario`` at the DEM's ``eta``,
    None where none in [0, 3] does (:func:`sandfish.dem.swim_law.fit_face_factor`)."""
    try:
        return fit_face_factor(scenario, float(eta))
    except ValueError:
        return None


def measure(runs_dir: Path | str = SWIM_RUNS, root: Path | str = ".",
            checks_dir: Path | str = SWIM_CHECKS) -> dict:
    """The report of the finished runs in ``runs_dir`` and checks in ``checks_dir`` (module
    docstring)."""
    t0 = time.perf_counter()
    folders = sorted(p.parent for p in Path(runs_dir).glob("*/result.json"))
    runs = [_load_run(f) for f in folders]
    entries, laws = [], {}
    for folder, (point, result, records, poses) in zip(folders, runs, strict=True):
        sc = point.scenario().replace(depth=result["depth"])
        law = fit_swim_law(records, poses, sc)
        laws[point.name] = law
        # the correction, at RFT cost: `sandfish swim --medium-file <run>/swim-law-medium.json`
        save_medium(folder / SWIM_LAW_MEDIUM, law.medium,
                    fitted_to=f"the DEM swim {point.name} (sandfish.dem.swim_law.fit_swim_law)")
        dem_rod = _DEM_ROD_MEDIA.get(sc.medium_name)
        dem_rod_eta = over_dem_rod = in_table_s3 = None
        if dem_rod is not None and (Path(root) / dem_rod).is_file():
            med = medium_from_dict(json.loads((Path(root) / dem_rod).read_text()))
            dem_rod_eta = _swim_eta(sc, med)
            # what swimming through its own wake changes against the rod in the resting bed
            over_dem_rod = list(side_law_ratios(law.medium, med))
            # the run read in the paper's medium, as the RFT twins see ours against it
            in_table_s3 = carried(sc, result["eta"], med, sc.medium)
        scale = _body_scale(sc, result["eta"])
        if scale is not None:
            save_medium(folder / SIDES_FACTOR_MEDIUM, body_scaled(sc.medium, scale),
                        fitted_to=f"the DEM swim {point.name}: table S3's sides x {scale:.4f} "
                                  "(sandfish.dem.swim_law.fit_body_scale)")
        faces = _face_factor(sc, result["eta"])
        if faces is not None and faces > 0.0:
            save_medium(folder / FACE_FACTOR_MEDIUM, face_factor_medium(sc.medium, faces),
                        fitted_to=f"the DEM swim {point.name}: table S3's sides x 0.5, every "
                                  f"leading face's end-cap law x {faces:.4f}, for head drag 1 "
                                  "(sandfish.dem.swim_law.fit_face_factor)")
        entries.append({
            "name": point.name, "body": sc.body, "shape": sc.shape, "medium": sc.medium_name,
            "n_segments": sc.n_segments, "a_over_lambda": sc.a_over_lambda,
            "frequency": sc.frequency, "depth": sc.depth, "eta": result["eta"],
            "v_x": result["v_x"], "lambda": result["lambda"], "rft_eta": result["rft_eta"],
            "rft_dem_rod_eta": dem_rod_eta, "swim_law_over_dem_rod": over_dem_rod,
            "in_table_s3": in_table_s3,
            "rft_swim_law_eta": _swim_eta(sc, law.medium),
            "rft_body_half_eta": _swim_eta(sc, body_scaled(sc.medium)),
            "body_scale": scale, "face_factor": faces,
            "swim_law": law.as_dict(), "grains": result["grains"],
            "footprint_m": result["footprint_m"], "fill_height_m": result["fill_height_m"],
            "packing_near_body": result["packing_near_body"],
            "mujoco_dt": result["mujoco_dt"],
            "exchange_steps": round(result["exchange_interval"] / result["dem_dt"]),
            # (runs before the coupling recorded its ring have none)
            "net_force_jitter": result.get("net_force_jitter"),
            "bed_volume_fraction": result["bed_volume_fraction"],
            "wall_time_s": result["wall_time_s"], "steps": result["steps"],
            "momentum_residual": result["momentum_residual"],
            # what the gait asks beyond the servos (sandfish.scenario.gait_limits_exceeded),
            # the fraction of samples a servo sat at its torque limit, the A/lambda swum
            "limits_exceeded": list(sc.limits_exceeded),
            "servo_saturation": result.get("servo_saturation"),
            "a_over_lambda_fitted": result.get("a_over_lambda_fitted"),
            "per_segment": {key: law.as_dict()[key]
                            for key in ("magnitude_ratio", "angle_dem", "angle_rft")},
            "held_out": [],
        })
    scales = {e["name"]: e["body_scale"] for e in entries}
    face_factors = {e["name"]: e["face_factor"] for e in entries}
    for entry, (point, result, _, _) in zip(entries, runs, strict=True):
        sc = point.scenario().replace(depth=result["depth"])
        for other_point, _, _, _ in runs:
            if other_point.name == point.name:
                continue
            law = laws[other_point.name]
            same_medium = (law.medium.grains == sc.medium.grains
                           and law.medium.volume_fraction == sc.medium.volume_fraction)
            # the refitted law is a medium: it transfers within its medium only; the sides'
            # and the faces' factors are relative to the medium's table-S3 law: they also
            # transfer to the same body and head in another medium, or with another number of
            # segments (the robot's head is the same box face at every N)
            same_body = other_point.body == point.body and other_point.shape == point.shape
            if not (same_medium or same_body):
                continue
            held = {"fitted_on": other_point.name, "swim_law_eta": None,
                    "swim_law_error": None, "body_scale": scales[other_point.name],
                    "body_scale_eta": None, "body_scale_error": None,
                    "face_factor": face_factors[other_point.name], "face_factor_eta": None,
                    "face_factor_error": None}
            if same_medium:
                eta = _swim_eta(sc, law.medium)
                held["swim_law_eta"] = eta
                held["swim_law_error"] = eta / entry["eta"] - 1.0
            if scales[other_point.name] is not None:
                eta = _swim_eta(sc, body_scaled(sc.medium, scales[other_point.name]))
                held["body_scale_eta"] = eta
                held["body_scale_error"] = eta / entry["eta"] - 1.0
            if face_factors[other_point.name] is not None:
                corrected = face_corrected(sc, face_factors[other_point.name])
                eta = _swim_eta(corrected, corrected.medium)
                held["face_factor_eta"] = eta
                held["face_factor_error"] = eta / entry["eta"] - 1.0
            entry["held_out"].append(held)
    done = {e["name"] for e in entries}
    checks = measure_checks(checks_dir, runs_dir, root)
    checked = {row["name"] for row in checks}
    return {"runs": entries, "eta_slope": eta_slopes(entries),
            "rod_ratios": _rod_ratios(root),
            "head_drag": head_drags(runs, root, checks_dir, face_factors),
            "smooth_taper_slope": smooth_taper_slopes(checks_dir, root),
            "not_run": [p.name for p in POINTS if p.name not in done],
            "checks": checks, "over_beds": over_beds(checks, entries),
            "smooth_taper_over_beds": smooth_taper_over_beds(checks),
            # a check is not run unless its run is there, or the table's run is its run
            "checks_not_run": [c.name for c in CHECKS if c.name not in checked
                               and not _is_table_run(runs_dir, c)],
            "wall_time_s": time.perf_counter() - t0}


def _rod_ratios(root) -> dict:
    """Per medium of :data:`_DEM_ROD_MEDIA` with its file under ``root``: the rod laws' stress
    ratios (:func:`sandfish.dem.medium_transfer.rod_ratios`), table S3's and our DEM rod's."""
    from sandfish.media import get_medium

    return {name: {"table_s3": rod_ratios(get_medium(name)),
                   "dem_rod": rod_ratios(medium_from_dict(json.loads(
                       (Path(root) / path).read_text())))}
            for name, path in _DEM_ROD_MEDIA.items() if (Path(root) / path).is_file()}


def head_drags(runs: list[tuple], root: Path | str = ".", checks_dir: Path | str = SWIM_CHECKS,
               face_factors: dict | None = None) -> list[dict]:
    """The tapered head's drag over the flat head's (:mod:`sandfish.dem.head_drag`) for every
    medium and frequency with a run of both heads (``runs``: :func:`_load_run`'s tuples), over
    the measured cycle, and for every finished smooth-taper check in ``checks_dir`` against the
    flat head of its run's medium and frequency; beside it the rod laws' smooth taper (table
    S3's and, for 3 mm glass, the project's DEM rod law), the paper's 30 per cent, the RFT twins
    (table S3) of both heads, and the tapered one with the model's head drag (the paper's 0.3
    on every leading face) replaced by the DEM's ratio; and the faces' factors that swim both
    runs at their DEM etas (``face_factors``: those of the table's runs by name, already
    fitted; the others are fitted here) and their ratio, tapered over flat: the taper's faces'
    drag per unit area against the flat head's, read through the RFT."""
    fitted = dict(face_factors or {})

    def faces(name, sc, eta):
        if name not in fitted:
            fitted[name] = _face_factor(sc, eta)
        return fitted[name]

    by_key = {}
    for point, result, records, _ in runs:
        sc = point.scenario().replace(depth=result["depth"])
        if sc.body == "sandfish":
            by_key[(sc.medium_name, sc.frequency, sc.shape)] = (point.name, sc, records,
                                                                result)
    tapered = [value for key, value in sorted(by_key.items()) if key[2] == "tapered"]
    for check in CHECKS:
        folder = Path(checks_dir) / check.name
        if check in SMOOTH_TAPER_CHECKS and (folder / "result.json").is_file():
            _, result, records, _ = _load_run(folder)
            if result.get("complete", True):
                sc = check.scenario().replace(depth=result["depth"])
                tapered.append((check.name, sc, records, result))
    rows = []
    for name, sc, records, result in tapered:
        flat = by_key.get((sc.medium_name, sc.frequency, "uniform"))
        if flat is None:
            continue
        flat_name, flat_sc, flat_records, flat_result = flat
        measured = head_drag_ratio(records, flat_records, sc, flat_sc,
                                   START_UP_CYCLES / sc.frequency)
        dem_rod = _DEM_ROD_MEDIA.get(sc.medium_name)
        rod_med = (medium_from_dict(json.loads((Path(root) / dem_rod).read_text()))
                   if dem_rod is not None and (Path(root) / dem_rod).is_file() else None)
        rod_wedge = None if rod_med is None else wedge_drag_ratio(rod_med)
        # (a head drag is a factor in [0, 10]: sandfish.scenario.FIELDS)
        at_ratio = 0.0 <= measured["ratio"] <= 10.0
        factor, flat_factor = (faces(name, sc, result["eta"]),
                               faces(flat_name, flat_sc, flat_result["eta"]))
        smooth = bool(result.get("smooth_taper", False))
        # the flat head's faces' factor carried over to this taper, held out: as it is on the
        # staircase (each shoulder a face across the axis), times the DEM rod law's smooth
        # taper on the smooth one (the laws of inclined faces, as sandfish.dem.head_drag)
        from_flat = eta_carried = None
        if flat_factor is not None and (rod_wedge is not None or not smooth):
            from_flat = flat_factor * (rod_wedge["ratio"] if smooth else 1.0)
            corrected = face_corrected(sc, from_flat)
            eta_carried = _swim_eta(corrected, corrected.medium)
        rows.append({"medium": sc.medium_name, "frequency": sc.frequency, "tapered": name,
                     "face_factor": factor, "uniform_face_factor": flat_factor,
                     "face_factor_ratio": (factor / flat_factor if factor is not None
                                           and flat_factor else None),
                     "face_factor_from_flat_head": from_flat, "eta_from_flat_head": eta_carried,
                     "smooth_taper": smooth,
                     "uniform": flat_name, **measured, "eta": result["eta"],
                     "uniform_eta": flat_result["eta"],
                     "wedge_table_s3": wedge_drag_ratio(sc.medium),
                     "wedge_dem_rod": rod_wedge,
                     "paper": target("rft.head_drag_reduced").value,
                     "rft_tapered_eta": result["rft_eta"],
                     "rft_uniform_eta": flat_result["rft_eta"],
                     "rft_eta_at_ratio": _swim_eta(sc.replace(head_drag=measured["ratio"]),
                                                   sc.medium) if at_ratio else None,
                     # the tapered run read in table S3's medium with the twins' head drag at
                     # the DEM's ratio, the head as the DEM measured it (not the paper's 0.3)
                     "in_table_s3_at_ratio": carried(sc, result["eta"], rod_med, sc.medium,
                                                     head_drag=measured["ratio"])["eta"]
                     if at_ratio and rod_med is not None else None})
    return rows


def smooth_taper_slopes(checks_dir: Path | str = SWIM_CHECKS,
                        root: Path | str = ".") -> list[dict]:
    """:func:`eta_slopes` of the finished smooth-taper checks in ``checks_dir`` (per medium,
    over their frequencies), as the table's runs have theirs, each read in table S3's medium
    too where the medium's DEM rod law is under ``root``."""
    rows = []
    for check in CHECKS:
        path = Path(checks_dir) / check.name / "result.json"
        if check in SMOOTH_TAPER_CHECKS and path.is_file():
            result = json.loads(path.read_text())
            if result.get("complete", True):
                sc = check.scenario().replace(depth=result["depth"])
                dem_rod = Path(root) / _DEM_ROD_MEDIA.get(sc.medium_name, "-")
                rows.append({"name": check.name, **{key: result[key] for key in (
                    "body", "shape", "medium", "n_segments", "a_over_lambda", "frequency",
                    "v_x", "lambda", "rft_eta")},
                    "limits_exceeded": result.get("limits_exceeded", []),
                    "in_table_s3": carried(sc, result["eta"], medium_from_dict(json.loads(
                        dem_rod.read_text())), sc.medium) if dem_rod.is_file() else None})
    return eta_slopes(rows)


def across_heads(entries: list[dict]) -> list[dict]:
    """The held-out corrections of :func:`measure` between the sandfish's two heads (tapered
    and uniform) in one medium: per correction (``body_scale``, ``face_factor``), the errors
    against the DEM eta of every such pair, as ``{"correction", "pairs", "errors"}``."""
    shape = {e["name"]: (e["body"], e["shape"], e["medium"]) for e in entries}
    rows = []
    for key in ("body_scale", "face_factor"):
        pairs, errors = [], []
        for e in entries:
            for h in e["held_out"]:
                body, other_shape, medium = shape[h["fitted_on"]]
                if (body == e["body"] == "sandfish" and medium == e["medium"]
                        and other_shape != e["shape"] and h.get(f"{key}_error") is not None):
                    pairs.append([e["name"], h["fitted_on"]])
                    errors.append(h[f"{key}_error"])
        if pairs:
            rows.append({"correction": key, "pairs": pairs, "errors": errors})
    return rows


def _across_heads(entries: list[dict]) -> list[str]:
    names = {"body_scale": "the sides' factor", "face_factor": "the faces' factor"}
    rows = across_heads(entries)
    if not rows:
        return []
    return ["", "Across the heads (fitted on the tapered sandfish, applied to the uniform one "
            "in the same medium, and the other way): " + "; ".join(
                f"{names[row['correction']]} {100 * min(row['errors']):+.1f} to "
                f"{100 * max(row['errors']):+.1f} % over {len(row['errors'])} pairs"
                for row in rows) + "."]


def _carried(row: dict) -> str:
    eta = row.get("eta_from_flat_head")
    if eta is None:
        return "-"
    return f"{eta:.3f} ({100 * (eta / row['eta'] - 1.0):+.1f} %)"


def _head_drags(rows: list[dict]) -> list[str]:
    if not rows:
        return []
    out = ["", "### The head's drag, tapered against flat", "",
           "The DEM's mean force along the swimming direction over the measured cycle on the "
           "first fifth of the body (every segment of the head's taper, which ends at 1/6), the "
           "tapered body's against the uniform one's in the same medium and gait "
           "(`sandfish.dem.head_drag`; both regions have the same sides). The tapered body is "
           "the segments' boxes, a staircase of shoulders, or (`smooth`) wedges of the taper's "
           "own widths in the DEM (`sandfish dem swim --smooth-taper`). Beside it what a rod law "
           "gives a smooth taper moving straight ahead (its inclined faces as rod sides at the "
           "taper's half angle of 21.8 deg; in brackets the normal stresses only), the paper's "
           "30 per cent (section 4.1), both DEM etas, the faces' factors that swim them (the "
           "sides halved: `face_corrected`; their ratio is the taper's faces' drag per unit "
           "area against the flat head's, read through the RFT), the eta the flat head's "
           "factor predicts for the tapered body, held out (times 1 on the staircase, whose "
           "shoulders are faces across the axis; times the DEM rod law's smooth taper on the "
           "smooth one), and the RFT twins (table S3): "
           "the tapered one with its head drag at the paper's 0.3 and at the DEM's ratio, and "
           "the uniform one.", "",
           "| tapered run | medium | f (Hz) | DEM force, tapered / flat (mN) | DEM ratio "
           "| smooth taper, DEM rod law | smooth taper, table S3 | paper "
           "| DEM eta, tapered / uniform | faces factors, tapered / flat (ratio) "
           "| eta from the flat head's factor (error) "
           "| RFT tapered, head drag 0.3 / DEM ratio | RFT uniform |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        rod = r["wedge_dem_rod"]
        rod = "-" if rod is None else f"{rod['ratio']:.2f} ({rod['frictionless']:.2f})"
        s3 = r["wedge_table_s3"]
        name = r["tapered"] + (" (smooth)" if r["smooth_taper"] else "")
        out.append(f"| {name} | {r['medium']} | {r['frequency']:g} | "
                   f"{1e3 * r['tapered_n']:.0f} / {1e3 * r['uniform_n']:.0f} | "
                   f"{r['ratio']:.2f} | {rod} | {s3['ratio']:.2f} ({s3['frictionless']:.2f}) | "
                   f"{r['paper']:g} | {r['eta']:.3f} / {r['uniform_eta']:.3f} | "
                   f"{_f(r['face_factor'])} / {_f(r['uniform_face_factor'])} "
                   f"({_f(r['face_factor_ratio'], 2)}) | {_carried(r)} | "
                   f"{r['rft_tapered_eta']:.3f} / {_f(r['rft_eta_at_ratio'])} | "
                   f"{r['rft_uniform_eta']:.3f} |")
    return out


def _in_table_s3(report: dict) -> list[str]:
    runs = [e for e in report["runs"] if e.get("in_table_s3")]
    if not runs:
        return []
    out = ["", "### Our swimmers read in table S3's medium", "",
           "Our DEM's rod drags are not table S3's (`docs/dem/user-*-medium.json` against the "
           "paper's fits): their stress ratios on the same rod (per unit area; "
           "`sandfish.dem.medium_transfer.rod_ratios`):", "",
           "| medium | cap (psi 0) / sides normal (psi 90), table S3 / DEM rod "
           "| sides axial (psi 0) / normal (psi 90) | sides axial / normal at psi 45 |",
           "|---|---|---|---|"]
    for name, r in report.get("rod_ratios", {}).items():
        s3, rod = r["table_s3"], r["dem_rod"]
        out.append(f"| {name} | " + " | ".join(
            f"{s3[k]:.3f} / {rod[k]:.3f}" for k in (
                "cap_over_side_normal", "side_axial_over_normal", "side_axial_over_normal_45"))
            + " |")
    out += ["", "Each run's eta carried into table S3's medium by its RFT twins "
            "(`sandfish.dem.medium_transfer.carried`: the DEM eta times the twin's eta with "
            "table S3's law over the twin's with our DEM rod law, the model's head drag; and "
            "with only the sides' or only the end cap's law of table S3): what our swimmer "
            "would swim in the paper's medium if it departed from its twin there as it does "
            "here. A reading, not a prediction: the checks of another medium below say how "
            "well the twins follow our DEM swimmer when its medium changes.", "",
            "| run | DEM eta | twin, DEM rod law / table S3 | in table S3's medium "
            "| sides only | cap only | paper |", "|---|---|---|---|---|---|---|"]
    for e in runs:
        c = e["in_table_s3"]
        paper_eta = paper_target(e["body"], e["shape"], e["medium"], e["n_segments"])
        out.append(f"| {e['name']} | {e['eta']:.3f} | {c['twin_source']:.3f} / "
                   f"{c['twin_to']:.3f} | {c['eta']:.3f} | {c['sides_only']:.3f} | "
                   f"{c['cap_only']:.3f} | {'-' if paper_eta is None else paper_eta.quote()} |")
    slopes = [s for s in report["eta_slope"] if s.get("in_table_s3_eta_slope") is not None]
    if slopes:
        out += ["", "Slopes of the carried runs: " + "; ".join(
            f"{_slope_body(s)}, {s['medium']}: {s['in_table_s3_eta_slope']:.3f} (ours "
            f"{s['eta_slope']:.3f})" for s in slopes) + "."]
    heads = [h for h in report.get("head_drag", []) if h.get("in_table_s3_at_ratio")]
    if heads:
        out += ["", "The tapered runs carried with the twins' head drag at the DEM's ratio "
                "(the head as our DEM measured it, not the paper's 0.3): " + "; ".join(
                    f"{h['tapered']}{' (smooth)' if h['smooth_taper'] else ''} "
                    f"{h['in_table_s3_at_ratio']:.3f} at {h['ratio']:.2f}" for h in heads)
                + "."]
    return out


def _slope_body(s: dict) -> str:
    return (f"sandfish, {s['shape']}" if s["body"] == "sandfish"
            else f"{s['body']}, N = {s['n_segments']}")


def eta_slopes(entries: list[dict]) -> list[dict]:
    """Eta as the paper measured it (section 2 for the sandfish, figure 5a for the robot): the
    slope of v_x / lambda (1/s) against f (Hz), least squares over the runs of one body, head,
    medium, N and A/lambda at two or more frequencies; beside it the same slope of the RFT
    twins (their v_x / lambda is ``rft_eta`` f). A run whose gait asks more than its servos
    give (``limits_exceeded``) swims another gait and is left out of its group's slope (named
    in ``left_out``)."""
    groups: dict[tuple, list[dict]] = {}
    left_out: dict[tuple, list[str]] = {}
    for e in entries:
        key = (e["body"], e["shape"], e["medium"], e["n_segments"], e["a_over_lambda"])
        if e.get("limits_exceeded"):
            left_out.setdefault(key, []).append(e["name"])
            continue
        groups.setdefault(key, []).append(e)
    slopes = []
    for key, rows in groups.items():
        body, shape, medium, n_segments, a_over_lambda = key
        if len({e["frequency"] for e in rows}) < 2:
            continue
        rows = sorted(rows, key=lambda e: e["frequency"])
        f = np.array([e["frequency"] for e in rows])
        v_over_lam = np.array([e["v_x"] / e["lambda"] for e in rows])
        rft_v_over_lam = np.array([e["rft_eta"] * e["frequency"] for e in rows])
        # the runs read in table S3's medium (:mod:`sandfish.dem.medium_transfer`), where all
        # of them have been: their v_x / lambda is the carried eta times f
        carried_etas = [(e.get("in_table_s3") or {}).get("eta") for e in rows]
        in_s3 = (None if None in carried_etas else
                 float(np.polyfit(f, np.array(carried_etas) * f, 1)[0]))
        slopes.append({"body": body, "shape": shape, "medium": medium,
                       "n_segments": n_segments, "a_over_lambda": a_over_lambda,
                       "runs": [e["name"] for e in rows], "frequencies": f.tolist(),
                       "eta_slope": float(np.polyfit(f, v_over_lam, 1)[0]),
                       "rft_eta_slope": float(np.polyfit(f, rft_v_over_lam, 1)[0]),
                       "in_table_s3_eta_slope": in_s3,
                       "left_out": left_out.get(key, [])})
    return slopes


def load_report(path) -> dict | None:
    """The report at ``path``, or None where there is none."""
    p = Path(path)
    return json.loads(p.read_text()) if p.is_file() else None


def _f(x, d=3) -> str:
    return "-" if x is None else f"{round(x, d) + 0.0:.{d}f}"


def _pct(x) -> str:
    return "n/a" if x is None else f"{100 * x:.0f} %"


def markdown(report: dict | None) -> list[str]:
    """REPRODUCTION.md's DEM-swimming section (Markdown lines; empty without a report)."""
    if not report or not report["runs"]:
        return []
    out = ["## DEM swimming: the paper's numerical model", "",
           "The MuJoCo body swims inside the project's DEM bed (`sandfish dem swim`, "
           "`sandfish.dem.coupled`; `make reproduce-dem-swim` runs the points and writes "
           f"`{SWIM_REPORT.as_posix()}`). Half a start-up and one measured cycle, `user` beds "
           "long enough for them, the "
           "body at the model's burial depth. The RFT columns swim the same scenario at the "
           "same depth through `simulate`: with table S3's law; with its sides' force halved, "
           "the head's kept (the paper's own correction, section 5 and figure 6a); with the "
           "law of the project's DEM rod drags; and with the law refitted to the "
           "run's own segment forces (`sandfish.dem.swim_law`), its own and another run's.",
           "",
           "Each run's coupling: its MuJoCo step, its DEM steps per exchange, and the "
           "ring of the exchange (`net_force_jitter`: rms of half the change of the body's "
           "net horizontal force from one exchange to the next; '-' for runs made before it "
           "was recorded).", "",
           "| run | grains | MuJoCo step (s) | DEM steps per exchange | ring (N) | wall (s) "
           "| DEM eta | paper | RFT, table S3 | RFT, sides x 0.5 | RFT, DEM rod law "
           "| RFT, own swim law | sides factor fitted to DEM eta "
           "| faces factor fitted to DEM eta (sides x 0.5) |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for e in report["runs"]:
        paper_eta = paper_target(e["body"], e["shape"], e["medium"], e["n_segments"])
        paper = "-" if paper_eta is None else paper_eta.quote()
        out.append(f"| {e['name']} | {e['grains']:,} | {e['mujoco_dt']:.2g} | "
                   f"{e['exchange_steps']} | {_f(e['net_force_jitter'], 2)} | "
                   f"{e['wall_time_s']:.0f} | "
                   f"{_f(e['eta'])} | {paper} | {_f(e['rft_eta'])} | "
                   f"{_f(e['rft_body_half_eta'])} | {_f(e['rft_dem_rod_eta'])} | "
                   f"{_f(e['rft_swim_law_eta'])} | {_f(e['body_scale'])} | "
                   f"{_f(e.get('face_factor'))} |")
    held = [(e, h) for e in report["runs"] for h in e["held_out"]]
    if held:
        out += ["", "Held out: each correction fitted on one run, applied to another (RFT eta, "
                "its error against that run's DEM eta): the refitted law to the runs in its "
                "medium; the sides' factor (relative to the medium's table S3 law) and the "
                "faces' factor (the sides halved, every leading face's end-cap law times it, "
                "the tapered head's shoulders as the flat head's face: "
                "`sandfish.dem.swim_law.face_corrected`) to those and to the same body in "
                "another medium.", "",
                "| run | fitted on | own swim law of that run | sides factor of that run "
                "| faces factor of that run |",
                "|---|---|---|---|---|"]
        for e, h in held:
            by_scale = ("-" if h["body_scale_eta"] is None else
                        f"{h['body_scale_eta']:.3f} ({100 * h['body_scale_error']:+.0f} %, "
                        f"factor {h['body_scale']:.3f})")
            by_law = ("- (another medium)" if h["swim_law_eta"] is None else
                      f"{h['swim_law_eta']:.3f} ({100 * h['swim_law_error']:+.0f} %)")
            by_faces = ("-" if h.get("face_factor_eta") is None else
                        f"{h['face_factor_eta']:.3f} ({100 * h['face_factor_error']:+.0f} %, "
                        f"factor {h['face_factor']:.3f})")
            out.append(f"| {e['name']} | {h['fitted_on']} | {by_law} | {by_scale} | "
                       f"{by_faces} |")
        out += _across_heads(report["runs"])
    out.append("")
    for s in report["eta_slope"]:
        body = _slope_body(s)
        paper_eta = paper_target(s["body"], s["shape"], s["medium"], s["n_segments"])
        paper = "" if paper_eta is None else f"; paper {paper_eta.quote()}"
        left = s.get("left_out", [])
        left = (f"; left out, its gait beyond the servos: {', '.join(left)}" if left else "")
        out.append(f"Slope of v_x / lambda against f ({body}, {s['medium']}, "
                   f"{', '.join(f'{f:g}' for f in s['frequencies'])} Hz): eta = "
                   f"{s['eta_slope']:.3f} (the RFT twins' slope {s['rft_eta_slope']:.3f}"
                   f"{paper}{left}).")
    out += _head_drags(report.get("head_drag", []))
    out += _in_table_s3(report)
    for sl in report.get("smooth_taper_slope", []):
        out.append("")
        out.append(f"Slope of v_x / lambda against f (the smooth-taper checks, {sl['medium']}, "
                   f"{', '.join(f'{f:g}' for f in sl['frequencies'])} Hz): eta = "
                   f"{sl['eta_slope']:.3f} (the RFT twins' {sl['rft_eta_slope']:.3f}"
                   + ("" if sl.get("in_table_s3_eta_slope") is None else
                      f"; read in table S3's medium {sl['in_table_s3_eta_slope']:.3f}")
                   + f"; the paper's tapered sandfish in LP {target('sim.eta_tapered').quote()}).")
    beyond = [e for e in report["runs"] if e.get("limits_exceeded")]
    if beyond:
        out += ["", "Gaits beyond the servos (`sandfish.scenario.gait_limits_exceeded`; the RFT "
                "twin has the same servos): "
                + "; ".join(f"{e['name']}: {', '.join(e['limits_exceeded'])}, a servo at its "
                            f"torque limit in {_pct(e.get('servo_saturation'))} of the samples, "
                            f"A/lambda swum {_f(e.get('a_over_lambda_fitted'))} for "
                            f"{e['a_over_lambda']:g} asked" for e in beyond) + "."]
    out += ["", "### The force the swimming body meets, per segment: DEM against RFT in the "
            "same state", "", "The RFT is table S3's law (`GranularForce`) at each record's "
            "state, rebuilt from the run's poses; quarters of the body from the head.", "",
            "| run | DEM over RFT force (mean magnitudes) by quarter | angle from -v, DEM (rad) "
            "| angle from -v, RFT | swim law: F_perp, F_par over table S3's "
            "| over the DEM rod law's (the rod in the resting bed) | cap factor |",
            "|---|---|---|---|---|---|---|"]

    def quarters(values):
        arr = np.array([np.nan if x is None else x for x in values])
        return ", ".join(f"{np.nanmean(q):.2f}" for q in np.array_split(arr, 4))

    for e in report["runs"]:
        seg, law = e["per_segment"], e["swim_law"]
        rod = e.get("swim_law_over_dem_rod")
        rod = "-" if rod is None else f"{rod[0]:.2f}, {rod[1]:.2f}"
        out.append(f"| {e['name']} | {quarters(seg['magnitude_ratio'])} | "
                   f"{quarters(seg['angle_dem'])} | {quarters(seg['angle_rft'])} | "
                   f"{law['perp_ratio']:.2f}, {law['par_ratio']:.2f} | {rod} | "
                   f"{law['cap_factor']:.2f} |")
    checks = report.get("checks", [])
    if checks:
        out += ["", "### Checks: the coupling's steps, the bed's walls, the depth, the spread "
                "of beds", "",
                "Each check is a table run with one thing changed, its eta against that run's "
                "or another check's (the RFT twin at the check's depth beside it); the spread "
                "of beds (another pour, a DEM step changed by 1e-6) is the floor under which a "
                "change is not resolved.", "",
                "| check | of run | changed | grains | ring (N) | DEM eta | run's DEM eta "
                "| change | RFT eta (change) |", "|---|---|---|---|---|---|---|---|---|"]
        for c in checks:
            out.append(f"| {c['name']} | {c['base']} | {c['what']} | {c['grains']:,} | "
                       f"{_f(c['net_force_jitter'], 2)} | {_f(c['eta'])} | {_f(c['base_eta'])} | "
                       f"{100 * c['eta_change']:+.1f} % | {_f(c['rft_eta'])} "
                       f"({100 * c['rft_eta_change']:+.1f} %) |")
    media = [c for c in checks if "rod_law_eta" in c]
    if media:
        out += [""] + [
            f"{c['name']} changes the medium, which its RFT twin (table S3) does not see; with "
            f"the DEM rod law of the changed medium (`{c['rod_law']}`) the twin swims at "
            f"{c['rod_law_eta']:.3f} against {c['base_rod_law_eta']:.3f} with the run's "
            f"medium's ({100 * c['rod_law_eta_change']:+.1f} %; the DEM swimmer: "
            f"{100 * c['eta_change']:+.1f} %)." for c in media]
    beds = report.get("over_beds")
    if beds:
        sd = beds["beds_eta_sd"]
        out += ["", f"Over beds: the exchange halved in {len(beds['changes'])} beds, each "
                "against the run at the defaults in its own bed ("
                + ", ".join(beds["halved"]) + "): "
                + ", ".join(f"{100 * c:+.1f}" for c in beds["changes"])
                + f" %, mean {100 * beds['mean_change']:+.1f} +- "
                f"{100 * beds['sem_change']:.1f} % (standard error). Eta at the defaults in "
                f"those beds: {', '.join(f'{e:.3f}' for e in beds['beds_eta'])} (mean "
                f"{beds['beds_eta_mean']:.3f}"
                + ("" if sd is None else f", standard deviation {sd:.3f}, "
                   f"{100 * sd / beds['beds_eta_mean']:.1f} %") + ")."]
    smooth = report.get("smooth_taper_over_beds")
    if smooth:
        out += ["", f"The smooth taper over beds ({smooth['point']} at the defaults, each "
                "against the staircase in its own bed: " + ", ".join(smooth["checks"]) + "): "
                f"eta {', '.join(f'{e:.3f}' for e in smooth['etas'])} (mean "
                f"{smooth['eta_mean']:.3f}, standard deviation {smooth['eta_sd']:.3f}); the "
                f"staircase's {', '.join(f'{e:.3f}' for e in smooth['staircase_etas'])}; "
                f"change {', '.join(f'{100 * c:+.1f}' for c in smooth['changes'])} % (mean "
                f"{100 * smooth['mean_change']:+.1f} %)."]
    not_run = [*report["not_run"], *report.get("checks_not_run", [])]
    if not_run:
        out += ["", f"Not run yet: {', '.join(not_run)}."]
    return out + [""]


def summary_runs(runs_dir: Path | str = SWIM_RUNS,
                 checks_dir: Path | str = SWIM_CHECKS) -> list[Path]:
    """The run folders of ``docs/dem/swim-summary.json``: the table's (``runs_dir``) and the
    checks that ran a point in another mode than the table's ``user`` (the paper's container)
    or with the smooth taper (in ``checks_dir``)."""
    table = sorted(p.parent for p in Path(runs_dir).glob("*/result.json"))
    other_modes = [Path(checks_dir) / c.name for c in CHECKS
                   if (c.mode != "user" or c in SMOOTH_TAPER_CHECKS)
                   and (Path(checks_dir) / c.name / "result.json").is_file()]
    return table + other_modes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sandfish.experiments.dem_swim_report",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--work", default="out/dem-swim", help="run folders (resumable)")
    parser.add_argument("--points", nargs="*", default=None,
                        help=f"names of the points and checks to run (default all: "
                             f"{', '.join(p.name for p in (*POINTS, *CHECKS))})")
    parser.add_argument("--report-only", action="store_true",
                        help="run nothing: report the runs in docs/dem/swim-runs")
    args = parser.parse_args(argv)
    names = {p.name for p in (*POINTS, *CHECKS)}
    chosen = names if args.points is None else set(args.points)
    unknown = chosen - names
    if unknown:
        print(f"dem_swim_report: error: unknown points {', '.join(sorted(unknown))} (allowed: "
              f"{', '.join(sorted(names))})", file=sys.stderr)
        return 2
    if not args.report_only:
        for point, runs_dir in [*((p, SWIM_RUNS) for p in POINTS),
                                *((c, SWIM_CHECKS) for c in CHECKS)]:
            if point.name in chosen:
                folder = run_point(point, Path(args.work))
                dest = runs_dir / point.name
                dest.mkdir(parents=True, exist_ok=True)
                for name in ("result.json", "segments.npz"):
                    with atomic_path(dest / name) as tmp:
                        shutil.copyfile(folder / name, tmp)
    write_json_atomic(SWIM_SUMMARY, collect(summary_runs()))
    report = measure(SWIM_RUNS)
    write_json_atomic(SWIM_REPORT, report)
    print(f"{len(report['runs'])} runs -> {SWIM_SUMMARY}, {SWIM_REPORT}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
