"""REPRODUCTION.md's DEM-swimming report (sandfish.experiments.dem_swim_report), on run folders
whose segment records table S3's RFT force wrote (tests/test_dem_swim_law.py): the refitted law
must swim as that law does, held out or not, and the paper's numbers come from the targets."""

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from test_dem_swim_law import records_of_states

from sandfish.dem.fit import load_medium
from sandfish.dem.head_drag import head_drag_ratio, wedge_drag_ratio
from sandfish.dem.medium_transfer import carried
from sandfish.dem.swim_law import body_scaled, face_corrected
from sandfish.experiments import dem_swim_report as report_module
from sandfish.experiments.dem_swim_report import (
    FACE_FACTOR_MEDIUM,
    POINTS,
    SIDES_FACTOR_MEDIUM,
    SWIM_LAW_MEDIUM,
    across_heads,
    eta_slopes,
    head_drags,
    markdown,
    measure,
    paper_target,
    smooth_taper_slopes,
)
from sandfish.swim import simulate
from sandfish.targets import target

ROOT = Path(__file__).resolve().parents[1]


def _fake_run(folder, point, depth, v_over_lambda, seed):
    sc = point.scenario().replace(depth=depth)
    records, poses, _, _ = records_of_states(sc, sc.medium, t_count=20, seed=seed,
                                             start=1.0 / sc.frequency)
    folder.mkdir(parents=True)
    np.savez(folder / "segments.npz", **records, **{f"pose_{k}": v for k, v in poses.items()})
    lam = 0.1
    result = {"body": sc.body, "shape": sc.shape, "medium": sc.medium_name,
              "n_segments": sc.n_segments, "a_over_lambda": sc.a_over_lambda,
              "frequency": sc.frequency, "mode": "user", "eta": 0.5, "rft_eta": 0.69,
              "grains": 1000, "wall_time_s": 1.0, "depth": depth, "samples": 72,
              "momentum_residual": 1e-14, "complete": True, "v_x": v_over_lambda * lam,
              "lambda": lam, "footprint_m": [0.1, 0.1], "fill_height_m": 0.1,
              "packing_near_body": 0.55, "bed_volume_fraction": 0.61, "steps": 10,
              "dem_dt": 2e-5, "mujoco_dt": 1e-4, "exchange_interval": 2e-4}
    (folder / "result.json").write_text(json.dumps(result))
    return sc


