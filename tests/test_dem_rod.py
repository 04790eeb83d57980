"""Rod drag in a tiny settled bed: overlap, speed independence, depth, psi, fit, LIGGGHTS.

One loosely packed 3 mm glass bed (~8,000 grains, 8.4 x 6.4 x 4.5 cm) is poured once for the
module; every drag runs on a copy of it (2 cm of travel, steady-state mean over the last cm).
Slow (minutes on 2 cores; the speed check on a user-size bed alone ~4 min): make test-all.
"""

import dataclasses
import json
import math

import numpy as np
import pytest
from conftest import needs_liggghts

from sandfish.cli import main as cli_main
from sandfish.dem.rod_drag import (
    MODES,
    bed_key,
    drag_once,
    drag_setup,
    prepare_bed,
    read_csv,
    save_bed,
    write_csv,
)

pytestmark = pytest.mark.slow

CFG = MODES["tiny"]


@pytest.fixture(scope="module")
def bed():
    return prepare_bed(CFG)


@pytest.fixture(scope="module")
def drags(bed):
    """psi (deg) -> result at the tiny mode's depth and speed."""
    return {psi: drag_once(bed, CFG, psi) for psi in (0.0, 45.0, 90.0)}


def test_settled_bed_overlap_and_packing(bed):
    # Table S1 note: hardness chosen so that overlap < 0.4 % of the radius. In our 4.5 cm bed
    # 99 % of the grains are below it; the few above are on the floor under the full column,
    # where force chains concentrate the weight (overlap grows as load^(2/3)): we allow them
    # 0.6 % (measured 0.29 % / 0.41 %). (The paper's 17 cm bed would press the bottom grains
    # ~2.4x harder.)
    ratio = bed.system.overlaps() / bed.system.rad
    assert np.percentile(ratio, 99) < 0.004, np.percentile(ratio, 99)
    assert ratio.max() < 0.006, ratio.max()
    # Section 2: loosely packed 0.60. Our protocol lands at 0.611: poured with friction 1.0 the
    # bed is at 0.607, and restoring table S1's mu_pp = 0.10 lets it slump (3 or 10 instead of
    # 1.0 gave 0.612 / 0.609). 0.015 bounds that known deviation (README, closing note).
    assert abs(bed.volume_fraction - 0.60) < 0.015, bed.volume_fraction


def test_closely_packed_bed_is_denser():
    # Section 2: closely packed 0.62 (measured 0.617; 0.01 is the seed-to-seed spread of this
    # small bed's bulk estimate), and denser than the LP bed of the same seed (0.611): the
    # tangential spring holds each packing once it has settled.
    cp = prepare_bed(dataclasses.replace(CFG, packing="cp"))
    assert abs(cp.volume_fraction - 0.62) < 0.01, cp.volume_fraction
    assert cp.volume_fraction > prepare_bed(CFG).volume_fraction + 0.003


def test_force_speed_independent():
    # Paper section 5.1: granular drag is speed independent below ~40 cm/s. Measured, psi = 90,
    # LP: in the user-mode bed (23,228 grains, 4 cm deep, 2 cm from the walls) 1.537 / 1.634 /
    # 1.840 N at 5 / 10 / 20 cm/s: +6.3 %, then +12.6 % (rate-strengthening beyond 10 cm/s,
    # reported in REPRODUCTION.md). We allow 10 % between 5 and 10 cm/s: the measured 6.3 %
    # with margin, and twice the paper's < 5 % mean deviation of simulated from measured drag
    # (section 3, figure S1b), by which each of the two forces could be off. The tiny beds
    # of the other tests rise 12-16 % from 5 to 10 cm/s (3 seeds): too small and shallow for
    # this check, so it pays for the user bed (~4 min on 2 cores).
    cfg = MODES["user"]
    user_bed = prepare_bed(cfg)
    slow = drag_once(user_bed, cfg, 90.0, speed=0.05)
    fast = drag_once(user_bed, cfg, 90.0, speed=0.1)
    assert abs(slow.side_perp_N - fast.side_perp_N) / fast.side_perp_N < 0.10, (slow, fast)


