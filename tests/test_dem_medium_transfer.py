"""A DEM swimmer read in another medium through its RFT twins (sandfish.dem.medium_transfer):
one law moved between media keeps its weight against the sides' push, whatever rod and depth it
was measured on; a medium carried into itself changes nothing; each half of a change is carried
by that half alone."""

import dataclasses
import math

import numpy as np
import pytest

from sandfish.dem.medium_transfer import carried, rod_ratios, with_law_of
from sandfish.media import ForceFit, get_medium
from sandfish.scenario import Scenario

PSI = np.linspace(0.0, math.pi / 2, 7)


def _rescaled(medium, depth_factor, length_factor, width_factor):
    """The same law on a rod of other size at another reference depth: every force times the
    depth and the area ratios (the laws are linear in both)."""
    rod = dataclasses.replace(medium.rod, length=medium.rod.length * length_factor,
                              width=medium.rod.width * width_factor)
    side_k = depth_factor * length_factor  # side area height x length
    cap_k = depth_factor * width_factor  # cap area width x height

    def scaled(fit, k):
        return ForceFit(fit.c_s * k, fit.c_f * k, fit.c_l * k, fit.gamma)

    return dataclasses.replace(medium, rod=rod,
                               reference_depth=medium.reference_depth * depth_factor,
                               side=scaled(medium.side, side_k), cap=scaled(medium.cap, cap_k))


def _thrust(medium):
    return float(medium.side_stresses(math.pi / 2)[0])


def test_a_law_moved_between_media_keeps_its_weight_against_the_sides_push():
    base, donor = get_medium("glass-3mm-lp"), get_medium("plastic-6mm")
    # the donor's law on another rod at another reference depth: the same law
    rescaled = _rescaled(donor, 1.9, 1.75, 0.8)
    for part, stresses in (("side", "side_stresses"), ("cap", "cap_stresses")):
        moved = with_law_of(base, donor, part)
        np.testing.assert_allclose(getattr(with_law_of(base, rescaled, part), stresses)(PSI),
                                   getattr(moved, stresses)(PSI), rtol=1e-12)
        # in units of each medium's push across its sides (psi 90), the donor's law
        np.testing.assert_allclose(np.array(getattr(moved, stresses)(PSI)) / _thrust(base),
                                   np.array(getattr(donor, stresses)(PSI)) / _thrust(donor),
                                   rtol=1e-12)
        # the other part is the base's own
        other = "cap_stresses" if part == "side" else "side_stresses"
        np.testing.assert_array_equal(getattr(moved, other)(PSI), getattr(base, other)(PSI))
    assert _thrust(with_law_of(base, donor, "side")) == pytest.approx(_thrust(base), rel=1e-12)
    # the ratios are stresses against stresses: the rod's size and the depth do not enter
    ratios = rod_ratios(rescaled)
    for key, value in rod_ratios(donor).items():
        assert ratios[key] == pytest.approx(value, rel=1e-12)


def test_a_part_that_is_not_a_law_is_refused():
    m = get_medium("glass-3mm-lp")
    with pytest.raises(ValueError, match="part must be one of side, cap, got 'head'"):
        with_law_of(m, m, "head")


def _uniform_sandfish():
    return Scenario("sandfish", "glass-3mm-lp", 0.22, 4.0, shape="uniform", cycles=0.5,
                    transient_cycles=0.5, depth=0.05)


def test_a_swimmer_carried_into_its_own_medium_keeps_its_eta():
    sc = _uniform_sandfish()
    m = sc.medium
    out = carried(sc, 0.41, m, m)
    assert out["twin_source"] == out["twin_to"] > 0.0
    assert out["eta"] == out["sides_only"] == out["cap_only"] == pytest.approx(0.41,
                                                                               rel=1e-12)


def test_a_stronger_end_cap_is_carried_by_the_cap_alone_and_slows_a_flat_head():
    sc = _uniform_sandfish()
    m = sc.medium
    cap = m.cap
    heavy = m.with_fits(cap=ForceFit(2 * cap.c_s, 2 * cap.c_f, 2 * cap.c_l, cap.gamma),
                        name="caps doubled")
    out = carried(sc, 0.41, m, heavy)
    assert out["sides_only"] == pytest.approx(0.41, rel=1e-12)  # the sides are the same
    assert out["cap_only"] == pytest.approx(out["eta"], rel=1e-12)
    # twice the drag on the flat head (head drag 1) against the same thrust: slower
    assert out["eta"] < 0.41 and out["twin_to"] < out["twin_source"]


@pytest.mark.parametrize("eta", [math.nan, math.inf, "0.5", None, True])
def test_an_eta_that_is_not_a_finite_number_is_refused(eta):
    m = get_medium("glass-3mm-lp")
    with pytest.raises(ValueError, match="eta must be a finite number"):
        carried(_uniform_sandfish(), eta, m, m)


def test_a_medium_twice_as_strong_everywhere_hardly_moves_the_swimmer():
    # eta is set by the laws' ratios; their overall strength enters only through the body's
    # inertia against the grains (recoil), which is small: with table S3's laws at our DEM
    # rod's strength the uniform LP 4 Hz twin swam 0.488 against 0.489 at table S3's own
    sc = _uniform_sandfish()
    m = sc.medium

    def doubled(fit):
        return ForceFit(2 * fit.c_s, 2 * fit.c_f, 2 * fit.c_l, fit.gamma)

    strong = m.with_fits(side=doubled(m.side), cap=doubled(m.cap), name="twice as strong")
    # (measured: +0.35 % here)
    assert carried(sc, 0.41, m, strong)["eta"] == pytest.approx(0.41, rel=0.01)