def test_a_law_refitted_from_its_own_records_swims_as_that_law(tmp_path):
    by_name = {p.name: p for p in POINTS}
    sc2 = _fake_run(tmp_path / "a", by_name["sandfish-tapered-lp-2hz"], 0.05, 0.55 * 2.0, 0)
    _fake_run(tmp_path / "sandfish-tapered-lp-4hz", by_name["sandfish-tapered-lp-4hz"], 0.05,
              0.55 * 4.0, 1)
    _fake_run(tmp_path / "c", by_name["sandfish-tapered-cp-4hz"], 0.05, 0.55 * 4.0, 2)
    check = next(c for c in report_module.CHECKS
                 if c.base == "sandfish-tapered-lp-4hz" and c.against is None)
    _fake_run(tmp_path / "checks" / check.name, by_name[check.base], 0.05, 0.54 * 4.0, 3)
    report = measure(tmp_path, root=tmp_path, checks_dir=tmp_path / "checks")
    (row,) = report["checks"]  # the check's run is not a run of the table
    assert row["name"] == check.name and row["eta_change"] == 0.0  # both fake etas are 0.5
    runs = {e["name"]: e for e in report["runs"]}
    assert set(runs) == {"sandfish-tapered-lp-2hz", "sandfish-tapered-lp-4hz",
                         "sandfish-tapered-cp-4hz"}
    reference = simulate(sc2).eta  # table S3's law, the law that wrote the records
    entry = runs["sandfish-tapered-lp-2hz"]
    assert entry["rft_swim_law_eta"] == pytest.approx(reference, rel=1e-4)
    by_fit = {h["fitted_on"]: h for h in entry["held_out"]}
    assert set(by_fit) == {"sandfish-tapered-lp-4hz", "sandfish-tapered-cp-4hz"}
    held = by_fit["sandfish-tapered-lp-4hz"]
    # a CP law is not a law of the LP bed; the CP run's sides' factor is applied to the LP one
    other_medium = by_fit["sandfish-tapered-cp-4hz"]
    assert other_medium["swim_law_eta"] is None
    scale_cp = runs["sandfish-tapered-cp-4hz"]["body_scale"]
    assert other_medium["body_scale_eta"] == pytest.approx(
        simulate(sc2.replace(medium=body_scaled(sc2.medium, scale_cp))).eta)
    assert held["swim_law_eta"] == pytest.approx(reference, rel=1e-4)
    assert held["swim_law_error"] == pytest.approx(held["swim_law_eta"] / 0.5 - 1.0)
    # the sides' factor that swims the scenario at the (fake) DEM eta 0.5 of the other run
    scale = runs["sandfish-tapered-lp-4hz"]["body_scale"]
    assert 0.02 < scale < 1.0 and held["body_scale"] == scale
    assert held["body_scale_eta"] is not None
    assert entry["swim_law"]["perp_ratio"] == pytest.approx(1.0, rel=1e-4)
    np.testing.assert_allclose(entry["per_segment"]["magnitude_ratio"], 1.0, rtol=1e-9)
    assert entry["rft_dem_rod_eta"] is None  # no docs/dem medium under tmp_path
    assert entry["in_table_s3"] is None and report["rod_ratios"] == {}
    (slope,) = report["eta_slope"]
    assert slope["eta_slope"] == pytest.approx(0.55)
    assert slope["rft_eta_slope"] == pytest.approx(0.69)  # the fake twins' eta at both f
    assert "robot-n7" in report["not_run"]
    text = "\n".join(markdown(report))
    assert target("sim.eta_tapered").quote() in text and "sandfish-tapered-lp-4hz" in text
    assert "Not run yet" in text
    assert f"| {check.name} | {check.base} | {check.what} |" in text
    # the refitted law as a medium file for `sandfish swim --medium-file`
    saved = load_medium(tmp_path / "a" / SWIM_LAW_MEDIUM)
    np.testing.assert_allclose(saved.side.as_tuple(), sc2.medium.side.as_tuple(), rtol=1e-5,
                               atol=1e-6)
    # and the sides' factor's medium, which swims at the run's DEM eta
    scaled = load_medium(tmp_path / "a" / SIDES_FACTOR_MEDIUM)
    assert simulate(sc2.replace(medium=scaled)).eta == pytest.approx(0.5, abs=2e-3)
    # the faces' factor: held out as the sides' is, and its medium swum with head drag 1
    faces = runs["sandfish-tapered-lp-4hz"]["face_factor"]
    assert 0.0 < faces < 3.0 and held["face_factor"] == faces
    assert held["face_factor_eta"] == pytest.approx(
        simulate(face_corrected(sc2, faces)).eta, rel=1e-12)
    assert held["face_factor_error"] == pytest.approx(held["face_factor_eta"] / 0.5 - 1.0)
    assert other_medium["face_factor_eta"] is not None
    corrected = load_medium(tmp_path / "a" / FACE_FACTOR_MEDIUM)
    assert simulate(sc2.replace(medium=corrected, head_drag=1.0)).eta == pytest.approx(
        0.5, abs=2e-3)
    assert "faces factor of that run" in text
    assert across_heads(report["runs"]) == []  # one head only
    assert report["head_drag"] == [] and "### The head's drag" not in text
    assert "read in table S3's medium" not in text  # nothing to read it by


def test_across_heads_takes_the_sandfishs_other_head_in_the_same_medium():
    def entry(name, shape, medium, held_out):
        return {"name": name, "body": "sandfish", "shape": shape, "medium": medium,
                "held_out": [{"fitted_on": other, "body_scale_error": b,
                              "face_factor_error": f} for other, b, f in held_out]}

    entries = [entry("t", "tapered", "lp", [("u", 0.4, 0.03), ("t2", 0.01, 0.02),
                                            ("c", 0.05, None)]),
               entry("t2", "tapered", "lp", [("t", -0.01, -0.02)]),
               entry("u", "uniform", "lp", [("t", -0.7, -0.02)]),
               entry("c", "uniform", "cp", [("t", 0.1, 0.1)]),
               {"name": "r", "body": "robot", "shape": None, "medium": "lp", "held_out": []}]
    rows = {row["correction"]: row for row in across_heads(entries)}
    assert rows["body_scale"]["pairs"] == [["t", "u"], ["u", "t"]]
    assert rows["body_scale"]["errors"] == [0.4, -0.7]
    assert rows["face_factor"]["errors"] == [0.03, -0.02]
    one_head = [entry("t", "tapered", "lp", [("t2", 0.01, 0.02)]), entries[1]]
    assert across_heads(one_head) == []


