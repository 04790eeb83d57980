"""The rod law refitted to a DEM swim's segment records (sandfish.dem.swim_law).

Records made from a known law (the table S3 rod's, or a scaled one) in the world frame, with
axes and velocities at random, must give that law back: the split into F_perp and F_par, the
area, depth and rate scalings and the head's cap share are what is checked.
"""

import numpy as np
import pytest

from sandfish.dem.swim_law import body_scaled, fit_swim_law, law_records, rod_terms
from sandfish.media import ForceFit
from sandfish.scenario import Scenario

SCENARIO = Scenario("sandfish", "glass-3mm-lp", shape="tapered", n_segments=50,
                    transient_cycles=1.0, frequency=2.0)


def _records(scenario, side: ForceFit, cap_factor: float, t_count=40, seed=0):
    rng = np.random.default_rng(seed)
    m = scenario.n_segments
    time = 0.5 + 0.01 * np.arange(t_count)  # all after the start-up cycle (0.5 s)
    heading = rng.uniform(-np.pi, np.pi, (t_count, m))
    axis = np.stack([np.cos(heading), np.sin(heading)], -1)
    direction = rng.uniform(-np.pi, np.pi, (t_count, m))
    vel = np.zeros((t_count, m, 3))
    vel[..., :2] = rng.uniform(0.01, 0.1, (t_count, m, 1)) * np.stack(
        [np.cos(direction), np.sin(direction)], -1)
    depth = rng.uniform(0.02, 0.08, (t_count, m))
    return law_records(scenario, time, axis, vel, depth, side=side, cap_factor=cap_factor)


def test_the_rod_law_comes_back_from_records_it_made():
    med = SCENARIO.medium
    law = fit_swim_law(_records(SCENARIO, med.side, 1.0), SCENARIO)
    np.testing.assert_allclose(law.side.fit.as_tuple(), med.side.as_tuple(), rtol=1e-5,
                               atol=1e-6)
    assert law.cap_factor == pytest.approx(1.0, rel=1e-9)
    assert law.perp_ratio == pytest.approx(1.0, rel=1e-6)
    assert law.side_samples == 40 * 49 and law.cap_samples == 40
    assert law.medium.name == "glass-3mm-lp-dem-swim"


def test_a_weaker_law_and_cap_are_measured_as_such():
    med = SCENARIO.medium
    weak = ForceFit(0.4 * med.side.c_s, 0.7 * med.side.c_f, 0.7 * med.side.c_l, 3.0)
    law = fit_swim_law(_records(SCENARIO, weak, 0.3, seed=1), SCENARIO)
    np.testing.assert_allclose(law.side.fit.as_tuple(), weak.as_tuple(), rtol=1e-5, atol=1e-6)
    assert law.cap_factor == pytest.approx(0.3, rel=1e-9)
    assert law.par_ratio == pytest.approx(0.7, rel=1e-6)
    np.testing.assert_allclose(law.medium.cap.as_tuple()[:3],
                               0.3 * np.array(med.cap.as_tuple()[:3]))


def test_start_up_records_and_resting_segments_are_left_out():
    rec = _records(SCENARIO, SCENARIO.medium.side, 1.0, t_count=10)
    rec["time"] = np.linspace(0.0, 0.9, 10)  # the first five lie in the start-up cycle
    rec["velocity"][7, 3] = 0.0
    terms = rod_terms(rec, SCENARIO)
    assert terms.psi.size == 5 * 50 - 1
    assert np.all(terms.time >= 0.5)


def test_records_without_the_axis_are_refused_by_name():
    rec = _records(SCENARIO, SCENARIO.medium.side, 1.0, t_count=3)
    del rec["axis"]
    with pytest.raises(ValueError, match="axis"):
        fit_swim_law(rec, SCENARIO)
    with pytest.raises(ValueError, match="min_speed"):
        rod_terms(_records(SCENARIO, SCENARIO.medium.side, 1.0, t_count=3), SCENARIO,
                  min_speed=float("nan"))


def test_the_papers_body_scaling_halves_the_sides_only():
    med = SCENARIO.medium
    half = body_scaled(med)
    np.testing.assert_allclose(half.side_forces(0.7), 0.5 * np.array(med.side_forces(0.7)))
    np.testing.assert_allclose(half.cap_forces(0.7), med.cap_forces(0.7))
    for bad in (0.0, 1.5, float("nan"), True):
        with pytest.raises(ValueError, match="factor"):
            body_scaled(med, bad)
