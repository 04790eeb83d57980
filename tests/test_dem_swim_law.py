"""The rod law refitted to a DEM swim's segment records (sandfish.dem.swim_law).

The records here are made by the project's own RFT force (GranularForce) of a known law at
random states of the tapered sandfish, as a DEM swim records them (segment velocity, axis,
depth, force; the poses): the refit must give that law back, and the rebuilt states must be
the states that made them.
"""

import mujoco
import numpy as np
import pytest

from sandfish.dem.swim_law import (
    body_scaled,
    face_corrected,
    face_factor_medium,
    fit_body_scale,
    fit_face_factor,
    fit_swim_law,
    states_of_records,
)
from sandfish.granular.force import GranularForce
from sandfish.media import ForceFit
from sandfish.scenario import Scenario
from sandfish.swim import bare_body, simulate

SCENARIO = Scenario("sandfish", "glass-3mm-lp", shape="tapered", n_segments=50,
                    transient_cycles=1.0, frequency=2.0, depth=0.05)


def records_of_states(scenario, medium, t_count=30, seed=0, start=0.5):
    """(records, poses, qpos, qvel) of ``t_count`` random states, forces of ``medium``."""
    rng = np.random.default_rng(seed)
    model = bare_body(scenario)
    data = mujoco.MjData(model)
    force = GranularForce(model, medium, z_surface=scenario.depth,
                          head_drag=scenario.effective_head_drag)
    m = force.n
    hinges = np.array([model.jnt_qposadr[model.joint(f"joint_{i}").id] for i in range(m - 1)])
    yaw = model.jnt_qposadr[model.joint("root_yaw").id]
    head = model.body("segment_0").id
    half = 0.5 * scenario.spec.segment_lengths[0]
    rec = {k: [] for k in ("time", "depth", "velocity", "force", "axis")}
    poses = {k: [] for k in ("time", "head_yaw", "joint_angles", "snout")}
    qpos, qvel = [], []
    for k in range(t_count):
        data.qpos[:] = model.qpos0
        data.qpos[:2] += rng.uniform(-0.05, 0.05, 2)
        data.qpos[yaw] = rng.uniform(-np.pi, np.pi)
        data.qpos[hinges] = rng.uniform(-0.3, 0.3, m - 1)
        data.qvel[:] = rng.uniform(-0.1, 0.1, model.nv)
        data.qvel[yaw] = rng.uniform(-2.0, 2.0)
        data.qvel[hinges] = rng.uniform(-4.0, 4.0, m - 1)
        mujoco.mj_forward(model, data)
        sf = force.forces(data)
        t = start + 0.01 * k
        axis = data.geom_xmat[force.geom_ids].reshape(-1, 3, 3)[:, :2, 0]
        rec["time"].append(t)
        rec["depth"].append(scenario.depth - data.geom_xpos[force.geom_ids, 2])
        rec["velocity"].append(sf.velocity)
        rec["force"].append(sf.force)
        rec["axis"].append(axis / np.linalg.norm(axis, axis=1)[:, None])
        x_axis = data.xmat[head].reshape(3, 3)[:, 0]
        poses["time"].append(t)
        poses["head_yaw"].append(data.qpos[yaw])
        poses["joint_angles"].append(data.qpos[hinges].copy())
        poses["snout"].append((data.xpos[head] + half * x_axis)[:2])
        qpos.append(data.qpos.copy())
        qvel.append(data.qvel.copy())
    return ({k: np.array(v) for k, v in rec.items()}, {k: np.array(v) for k, v in poses.items()},
            np.array(qpos), np.array(qvel))


def test_the_states_come_back_from_the_records():
    rec, poses, qpos, qvel = records_of_states(SCENARIO, SCENARIO.medium, t_count=5)
    states = states_of_records(rec, poses, SCENARIO)
    np.testing.assert_allclose(states.qpos, qpos, atol=1e-12)
    np.testing.assert_allclose(states.qvel, qvel, atol=1e-9)
    assert states.velocity_error < 1e-12