def test_the_head_drag_pairs_the_two_heads_of_one_medium_and_frequency(tmp_path, monkeypatch):
    names = ["sandfish-tapered-lp-4hz", "sandfish-uniform-lp-4hz", "sandfish-tapered-lp-2hz",
             "sandfish-tapered-cp-4hz", "robot-n7"]
    points = {p.name: p for p in POINTS}
    runs = []
    # (random states: seeds 5 and 3 give the two heads' regions a net drag)
    for seed, name in zip([5, 3, 1, 2, 4], names, strict=True):
        _fake_run(tmp_path / name, points[name], 0.03, 0.4, seed)
        runs.append(report_module._load_run(tmp_path / name))
    swum = []
    monkeypatch.setattr(report_module, "_swim_eta",
                        lambda sc, medium: swum.append(sc) or 0.123)
    # no DEM rod law, no checks under tmp_path
    rows = head_drags(runs, root=tmp_path, checks_dir=tmp_path / "checks",
                      face_factors={"sandfish-tapered-lp-4hz": 0.2,
                                    "sandfish-uniform-lp-4hz": 0.4})
    assert [(r["tapered"], r["uniform"]) for r in rows] == [
        ("sandfish-tapered-lp-4hz", "sandfish-uniform-lp-4hz")]
    (_, _, rec_t, _), (_, _, rec_u, _) = runs[0], runs[1]
    sc_t, sc_u = (points[n].scenario().replace(depth=0.03) for n in names[:2])
    want = head_drag_ratio(rec_t, rec_u, sc_t, sc_u, report_module.START_UP_CYCLES / 4.0)
    row = rows[0]
    assert row["ratio"] == want["ratio"] and row["tapered_n"] == want["tapered_n"]
    assert row["paper"] == target("rft.head_drag_reduced").value
    assert row["wedge_dem_rod"] is None and 0.0 < row["wedge_table_s3"]["ratio"] < 1.0
    # the tapered twin with the DEM's ratio as its head drag, in table S3's medium
    assert row["rft_eta_at_ratio"] == 0.123
    assert swum[-1].shape == "tapered" and swum[-1].head_drag == want["ratio"]
    assert swum[-1].medium == sc_t.medium
    assert row["smooth_taper"] is False and row["eta"] == row["uniform_eta"] == 0.5
    # the table runs' faces' factors are taken as fitted, not fitted again
    assert (row["face_factor"], row["uniform_face_factor"], row["face_factor_ratio"]) == (
        0.2, 0.4, 0.5)
    # the flat head's factor carried to the staircase as it is, and swum there
    assert row["face_factor_from_flat_head"] == 0.4 and row["eta_from_flat_head"] == 0.123
    assert swum[-2].head_drag == 0.4 and swum[-2].shape == "tapered"
    # a smooth-taper check of the tapered run: a row of its own against the same flat head
    check = next(c for c in report_module.SMOOTH_TAPER_CHECKS
                 if c.base == "sandfish-tapered-lp-4hz")
    _fake_run(tmp_path / "checks" / check.name, points[check.base], 0.03, 0.4, 5)
    result_path = tmp_path / "checks" / check.name / "result.json"
    result_path.write_text(json.dumps({**json.loads(result_path.read_text()),
                                       "smooth_taper": True, "eta": 0.52}))
    monkeypatch.setattr(report_module, "_face_factor", lambda sc, eta: 0.3)  # the check's
    rows = head_drags(runs, root=tmp_path, checks_dir=tmp_path / "checks",
                      face_factors={"sandfish-tapered-lp-4hz": 0.2,
                                    "sandfish-uniform-lp-4hz": 0.4})
    assert rows[1]["face_factor"] == 0.3 and rows[1]["face_factor_ratio"] == 0.3 / 0.4
    # a smooth taper needs the DEM rod law's wedge to carry the flat head's factor: none here
    assert rows[1]["eta_from_flat_head"] is None
    rod_law = tmp_path / "docs" / "dem" / "user-lp-medium.json"
    rod_law.parent.mkdir(parents=True)
    shutil.copyfile(ROOT / "docs" / "dem" / "user-lp-medium.json", rod_law)
    rows = head_drags(runs, root=tmp_path, checks_dir=tmp_path / "checks",
                      face_factors={"sandfish-tapered-lp-4hz": 0.2,
                                    "sandfish-uniform-lp-4hz": 0.4})
    wedge = wedge_drag_ratio(load_medium(rod_law))["ratio"]
    assert rows[0]["wedge_dem_rod"]["ratio"] == rows[1]["wedge_dem_rod"]["ratio"] == wedge
    assert rows[0]["face_factor_from_flat_head"] == 0.4  # the staircase: as it is
    assert rows[1]["face_factor_from_flat_head"] == pytest.approx(0.4 * wedge, rel=1e-15)
    assert swum[-2].head_drag == pytest.approx(0.4 * wedge, rel=1e-15)
    assert [(r["tapered"], r["uniform"], r["smooth_taper"], r["eta"]) for r in rows] == [
        ("sandfish-tapered-lp-4hz", "sandfish-uniform-lp-4hz", False, 0.5),
        (check.name, "sandfish-uniform-lp-4hz", True, 0.52)]
    assert rows[1]["ratio"] == row["ratio"]  # the same records (seed 5) here
    # each tapered run read in table S3's medium, the twins' head drag at the DEM's ratio
    assert rows[0]["in_table_s3_at_ratio"] == carried(
        sc_t, 0.5, load_medium(rod_law), sc_t.medium, head_drag=want["ratio"])["eta"]


