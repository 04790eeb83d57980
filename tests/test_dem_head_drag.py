"""The head's drag, tapered against flat (sandfish.dem.head_drag).

The records are made by the project's RFT force (GranularForce, table S3) on the straight
sandfish gliding ahead, as a DEM swim records them: the region's force is then the RFT's, whose
faces are known (the tapered head's staircase of shoulders adds up to the flat head's face).
"""

import math

import mujoco
import numpy as np
import pytest

from sandfish.dem.head_drag import (
    HEAD_REGION,
    head_drag_ratio,
    region_force_x,
    taper_half_angle,
    wedge_drag_ratio,
)
from sandfish.granular.force import GranularForce
from sandfish.media import ForceFit, get_medium
from sandfish.models import constants as C
from sandfish.scenario import Scenario
from sandfish.swim import bare_body


def _gliding(scenario, speed=0.1, times=(0.0, 0.1, 0.2, 0.3)):
    """Records of the straight body moving at ``speed`` (m/s) along +x, its axis, under the
    RFT force of the scenario's medium and head drag, and the force's sides and caps (N)."""
    model = bare_body(scenario)
    data = mujoco.MjData(model)
    force = GranularForce(model, scenario.medium, z_surface=scenario.depth,
                          head_drag=scenario.effective_head_drag)
    data.qvel[model.jnt_dofadr[model.joint("root_x").id]] = speed
    mujoco.mj_forward(model, data)
    sf = force.forces(data)
    records = {"time": np.array(times), "force": np.repeat(sf.force[None], len(times), 0)}
    return records, sf


def _scenario(shape, head_drag=None):
    return Scenario("sandfish", "glass-3mm-lp", shape=shape, n_segments=50, depth=0.03,
                    head_drag=head_drag)


def test_the_taper_half_angle_is_the_models():
    # width 0 -> 1.6 cm over 1/6 of 12 cm (section 4.1, table S1): atan(0.8 / 2)
    assert math.degrees(taper_half_angle()) == pytest.approx(21.80, abs=0.01)
    assert C.TAPER_TIP_WIDTH == 0.0


def test_the_region_force_sums_its_segments_over_the_window():
    sc = _scenario("uniform")
    records, sf = _gliding(sc)
    records["force"] = records["force"].copy()
    records["force"][0] += 5.0  # before the window: must not count
    got = region_force_x(records, sc, 0.0, C.TAPER_HEAD_END, t_from=0.1)
    u = np.arange(50) / 50  # the segments' front ends
    assert got == pytest.approx(sf.force[u < C.TAPER_HEAD_END, 0].sum(), rel=1e-12)
    assert got < 0.0  # drag: the body moves along +x
    whole = region_force_x(records, sc, 0.0, 1.0, t_from=0.1)
    assert whole == pytest.approx(sf.force[:, 0].sum(), rel=1e-12)


@pytest.mark.parametrize("lo, hi", [(-0.1, 0.5), (0.5, 0.5), (0.2, 1.5), (0.6, 0.1)])
def test_a_region_outside_the_body_is_refused(lo, hi):
    sc = _scenario("uniform")
    records, _ = _gliding(sc)
    with pytest.raises(ValueError, match="lo, hi"):
        region_force_x(records, sc, lo, hi, 0.0)


def test_records_of_another_body_or_no_window_are_refused():
    sc = _scenario("uniform")
    records, _ = _gliding(sc)
    with pytest.raises(ValueError, match="no record"):
        region_force_x(records, sc, 0.0, 0.5, t_from=1.0)
    robot = Scenario("robot", "plastic-6mm", n_segments=7)
    with pytest.raises(ValueError, match="segments"):
        region_force_x(records, robot, 0.0, 0.5, 0.0)


@pytest.mark.parametrize("head_drag", [1.0, 0.3])
def test_the_ratio_of_rft_records_is_the_rft_faces(head_drag):
    """Gliding ahead, the RFT puts the cap law on the tapered head's tip and shoulders (their
    widths add up to the flat head's face) times the head drag, and equal sides on both: the
    ratio is (head_drag cap + sides) / (cap + sides) of the flat head's region."""
    tapered, uniform = _scenario("tapered", head_drag), _scenario("uniform", 1.0)
    rec_t, sf_t = _gliding(tapered)
    rec_u, sf_u = _gliding(uniform)
    got = head_drag_ratio(rec_t, rec_u, tapered, uniform, t_from=0.0)
    u = np.arange(50) / 50  # the segments' front ends
    head = u < HEAD_REGION
    cap, side = sf_u.cap[head, 0].sum(), sf_u.side[head, 0].sum()
    assert cap < 0.0 and side < 0.0
    # every shoulder of the staircase lies in the region, and none behind it
    assert np.sum(sf_t.cap[head, 0]) == pytest.approx(head_drag * cap, rel=1e-6)
    assert np.all(sf_t.cap[~head, 0] == 0.0) and np.all(sf_t.cap[head, 0] < 0.0)
    assert got["ratio"] == pytest.approx((head_drag * cap + side) / (cap + side), rel=1e-6)
    assert got["uniform_n"] == pytest.approx(cap + side, rel=1e-12)


def test_the_ratio_takes_the_tapered_and_the_uniform_head_in_that_order():
    tapered, uniform = _scenario("tapered"), _scenario("uniform")
    rec_t, _ = _gliding(tapered)
    rec_u, _ = _gliding(uniform)
    with pytest.raises(ValueError, match="tapered sandfish with the uniform"):
        head_drag_ratio(rec_u, rec_t, uniform, tapered, 0.0)
    backwards, _ = _gliding(uniform, speed=-0.1)
    with pytest.raises(ValueError, match="pushed forward"):
        head_drag_ratio(rec_t, backwards, tapered, uniform, 0.0)


def test_a_frictionless_taper_drags_by_its_normal_stress_per_frontal_area():
    """Without the sides' parallel law, each inclined face's drag is P_perp(a) times its
    frontal share: the ratio is P_perp(a) / P_cap(0) at any half angle."""
    lp = get_medium("glass-3mm-lp")
    frictionless = lp.with_fits(side=ForceFit(lp.side.c_s, 0.0, 0.0, lp.side.gamma))
    for a in (0.2, taper_half_angle(), 1.0):
        got = wedge_drag_ratio(frictionless, a)
        perp = frictionless.side_stresses(np.array([a]))[0][0]
        cap = frictionless.cap_stresses(np.array([0.0]))[0][0]
        assert got["ratio"] == pytest.approx(perp / cap, rel=1e-12)
        assert got["frictionless"] == pytest.approx(perp / cap, rel=1e-12)
    # the sides' friction is what a face inclined to the motion adds over a flat face
    assert wedge_drag_ratio(lp)["ratio"] > wedge_drag_ratio(lp)["frictionless"]


@pytest.mark.parametrize("bad", [0.0, -0.1, math.pi / 2, 2.0, float("nan"), True, "0.3"])
def test_a_half_angle_outside_the_open_quarter_turn_is_refused(bad):
    with pytest.raises(ValueError, match="half_angle"):
        wedge_drag_ratio(get_medium("glass-3mm-lp"), bad)