def test_the_rod_law_comes_back_from_records_it_made():
    med = SCENARIO.medium
    rec, poses, _, _ = records_of_states(SCENARIO, med)
    law = fit_swim_law(rec, poses, SCENARIO)
    np.testing.assert_allclose(law.side.fit.as_tuple(), med.side.as_tuple(), rtol=1e-4,
                               atol=1e-5)
    assert law.cap_factor == pytest.approx(1.0, rel=1e-6)
    assert law.perp_ratio == pytest.approx(1.0, rel=1e-5)
    np.testing.assert_allclose(law.magnitude_ratio, 1.0, rtol=1e-9)
    assert law.side_samples > 20 * 20 and law.cap_samples > 30
    assert law.medium.name == "glass-3mm-lp-dem-swim"


def test_a_weaker_law_and_cap_are_measured_as_such():
    med = SCENARIO.medium
    weak_side = ForceFit(0.4 * med.side.c_s, 0.7 * med.side.c_f, 0.7 * med.side.c_l, 3.0)
    cap = med.cap
    weak = med.with_fits(side=weak_side, cap=ForceFit(0.3 * cap.c_s, 0.3 * cap.c_f,
                                                      0.3 * cap.c_l, cap.gamma))
    rec, poses, _, _ = records_of_states(SCENARIO, weak, seed=1)
    law = fit_swim_law(rec, poses, SCENARIO)
    np.testing.assert_allclose(law.side.fit.as_tuple(), weak_side.as_tuple(), rtol=1e-4,
                               atol=1e-5)
    assert law.cap_factor == pytest.approx(0.3, rel=1e-6)
    np.testing.assert_allclose(law.medium.cap.as_tuple()[:3], 0.3 * np.array(cap.as_tuple()[:3]))


def test_start_up_records_are_left_out_and_missing_keys_named():
    rec, poses, _, _ = records_of_states(SCENARIO, SCENARIO.medium, t_count=6, start=0.0)
    with pytest.raises(ValueError, match="no record lies after"):
        fit_swim_law(rec, poses, SCENARIO)  # all six before 0.5 s, the start-up cycle
    del rec["axis"]
    with pytest.raises(ValueError, match="axis"):
        fit_swim_law(rec, poses, SCENARIO, start_time=0.0)
    with pytest.raises(ValueError, match="min_speed"):
        fit_swim_law(rec, poses, SCENARIO, min_speed=float("nan"))


def test_the_papers_body_scaling_halves_the_sides_only():
    med = SCENARIO.medium
    half = body_scaled(med)
    np.testing.assert_allclose(half.side_forces(0.7), 0.5 * np.array(med.side_forces(0.7)))
    np.testing.assert_allclose(half.cap_forces(0.7), med.cap_forces(0.7))
    for bad in (0.0, 10.5, float("nan"), True):
        with pytest.raises(ValueError, match="factor"):
            body_scaled(med, bad)


def test_the_sides_factor_that_swims_at_a_given_eta_is_found():
    robot = Scenario("robot", cycles=1.0, transient_cycles=0.5)
    target = simulate(robot.replace(medium=body_scaled(robot.medium, 0.4))).eta
    assert fit_body_scale(robot, target) == pytest.approx(0.4, abs=2e-3)
    with pytest.raises(ValueError, match="outside"):
        fit_body_scale(robot, 0.999)
    with pytest.raises(ValueError, match="eta"):
        fit_body_scale(robot, float("nan"))