def test_the_smooth_taper_checks_have_their_slope_per_medium(tmp_path):
    points = {p.name: p for p in POINTS}
    checks = {c.base: c for c in report_module.SMOOTH_TAPER_CHECKS}
    # v_x / lambda = 0.6 f - 0.1 (1/s) in LP at 2 and 4 Hz; one CP run: no slope there
    for base, v_over_lambda in (("sandfish-tapered-lp-2hz", 1.1),
                                ("sandfish-tapered-lp-4hz", 2.3),
                                ("sandfish-tapered-cp-4hz", 2.0)):
        _fake_run(tmp_path / checks[base].name, points[base], 0.03, v_over_lambda, 0)
    (slope,) = smooth_taper_slopes(tmp_path, root=tmp_path)
    assert slope["medium"] == "glass-3mm-lp" and slope["frequencies"] == [2.0, 4.0]
    assert slope["eta_slope"] == pytest.approx(0.6, rel=1e-12)
    assert slope["in_table_s3_eta_slope"] is None  # no DEM rod law under tmp_path
    assert smooth_taper_slopes(tmp_path / "none") == []
    # with it, each run is read in table S3's medium, and the slope is of those
    rod_law = tmp_path / "docs" / "dem" / "user-lp-medium.json"
    rod_law.parent.mkdir(parents=True)
    shutil.copyfile(ROOT / "docs" / "dem" / "user-lp-medium.json", rod_law)
    (slope,) = smooth_taper_slopes(tmp_path, root=tmp_path)
    etas = [carried(points[b].scenario().replace(depth=0.03), 0.5, load_medium(rod_law),
                    points[b].scenario().medium)["eta"]
            for b in ("sandfish-tapered-lp-2hz", "sandfish-tapered-lp-4hz")]
    assert slope["in_table_s3_eta_slope"] == pytest.approx(2 * etas[1] - etas[0], rel=1e-12)


def _entry(name, body, shape, n_segments, frequency, v_over_lambda, rft_eta):
    return {"name": name, "body": body, "shape": shape, "medium": "m", "n_segments": n_segments,
            "a_over_lambda": 0.2, "frequency": frequency, "v_x": 0.2 * v_over_lambda,
            "lambda": 0.2, "rft_eta": rft_eta}


def test_eta_is_the_slope_of_v_over_lambda_against_f_per_body_and_n():
    # v_x / lambda = 0.3 f + 0.1 (1/s): eta from the slope 0.3, not v_x / (f lambda) at any f;
    # the RFT twins' eta 0.6 at every f is their slope
    entries = [_entry("b", "robot", "box", 7, 2.0, 0.3 * 2.0 + 0.1, 0.6),
               _entry("a", "robot", "box", 7, 0.5, 0.3 * 0.5 + 0.1, 0.6),
               _entry("c", "robot", "box", 15, 2.0, 1.0, 0.6),  # one frequency: no slope
               _entry("d", "sandfish", "tapered", 50, 4.0, 2.0, 0.7)]
    # a run whose gait asks more than its servos give swims another gait: not in the slope
    beyond = {**_entry("e", "robot", "box", 7, 4.0, 0.1, 0.2),
              "limits_exceeded": ["joint speed: needs 22.6 rad/s, the servos are rated 7.48"]}
    (slope,) = eta_slopes([*entries, beyond])
    assert slope["body"] == "robot" and slope["n_segments"] == 7
    assert slope["runs"] == ["a", "b"] and slope["frequencies"] == [0.5, 2.0]
    assert slope["eta_slope"] == pytest.approx(0.3, rel=1e-12)
    assert slope["rft_eta_slope"] == pytest.approx(0.6, rel=1e-12)
    assert slope["left_out"] == ["e"]
    assert slope["in_table_s3_eta_slope"] is None  # the runs were not read in table S3's
    # read there at 0.35 + 0.02 (f - 0.5): v_x / lambda 0.35 f + 0.02 f^2 - 0.01 f, whose
    # least-squares slope through two points is the chord's
    read = [{**e, "in_table_s3": {"eta": 0.35 + 0.02 * (e["frequency"] - 0.5)}}
            for e in entries[:2]]
    (slope_s3,) = eta_slopes(read)
    assert slope_s3["in_table_s3_eta_slope"] == pytest.approx(
        (0.38 * 2.0 - 0.35 * 0.5) / 1.5, rel=1e-12)
    assert eta_slopes(entries[2:]) == []
    report = {"runs": [{**beyond, "servo_saturation": 1.0, "a_over_lambda_fitted": 0.15}],
              "eta_slope": [slope], "not_run": []}
    text = "\n".join(_markdown_of_one_run(report))
    assert "left out, its gait beyond the servos: e" in text
    assert "e: joint speed: needs 22.6 rad/s" in text and "in 100 % of the samples" in text


