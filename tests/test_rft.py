"""Resistive force theory (paper section 3, 5.1, 6) against the paper's numbers."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sandfish import rft
from sandfish.targets import target

A_ANIMAL = target("rft.a_over_lambda").value  # section 3, the RFT at the animal's A/lambda


@pytest.mark.parametrize("medium, key", [("glass-3mm-lp", "rft.eta_lp_flat"),
                                         ("glass-3mm-cp", "rft.eta_cp_flat")])
def test_flat_head_eta_matches_paper(medium, key):
    # Section 3 quotes two digits, from eq. 3.5 solved on the table S3 fits. Measured: 0.655
    # (LP, rounds to 0.66) and 0.602 (CP, 0.012 above 0.59: the paper's number needs 1.06 x the
    # table S3 end-cap force, REPRODUCTION.md). 0.015 holds that measured gap, so a change of
    # the force law or the quadrature by more shows.
    eta = rft.wave_efficiency(A_ANIMAL, medium, head_drag=1.0)
    assert eta == pytest.approx(target(key).value, abs=0.015)


def test_reduced_head_drag_raises_eta_and_thrust_scaling_lowers_it():
    flat = rft.wave_efficiency(A_ANIMAL, head_drag=1.0)
    tapered = rft.wave_efficiency(A_ANIMAL, head_drag=target("rft.head_drag_reduced").value)
    half = rft.wave_efficiency(A_ANIMAL, head_drag=1.0,
                               thrust_scale=target("rft.thrust_scale").value)
    assert tapered > flat > half
    # Paper section 4.1: the reduced-head-drag RFT predicts 0.75. We get 0.794: the paper does
    # not say which reduction it used for that number (30 % of, or 30 % less than, the flat
    # drag); 0.05 covers the measured 0.044 and is recorded in REPRODUCTION.md.
    assert tapered == pytest.approx(target("rft.eta_reduced_head").value, abs=0.05)


def test_eta_rises_monotonically_over_0_to_0_6():
    # Section 5 / figure 6a: eta increases monotonically for 0 < A/lambda < 0.6.
    _, a_max = target("rft.monotonic_range").value
    a = np.linspace(0.006, a_max, 100)
    for head_drag in (1.0, 0.3, 0.0):
        eta = rft.wave_efficiency(a, head_drag=head_drag)
        assert np.all(np.diff(eta) > 0), head_drag
        assert 0 < eta[0] < 0.05 and eta[-1] < 1


@pytest.mark.parametrize("head_drag", [1.0, target("rft.head_drag_reduced").value])
def test_speed_per_cycle_optimum_near_0_2(head_drag):
    # Figure 7a: the paper's optima lie at 0.19 (RFT, flat head), 0.21 (RFT, 30 % head drag) and
    # 0.23 +- 0.01 (tapered simulation). Ours must lie in that span widened by 0.02, the spacing
    # of the paper's simulated A/lambda points near the peak. Measured 0.220 (flat) and 0.180
    # (30 %): the peak is flat (1-2 % in speed at the paper's optima, REPRODUCTION.md).
    low = target("rft.a_opt_flat").value - 0.02
    high = target("sim.a_opt").value + 0.02
    a_opt, spc = rft.optimal_a_over_lambda(head_drag=head_drag)
    assert low <= a_opt <= high
    assert spc == pytest.approx(rft.speed_per_cycle(a_opt, head_drag=head_drag))


def test_thrust_scaling_moves_optimum_up():
    # Ref: figure 7a: the 0.5-scaled RFT peaks at A/lambda = 0.27. Measured 0.273; the tolerance
    # 0.02 is the spacing of the paper's simulated A/lambda points near the peak.
    a_flat, _ = rft.optimal_a_over_lambda(head_drag=1.0)
    a_half, _ = rft.optimal_a_over_lambda(head_drag=1.0,
                                          thrust_scale=target("rft.thrust_scale").value)
    assert a_half > a_flat
    assert a_half == pytest.approx(target("rft.a_opt_half_thrust").value, abs=0.02)


def test_speed_per_cycle_is_eta_lambda_over_length():
    res = rft.solve(A_ANIMAL)
    assert res.speed_per_cycle == pytest.approx(res.eta * res.wavelength_over_length)
    # one period of a sine with A/lambda = 0.22 is 1.376 wavelengths long (elliptic integral)
    assert 1 / res.wavelength_over_length == pytest.approx(1.3762, abs=2e-4)


def test_eta_independent_of_body_scale_when_head_scales_too():
    # Forces per area are the same, so doubling every length changes nothing (depth-free RFT).
    a = rft.wave_efficiency(A_ANIMAL)
    b = rft.wave_efficiency(A_ANIMAL, body_length=0.24, body_height=0.032, body_width=0.032)
    assert a == pytest.approx(b, rel=1e-9)


def test_root_is_a_zero_of_the_net_force():
    from sandfish.media import MEDIA
    eta = rft.wave_efficiency(A_ANIMAL)
    assert abs(rft.net_forward_force(eta, A_ANIMAL, MEDIA["glass-3mm-lp"])) < 1e-10


def test_no_forward_solution_returns_zero():
    # A head so draggy that even standing still the body cannot push it: eta = 0, no NaN.
    assert rft.wave_efficiency(0.05, head_drag=100.0) == 0.0


class TestAnalyticRegions:
    """Section 5.1 / supplement eqs. 9, 13, 19 with table S2 against the numerical RFT."""

    def test_region_1_is_quadratic_and_same_order_as_numerical(self):
        a = np.array([0.02, 0.03, 0.04, 0.05])
        analytic = rft.analytic_wave_efficiency(a, 1)
        numerical = rft.wave_efficiency(a, head_drag=0.0)  # the analysis neglects head drag
        # eq. 5.2 is exactly quadratic
        np.testing.assert_allclose(analytic / a**2, analytic[0] / a[0] ** 2)
        # Both rise with positive curvature (the paper's "quadratic" region 1).
        assert np.all(np.diff(numerical, 2) > 0)
        # Region 1's stated approximations (theta ~ 0, psi ~ pi/2, |I| and I^2 replaced by their
        # cycle means, and table S2's secant C_par = 0.27 N/cm^2 where eq. 20's tangent at
        # 90 deg is 0.36) are crude: measured ratio analytic/numerical 1.40 at A/lambda = 0.05,
        # 2.36 at 0.03, growing toward 0 because the averaged eta/|I| term overweights the body
        # near the wave crests. We assert the measured band so a change of either shows.
        ratio = analytic / numerical
        assert 1.2 < ratio[-1] < 1.6
        assert np.all(np.diff(ratio) < 0)

    def test_region_2_and_3_agree_with_numerical(self):
        # Region 2 uses a first-order Taylor expansion the supplement calls "relatively poor":
        # measured deviation -18 % .. +19 % over 0.08-0.12; at the region's centre 0.1, 4 %.
        assert rft.analytic_wave_efficiency(0.1, 2) == pytest.approx(
            rft.wave_efficiency(0.1, head_drag=0.0), rel=0.06)
        # Region 3 (theta ~ pi/2, psi ~ 0): measured within 11 % at 0.2 and 1.6 % at 0.6.
        for a, tol in ((0.2, 0.12), (0.4, 0.04), (0.6, 0.03)):
            assert rft.analytic_wave_efficiency(a, 3) == pytest.approx(
                rft.wave_efficiency(a, head_drag=0.0), rel=tol)

    def test_region_bounds_are_the_papers(self):
        # Section 5.1: region 2 spans 0.05 < A/lambda < 0.15, region 1 below, region 3 above.
        low, high = target("rft.region_2").value
        assert rft.REGION_BOUNDS[2] == (low, high)
        assert rft.REGION_BOUNDS[1][1] == low and rft.REGION_BOUNDS[3][0] == high

    def test_bad_region(self):
        with pytest.raises(ValueError, match="region"):
            rft.analytic_wave_efficiency(0.1, 4)


@pytest.mark.parametrize("kwargs, name", [
    (dict(a_over_lambda=0.0), "a_over_lambda"),
    (dict(a_over_lambda=1.0), "a_over_lambda"),
    (dict(a_over_lambda=-0.2), "a_over_lambda"),
    (dict(a_over_lambda=0.2, medium="mud"), "medium"),
    (dict(a_over_lambda=0.2, head_drag=-0.1), "head_drag"),
    (dict(a_over_lambda=0.2, thrust_scale=0.0), "thrust_scale"),
    (dict(a_over_lambda=float("nan")), "a_over_lambda"),
])
def test_bad_input_names_the_parameter(kwargs, name):
    with pytest.raises(ValueError, match=name):
        rft.wave_efficiency(**kwargs)


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "sandfish.cli", *args], capture_output=True,
                          text=True)


def test_cli_eta_json():
    out = _cli("rft", "eta", "--medium", "glass-3mm-cp", "--a-over-lambda", "0.22", "--json")
    assert out.returncode == 0, out.stderr
    obj = json.loads(out.stdout)
    assert {"eta", "speed_per_cycle", "a_over_lambda", "medium"} <= set(obj)
    assert obj["eta"] == pytest.approx(rft.wave_efficiency(0.22, "glass-3mm-cp"))


@pytest.mark.parametrize("args", [
    ("rft", "eta", "--a-over-lambda", "1.5"),
    ("rft", "eta", "--medium", "mud"),
    ("rft", "eta", "--head-drag", "-2"),
])
def test_cli_bad_input_exits_2_with_one_line(args):
    out = _cli(*args)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1, out.stderr


def test_cli_curve_writes_png_and_csv(tmp_path):
    png, csv = tmp_path / "f.png", tmp_path / "f.csv"
    out = _cli("rft", "curve", "--out", str(png), "--csv", str(csv), "--points", "20")
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    lines = csv.read_text().splitlines()
    assert len(lines) == 21 and lines[0].startswith("a_over_lambda")
    assert not list(tmp_path.glob(".*tmp"))  # atomic write left no temporary file


def test_cli_reads_a_medium_file(tmp_path):
    # a medium JSON as `sandfish dem fit` writes it feeds the RFT directly
    from sandfish.dem import save_medium
    from sandfish.media import MEDIA

    path = tmp_path / "cp.json"
    save_medium(path, MEDIA["glass-3mm-cp"])
    out = _cli("rft", "eta", "--medium-file", str(path), "--json")
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["eta"] == pytest.approx(rft.wave_efficiency(0.22,
                                                                              "glass-3mm-cp"))
    missing = _cli("rft", "eta", "--medium-file", str(tmp_path / "none.json"))
    assert missing.returncode == 2 and "medium_file" in missing.stderr