def test_force_grows_linearly_with_depth(bed, drags):
    depths = [0.018, CFG.depth, 0.032]
    forces = [drag_once(bed, CFG, 90.0, depth=depths[0]).side_perp_N, drags[90.0].side_perp_N,
              drag_once(bed, CFG, 90.0, depth=depths[2]).side_perp_N]
    assert forces[0] < forces[1] < forces[2], forces
    slope, intercept = np.polyfit(depths, forces, 1)
    pred = np.polyval([slope, intercept], depths)
    r2 = 1 - np.sum((forces - pred) ** 2) / np.sum((forces - np.mean(forces)) ** 2)
    # ~linear: a straight line explains 95 % of the variation, and force per depth varies by
    # less than 35 % over a factor 1.8 in depth (a quadratic law would vary by 80 %).
    assert r2 > 0.95, (depths, forces)
    per_depth = np.array(forces) / np.array(depths)
    assert per_depth.max() / per_depth.min() < 1.35, per_depth


def test_perpendicular_force_rises_to_maximum_at_90(drags):
    f = [drags[p].side_perp_N for p in (0.0, 45.0, 90.0)]
    assert f[0] < f[1] < f[2], f
    # at psi = 0 the sides see no perpendicular force by symmetry; the end cap takes the load
    assert abs(f[0]) < 0.1 * f[2]
    assert drags[0.0].cap_perp_N > drags[90.0].cap_perp_N
    # parallel (axial) side force is largest for motion along the axis (eq. 20 F_par)
    assert drags[0.0].side_par_N > drags[90.0].side_par_N


def test_cli_rod_drag_resume_fit_and_rft(tmp_path, bed, drags, capsys):
    out = tmp_path / "tiny.csv"
    save_bed(bed, tmp_path / "tiny.csv.bed.npz", bed_key(CFG))
    args = ["dem", "rod-drag", "--mode", "tiny", "--angles", "0", "30", "45", "90", "--quiet",
            "--out", str(out)]
    # a table computed with another speed is never mixed into this one
    write_csv(out, list(drags.values()), {**drag_setup(CFG), "speed_m_s": "0.05"})
    assert cli_main(args) == 2
    assert "was written with speed_m_s = '0.05'" in capsys.readouterr().err
    write_csv(out, list(drags.values()), drag_setup(CFG))
    assert cli_main(args) == 0
    rows, meta = read_csv(out)
    assert [r.psi_deg for r in rows] == [0.0, 30.0, 45.0, 90.0]
    # resumed, not recomputed (the CSV keeps 6 significant digits)
    assert rows[-1].side_perp_N == pytest.approx(drags[90.0].side_perp_N, rel=1e-5)
    medium_path = tmp_path / "medium.json"
    assert cli_main(["dem", "fit", str(out), "--out", str(medium_path)]) == 0
    from sandfish.dem.fit import load_medium

    medium = load_medium(medium_path)
    assert medium.reference_depth == pytest.approx(CFG.depth)
    fp, _ = medium.side_forces(math.pi / 2)
    assert fp == pytest.approx(drags[90.0].side_perp_N, rel=0.15)
    from sandfish import rft

    eta = rft.wave_efficiency(0.22, medium, head_drag=1.0)
    assert 0.0 < eta < 1.0
    data = json.loads(medium_path.read_text())
    assert data["grains"] == "glass-3mm"


@needs_liggghts
def test_liggghts_drag_matches_ours(tmp_path, bed, drags):
    # Same bed, same rod, same contact law in LIGGGHTS 3.8: the steady-state side force must
    # agree within 15 % or three combined standard errors, whichever is larger (the two runs
    # start identical but granular flow is chaotic, so the samples decorrelate).
    from sandfish.dem.liggghts import export_deck, run_deck

    bed_path = tmp_path / "bed.npz"
    save_bed(bed, bed_path, bed_key(CFG))
    deck = export_deck(CFG, tmp_path / "lig", 90.0, bed_path=bed_path)
    rows, meta = read_csv(run_deck(deck))
    ours, theirs = drags[90.0], rows[0]
    tol = max(0.15 * ours.side_perp_N,
              3 * math.hypot(ours.side_perp_sem_N, theirs.side_perp_sem_N))
    assert abs(ours.side_perp_N - theirs.side_perp_N) < tol, (ours, theirs)
    assert meta["engine"].startswith("LIGGGHTS")