def test_the_runs_read_in_table_s3s_medium_have_their_table():
    run = {**_entry("sandfish-uniform-lp-4hz", "sandfish", "uniform", 50, 4.0, 2.0, 0.49),
           "medium": "glass-3mm-lp",
           "in_table_s3": {"twin_source": 0.594, "twin_to": 0.489, "eta": 0.454,
                           "sides_only": 0.579, "cap_only": 0.377}}
    ratios = {"cap_over_side_normal": 1.368, "side_axial_over_normal": 0.113,
              "side_axial_over_normal_45": 0.249}
    report = {"runs": [run], "eta_slope": [], "not_run": [],
              "rod_ratios": {"glass-3mm-lp": {"table_s3": ratios, "dem_rod": {
                  **ratios, "side_axial_over_normal_45": 0.128}}}}
    text = "\n".join(_markdown_of_one_run(report))
    assert "| glass-3mm-lp | 1.368 / 1.368 | 0.113 / 0.113 | 0.249 / 0.128 |" in text
    # the paper's flat head beside the run read in its medium
    assert (f"| sandfish-uniform-lp-4hz | 0.500 | 0.594 / 0.489 | 0.454 | 0.579 | 0.377 | "
            f"{target('sim.eta_flat_head').quote()} |") in text


def _markdown_of_one_run(report):
    """``markdown`` of ``report`` with its one run's entry completed by placeholders."""
    entry = report["runs"][0]
    full = {**entry, "grains": 1, "mujoco_dt": 5e-5, "exchange_steps": 4,
            "net_force_jitter": None, "wall_time_s": 1.0, "eta": 0.5, "rft_body_half_eta": 0.3,
            "rft_dem_rod_eta": None, "rft_swim_law_eta": 0.4, "body_scale": 0.5, "held_out": [],
            "per_segment": {key: [1.0] * 4 for key in ("magnitude_ratio", "angle_dem",
                                                       "angle_rft")},
            "swim_law": {"perp_ratio": 1.0, "par_ratio": 1.0, "cap_factor": 1.0}}
    return markdown({**report, "runs": [full]})


def test_paper_targets_of_the_table():
    assert paper_target("sandfish", "tapered", "glass-3mm-lp", 50).key == "sim.eta_tapered"
    assert paper_target("sandfish", "uniform", "glass-3mm-lp", 50).key == "sim.eta_flat_head"
    assert paper_target("sandfish", "tapered", "glass-3mm-cp", 50) is None
    assert paper_target("robot", None, "plastic-6mm", 7).key == "robot.eta_simulation"
    assert paper_target("robot", None, "plastic-6mm", 30).key == "robot.eta_plateau"
    assert markdown(None) == [] and markdown({"runs": []}) == []


def test_unknown_points_exit_2(capsys):
    assert report_module.main(["--points", "robot-n99", "--report-only"]) == 2
    assert "robot-n99" in capsys.readouterr().err


