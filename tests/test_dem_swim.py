"""A MuJoCo body swimming in the DEM bed (sandfish.dem.coupled), tiny mode.

The body checks share one tiny robot bed (7 segments in 6 mm plastic, ~23,300 grains poured,
39.3 x 17.2 x 6.1 cm: room for the half cycle swum), poured once for the module and copied
into every run's folder. The drag check pours the rod drag's own tiny bed
(sandfish.dem.rod_drag.MODES["tiny"]). Slow (minutes on one core): make test-all. The first
test needs no bed.
"""

import copy
import json
import math
import shutil

import mujoco
import numpy as np
import pytest

from sandfish.cli import main as cli_main
from sandfish.dem.coupled import (
    BED_DECIMALS,
    MODES,
    BedTooSmall,
    CouplingNumerics,
    DemSwim,
    RingMeter,
    drag_segment,
    mode_table,
    plan_bed,
    swim_reach,
)
from sandfish.dem.engine import Box, DemSystem
from sandfish.dem.intruders import (
    SHAPE_BOX,
    SHAPE_CYLINDER,
    SHAPE_WEDGE,
    bodies_overlap_mask,
    closest_on_intruder,
)
from sandfish.scenario import Scenario

# Half a cycle at 1 Hz from the gait's t = 0 shape, 16 samples per cycle (62.5 ms apart).
ROBOT = Scenario("robot", cycles=0.5, transient_cycles=0.0, samples_per_cycle=16,
                 frequency=1.0)


