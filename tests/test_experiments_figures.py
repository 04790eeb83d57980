"""Figures and REPRODUCTION.md from sweep rows: derived numbers, honesty about missing models."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sandfish.cli import main as cli_main
from sandfish.experiments import analysis, read_table
from sandfish.experiments.figures import FIGURE_NAMES, figure_sweeps
from sandfish.experiments.reproduction import TARGETS_LINK, render
from sandfish.experiments.results import compute, dem_results
from sandfish.experiments.verdicts import NOT_YET, SPEED_RISE_BOUND, dem_lines, judge, within
from sandfish.targets import target


def test_cubic_peak_finds_the_maximum_of_a_sampled_cubic():
    x = np.linspace(0.1, 0.4, 7)
    y = -(x - 0.23) ** 2 * (1 + x) + 0.41  # maximum near 0.23
    fine = np.linspace(0.1, 0.4, 100001)
    exact = fine[np.argmax(-(fine - 0.23) ** 2 * (1 + fine) + 0.41)]
    xp, yp = analysis.cubic_peak(x, y)
    # a cubic fits this cubic exactly: the peak to the fine grid's resolution (1.5e-4 in x)
    assert abs(xp - exact) < 2e-4 and abs(yp - 0.41) < 1e-6


def test_slope_plateau_and_tolerances():
    f = np.array([1.0, 2.0, 3.0])
    assert analysis.slope_through_origin(f, 0.57 * f) == pytest.approx(0.57, abs=1e-15)
    assert analysis.linear_r2(f, 2 * f + 1) == pytest.approx(1.0)
    n = np.array([3, 5, 7, 15, 30, 48])
    assert analysis.plateau_onset(n, np.array([0.2, 0.3, 0.4, 0.52, 0.53, 0.54])) == 15
    # a bare number (section 3: 0.66, 0.59) is met by rounding to it; a number with an error
    # (section 4.1: 0.57 +- 0.01) by lying within it
    lp, cp, tapered = (target(k) for k in ("rft.eta_lp_flat", "rft.eta_cp_flat",
                                            "sim.eta_tapered"))
    assert within(0.655, lp.value, lp.error, digits=2)
    assert not within(0.602, cp.value, cp.error, digits=2)
    assert within(0.56, tapered.value, tapered.error)
    assert not within(0.555, tapered.value, tapered.error)
    assert not within(math.nan, 0.5, 1.0)


def test_every_figure_has_valid_sweeps():
    for name in FIGURE_NAMES:
        for quick in (True, False):
            assert figure_sweeps(name, quick), name
    with pytest.raises(ValueError, match="figure must be one of"):
        figure_sweeps("fig9z", True)


def test_reproduction_without_model_data_says_not_yet_measured():
    lines = judge(compute({}))
    text = render(lines, summary=[], meta=[])
    sim = [ln for ln in lines if ln.model == "MuJoCo simulation"]
    assert sim and all(ln.verdict == NOT_YET and ln.ours == NOT_YET for ln in sim)
    # numbers that need no sweep rows are measured (the RFT's optimum), never left blank; the
    # paper gives a bare 0.27 (figure 7a): ours must round to it, within 0.005
    paper = target("rft.a_opt_half_thrust")
    opt = [ln for ln in lines if ln.quantity.startswith("A/lambda of max speed, body force")]
    assert opt[0].paper == paper.quote() and opt[0].verdict == "yes"
    assert float(opt[0].ours) == pytest.approx(paper.value, abs=0.005)
    assert "| quantity | paper | ours | model | within | note |" in text
    # the link to the targets file points at the package's file, from the repository root
    assert f"[`{TARGETS_LINK}`]({TARGETS_LINK})" in text
    assert (Path(__file__).parents[1] / TARGETS_LINK).is_file()


@pytest.mark.slow  # ~30 s on 2 cores: every sweep of a figure, twice
def test_cli_figure_writes_png_and_csv_and_reuses_the_store(tmp_path, capsys):
    args = ["figure", "dive", "--quick", "--executor", "serial", "--no-progress",
            "--store", str(tmp_path / "store"), "--out", str(tmp_path / "fig")]
    assert cli_main(args) == 0
    first = capsys.readouterr().out
    png, csv = tmp_path / "fig" / "dive.png", tmp_path / "fig" / "dive.csv"
    assert png.read_bytes()[:4] == b"\x89PNG"
    rows = read_table(csv)
    rft = [r for r in rows if r["sweep"] == "dive-rft"]
    flat = {r["head_drag"]: r["eta"] for r in rft}
    # Section 7: the RFT predicts eta about 15 % lower with head stress 1.5 x; our RFT's flat
    # head gives 14.5 % (REPRODUCTION.md). The paper gives no error: +- 5 points reads
    # "approximately 15 per cent" and still fails the tapered head's 3.9 % (REPRODUCTION.md).
    paper = target("rft.dive_eta_reduction").value / 100
    stress = target("rft.dive_head_stress").value
    assert abs(1 - flat[stress] / flat[1.0] - paper) < 0.05
    assert cli_main(args) == 0
    assert "(0 points computed" in capsys.readouterr().out and "0 points" not in first


def test_dem_lines_read_the_dem_summary():
    fit = {"c_s": 1.0, "c_f": 0.2, "c_l": -0.1, "gamma": 1.5}
    pack = dict(grains=100, volume_fraction=0.605, depth_m=0.038, speed_m_s=0.1,
                side=fit, cap=fit, side_r2=0.99, cap_r2=0.9, table_s3_side=fit,
                table_s3_cap=fit, eta_rft=0.655, eta_rft_table_s3=0.655)
    summary = {"mode": "user", "packings": {"lp": pack, "cp": dict(pack, eta_rft=0.7)},
               "collisions": {"glass-3mm": dict(restitution=0.87, contact_time_s=2e-4,
                                                max_overlap_over_radius=0.02),
                              "plastic-6mm": dict(restitution=0.85, contact_time_s=8e-4,
                                                  max_overlap_over_radius=0.04)},
               "speed_check": [dict(depth_m=0.025, speed_m_s=v, side_perp_N=f)
                               for v, f in ((0.05, 1.0), (0.1, 1.05), (0.2, 1.2))]}
    lines = dem_lines(dem_results(summary))
    verdict = {ln.quantity: ln.verdict for ln in lines}
    assert verdict["restitution at 0.48 m/s, glass-3mm (table S1)"] == "yes"
    assert verdict["restitution at 0.48 m/s, plastic-6mm (table S1)"] == "no"
    assert verdict["eta at A/lambda 0.22 from the DEM-derived medium, LP"] == "yes"
    assert verdict["eta at A/lambda 0.22 from the DEM-derived medium, CP"] == "no"
    speed = [ln for ln in lines if ln.quantity.startswith("speed independence")]
    # the paper's claim covers every measured speed (to 40 cm/s): one 14 % step fails the 10 %
    # bound (twice the paper's 5 % DEM-experiment deviation), the 5 % step alone would pass
    assert SPEED_RISE_BOUND == pytest.approx(0.10)
    assert speed[0].verdict == "no" and "then 14.3 % per doubling" in speed[0].note
    # fits are scaled from the drag depth to the 7.6 cm reference: c_s 1.0 x 2
    side = [ln for ln in lines if ln.quantity.startswith("eq. 20 side")][0]
    assert side.ours.startswith("2/0.4/-0.2/1.5")
    empty = dem_lines(dem_results(None))
    assert empty and all(ln.ours == NOT_YET for ln in empty)
    # no plastic drag in the summary: its lines read "not yet measured"
    assert [ln.ours for ln in lines if "6 mm plastic" in ln.quantity] == [NOT_YET]


def test_dem_lines_compare_our_plastic_medium_with_table_s3s():
    from sandfish import media

    s3_side = dict(zip(("c_s", "c_f", "c_l", "gamma"), media.MEDIA["plastic-6mm"].side.as_tuple(),
                       strict=True))
    ours_side = dict(s3_side, c_f=0.5 * s3_side["c_f"], c_l=0.5 * s3_side["c_l"])
    plastic = dict(grains=22301, volume_fraction=0.621, depth_m=0.076, speed_m_s=0.1,
                   side=ours_side, cap=s3_side, side_r2=0.99, cap_r2=0.99,
                   table_s3_side=s3_side, table_s3_cap=s3_side, eta_rft=0.7,
                   eta_rft_table_s3=0.7, eta_rft_robot=0.763, eta_rft_robot_table_s3=0.793)
    fit = {"c_s": 1.0, "c_f": 0.2, "c_l": -0.1, "gamma": 1.5}
    pack = dict(grains=100, volume_fraction=0.605, depth_m=0.038, speed_m_s=0.1, side=fit,
                cap=fit, side_r2=0.99, cap_r2=0.9, table_s3_side=fit, table_s3_cap=fit,
                eta_rft=0.655, eta_rft_table_s3=0.655)
    summary = {"mode": "user", "packings": {"lp": pack, "cp": pack}, "collisions": {},
               "speed_check": [], "plastic": plastic}
    dem = dem_results(summary)
    # the sides' F_par halved, F_perp kept: half the share, the same F_perp shape
    psi = np.linspace(0.0, 0.5 * np.pi, 10001)
    law = media.MEDIA["plastic-6mm"].side
    share = np.max(law.parallel(psi)) / law.perpendicular(0.5 * np.pi)
    assert dem["plastic"]["table_s3_side_par_share"] == pytest.approx(share, rel=1e-4)
    assert dem["plastic"]["side_par_share"] == pytest.approx(0.5 * share, rel=1e-4)
    assert dem["plastic"]["side_perp_shape_gap"] == pytest.approx(0.0, abs=1e-12)
    lines = {ln.quantity: ln for ln in dem_lines(dem)}
    eta = lines["eta of the continuous robot body, A/lambda 0.2, from the DEM-derived 6 mm medium"]
    paper = target("rft.eta_robot_continuous").value
    assert eta.paper == f"{paper:.2f}" and eta.verdict == "no" and "0.793" in eta.note
    side = lines["eq. 20 side C_S/C_F/C_L/gamma (N), 6 mm plastic LP (figure S4 rod)"]
    # at table S3's depth, no scaling; the shares in the note
    assert side.ours.startswith("3.21/0.67/-0.41/2.79")
    assert f"{0.5 * share:.3f} against table S3's {share:.3f}" in side.note


def test_dem_summary_is_read_from_the_path_given(tmp_path):
    from sandfish.experiments.results import load_dem_summary

    assert load_dem_summary(tmp_path / "summary.json") is None
    (tmp_path / "summary.json").write_text('{"mode": "user"}')
    assert load_dem_summary(tmp_path / "summary.json") == {"mode": "user"}