def test_a_check_is_reported_against_its_own_run(tmp_path):
    from sandfish.experiments.dem_swim_report import CHECKS, measure_checks

    def by_name_of(name):
        return next(c for c in CHECKS if c.name == name)

    def result(folder, **values):
        folder.mkdir(parents=True)
        base = {"eta": 0.5, "rft_eta": 0.68, "grains": 1000, "footprint_m": [0.3, 0.1],
                "fill_height_m": 0.11, "depth": 0.076, "dem_dt": 2e-5, "mujoco_dt": 1e-4,
                "exchange_interval": 2e-4, "wall_time_s": 10.0, "momentum_residual": 1e-14,
                "packing_near_body": 0.54}
        (folder / "result.json").write_text(json.dumps({**base, **values}))

    check = next(c for c in CHECKS if c.against is None)  # against its point's run
    assert check.point().name == check.base
    assert check.scenario() == check.point().scenario()
    reseeded = next(c for c in CHECKS if c.seed != 0)
    assert reseeded.scenario() == reseeded.point().scenario().replace(seed=reseeded.seed)
    result(tmp_path / "runs" / check.base)
    result(tmp_path / "checks" / check.name, eta=0.49, grains=2000)
    result(tmp_path / "checks" / "not-a-check", eta=0.1)  # a folder no check names
    # a check against another check: compared with that check's run, not the point's
    second = next(c for c in CHECKS if c.bed_margin != 1.0)
    assert second.against is not None and second.against != check.name
    result(tmp_path / "checks" / second.name, eta=0.45, bed_margin=1.5)
    # the check it is against is not run yet: against the table's run, and said so
    result(tmp_path / "runs" / second.base, mujoco_dt=4e-5, exchange_interval=8e-5)
    early = {r["name"]: r for r in measure_checks(tmp_path / "checks", tmp_path / "runs")}
    assert early[second.name]["base"] == second.base
    assert early[second.name]["what"].endswith(
        f"; {second.against} not run: against the table's run, at its coupling")
    result(tmp_path / "checks" / second.against, eta=0.48)
    rows = {r["name"]: r for r in measure_checks(tmp_path / "checks", tmp_path / "runs")}
    assert rows[second.name]["base"] == second.against and rows[second.name]["bed_margin"] == 1.5
    assert rows[second.name]["eta_change"] == pytest.approx(0.45 / 0.48 - 1.0)
    row = rows[check.name]
    # meant for its run's bed, run in another pour (2000 grains against 1000): said in the row
    assert row["what"] == (f"{check.what}; in another pour of the bed (2,000 grains against "
                           "1,000): the spread of beds is in the change")
    assert rows[second.name]["what"] == second.what  # its bed is meant to be another
    # a check against a check in the same (reseeded) bed, run in another pour of it: said too
    halved = next(c for c in CHECKS if c.against is not None and c.seed != 0
                  and by_name_of(c.against).seed == c.seed)
    result(tmp_path / "checks" / halved.against, eta=0.5, seed=halved.seed)
    result(tmp_path / "checks" / halved.name, eta=0.51, grains=1001)
    rows = {r["name"]: r for r in measure_checks(tmp_path / "checks", tmp_path / "runs")}
    assert rows[halved.name]["base"] == halved.against
    assert rows[halved.name]["what"].endswith("(1,001 grains against 1,000): the spread of "
                                              "beds is in the change")
    assert rows[halved.against]["what"] == by_name_of(halved.against).what  # another seed
    assert row["name"] == check.name and row["bed_margin"] == 1.0
    assert row["eta_change"] == pytest.approx(0.49 / 0.5 - 1.0)
    # in the run's own pour (as many grains poured, the same packing), another body shape
    # removes other grains at its insertion: not another pour; another packing is
    smooth = next(c for c in CHECKS if c.smooth_taper)
    pour = {"bed_volume_fraction": 0.61022}
    shutil.rmtree(tmp_path / "runs" / smooth.base, ignore_errors=True)
    result(tmp_path / "runs" / smooth.base, grains=1000, grains_removed=20, **pour)
    result(tmp_path / "checks" / smooth.name, grains=1005, grains_removed=15, **pour)
    rows = {r["name"]: r for r in measure_checks(tmp_path / "checks", tmp_path / "runs")}
    assert rows[smooth.name]["what"] == smooth.what
    shutil.rmtree(tmp_path / "checks" / smooth.name)
    result(tmp_path / "checks" / smooth.name, grains=1005, grains_removed=15,
           bed_volume_fraction=0.61095)
    rows = {r["name"]: r for r in measure_checks(tmp_path / "checks", tmp_path / "runs")}
    assert rows[smooth.name]["what"].endswith("(1,005 grains against 1,000): the spread of "
                                              "beds is in the change")
    assert row["base_grains"] == 1000 and row["rft_eta_change"] == 0.0


def test_a_check_against_a_missing_check_uses_the_table_run_that_ran_as_it(tmp_path):
    # the table's run of a point may be the run of the check another check is against (the
    # earlier default's): then that run is the one compared with, as that check; at another
    # coupling it is compared with as well, and the row says so
    from sandfish.experiments.dem_swim_report import CHECKS, measure_checks

    check = next(c for c in CHECKS if c.name == "sandfish-tapered-lp-2hz-exchange-10-mujoco-1e-4")
    assert check.against == "sandfish-tapered-lp-2hz-exchange-10"

    def result(folder, **values):
        folder.mkdir(parents=True, exist_ok=True)
        base = {"eta": 0.5, "rft_eta": 0.68, "grains": 1000, "footprint_m": [0.3, 0.1],
                "fill_height_m": 0.11, "depth": 0.076, "dem_dt": 2e-5, "mujoco_dt": 1e-4,
                "exchange_interval": 2e-4, "wall_time_s": 10.0, "momentum_residual": 1e-14,
                "packing_near_body": 0.54}
        (folder / "result.json").write_text(json.dumps({**base, **values}))

    result(tmp_path / "checks" / check.name, eta=0.51)
    # the table's run at 4-step exchanges (the default): not the run it is against
    result(tmp_path / "runs" / check.base, eta=0.52, mujoco_dt=4e-5, exchange_interval=8e-5)
    (row,) = measure_checks(tmp_path / "checks", tmp_path / "runs")
    assert row["base"] == check.base and row["eta_change"] == pytest.approx(0.51 / 0.52 - 1.0)
    assert row["what"] == (f"{check.what}; {check.against} not run: against the table's run, "
                           "at its coupling")
    # at 10-step exchanges and MuJoCo substeps of 5e-5 s: it is that check's run
    result(tmp_path / "runs" / check.base, eta=0.5, mujoco_dt=5e-5, exchange_interval=2e-4)
    (row,) = measure_checks(tmp_path / "checks", tmp_path / "runs")
    assert row["base"] == check.base and row["eta_change"] == pytest.approx(0.51 / 0.5 - 1.0)
    assert row["what"] == check.what