def test_the_faces_factor_replaces_the_models_head_drag_on_every_leading_face():
    # the tapered sandfish's model carries head drag 0.3 (the paper's taper estimate); the
    # correction puts every leading face at the factor itself, and its medium file swum with
    # head drag 1 is the same law
    sc = SCENARIO.replace(cycles=1.0, transient_cycles=0.5)
    assert sc.head_drag == 0.3
    corrected = face_corrected(sc, 0.4)
    assert corrected.head_drag == 0.4
    np.testing.assert_allclose(corrected.medium.side_forces(0.7),
                               0.5 * np.array(sc.medium.side_forces(0.7)))
    np.testing.assert_allclose(corrected.medium.cap_forces(0.7), sc.medium.cap_forces(0.7))
    as_file = sc.replace(medium=face_factor_medium(sc.medium, 0.4), head_drag=1.0)
    assert simulate(as_file).eta == pytest.approx(simulate(corrected).eta, rel=1e-9)
    # and it is not the model's head drag times the factor: that head drags 0.3 x less
    assert simulate(sc.replace(medium=corrected.medium, head_drag=0.12)).eta > (
        simulate(corrected).eta + 0.05)
    for bad in (0.0, 10.5, float("nan"), True):
        with pytest.raises(ValueError, match="face_factor"):
            face_factor_medium(sc.medium, bad)
    for bad in (-0.1, 10.5, float("nan"), True, "0.4"):
        with pytest.raises(ValueError, match="face_factor"):
            face_corrected(sc, bad)


def test_the_faces_factor_that_swims_at_a_given_eta_is_found():
    robot = Scenario("robot", cycles=1.0, transient_cycles=0.5)
    target = simulate(face_corrected(robot, 0.7)).eta
    assert fit_face_factor(robot, target) == pytest.approx(0.7, abs=2e-3)
    with pytest.raises(ValueError, match="outside"):
        fit_face_factor(robot, 0.999)
    with pytest.raises(ValueError, match="eta"):
        fit_face_factor(robot, float("nan"))
    with pytest.raises(ValueError, match="lo"):
        fit_face_factor(robot, target, lo=-1.0)


def test_the_per_segment_comparison_sees_a_weaker_back_half():
    # the DEM forces equal the RFT's (ratio 1, same angles); scaled by 0.6 on the back half
    # of the body they show as a magnitude ratio of 0.6 there, the angles unchanged
    rec, poses, _, _ = records_of_states(SCENARIO, SCENARIO.medium, seed=2)
    same = fit_swim_law(rec, poses, SCENARIO)
    np.testing.assert_allclose(same.angle_dem, same.angle_rft, rtol=1e-9)
    m = SCENARIO.n_segments
    damped = dict(rec, force=rec["force"] * np.where(np.arange(m) >= m // 2, 0.6, 1.0)[:, None])
    law = fit_swim_law(damped, poses, SCENARIO)
    np.testing.assert_allclose(law.magnitude_ratio[m // 2:], 0.6, rtol=1e-9)
    np.testing.assert_allclose(law.magnitude_ratio[:m // 2], 1.0, rtol=1e-9)
    np.testing.assert_allclose(law.angle_dem, same.angle_dem, rtol=1e-9)


def test_side_law_ratios_compare_laws_per_unit_depth_and_area():
    import dataclasses

    from sandfish import media
    from sandfish.dem.swim_law import side_law_ratios

    lp = media.MEDIA["glass-3mm-lp"]
    assert side_law_ratios(lp, lp) == pytest.approx((1.0, 1.0), rel=1e-12)
    assert side_law_ratios(body_scaled(lp, 0.5), lp) == pytest.approx((0.5, 0.5), rel=1e-12)
    # the same forces measured twice as deep: half the law per unit depth
    deeper = dataclasses.replace(lp, reference_depth=2 * lp.reference_depth)
    assert side_law_ratios(deeper, lp) == pytest.approx((0.5, 0.5), rel=1e-12)
    # on a rod twice as long (twice the side area): half the stress
    long_rod = dataclasses.replace(lp.rod, length=2 * lp.rod.length)
    assert side_law_ratios(dataclasses.replace(lp, rod=long_rod), lp) == pytest.approx(
        (0.5, 0.5), rel=1e-12)
    # only the sides' F_par halved: F_perp kept
    half_par = lp.with_fits(side=media.ForceFit(lp.side.c_s, 0.5 * lp.side.c_f,
                                                0.5 * lp.side.c_l, lp.side.gamma))
    assert side_law_ratios(half_par, lp) == pytest.approx((1.0, 0.5), rel=1e-12)
