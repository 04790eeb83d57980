"""A medium is physically valid or refused, on every path that builds one (sandfish/media.py).

Valid (supplement eq. 20 on the reference rod): every force resistive, F_perp >= 0 and
F_par >= 0 for psi in [0, pi/2] on the sides and the end cap; constants finite; rod sizes and
reference depth finite and > 0; packing in (0, 1); a side force that is not zero everywhere.
Paths: the presets, ``Medium`` itself, ``medium_from_table`` (fits), ``sandfish.dem.load_medium``
(JSON files), and the CLI (``sandfish rft eta --medium-file``). Property tests draw eq. 20
constants and JSON mutations with hypothesis; the resistance of an accepted medium is checked
on a grid of its own (not the one media.py uses) plus drawn angles.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sandfish import media
from sandfish.cli import main as cli_main
from sandfish.dem.fit import load_medium, save_medium
from sandfish.media import MEDIA, ForceFit, Medium

ROD = media.ROD_3MM
CHECK_PSI = np.concatenate([np.linspace(0.0, math.pi / 2, 4099),
                            math.pi / 2 - np.logspace(-12, -1, 45), np.logspace(-12, -1, 45)])

# constants of every sign and scale: zeros, the table S3 range, tiny and huge values
constant = st.one_of(
    st.sampled_from([0.0, -0.0, 1.0, -1.0, 2.30, -1.74, -23.0, 1e-12, -1e-12]),
    st.floats(-60.0, 60.0, allow_nan=False),
    st.floats(-1e6, 1e6, allow_nan=False),
)
fits = st.builds(ForceFit, constant, constant, constant, constant)


def _resistive(fit: ForceFit, psi: np.ndarray, round_off: bool = True) -> bool:
    """F_perp, F_par >= 0 at the law's angles ``psi``, by direct evaluation (to round-off, or
    strictly with ``round_off=False``)."""
    tol = 1e-12 * (abs(fit.c_s) + abs(fit.c_f) + abs(fit.c_l)) if round_off else 0.0
    return bool(np.all(fit.perpendicular(psi) >= -tol) and np.all(fit.parallel(psi) >= -tol))


def _medium(side: ForceFit, cap: ForceFit, **kw) -> Medium:
    return Medium("drawn", side, cap, ROD, 0.6, **kw)


@settings(max_examples=400, deadline=None)
@given(side=fits, cap=fits, extra_psi=st.lists(st.floats(0.0, math.pi / 2), max_size=8))
def test_drawn_constants_give_a_resistive_medium_or_a_value_error(side, cap, extra_psi):
    psi = np.concatenate([CHECK_PSI, extra_psi])
    try:
        med = _medium(side, cap)
    except ValueError as err:
        msg = str(err)
        assert "medium 'drawn'" in msg
        # refused for a reason that holds: a non-resistive surface (named) or a zero side
        if "zero at every psi" in msg:  # no force at all, or no lateral (F_perp) resistance
            assert side.perpendicular(math.pi / 2) == 0  # its largest value (C_S, gamma >= 0)
        else:
            surface = "side" if msg.startswith("medium 'drawn': side") else "cap"
            fit = side if surface == "side" else cap
            convention = fit.c_s < 0 or fit.gamma < 0
            near_pi_2 = fit.c_f < 0  # F_par ~ C_F (pi/2 - psi): negative just below pi/2
            assert convention or near_pi_2 or not _resistive(fit, psi, round_off=False), msg
        return
    # accepted: the forces oppose the motion at every angle, sides and cap, through Medium's API
    f_perp, f_par = med.side_forces(psi)
    c_n, c_s = med.cap_forces(psi)
    tol = 1e-12 * sum(abs(c) for f in (side, cap) for c in (f.c_s, f.c_f, f.c_l))
    assert np.all(f_perp >= -tol) and np.all(f_par >= -tol)
    assert np.all(c_n >= -tol) and np.all(c_s >= -tol)
    assert np.max(f_perp) > 0  # lateral resistance: something to swim against


@settings(max_examples=200, deadline=None)
@given(c_s=st.floats(0, 100), gamma=st.floats(0, 100), c_f=st.floats(0, 100),
       c_l_fraction=st.floats(-1.0, 100.0))
def test_every_resistive_law_is_accepted(c_s, gamma, c_f, c_l_fraction):
    # eq. 20 is resistive for C_S, gamma, C_F >= 0 and C_L >= -C_F (F_par(0) = C_F + C_L >= 0):
    # no such law may be refused, unless its side F_perp is zero everywhere (C_S gamma = 0)
    fit = ForceFit(c_s, c_f, max(c_l_fraction * c_f, -c_f), gamma)
    assert _resistive(fit, CHECK_PSI)
    if fit.perpendicular(math.pi / 2) == 0:  # C_S gamma = 0 (or below the smallest double)
        with pytest.raises(ValueError, match="zero at every psi"):
            _medium(fit, fit)
    else:
        _medium(fit, fit)


def test_presets_validate_and_are_resistive():
    for med in MEDIA.values():
        assert dataclasses.replace(med) == med  # construction re-runs every check
        for fit in (med.side, med.cap):
            assert fit.resistance_problem("side") is None and _resistive(fit, CHECK_PSI)


def test_the_pushing_side_law_is_refused_with_where_and_why():
    side = dataclasses.replace(MEDIA["glass-3mm-lp"].side, c_f=-23.0)
    with pytest.raises(ValueError) as err:
        MEDIA["glass-3mm-lp"].with_fits(side=side, name="pushy")
    msg = str(err.value)
    assert msg.startswith("medium 'pushy': side force F_par is negative (-24.7 N) at psi = 0 rad")
    assert "must oppose the motion" in msg


@pytest.mark.parametrize("surface", ["side", "cap"])
@pytest.mark.parametrize("key,value,words", [
    ("c_s", -1.0, "C_S is negative"), ("gamma", -0.5, "gamma is negative"),
    ("c_f", -0.1, "F_par is negative"), ("c_l", -50.0, "F_par is negative"),
    ("c_s", math.nan, "must be finite"), ("c_f", math.inf, "must be finite"),
    ("gamma", 1e200, "must be finite with"), ("c_l", "1.0", "must be a real number"),
    ("c_s", True, "must be a real number"),
])
def test_bad_constants_name_the_surface_and_the_failure(surface, key, value, words):
    base = MEDIA["plastic-6mm"]
    with pytest.raises(ValueError, match=words) as err:
        base.with_fits(**{surface: dataclasses.replace(getattr(base, surface), **{key: value})})
    if "ForceFit" not in str(err.value):
        assert str(err.value).startswith(f"medium 'plastic-6mm': {surface}")


def test_cap_message_gives_the_velocity_angle_not_the_laws():
    # the cap law is evaluated at pi/2 - psi: C_F + C_L < 0 fails at the law's angle 0, which is
    # psi = pi/2 (the rod moving sideways)
    cap = ForceFit(1.0, 1.0, -2.0, 1.0)
    with pytest.raises(ValueError, match=r"cap force F_par is negative \(-1 N\) at psi = 1.571"):
        _medium(MEDIA["glass-3mm-lp"].side, cap)


def test_zero_medium_is_an_error():
    zero = ForceFit(0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="zero at every psi"):
        _medium(zero, zero)
    with pytest.raises(ValueError, match="side force F_perp is zero at every psi"):
        _medium(ForceFit(5.0, 1.0, 0.0, 0.0), MEDIA["glass-3mm-lp"].cap)  # gamma 0: no F_perp
    _medium(MEDIA["glass-3mm-lp"].side, zero)  # no end-cap drag is allowed (head_drag = 0)


@pytest.mark.parametrize("field,value", [
    ("volume_fraction", 0.0), ("volume_fraction", 1.0), ("volume_fraction", math.nan),
    ("volume_fraction", "0.6"), ("reference_depth", 0.0), ("reference_depth", -0.01),
    ("reference_depth", math.inf), ("reference_depth", math.nan), ("name", ""), ("name", 3),
    ("grains", "glass-3mm"), ("side", (1, 1, 0, 1)), ("rod", (0.01, 0.01, 0.04)),
])
def test_bad_medium_fields_are_refused_by_name(field, value):
    with pytest.raises(ValueError, match=field if field != "name" else "name"):
        dataclasses.replace(MEDIA["glass-3mm-lp"], **{field: value})


@pytest.mark.parametrize("dim", ["width", "height", "length"])
@pytest.mark.parametrize("value", [0.0, -0.016, math.nan, math.inf, None])
def test_bad_rod_sizes_are_refused(dim, value):
    with pytest.raises(ValueError, match=f"rod.{dim} must be a finite length > 0 m"):
        dataclasses.replace(ROD, **{dim: value})


# --- medium_from_table: documented format, clear errors, validated fits ----------------------

def _tables(med: Medium, n: int = 9):
    psi = np.linspace(0, math.pi / 2, n)
    return (psi, *med.side_forces(psi)), (psi, *med.cap_forces(psi))


def test_medium_from_table_rows_instead_of_columns_is_explained():
    side, cap = _tables(MEDIA["glass-3mm-cp"])
    rows = np.column_stack(side)  # (9, 3): one row per angle
    with pytest.raises(ValueError, match=r"side_table .*looks like rows.*rows\.T"):
        media.medium_from_table("m", rows, cap, ROD, 0.6)
    with pytest.raises(ValueError, match="cap_table must be a .psi, F_perp, F_par. triple"):
        media.medium_from_table("m", side, {"psi": side[0]}, ROD, 0.6)
    with pytest.raises(ValueError, match="cap_table must be .* of one length"):
        media.medium_from_table("m", side, (side[0], side[1][:-1], side[2]), ROD, 0.6)


def test_medium_from_table_refuses_a_table_that_pushes():
    side, cap = _tables(MEDIA["glass-3mm-cp"])
    pushing = (side[0], side[1], -1.0 - side[2])  # axial force along the motion everywhere
    with pytest.raises(ValueError, match="medium 'm': side force F_par is negative"):
        media.medium_from_table("m", pushing, cap, ROD, 0.6)


# --- JSON files: sandfish.dem.load_medium -----------------------------------------------------

def _medium_json(med: Medium = MEDIA["glass-3mm-lp"]) -> dict:
    return {"name": med.name, "side": dataclasses.asdict(med.side),
            "cap": dataclasses.asdict(med.cap), "rod": dataclasses.asdict(med.rod),
            "volume_fraction": med.volume_fraction, "reference_depth": med.reference_depth,
            "grains": med.grains.name if med.grains else None}


def test_presets_round_trip_through_json(tmp_path):
    for name, med in MEDIA.items():
        path = save_medium(tmp_path / f"{name}.json", med, source="table S3")
        back = load_medium(path)
        assert back == dataclasses.replace(med, regions=None)
        assert json.loads(path.read_text())["metadata"] == {"source": "table S3"}


@pytest.mark.parametrize("mutate,words", [
    (lambda d: d.update(colour="red"), "unknown key 'colour'"),
    (lambda d: d["side"].update(c_x=1.0), "unknown key 'side.c_x'"),
    (lambda d: d["rod"].update(depth=1.0), "unknown key 'rod.depth'"),
    (lambda d: d.pop("reference_depth"), "missing key 'reference_depth'"),
    (lambda d: d["cap"].pop("gamma"), "missing key 'cap.gamma'"),
    (lambda d: d["side"].update(c_s="5.57"), "side.c_s must be a number"),
    (lambda d: d.update(grains="sand"), "grains must be one of"),
    (lambda d: d.update(side=[1, 2, 3, 4]), "side must be an object"),
    (lambda d: d["side"].update(c_f=-23.0), "side force F_par is negative"),
    (lambda d: d["rod"].update(width=0), "rod.width must be a finite length"),
])
def test_bad_medium_files_name_the_key_and_the_file(tmp_path, mutate, words):
    data = _medium_json()
    mutate(data)
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    with pytest.raises(ValueError, match=words) as err:
        load_medium(path)
    assert str(err.value).startswith(f"{path}: ")


def test_non_json_and_nan_files_are_errors(tmp_path):
    path = tmp_path / "m.json"
    path.write_text("{not json")
    with pytest.raises(ValueError, match="not a readable medium JSON file"):
        load_medium(path)
    path.write_text(json.dumps(_medium_json()).replace("0.076", "NaN"))
    with pytest.raises(ValueError, match="reference_depth must lie in"):
        load_medium(path)


json_values = st.recursive(
    st.none() | st.booleans() | st.floats(allow_nan=True, allow_infinity=True) | st.integers()
    | st.text(max_size=4), lambda inner: st.lists(inner, max_size=3)
    | st.dictionaries(st.text(max_size=4), inner, max_size=3), max_leaves=6)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.lists(st.sampled_from(["name", "side", "cap", "rod", "volume_fraction",
                                      "reference_depth", "grains", "c_s", "c_f", "c_l",
                                      "gamma", "width", "length", "extra"]), min_size=1,
                     max_size=2),
       value=json_values, drop=st.booleans())
def test_mutated_medium_json_loads_valid_or_raises_value_error(tmp_path_factory, path, value,
                                                               drop):
    data = _medium_json()
    node = data
    for key in path[:-1]:
        node = node.get(key) if isinstance(node, dict) else None
    if isinstance(node, dict):
        if drop:
            node.pop(path[-1], None)
        else:
            node[path[-1]] = value
    file = tmp_path_factory.mktemp("m") / "m.json"
    file.write_text(json.dumps(data))
    try:
        med = load_medium(file)
    except ValueError as err:
        assert str(err).startswith(f"{file}: ")
        return
    for fit in (med.side, med.cap):
        assert _resistive(fit, CHECK_PSI)


# --- the CLI: a degenerate medium is one line on stderr and exit status 2 ---------------------

@pytest.mark.parametrize("side", [(5.57, -23.0, -1.74, 1.93), (0.0, 0.0, 0.0, 0.0),
                                  (-5.57, 2.3, -1.74, 1.93)])
@pytest.mark.parametrize("command", [["rft", "eta", "--json"], ["rft", "optimum", "--json"],
                                     ["swim", "--inertia-free", "--json"]])
def test_cli_refuses_degenerate_media_in_one_line(tmp_path, capsys, side, command):
    data = _medium_json()
    data["side"] = dict(zip(("c_s", "c_f", "c_l", "gamma"), side, strict=True))
    if side == (0.0, 0.0, 0.0, 0.0):
        data["cap"] = data["side"]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    assert cli_main([*command, "--medium-file", str(path)]) == 2
    out = capsys.readouterr()
    assert out.out == ""
    assert len(out.err.strip().splitlines()) == 1 and "side" in out.err