def test_the_halving_over_beds_pairs_each_bed_with_its_own_run():
    from sandfish.experiments.dem_swim_report import over_beds

    def row(name, base, eta, base_eta, grains=1000, base_grains=1000):
        return {"name": name, "base": base, "eta": eta, "base_eta": base_eta,
                "eta_change": eta / base_eta - 1.0, "grains": grains,
                "base_grains": base_grains}

    lp4 = "sandfish-tapered-lp-4hz"
    runs = [{"name": lp4, "eta": 0.50}]
    checks = [row(f"{lp4}-exchange-half", lp4, 0.49, 0.50),
              row(f"{lp4}-seed-2", lp4, 0.48, 0.50, grains=990),
              row(f"{lp4}-seed-2-exchange-half", f"{lp4}-seed-2", 0.492, 0.48, 990, 990),
              row(f"{lp4}-seed-3", lp4, 0.52, 0.50, grains=995),
              # in another pour than its run: the spread of beds would be in its change
              row(f"{lp4}-seed-3-exchange-half", f"{lp4}-seed-3", 0.50, 0.52, 996, 995),
              # quartered, and the DEM step perturbed: not halvings at the defaults
              row(f"{lp4}-exchange-quarter", lp4, 0.45, 0.50),
              row(f"{lp4}-exchange-half-dem-dt-perturbed", f"{lp4}-exchange-half", 0.6, 0.49),
              # the smooth taper's halving: another body, not one of the staircase's beds
              row(f"{lp4}-smooth-taper-exchange-half", f"{lp4}-smooth-taper", 0.585, 0.597)]
    beds = over_beds(checks, runs)
    assert beds["halved"] == [f"{lp4}-exchange-half", f"{lp4}-seed-2-exchange-half"]
    changes = [0.49 / 0.50 - 1, 0.492 / 0.48 - 1]
    assert beds["changes"] == pytest.approx(changes)
    assert beds["mean_change"] == pytest.approx(np.mean(changes))
    assert beds["sem_change"] == pytest.approx(np.std(changes, ddof=1) / np.sqrt(2))
    # the beds of the halvings: the table's and seed 2's
    assert beds["beds_eta"] == [0.50, 0.48]
    assert beds["beds_eta_sd"] == pytest.approx(np.std([0.50, 0.48], ddof=1))
    assert over_beds(checks[:2], runs) is None


def test_the_smooth_taper_over_beds_pairs_each_bed_with_its_staircase():
    from sandfish.experiments.dem_swim_report import CHECKS, smooth_taper_over_beds

    names = [c.name for c in CHECKS if c.smooth_taper and c.base == "sandfish-tapered-lp-4hz"]
    table_bed = "sandfish-tapered-lp-4hz-smooth-taper"
    seeded = [n for n in names if "-seed-" in n]
    halved = "sandfish-tapered-lp-4hz-smooth-taper-exchange-half"  # against a smooth run
    assert table_bed in names and halved in names and len(seeded) >= 2
    by_name = {c.name: c for c in CHECKS}
    rows = [{"name": table_bed, "base": "sandfish-tapered-lp-4hz", "eta": 0.60,
             "base_eta": 0.51, "eta_change": 0.60 / 0.51 - 1.0},
            *({"name": n, "base": by_name[n].against, "eta": eta, "base_eta": base,
               "eta_change": eta / base - 1.0}
              for n, eta, base in zip(seeded, (0.58, 0.56), (0.49, 0.48), strict=True)),
            {"name": halved, "base": table_bed, "eta": 0.59, "base_eta": 0.60,
             "eta_change": 0.59 / 0.60 - 1.0}]
    beds = smooth_taper_over_beds(rows)
    assert beds["checks"] == [table_bed, *seeded[:2]]  # not the halving: its base is smooth
    assert beds["eta_mean"] == pytest.approx(0.58) and beds["eta_sd"] == pytest.approx(0.02)
    assert beds["staircase_etas"] == [0.51, 0.49, 0.48]
    assert beds["mean_change"] == pytest.approx(np.mean([0.6 / 0.51, 0.58 / 0.49,
                                                         0.56 / 0.48]) - 1.0)
    assert smooth_taper_over_beds(rows[:1] + rows[-1:]) is None  # one bed only


