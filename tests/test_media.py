"""The media constants and force laws (supplement eq. 20, tables S1-S3)."""

import math

import numpy as np
import pytest

from sandfish import media
from sandfish.media import MEDIA, ForceFit, fit_force_law, get_medium


def test_presets_exist_with_their_rods():
    assert set(MEDIA) == {"glass-3mm-lp", "glass-3mm-cp", "plastic-6mm"}
    assert MEDIA["glass-3mm-lp"].rod.length == pytest.approx(0.04)
    assert MEDIA["plastic-6mm"].rod.length == pytest.approx(0.07)
    assert MEDIA["glass-3mm-lp"].volume_fraction == 0.60
    assert MEDIA["glass-3mm-cp"].volume_fraction == 0.62
    assert MEDIA["glass-3mm-lp"].grains.restitution == 0.88


def test_side_stress_at_90_degrees_matches_table_s2_region_1():
    # Table S2's region-1 constant perpendicular stress (0.79 N/cm^2) is the psi ~ 90 deg value of
    # the table S3 LP side fit: 5.57 N sin(atan 1.93) / 6.4 cm^2 = 0.773 N/cm^2. Two independent
    # tables of the paper agree to 3 %, which also confirms the reference area b * d.
    p_perp, _ = MEDIA["glass-3mm-lp"].side_stresses(math.pi / 2)
    assert p_perp / 1e4 == pytest.approx(0.79, rel=0.03)


def test_force_laws_shape():
    m = MEDIA["glass-3mm-lp"]
    psi = np.linspace(0, math.pi / 2, 91)
    f_perp, f_par = m.side_forces(psi)
    assert f_perp[0] == 0.0 and np.all(np.diff(f_perp) > 0)  # rises to its max at 90 deg
    assert f_par[-1] == pytest.approx(0.0, abs=1e-12)  # no axial force when moving sideways
    cap_n, cap_s = m.cap_forces(psi)
    assert cap_n[0] > cap_n[-1] == pytest.approx(0.0, abs=1e-12)  # the cap leads when axial
    assert cap_s[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("bad", [-0.1, math.pi / 2 + 0.01, float("nan")])
def test_psi_out_of_range_is_rejected(bad):
    with pytest.raises(ValueError, match="psi"):
        MEDIA["glass-3mm-lp"].side_forces(bad)


def test_unknown_medium_names_the_choices():
    with pytest.raises(ValueError, match="glass-3mm-lp"):
        get_medium("sand")


def test_depth_factor_linear_and_zero_above_surface():
    m = MEDIA["glass-3mm-lp"]
    assert m.depth_factor(m.reference_depth) == pytest.approx(1.0)
    assert m.depth_factor(2 * m.reference_depth) == pytest.approx(2.0)
    assert m.depth_factor(-0.01) == 0.0


@pytest.mark.parametrize("surface", ["side", "cap"])
def test_fit_recovers_known_constants_from_noisy_table(surface):
    rng = np.random.default_rng(7)
    truth = MEDIA["glass-3mm-cp"].cap if surface == "cap" else MEDIA["glass-3mm-cp"].side
    psi = np.linspace(0, math.pi / 2, 10)
    arg = math.pi / 2 - psi if surface == "cap" else psi
    noise = 0.01 * truth.c_s * 0.1
    fp = truth.perpendicular(arg) + rng.normal(0, noise, psi.size)
    fa = truth.parallel(arg) + rng.normal(0, noise, psi.size)
    rep = fit_force_law(psi, fp, fa, surface=surface)
    # With 0.1 % noise the residual is noise-sized and the curves are recovered; the individual
    # constants C_F, C_L are correlated, so compare the fitted forces, not the constants.
    assert rep.rms_residual < 3 * noise
    grid = np.linspace(0, math.pi / 2, 50)
    garg = math.pi / 2 - grid if surface == "cap" else grid
    np.testing.assert_allclose(rep.fit.perpendicular(garg), truth.perpendicular(garg),
                               atol=0.01 * truth.c_s)
    assert rep.r_squared > 0.999


def test_fit_rejects_bad_tables():
    with pytest.raises(ValueError, match="at least 4"):
        fit_force_law([0.1, 0.2], [1, 2], [1, 2])
    with pytest.raises(ValueError, match="surface"):
        fit_force_law([0.1, 0.2, 0.3, 0.4], [1] * 4, [1] * 4, surface="top")


def test_medium_from_table_round_trip():
    truth = MEDIA["plastic-6mm"]
    psi = np.linspace(0, math.pi / 2, 8)
    side = (psi, *truth.side_forces(psi))
    cap = (psi, *truth.cap_forces(psi))
    med, side_rep, cap_rep = media.medium_from_table("mine", side, cap, truth.rod, 0.6)
    assert side_rep.rms_residual < 1e-6 and cap_rep.rms_residual < 1e-6
    np.testing.assert_allclose(med.side_forces(psi), truth.side_forces(psi), atol=1e-6)


def test_invalid_medium_constants_rejected():
    with pytest.raises(ValueError, match="volume_fraction"):
        media.Medium("x", ForceFit(1, 1, 0, 1), ForceFit(1, 1, 0, 1), media.ROD_3MM, 1.5)


def test_a_resistive_fit_keeps_the_force_opposing_the_motion():
    # F_par measured with a push-back near psi = 90 deg: the free fit follows it (C_F < 0),
    # the resistive fit stays at C_F >= 0 and C_F + C_L >= 0 and so makes a valid Medium
    psi = np.linspace(0.0, np.pi / 2, 40)
    truth = ForceFit(3.4, -0.08, 0.35, 0.93)
    f_perp, f_par = truth.perpendicular(psi), truth.parallel(psi)
    free = fit_force_law(psi, f_perp, f_par, "side")
    assert free.fit.resistance_problem("side") is not None
    held = fit_force_law(psi, f_perp, f_par, "side", resistive=True)
    assert held.fit.resistance_problem("side") is None
    assert held.fit.c_f >= 0.0 and held.fit.c_f + held.fit.c_l >= 0.0
    assert held.rms_residual < 0.05
    # where the free optimum is resistive the constraint changes nothing
    med = MEDIA["glass-3mm-lp"]
    p, a = med.side_forces(psi)
    np.testing.assert_allclose(fit_force_law(psi, p, a, "side", resistive=True).fit.as_tuple(),
                               med.side.as_tuple(), rtol=1e-6, atol=1e-8)