def _pile() -> DemSystem:
    rng = np.random.default_rng(3)
    grid = np.stack(np.meshgrid(*[np.arange(8)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = grid * 3.4e-3 + np.array([3.5e-3, 3.5e-3, 4e-3]) + rng.uniform(-3e-4, 3e-4,
                                                                          grid.shape)
    rad = rng.uniform(1.4e-3, 1.6e-3, len(pos))
    system = DemSystem("glass-3mm", pos, rad, Box((0, 0, 0), (0.03, 0.03, 0.06),
                                                  walls=(True,) * 6))
    system.vel[:] = rng.uniform(-0.05, 0.05, pos.shape)
    return system


def _two_boxes_and_knuckle(system: DemSystem, velocity=(0.1, -0.05, 0.0), spin=3.0,
                           first=SHAPE_BOX, taper=0.0):
    c, s = math.cos(0.4), math.sin(0.4)
    rot_b = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    rot_k = np.array([[0, 1.0, 0], [0, 0, 1.0], [1.0, 0, 0]])
    system.set_bodies(center=[[0.010, 0.014, 0.012], [0.021, 0.016, 0.012],
                              [0.016, 0.015, 0.012]],
                      rotation=[np.eye(3), rot_b, rot_k],
                      half_extents=[[0.005, 0.002, 0.004], [0.005, 0.002, 0.004],
                                    [0.004, 0.002, 0.002]],
                      velocity=[velocity] * 3, omega=[[0, 0, spin]] * 3,
                      shape=[first, SHAPE_BOX, SHAPE_CYLINDER], taper=[taper, 0.0, 0.0])


@pytest.mark.parametrize("first, taper", [(SHAPE_BOX, 0.0), (SHAPE_WEDGE, 0.3)])
def test_kernel_momentum_balance_and_reaction(first, taper):
    # Newton's third law at the kernel: the force the boxes get is minus what the grains get,
    # (a) at one state, against the grain forces computed without the boxes, and (b) summed
    # over 200 steps of moving, turning boxes, against the kernel's own reaction sum; with a
    # box or a wedge (the smooth taper's segment) first.
    system = _pile()
    system.step(400)
    _two_boxes_and_knuckle(system, first=first, taper=taper)
    # grains deeper than half their radius inside a box are removed, the others touch
    system.remove_particles(bodies_overlap_mask(system.pos, 0.5 * system.rad, system.bodies))
    bare = copy.deepcopy(system)
    bare.set_bodies(np.zeros((0, 3)), np.zeros((0, 3, 3)), np.zeros((0, 3)), np.zeros((0, 3)),
                    np.zeros((0, 3)))
    system.step(0)  # forces at this state, boxes included
    bare.step(0)
    grain_side = (system.frc - bare.frc).sum(axis=0)
    on_boxes = system.body_load[:, :3].sum(axis=0)
    scale = np.abs(system.body_load[:, :3]).sum()
    assert scale > 1e-2, scale  # the boxes do touch grains
    np.testing.assert_allclose(on_boxes, -grain_side, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(on_boxes, -system.body_reaction, rtol=0, atol=1e-13 * scale)
    system.step(200)
    load = np.abs(system.body_load).sum()
    assert load > 1e-2, load
    residual = np.linalg.norm(system.body_load[:, :3].sum(axis=0) + system.body_reaction)
    assert residual <= 1e-13 * load, residual
    assert np.all(np.isfinite(system.pos))


def test_every_grain_touching_a_long_body_gets_its_contact():
    # The contact search tries each grain against the boxes of its cell of an x-y grid over
    # the body: every grain touching some box (found by testing all boxes, bodies_overlap_mask)
    # must feel the body, and no other grain, on a curved chain of 40 thin boxes, wedges and
    # cylinders spanning 24 grid cells along x.
    rng = np.random.default_rng(11)
    m = 40
    x = np.linspace(0.02, 0.26, m)
    y = 0.05 + 0.02 * np.sin(2 * np.pi * x / 0.12)
    yaw = np.arctan(0.02 * 2 * np.pi / 0.12 * np.cos(2 * np.pi * x / 0.12))
    rot = np.zeros((m, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1] = np.cos(yaw), -np.sin(yaw)
    rot[:, 1, 0], rot[:, 1, 1] = np.sin(yaw), np.cos(yaw)
    rot[:, 2, 2] = 1.0
    shape = np.where(np.arange(m) % 5 == 4, SHAPE_CYLINDER,
                     np.where(np.arange(m) % 5 == 2, SHAPE_WEDGE, SHAPE_BOX))
    half = np.where(shape[:, None] == SHAPE_CYLINDER, [0.003, 0.004, 0.004],
                    [0.003, 0.008, 0.004])
    taper = np.where(shape == SHAPE_WEDGE, np.where(np.arange(m) % 2 == 0, 1.5, -2.0), 0.0)
    pos = np.column_stack([rng.uniform(0.005, 0.275, 4000), rng.uniform(0.015, 0.085, 4000),
                           rng.uniform(0.004, 0.016, 4000)])
    rad = rng.uniform(1.4e-3, 1.6e-3, len(pos))
    system = DemSystem("glass-3mm", pos, rad, Box((0, 0, 0), (0.28, 0.1, 0.02),
                                                  walls=(True,) * 6))
    bare = copy.deepcopy(system)
    system.set_bodies(center=np.column_stack([x, y, np.full(m, 0.01)]), rotation=rot,
                      half_extents=half, velocity=np.zeros((m, 3)), omega=np.zeros((m, 3)),
                      shape=shape, taper=taper)
    system.step(0)
    bare.step(0)
    felt = np.any(system.frc != bare.frc, axis=1)
    touching = bodies_overlap_mask(system.pos, system.rad, system.bodies)
    assert touching.sum() > 200, touching.sum()
    np.testing.assert_array_equal(felt, touching)


def test_mode_table_grains():
    rows = {(r["mode"], r["body"]): r for r in mode_table()}
    assert rows[("paper", "sandfish")]["footprint_m"] == (0.25, 0.24)  # section 3
    assert rows[("paper", "sandfish")]["fill_height_m"] == 0.17
    # tiny beds stay small enough for tests, paper beds hold a few 1e5 grains
    assert plan_bed(ROBOT, "tiny").grains < 25_000  # 23,311: wide for the sway, long for the swim
    assert rows[("paper", "sandfish")]["grains"] > 300_000
    # a clearance bed is longer by the farthest the body can swim: a wavelength per cycle
    lo, hi = np.array(plan_bed(ROBOT, "tiny").shape_lo), np.array(plan_bed(ROBOT, "tiny").shape_hi)
    size = MODES["tiny"]["robot"]
    assert swim_reach(ROBOT) == pytest.approx(0.5 * (hi[0] - lo[0]))
    assert plan_bed(ROBOT, "tiny").footprint[0] == pytest.approx(
        hi[0] - lo[0] + swim_reach(ROBOT) + size.ahead + size.behind)
    longer = plan_bed(ROBOT.replace(cycles=1.5), "tiny").footprint[0]
    assert longer == pytest.approx(plan_bed(ROBOT, "tiny").footprint[0] + (hi[0] - lo[0]))
    assert set(MODES) == {"tiny", "user", "paper"}
    with pytest.raises(ValueError, match="mode"):
        plan_bed(ROBOT, "huge")


@pytest.mark.parametrize("mode", ["tiny", "user"])
def test_bed_margin_scales_every_clearance_and_keeps_the_body_where_it_was(mode):
    base, roomy = plan_bed(ROBOT, mode), plan_bed(ROBOT, mode, margin=1.5)
    size = MODES[mode]["robot"]
    lo, hi = np.array(base.shape_lo), np.array(base.shape_hi)
    um = 10.0 ** -BED_DECIMALS  # the plan's box is rounded to it
    assert roomy.footprint[0] == pytest.approx(
        hi[0] - lo[0] + swim_reach(ROBOT) + 1.5 * (size.ahead + size.behind), abs=um)
    assert roomy.footprint[1] == pytest.approx(hi[1] - lo[1] + 3.0 * size.side, abs=um)
    for length in (*roomy.footprint, roomy.fill_height, *base.footprint, base.fill_height):
        assert length == round(length, BED_DECIMALS)
    assert roomy.behind == pytest.approx(1.5 * size.behind)
    # the same depth below the surface, the floor farther below the body
    assert roomy.depth == base.depth
    assert roomy.fill_height - base.fill_height == pytest.approx(0.5 * size.floor, abs=2 * um)
    volume = np.prod(roomy.footprint) * roomy.fill_height / (np.prod(base.footprint)
                                                             * base.fill_height)
    assert roomy.grains / base.grains == pytest.approx(volume, rel=1e-3)
    assert plan_bed(ROBOT, mode, margin=1.0) == base


@pytest.mark.parametrize("margin, match", [(0.99, r"margin must lie in \[1, 4\], got 0.99"),
                                           (4.5, "got 4.5"), (math.nan, "margin must lie"),
                                           (True, "margin must be a real number")])
def test_bed_margin_out_of_range_is_refused_by_name(margin, match):
    with pytest.raises(ValueError, match=match):
        plan_bed(ROBOT, "user", margin=margin)


def test_paper_container_takes_no_margin():
    assert plan_bed(ROBOT, "paper", margin=1.0).footprint == tuple(
        round(v, BED_DECIMALS) for v in MODES["paper"]["robot"].container[:2])
    with pytest.raises(ValueError, match="margin must be 1 in the paper mode"):
        plan_bed(ROBOT, "paper", margin=1.5)


@pytest.mark.parametrize("mu", [-0.1, float("nan"), 10.5])
def test_grain_friction_out_of_range_is_refused_by_name(mu):
    with pytest.raises(ValueError, match=r"grain_friction must lie in \[0, 10\]"):
        DemSwim(ROBOT, "tiny", grain_friction=mu)


def test_coupling_numerics_refuse_a_fractional_exchange():
    with pytest.raises(ValueError, match="exchange_interval"):
        CouplingNumerics(exchange_interval=1.05e-4).resolve(7e-5)


@pytest.fixture(scope="module")
def robot_bed(tmp_path_factory):
    """Folder whose bed.npz is the tiny robot bed (poured by a first, empty run)."""
    d = tmp_path_factory.mktemp("robot_bed")
    DemSwim(ROBOT, "tiny", out=d)
    return d / "bed.npz"


def _run_dir(tmp_path, bed, name):
    d = tmp_path / name
    d.mkdir()
    shutil.copy(bed, d / "bed.npz")
    shutil.copy(f"{bed}.json", d / "bed.npz.json")  # its sealed record (sandfish.dem.bed)
    return d


@pytest.mark.slow
def test_robot_swims_forward_momentum_every_exchange(robot_bed, tmp_path):
    run = DemSwim(ROBOT, "tiny", out=_run_dir(tmp_path, robot_bed, "swim"))
    run.run()
    res, extra = run.result()
    # momentum: what the body gets (xfrc_applied) is minus what its segments put on the grains
    # at every exchange (largest residual over the run; measured 1.2e-14 N on ~1 N loads)
    assert extra["momentum_residual"] < 1e-11, extra["momentum_residual"]
    # every sample runs whole exchanges until MuJoCo's time (summed substep by substep, as
    # mj_step does) reaches the sample's end
    t, exchanges, sample_dt = 0.0, 0, ROBOT.duration / ROBOT.n_samples
    for k in range(1, ROBOT.n_samples + 1):
        while t < k * sample_dt - 1e-12:
            for _ in range(run.mj_substeps):
                t += run.model.opt.timestep
            exchanges += 1
    assert extra["exchanges"] == exchanges
    # the exchange does not ring (EXCHANGE_DEM_STEPS): the net force's change from one exchange
    # to the next stays well below the net force itself (measured: 0.059 N against 0.52 N)
    net = np.linalg.norm(run.segment_records()["force"][..., :2].sum(axis=1), axis=-1)
    assert 0.0 < extra["net_force_jitter"] < 0.5 * np.sqrt(np.mean(net ** 2))
    # forward along +x (measured with 10-step exchanges: 4.35 cm in half a cycle, eta 0.424;
    # the RFT on the same Scenario, sandfish.swim.simulate: 0.589)
    assert res.com[-1, 0] - res.com[0, 0] > 0.01
    assert math.isfinite(res.eta) and 0.05 < res.eta < 1.0, res.eta
    rec = run.segment_records()
    assert rec["force"].shape == (8, 7, 3) and rec["psi"].shape == (8, 7)
    # each record is the state at a sample's start, where the pose before it was taken
    np.testing.assert_array_equal(rec["time"], np.array(run.recorder.rec["time"])[:-1])
    np.testing.assert_allclose(np.linalg.norm(rec["axis"], axis=-1), 1.0, rtol=1e-12)
    assert np.all(np.isfinite(rec["force"]))
    psi = rec["psi"][np.isfinite(rec["psi"])]
    assert np.all((psi >= 0) & (psi <= math.pi / 2))
    np.testing.assert_allclose(rec["depth"][0], run.plan.depth, atol=1e-9)


@pytest.mark.slow
def test_body_at_rest_balances_and_does_not_drift(robot_bed, tmp_path):
    # servos holding the t = 0 shape, from rest, 0.25 s (4 samples)
    run = DemSwim(ROBOT, "tiny", out=_run_dir(tmp_path, robot_bed, "rest"), still=True)
    run.run(stop_after=4)
    data = run.data
    net = data.xfrc_applied[:, :2].sum(axis=0)
    loads = np.abs(run.coupling.load[:, :2]).sum()
    weight = run.model.body_subtreemass[1] * 9.81
    com = np.array(run.recorder.rec["com"])
    drift = np.linalg.norm(com[-1, :2] - com[0, :2])
    # measured: |net| 0.0009 N against 1.11 N of |segment loads| (x, y summed) and a 6.18 N
    # weight; CoM drift 0.12 mm (the servos' give) in 0.25 s
    assert np.linalg.norm(net) < 0.05 * weight, (net, loads, weight)
    assert drift < 1e-3, drift


@pytest.mark.slow
def test_determinism_and_resume(robot_bed, tmp_path):
    sc = ROBOT.replace(samples_per_cycle=64)  # 15.6 ms per sample
    a = DemSwim(sc, "tiny", out=_run_dir(tmp_path, robot_bed, "a"))
    a.run(stop_after=2)
    b = DemSwim(sc, "tiny", out=_run_dir(tmp_path, robot_bed, "b"))
    b.run(stop_after=2)
    c_dir = _run_dir(tmp_path, robot_bed, "c")
    DemSwim(sc, "tiny", out=c_dir).run(stop_after=1)  # "interrupted" after one sample
    c = DemSwim(sc, "tiny", out=c_dir)  # resumes from the checkpoint
    assert c.sample == 1
    c.run(stop_after=2)
    for other in (b, c):
        for key in a.recorder.rec:
            assert np.array_equal(np.array(a.recorder.rec[key]), np.array(other.recorder.rec[key]))
        for key, value in a.segment_records().items():
            assert np.array_equal(value, other.segment_records()[key], equal_nan=True)
        assert np.array_equal(a.system.pos, other.system.pos)
        assert np.array_equal(a.data.qpos, other.data.qpos)
    with pytest.raises(ValueError, match="another setup"):
        DemSwim(sc.replace(frequency=0.5), "tiny", out=c_dir)
    # a checkpoint of an older sandfish (no servo-saturation record) is refused, not misread
    with np.load(c_dir / "run.npz") as z:
        old = {k: z[k] for k in z.files if k != "pose_saturated"}
    np.savez(c_dir / "run.npz", **old)
    with pytest.raises(ValueError, match="older sandfish"):
        DemSwim(sc, "tiny", out=c_dir)


@pytest.mark.slow
def test_a_smooth_taper_swims_as_wedges_and_is_part_of_the_setup(tmp_path):
    # the tapered sandfish in its tiny bed, one sample with the smooth taper: its DEM bodies
    # are wedges, a run of the staircase refuses its checkpoint, and it resumes as itself
    sc = Scenario("sandfish", "glass-3mm-lp", shape="tapered", frequency=4.0, cycles=0.5,
                  transient_cycles=0.0, samples_per_cycle=16)
    d = tmp_path / "smooth"
    run = DemSwim(sc, "tiny", out=d, smooth_taper=True)
    assert np.all(run.system.bodies.shape[:50] == SHAPE_WEDGE)
    run.run(stop_after=1)
    assert run.coupling.momentum_residual < 1e-12
    with pytest.raises(ValueError, match="another setup"):
        DemSwim(sc, "tiny", out=d)
    again = DemSwim(sc, "tiny", out=d, smooth_taper=True)
    assert again.sample == 1 and np.all(again.system.bodies.shape[:50] == SHAPE_WEDGE)
    np.testing.assert_array_equal(again.system.bodies.half_extents[:50, 3], run.coupling.taper[:50])


def _plain_and_changed(tmp_path, bed, **changed):
    """The tiny robot at 64 samples a cycle: a run of table S1's medium swum 2 samples, and a
    run in the same bed with ``changed`` (DemSwim's keywords) set up, not swum; its folder."""
    sc = ROBOT.replace(samples_per_cycle=64)
    plain = DemSwim(sc, "tiny", out=_run_dir(tmp_path, bed, "plain"))
    plain.run(stop_after=2)
    changed_dir = _run_dir(tmp_path, bed, "changed")
    other = DemSwim(sc, "tiny", out=changed_dir, **changed)
    # the same bed and the same insertion: only the medium differs
    assert other.system.n == plain.system.n and other.removed == plain.removed
    return sc, plain, other, changed_dir


@pytest.mark.slow
def test_grain_friction_acts_from_the_insertion_and_is_part_of_the_setup(robot_bed, tmp_path):
    sc, plain, rough, rough_dir = _plain_and_changed(tmp_path, robot_bed, grain_friction=0.16)
    assert plain.system.mu_pp == pytest.approx(0.08) and rough.system.mu_pp == 0.16
    rough.run(stop_after=2)
    assert rough.result()[1]["mu_pp"] == 0.16 and plain.result()[1]["mu_pp"] == 0.08
    # the friction changes the grains' motion (not the walls': mu_wall stays table S1's)
    assert not np.array_equal(rough.system.pos, plain.system.pos)
    assert rough.system.mu_wall == plain.system.mu_wall
    # resumed with its friction, refused with another
    assert DemSwim(sc, "tiny", out=rough_dir, grain_friction=0.16).sample == 2
    with pytest.raises(ValueError, match="another setup"):
        DemSwim(sc, "tiny", out=rough_dir)


@pytest.mark.parametrize("flag", [0, 1, "no", None])
def test_grain_rotation_that_is_not_a_bool_is_refused_by_name(flag):
    with pytest.raises(ValueError, match="grain_rotation must be True or False"):
        DemSwim(ROBOT, "tiny", grain_rotation=flag)


@pytest.mark.slow
def test_grains_held_from_turning_stay_so_and_are_part_of_the_setup(robot_bed, tmp_path):
    sc, plain, held, held_dir = _plain_and_changed(tmp_path, robot_bed, grain_rotation=False)
    held.run(stop_after=2)
    assert np.all(held.system.inv_i == 0.0) and np.all(held.system.omg == 0.0)
    assert np.any(plain.system.omg != 0.0)  # the body turns the grains it touches
    assert held.result()[1]["grain_rotation"] is False
    assert plain.result()[1]["grain_rotation"] is True
    assert held.coupling.momentum_residual < 1e-12
    # resumed held (the checkpoint keeps it), refused as a run whose grains turn
    again = DemSwim(sc, "tiny", out=held_dir, grain_rotation=False)
    assert again.sample == 2 and np.all(again.system.inv_i == 0.0)
    with pytest.raises(ValueError, match="another setup"):
        DemSwim(sc, "tiny", out=held_dir)


@pytest.mark.slow
def test_segment_dragged_by_mujoco_matches_rod_drag():
    from sandfish.dem.rod_drag import MODES as ROD_MODES
    from sandfish.dem.rod_drag import drag_once, prepare_bed

    cfg = ROD_MODES["tiny"]
    bed = prepare_bed(cfg)
    ref = drag_once(bed, cfg, 90.0)
    # at psi = 90 the drag along x is the sides' perpendicular force plus both caps' shear
    ref_drag = ref.side_perp_N + 2 * ref.cap_par_N
    got = drag_segment(bed, cfg, 90.0)
    assert abs(got["speed_m_s"] - cfg.speed) < 0.01 * cfg.speed, got["speed_m_s"]
    assert got["momentum_residual"] < 1e-11
    # measured: 1.088 N against rod_drag's 1.084 N (+0.4 %), at 0.19987 m/s
    assert abs(got["drag_N"] - ref_drag) < 0.10 * ref_drag, (got["drag_N"], ref_drag)


@pytest.mark.slow
def test_cli_dem_swim_json(robot_bed, tmp_path, capsys):
    out = _run_dir(tmp_path, robot_bed, "cli")
    code = cli_main(["dem", "swim", "--body", "robot", "--n-segments", "7", "--medium",
                     "plastic-6mm", "--a-over-lambda", "0.2", "--frequency", "1", "--cycles",
                     "0.5", "--transient-cycles", "0", "--samples-per-cycle", "64",
                     "--stop-after", "2", "--mode", "tiny", "--out", str(out), "--json",
                     "--quiet"])
    assert code == 0
    obj = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    for key in ("eta", "v_x", "speed_per_cycle", "lambda", "grains", "steps", "wall_time_s",
                "momentum_residual", "rft_eta"):
        assert key in obj and math.isfinite(obj[key]), key
    assert obj["momentum_residual"] < 1e-11
    assert obj["limits_exceeded"] == []  # 1 Hz: below the servos' no-load speed
    assert (out / "run.npz").exists() and (out / "segments.npz").exists()
    with np.load(out / "segments.npz") as z:  # the records and the poses they belong to
        assert {"time", "force", "axis", "pose_time", "pose_joint_angles"} <= set(z.files)
    assert (out / "dem_0.npz").exists() and (out / "dem_1.npz").exists()


def test_knuckle_geometry():
    # the cylinder at each joint: on the hinge axis, between its two segments
    from sandfish.dem.coupled import Coupling, segment_geoms
    from sandfish.scenario import place_on_wave
    from sandfish.swim import bare_body

    model = bare_body(ROBOT)
    data = mujoco.MjData(model)
    place_on_wave(model, data, ROBOT.wave, ROBOT.spec.segment_lengths)
    mujoco.mj_forward(model, data)
    system = _pile()
    c = Coupling(model, data, system, segment_geoms(model), np.zeros(3), 10, 7)
    centers, rot, vel, omg = c.segment_state()
    assert centers.shape == (13, 3) and list(c.owner[7:]) == [1, 2, 3, 4, 5, 6]
    # knuckle i sits at the back end of segment i and the front end of segment i + 1
    for i in range(6):
        back = data.geom_xpos[i] - rot[i][:, 0] * model.geom_size[i, 0]
        front = data.geom_xpos[i + 1] + rot[i + 1][:, 0] * model.geom_size[i + 1, 0]
        np.testing.assert_allclose(centers[7 + i], back, atol=1e-9)
        np.testing.assert_allclose(centers[7 + i], front, atol=1e-9)
        np.testing.assert_allclose(rot[7 + i][:, 0], [0, 0, 1], atol=1e-12)


@pytest.mark.parametrize("half", [[1.2e-3, 0.96e-3, 8e-3, -0.4], [1.2e-3, 0.48e-3, 8e-3, -0.4],
                                  [1.2e-3, 5e-3, 8e-3, 0.4], [4e-3, 3e-3, 2e-3, 0.0]])
def test_the_wedges_closest_point_is_on_its_surface_and_nearest(half):
    # the tapered sandfish's second segment, its tip (a knife edge at the snout), a tail
    # segment turned the other way, and a wedge without taper (a box): the closest point lies on
    # the surface, no sampled surface point is nearer, and "inside" is the solid's
    rng = np.random.default_rng(5)
    half = np.asarray(half)
    hx, hy, hz, s = half
    u = rng.uniform(-1.0, 1.0, (6, 4000, 2))
    x = u[..., 0] * hx
    w = hy + s * x
    faces = [np.stack([x[0], w[0], u[0, :, 1] * hz], 1),
             np.stack([x[1], -w[1], u[1, :, 1] * hz], 1),
             np.stack([x[2], u[2, :, 1] * w[2], np.full(4000, hz)], 1),
             np.stack([x[3], u[3, :, 1] * w[3], np.full(4000, -hz)], 1)]
    for k, end in ((4, hx), (5, -hx)):
        faces.append(np.stack([np.full(4000, end), u[k, :, 0] * (hy + s * end),
                               u[k, :, 1] * hz], 1))
    surface = np.concatenate(faces)
    for p in rng.uniform(-1.0, 1.0, (300, 3)) * [3 * hx, 2 * (hy + abs(s) * hx), 1.3 * hz]:
        qx, qy, qz, inside, _ = closest_on_intruder(SHAPE_WEDGE, half, *p)
        q = np.array([qx, qy, qz])
        edge = [abs(qx) - hx, abs(qy) - (hy + s * qx), abs(qz) - hz]
        assert max(edge) <= 1e-15 and max(edge) >= -1e-15  # on the surface
        assert np.linalg.norm(p - q) <= np.min(np.linalg.norm(surface - p, axis=1)) + 1e-15
        solid = abs(p[0]) < hx and abs(p[1]) < hy + s * p[0] and abs(p[2]) < hz
        assert inside == solid
        if s == 0.0:  # a wedge without taper is the box
            # (the point; a face off a corner is a convention, which the bodies do not use)
            bx, by, bz, b_inside, _ = closest_on_intruder(SHAPE_BOX, half[:3], *p)
            np.testing.assert_allclose([bx, by, bz], q, rtol=0, atol=1e-17)
            assert b_inside == inside


def test_a_smooth_taper_is_the_tapered_sandfishs_widths_at_its_segments_ends():
    from sandfish.dem.coupled import Coupling, segment_geoms, taper_wedges
    from sandfish.models.sandfish import tapered_width
    from sandfish.swim import bare_body

    tapered = Scenario("sandfish", shape="tapered")
    model = bare_body(tapered)
    geoms = segment_geoms(model)
    ends = taper_wedges(tapered, model, geoms)  # local -x (tail-ward), +x (snout-ward)
    edges = np.linspace(0.0, 1.0, 51)
    np.testing.assert_allclose(ends[:, 1], 0.5 * tapered_width(edges[:-1]), atol=1e-15)
    np.testing.assert_allclose(ends[:, 0], 0.5 * tapered_width(edges[1:]), atol=1e-15)
    # the boxes are the taper's mean width over each segment: the wedges' mean where the
    # taper is linear over the segment, all but the two astride its knots (1/6 and 3/5)
    mean = ends.mean(axis=1)
    size = model.geom_size[geoms, 1]
    off = np.flatnonzero(np.abs(mean - size) > 1e-12)
    assert list(off) == [8] and abs(mean[8] - size[8]) < 0.11e-3
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    c = Coupling(model, data, _pile(), geoms, np.zeros(3), 10, 7, wedges=ends)
    assert np.all(c.shape[:50] == SHAPE_WEDGE) and np.all(c.shape[50:] == SHAPE_CYLINDER)
    np.testing.assert_allclose(c.half[:50, 1] + c.taper[:50] * c.half[:50, 0], ends[:, 1],
                               rtol=0, atol=1e-15)
    centers, rotations, vel, omg = c.segment_state()  # (the pile is smaller than the body)
    c.system.set_bodies(centers, rotations, c.half, vel, omg, c.shape, c.taper)
    assert c.system.bodies.half_extents.shape == (99, 4)
    for other in (Scenario("sandfish", shape="uniform"), ROBOT):
        with pytest.raises(ValueError, match="tapered sandfish only"):
            taper_wedges(other, bare_body(other), segment_geoms(bare_body(other)))
    with pytest.raises(ValueError, match="wedges must be"):
        Coupling(model, data, _pile(), geoms, np.zeros(3), 10, 7, wedges=ends[:, :1])


@pytest.mark.parametrize("shape, taper", [(SHAPE_BOX, 0.1), (SHAPE_CYLINDER, -0.1),
                                          (SHAPE_WEDGE, 0.5), (SHAPE_WEDGE, float("nan")),
                                          (3, 0.0)])
def test_set_bodies_refuses_a_taper_off_a_wedge_or_beyond_its_tip(shape, taper):
    system = _pile()
    # a wedge 2 x 4 mm in half length and width: |taper| <= 0.4 keeps both ends >= 0
    with pytest.raises(ValueError, match="taper|shape"):
        system.set_bodies([[0.01, 0.01, 0.01]], [np.eye(3)], [[0.005, 0.002, 0.002]],
                          [[0, 0, 0]], [[0, 0, 0]], shape=[shape], taper=[taper])


@pytest.mark.parametrize("scenario, capped", [
    (Scenario("sandfish", shape="uniform"), 6), (Scenario("sandfish", shape="tapered"), 0),
    (ROBOT, 0), (Scenario("robot", n_segments=30), 2)])
def test_no_knuckle_reaches_past_the_bodys_ends(scenario, capped):
    # a knuckle as wide as its segments, at a joint closer to an end than its radius (the
    # uniform sandfish's 2.4 mm segments, 16 mm wide; the 30-segment robot's 9.3 mm ones, 3 cm
    # wide), would stand out ahead of the head's flat face or behind the tail: its radius is cut
    # to the joint's distance to the end, the other knuckles keep the segments' half width
    from sandfish.dem.coupled import KNUCKLE_INSET, Coupling, segment_geoms
    from sandfish.swim import bare_body

    model = bare_body(scenario)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # qpos0: the straight body, head towards +x
    geoms = segment_geoms(model)
    system = _pile()
    c = Coupling(model, data, system, geoms, np.zeros(3), 10, 7)
    m = len(geoms)
    inset = KNUCKLE_INSET * float(np.min(system.rad))
    radius = c.half[m:, 1]
    anchors = data.xanchor[c.joints][:, 0]
    nose = data.geom_xpos[geoms[0], 0] + model.geom_size[geoms[0], 0]
    tail = data.geom_xpos[geoms[-1], 0] - model.geom_size[geoms[-1], 0]
    assert np.all(anchors + radius <= nose - inset + 1e-12)
    assert np.all(anchors - radius >= tail + inset - 1e-12)
    width = np.minimum(model.geom_size[geoms[:-1], 1], model.geom_size[geoms[1:], 1]) - inset
    assert int(np.sum(radius < width)) == capped
    # where uncut, the very same number as before the cut (the same bits for those bodies)
    assert np.array_equal(radius[radius >= width], width[radius >= width])


def test_a_body_at_the_beds_wall_stops_the_run():
    # the 28 cm robot over a 3 cm pile: its boxes reach past the walls; the coupling refuses
    # to place them (a swim through a wall would be reported as a swim), naming the wall
    from sandfish.cli import _what_to_change
    from sandfish.dem.coupled import Coupling, segment_geoms
    from sandfish.swim import bare_body

    model = bare_body(ROBOT)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    system = _pile()
    c = Coupling(model, data, system, segment_geoms(model), np.array([0.015, 0.015, 0.03]),
                 10, 7)
    with pytest.raises(BedTooSmall, match=r"bed's x- wall at t = 0 s"):
        c.place_bodies()
    assert "--mode" in _what_to_change(BedTooSmall("x"))


def test_dem_swim_is_a_sweep_kind_checked_up_front(monkeypatch, tmp_path):
    from sandfish.experiments import config_from_dict
    from sandfish.experiments.points import dem_swim_checkpoints, get_kind

    kind = get_kind("dem_swim")
    assert "mode" in kind.params and "stepper" not in kind.params
    with pytest.raises(ValueError, match="mode must be one of tiny, user, paper"):
        config_from_dict({"name": "bad", "base": {"kind": "dem_swim", "mode": "huge"}})
    with pytest.raises(ValueError, match="bed_margin must"):
        config_from_dict({"name": "bad", "base": {"kind": "dem_swim", "bed_margin": 0.5}})
    from sandfish.experiments import SerialExecutor, run_sweep

    monkeypatch.setenv("SANDFISH_DEM_SWIM_DIR", str(tmp_path / "refused"))
    paper_with_margin = config_from_dict({"name": "bad", "base": {
        "kind": "dem_swim", "body": "robot", "mode": "paper", "bed_margin": 2.0}})
    with pytest.raises(ValueError, match="margin must be 1 in the paper mode"):
        run_sweep(paper_with_margin, tmp_path / "store", executor=SerialExecutor(),
                  progress=False)
    assert not (tmp_path / "refused").exists()  # refused before any work
    monkeypatch.setenv("SANDFISH_DEM_SWIM_DIR", str(tmp_path / "ck"))
    assert dem_swim_checkpoints() == tmp_path / "ck"
    monkeypatch.delenv("SANDFISH_DEM_SWIM_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    assert dem_swim_checkpoints() == tmp_path / "cache" / "sandfish" / "dem-swim"


@pytest.mark.slow
def test_a_dem_swim_point_runs_through_a_sweep_and_is_reused(monkeypatch, tmp_path):
    # Half a cycle of the robot in its tiny bed (1 Hz: 0.5 s, the swim of the tests above; at
    # 2 Hz its recoil takes it within a grain of the tiny bed's side wall, BedTooSmall), one
    # point through the serial executor: its row carries the DEM eta beside simulate's RFT eta
    # at the same depth; a rerun reuses it.
    from sandfish.experiments import SerialExecutor, config_from_dict, run_sweep

    monkeypatch.setenv("SANDFISH_DEM_SWIM_DIR", str(tmp_path / "checkpoints"))
    spec = {"name": "dem-one", "seed": 0,
            "base": {"kind": "dem_swim", "body": "robot", "frequency": 1.0, "cycles": 0.5,
                     "transient_cycles": 0.0, "samples_per_cycle": 16, "mode": "tiny"},
            "grid": {"a_over_lambda": [0.2]}}
    first = run_sweep(config_from_dict(spec), tmp_path / "store", executor=SerialExecutor(),
                      progress=False)
    (row,) = first.rows
    assert row["grains"] > 5000 and abs(row["momentum_residual"]) < 1e-9
    assert math.isfinite(row["eta"]) and 0.3 < row["rft_eta"] < 0.8
    assert len(list((tmp_path / "checkpoints").iterdir())) == 1  # one folder per point
    again = run_sweep(config_from_dict(spec), tmp_path / "store", executor=SerialExecutor(),
                      progress=False)
    assert again.rows == first.rows


def test_swim_summary_collects_complete_runs_only(tmp_path):
    from sandfish.dem.swim_summary import SUMMARY_KEYS, collect, main

    def run(name, **changes):
        d = tmp_path / name
        d.mkdir()
        result = {"body": "robot", "medium": "plastic-6mm", "n_segments": 7,
                  "a_over_lambda": 0.2, "frequency": 0.5, "mode": "user", "eta": 0.3,
                  "rft_eta": 0.6, "grains": 85000, "wall_time_s": 5000.0, "depth": 0.06,
                  "samples": 72, "momentum_residual": 1e-13, "complete": True, **changes}
        (d / "result.json").write_text(json.dumps(result))
        return d

    a, b = run("n15", n_segments=15), run("n7")  # written before `shape` was recorded
    records = collect([a, b])
    assert [r["n_segments"] for r in records] == [7, 15]
    assert set(records[0]) == {*SUMMARY_KEYS, "smooth_taper"} and records[0]["shape"] == "box"
    assert records[0]["smooth_taper"] is False  # written before it was recorded
    smooth, boxes = (run(name, body="sandfish", shape="tapered", n_segments=50,
                         medium="glass-3mm-lp", frequency=4.0, smooth_taper=flag)
                     for name, flag in (("smooth", True), ("boxes", False)))
    assert [r["smooth_taper"] for r in collect([smooth, boxes])] == [False, True]
    c = run("half", complete=False, samples=30)
    with pytest.raises(ValueError, match="not complete"):
        collect([a, c])
    out = tmp_path / "summary.json"
    assert main([str(a), str(b), "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == records
    assert main([str(c), "--out", str(out)]) == 2


def test_a_grain_resting_on_the_body_over_its_joints_is_one_contact():
    # Grains resting on the straight tapered sandfish's top and side faces (overlap 2e-5 m),
    # one every 3.4 mm along the body: with the knuckles in place the body feels the same load
    # as with its boxes alone. Knuckles whose flat ends were coplanar with the top face added
    # one more contact per knuckle disc under the grain (up to 7 on this body: 8 mm radius,
    # 2.4 mm apart); knuckles as wide as the body touched a side grain near a joint.
    from sandfish.dem.coupled import Coupling, segment_geoms
    from sandfish.swim import bare_body

    scenario = Scenario("sandfish", "glass-3mm-lp", shape="tapered")
    model = bare_body(scenario)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)  # qpos0: straight, head at +x
    geoms = segment_geoms(model)
    top = float(np.max(data.geom_xpos[geoms, 2] + model.geom_size[geoms, 2]))
    x_lo = float(np.min(data.geom_xpos[geoms, 0])) + 0.004
    x_hi = float(np.max(data.geom_xpos[geoms, 0])) - 0.004
    xs = np.arange(x_lo, x_hi, 3.4e-3)
    # over the mid-body, where the height is uniform (the tapered ends are lower)
    mid = np.abs(xs - 0.5 * (x_lo + x_hi)) < 0.025
    xs = xs[mid]
    side = float(np.max(model.geom_size[geoms, 1]))  # half width
    offset = np.array([0.15, 0.05, 0.05])
    # on the top face, and on the side face half a grain apart (alternating sides)
    xs_side = xs[:-1] + 1.7e-3
    rad = np.full(len(xs) + len(xs_side), 1.5e-3)
    sign = np.where(np.arange(len(xs_side)) % 2 == 0, 1.0, -1.0)
    pos = np.concatenate([
        np.stack([xs, np.zeros_like(xs), np.full_like(xs, top + 1.5e-3 - 2e-5)], 1),
        np.stack([xs_side, sign * (side + 1.5e-3 - 2e-5), np.zeros_like(xs_side)], 1)]) + offset
    loads = []
    for knuckles in (True, False):
        system = DemSystem("glass-3mm", pos, rad, Box((0, 0, 0), (0.3, 0.1, 0.1),
                                                      walls=(True,) * 6), gravity=0.0)
        c = Coupling(model, mujoco.MjData(model), system, geoms, offset, 1, 1,
                     knuckles=knuckles)
        c.data.qpos[:] = data.qpos
        loads.append(c.exchange(None))
    with_knuckles, boxes_only = loads
    assert -boxes_only[:, 2].sum() > 0.5 * len(xs) * 1e-3  # every grain pushes down (N)
    np.testing.assert_allclose(with_knuckles[:, 2].sum(), boxes_only[:, 2].sum(), rtol=1e-12)
    # and the side grains push sideways as hard with the knuckles as without
    lateral = [np.abs(load[:, 1]).sum() for load in loads]
    assert lateral[1] > 0.5 * len(xs_side) * 1e-3
    np.testing.assert_allclose(lateral[0], lateral[1], rtol=1e-12)


def test_ring_meter_measures_a_force_that_alternates_every_exchange():
    # the ring of the explicit exchange (sandfish.dem.coupled.EXCHANGE_DEM_STEPS): a force of
    # +-A about any mean gives A, a constant force 0, and a resumed meter goes on exactly
    amplitude, mean = np.array([1.5, -2.0]), np.array([0.3, 0.1])
    meter = RingMeter()
    assert meter.rms == 0.0
    for n in range(41):
        meter.add(mean + (-1) ** n * amplitude)
    assert meter.rms == pytest.approx(np.linalg.norm(amplitude), rel=1e-12)
    steady = RingMeter()
    for _ in range(5):
        steady.add(mean)
    assert steady.rms == 0.0
    # DEM-like noise (rms s per component, uncorrelated): 0.5 sqrt(2) s per component
    rng = np.random.default_rng(0)
    noisy = RingMeter()
    for _ in range(20_000):
        noisy.add(rng.normal(0.0, 0.2, 2))
    assert noisy.rms == pytest.approx(0.5 * math.sqrt(2) * 0.2 * math.sqrt(2), rel=0.02)
    half = RingMeter()
    for n in range(20):
        half.add(mean + (-1) ** n * amplitude)
    resumed = RingMeter.from_state(half.state())
    for n in range(20, 41):
        resumed.add(mean + (-1) ** n * amplitude)
    assert resumed.rms == meter.rms and resumed.pairs == meter.pairs == 40
    assert RingMeter.from_state(RingMeter().state()).last is None