def test_a_check_of_another_medium_has_the_twins_of_both_rod_laws(tmp_path):
    # the table-S3 twin does not see a changed friction: the row carries the twins with the
    # changed medium's rod law and with the run's medium's DEM rod law
    from sandfish import media
    from sandfish.dem.fit import save_medium
    from sandfish.experiments.dem_swim_report import CHECKS, measure_checks

    check = next(c for c in CHECKS if c.rod_law is not None)
    assert check.grain_friction is not None
    for folder, eta in ((tmp_path / "checks" / check.name, 0.41),
                        (tmp_path / "runs" / check.base, 0.49)):
        folder.mkdir(parents=True)
        (folder / "result.json").write_text(json.dumps({
            "eta": eta, "rft_eta": 0.62, "grains": 1000, "footprint_m": [0.4, 0.2],
            "fill_height_m": 0.13, "depth": 0.0585, "dem_dt": 7e-5, "mujoco_dt": 4.7e-5,
            "exchange_interval": 2.8e-4, "wall_time_s": 10.0, "momentum_residual": 1e-14,
            "packing_near_body": 0.51}))
    (row,) = measure_checks(tmp_path / "checks", tmp_path / "runs", root=tmp_path)
    assert "rod_law_eta" not in row  # no rod-law files under this root
    plastic = media.MEDIA["plastic-6mm"]
    rougher = body_scaled(plastic, 1.5)
    (tmp_path / "docs" / "dem").mkdir(parents=True)
    save_medium(tmp_path / check.rod_law, rougher)
    save_medium(tmp_path / "docs" / "dem" / "user-plastic-lp-medium.json", plastic)
    (row,) = measure_checks(tmp_path / "checks", tmp_path / "runs", root=tmp_path)
    sc = check.point().scenario().replace(depth=0.0585)
    assert row["base_rod_law_eta"] == pytest.approx(simulate(sc).eta, rel=1e-12)
    assert row["rod_law_eta"] == pytest.approx(simulate(sc.replace(medium=rougher)).eta,
                                               rel=1e-12)
    # stronger sides, the head kept: the twin swims faster (the sides' factor, section 5)
    assert row["rod_law_eta_change"] > 0.0
    assert row["eta_change"] == pytest.approx(0.41 / 0.49 - 1.0)


def test_a_paper_mode_check_swims_in_the_papers_container(tmp_path, monkeypatch):
    from sandfish.dem import coupled
    from sandfish.experiments.dem_swim_report import CHECKS, open_run

    opened = []

    class Opened:  # what open_run asks of the coupling, without pouring a bed
        def __init__(self, scenario, mode, **options):
            opened.append((scenario, mode, coupled.plan_bed(scenario, mode)))

    monkeypatch.setattr(coupled, "DemSwim", Opened)
    check = next(c for c in CHECKS if c.mode == "paper")
    open_run(check, tmp_path / check.name)
    open_run(check.point(), tmp_path / "table")
    (scenario, mode, plan), (table_scenario, table_mode, table_plan) = opened
    assert (mode, table_mode) == ("paper", "user") and scenario == table_scenario
    # Ref: section 3 (the sandfish's container, 25 x 24 x 17 cm), as sandfish.dem.coupled has it
    assert plan.footprint == (0.25, 0.24) and plan.fill_height == 0.17
    assert table_plan.grains < plan.grains


def test_the_summary_holds_the_table_and_the_runs_in_the_papers_container(tmp_path):
    from sandfish.experiments.dem_swim_report import CHECKS, summary_runs

    paper = next(c for c in CHECKS if c.mode == "paper")
    user = next(c for c in CHECKS if c.mode == "user" and not c.smooth_taper)
    smooth = report_module.SMOOTH_TAPER_CHECKS[0]
    for folder in (tmp_path / "runs" / "b", tmp_path / "runs" / "a",
                   tmp_path / "checks" / paper.name, tmp_path / "checks" / user.name,
                   tmp_path / "checks" / smooth.name):
        folder.mkdir(parents=True)
        (folder / "result.json").write_text("{}")
    # (the checks in CHECKS' order: the smooth taper's come before the paper's container)
    assert summary_runs(tmp_path / "runs", tmp_path / "checks") == [
        tmp_path / "runs" / "a", tmp_path / "runs" / "b", tmp_path / "checks" / smooth.name,
        tmp_path / "checks" / paper.name]
