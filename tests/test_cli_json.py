"""Every ``--json`` output is strict JSON (RFC 8259: no NaN, no Infinity): cli/strict_json.py.

A quantity that cannot be measured is an error (one line on stderr, exit status 2) or ``null``
with a ``*_reason`` field, never ``NaN``. The commands with ``--json``: ``rft eta``,
``rft optimum``, ``dem collide``, ``dem fit``, ``bench`` (``swim`` has its own strict dumps).
The slow computations (DEM collision, bench timings) are replaced by results carrying NaN.
"""

from __future__ import annotations

import importlib
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandfish.cli import main as cli_main
from sandfish.cli.strict_json import dumps, first_non_finite
from sandfish.media import MEDIA


def strict_loads(text: str):
    """json.loads that refuses NaN, Infinity and -Infinity (as strict parsers do)."""
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")
    return json.loads(text, parse_constant=refuse)


values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.text(max_size=3)
    | st.floats(allow_nan=True, allow_infinity=True),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner,
                                                                max_size=3), max_leaves=8)


@settings(max_examples=300, deadline=None)
@given(obj=values)
def test_dumps_is_strict_or_names_the_non_finite_value(obj):
    try:
        text = dumps(obj, "test")
    except ValueError as err:
        key, value = first_non_finite(obj)
        assert not math.isfinite(value) and f"test: {key} is" in str(err)
        return
    assert first_non_finite(obj) is None
    assert strict_loads(text) == obj


def test_first_non_finite_gives_the_key_path():
    assert first_non_finite({"a": [1.0, {"b": math.inf}]}) == ("a[1].b", math.inf)
    assert first_non_finite(np.float64("nan")) is not None  # numpy floats are floats
    assert first_non_finite({"a": 1, "b": "nan"}) is None


@pytest.mark.parametrize("argv", [["rft", "eta", "--json"],
                                  ["rft", "eta", "--json", "--medium", "plastic-6mm",
                                   "--a-over-lambda", "0.6", "--head-drag", "0"],
                                  ["rft", "optimum", "--json", "--thrust-scale", "0.5"]])
def test_rft_json_is_strict(capsys, argv):
    assert cli_main(argv) == 0
    out = strict_loads(capsys.readouterr().out)
    assert all(math.isfinite(v) for v in out.values() if isinstance(v, float))


def test_rft_optimum_without_forward_motion_is_an_error(capsys):
    # a head drag of 10 flat heads against 1/1000 of the body's thrust: eq. 3.5 has no forward
    # solution at any A/lambda, so speed per cycle is 0 everywhere and no optimum exists
    weak = ["--thrust-scale", "1e-3", "--head-drag", "10"]
    assert cli_main(["rft", "optimum", "--json", *weak]) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.strip().splitlines()) == 1
    assert "no forward motion" in out.err
    assert cli_main(["rft", "eta", "--json", *weak]) == 0  # eta = 0 at one A/lambda: a fact
    assert strict_loads(capsys.readouterr().out)["eta"] == 0.0


def test_dem_collide_with_an_unmeasurable_value_is_an_error(monkeypatch, capsys):
    collide_module = importlib.import_module("sandfish.dem.collide")  # the module, not the function

    def fake(preset, speed, diameter, dt):
        return collide_module.CollisionResult(preset, 3e-3, speed, 1e-5, math.nan, 1e-4, 0.01)

    monkeypatch.setattr(collide_module, "collide", fake)
    assert cli_main(["dem", "collide", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and len(out.err.strip().splitlines()) == 1
    assert "restitution is nan" in out.err


def _drag_csv(path, side_perp, side_par, cap_perp, cap_par, psi_deg):
    from sandfish.dem.rod_drag import CSV_COLUMNS

    lines = ["# preset: glass-3mm", "# packing: lp", "# rod_m: 0.016x0.016x0.04",
             "# volume_fraction: 0.6", ",".join(CSV_COLUMNS)]
    for k, psi in enumerate(psi_deg):
        row = [psi, 0.076, 0.01, side_perp[k], side_par[k], cap_perp[k], cap_par[k],
               0, 0, 0, 0, 0, 0]
        lines.append(",".join(f"{v:.9g}" for v in row))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_dem_fit_json_is_strict_and_undefined_r2_is_null_with_a_reason(tmp_path, capsys):
    med = MEDIA["glass-3mm-lp"]
    psi_deg = np.linspace(0, 90, 7)
    psi = np.radians(psi_deg)
    good = _drag_csv(tmp_path / "good.csv", *med.side_forces(psi), *med.cap_forces(psi),
                     psi_deg)
    assert cli_main(["dem", "fit", str(good), "--json"]) == 0
    out = strict_loads(capsys.readouterr().out)
    assert out["side_r2"] > 0.999 and "side_r2_reason" not in out
    # a table whose every force is the same number: R^2 = 1 - residual / variance is 0 / 0
    flat = np.full(psi.size, 0.5)
    table = _drag_csv(tmp_path / "flat.csv", flat, flat, flat, flat, psi_deg)
    assert cli_main(["dem", "fit", str(table), "--json"]) == 0
    out = strict_loads(capsys.readouterr().out)
    for surface in ("side", "cap"):
        assert out[f"{surface}_r2"] is None and "all equal" in out[f"{surface}_r2_reason"]


def test_bench_json_is_strict_or_an_error(monkeypatch, capsys):
    from sandfish.bench import native as bench_native

    monkeypatch.setattr(bench_native, "summary", lambda quick: {"native_over_bare": 1.5,
                                                                "realtime_factor": 2.0})
    assert cli_main(["bench", "--json"]) == 0
    assert strict_loads(capsys.readouterr().out) == {"native_over_bare": 1.5,
                                                     "realtime_factor": 2.0}
    monkeypatch.setattr(bench_native, "summary", lambda quick: {"native_over_bare": math.inf})
    assert cli_main(["bench", "--json"]) == 2
    out = capsys.readouterr()
    assert out.out == "" and "native_over_bare is inf" in out.err
