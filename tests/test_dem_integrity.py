"""Stored DEM results are reused only if they prove themselves: rod-drag tables and beds.

A rod-drag table carries a checksum over its lines; a table to resume from must match it and
hold only finite rows. A bed checkpoint carries a sealed record (sandfish.integrity) of what it
was prepared from (preset, packing, box, fill, seed, contact law) and of its bytes; a bed for
another packing or seed, or changed bytes, is refused with the file named.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sandfish.dem import Box, DemSystem
from sandfish.dem.bed import Bed
from sandfish.dem.rod_drag import (
    MODES,
    DragResult,
    bed_key,
    drag_setup,
    load_bed,
    read_csv,
    save_bed,
    write_csv,
)

CFG = MODES["tiny"]
# values with at most 6 significant digits: the table keeps 6 (%.6g)
ROWS = [DragResult(psi, 0.025, 0.2, 1.0 + psi / 120, 0.2, 0.1, 0.05, 0.01, 0.0, 0.01, 0.01,
                   0.01, 0.01) for psi in (0.0, 30.0, 60.0, 90.0)]


def _bed() -> Bed:
    r = 0.0016
    pos = np.array([[0.005 + 0.004 * i, 0.005, 0.003] for i in range(4)])
    box = Box((0.0, 0.0, 0.0), (0.02, 0.02, 0.04), walls=(True,) * 6)
    return Bed(DemSystem("glass-3mm", pos, np.full(4, r), box), "lp", 0.6, 0.01, 0.0)


def test_table_round_trip_and_resume_verification(tmp_path):
    path = tmp_path / "t.csv"
    write_csv(path, ROWS, drag_setup(CFG))
    rows, meta = read_csv(path, verify=True)
    assert rows == ROWS and "checksum" not in meta
    text = path.read_text()
    path.write_text(text.replace("1.25", "123", 1))  # an edited value
    with pytest.raises(ValueError, match=r"t.csv: checksum does not match"):
        read_csv(path, verify=True)
    nan_row = dataclasses.replace(ROWS[1], side_perp_N=float("nan"))
    write_csv(path, [ROWS[0], nan_row], drag_setup(CFG))
    with pytest.raises(ValueError, match=r"rows at psi = \[30.0\] deg hold NaN"):
        read_csv(path, verify=True)
    path.write_text("".join(ln for ln in text.splitlines(True) if "checksum" not in ln))
    assert read_csv(path)[0] == ROWS  # an old table (no checksum) still reads, for fitting
    with pytest.raises(ValueError, match="no checksum line"):
        read_csv(path, verify=True)


@settings(max_examples=60, deadline=None, database=None)
@given(data=st.data())
def test_any_edit_truncation_or_binary_table_is_refused_naming_the_file(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("tables") / "t.csv"
    write_csv(path, ROWS, drag_setup(CFG))
    raw = bytearray(path.read_bytes())
    kind = data.draw(st.sampled_from(["truncate", "flip", "binary"]))
    if kind == "truncate":
        raw = raw[:data.draw(st.integers(0, len(raw) - 2))]
    elif kind == "flip":
        i = data.draw(st.integers(0, len(raw) - 1))
        raw[i] ^= 1 << data.draw(st.integers(0, 7))
    else:
        raw = bytearray(data.draw(st.binary(min_size=1, max_size=200)))
    path.write_bytes(bytes(raw))
    try:
        rows, _ = read_csv(path, verify=True)
    except ValueError as err:
        assert str(path) in str(err)
        return
    # what survives every check is the table as written (a flip that changes nothing read)
    assert rows == ROWS


def test_bed_checkpoint_is_reused_only_for_its_own_preparation(tmp_path):
    bed, path = _bed(), tmp_path / "bed.npz"
    save_bed(bed, path, bed_key(CFG))
    again = load_bed(path, bed_key(CFG))
    np.testing.assert_array_equal(again.system.pos, bed.system.pos)
    for change in ({"packing": "cp"}, {"seed": 1}, {"fill_height": 0.05}):
        other = dataclasses.replace(CFG, **change)
        with pytest.raises(ValueError, match=r"bed.npz cannot be reused: .*bed_key"):
            load_bed(path, bed_key(other))
    raw = bytearray(path.read_bytes())
    raw[len(raw) // 2] ^= 0xFF
    path.write_bytes(bytes(raw))
    with pytest.raises(ValueError, match="its bytes changed"):
        load_bed(path, bed_key(CFG))
    (tmp_path / "bed.npz.json").unlink()
    with pytest.raises(ValueError, match=r"bed.npz cannot be reused"):
        load_bed(path, bed_key(CFG))


def test_a_finished_table_is_returned_without_pouring_its_bed(tmp_path, monkeypatch):
    # every angle of the config is in the (verified) table: rod_drag returns its rows and its
    # header and never asks for the bed (which may be long gone: an 80 MB checkpoint)
    import importlib

    # the module, not the package's rod_drag function of the same name
    rod_drag_module = importlib.import_module("sandfish.dem.rod_drag")

    def no_bed(*args, **kwargs):
        raise AssertionError("a finished table needs no bed")

    monkeypatch.setattr(rod_drag_module, "checkpointed_bed", no_bed)
    cfg = dataclasses.replace(CFG, angles_deg=(0.0, 30.0, 60.0, 90.0))
    path = tmp_path / "t.csv"
    write_csv(path, ROWS, {**drag_setup(cfg), "grains": "8400", "volume_fraction": "0.6110"})
    rows, meta = rod_drag_module.rod_drag(cfg, path, progress=False)
    assert rows == ROWS and meta["grains"] == "8400"
    # one angle more than the table holds: that one needs the bed
    more = dataclasses.replace(cfg, angles_deg=(*cfg.angles_deg, 45.0))
    with pytest.raises(AssertionError, match="needs no bed"):
        rod_drag_module.rod_drag(more, path, progress=False)


def test_plastic_drags_figure_s4s_rod_in_beds_scaled_to_the_grains():
    from sandfish import media
    from sandfish.dem.presets import get_preset
    from sandfish.dem.rod_drag import PLASTIC_MODES, mode_config

    for mode in ("tiny", "user", "paper"):
        glass, plastic = mode_config(mode), mode_config(mode, "plastic-6mm")
        assert glass is MODES[mode] and plastic is PLASTIC_MODES[mode]
        assert plastic.preset == "plastic-6mm" and plastic.rod == media.ROD_6MM
        # the clearances to the walls and under the rod, counted in grain diameters, within
        # 20 % of the glass bed's (measured: 0.91-1.09)
        d_glass = float(np.mean(get_preset("glass-3mm").grains.diameters))
        d_plastic = float(np.mean(get_preset("plastic-6mm").grains.diameters))
        def clearances(c, d):
            """(to the side walls, under the rod) in grain diameters"""
            return np.array([c.margin, c.fill_height - c.depth - 0.5 * c.rod.height]) / d

        ratio = clearances(plastic, d_plastic) / clearances(glass, d_glass)
        assert np.all(abs(ratio - 1) < 0.2), (mode, ratio)
    assert mode_config("user", "plastic-6mm").depth == media.REFERENCE_DEPTH_M
    with pytest.raises(ValueError, match="mode must be one of tiny, user, paper, got 'huge'"):
        mode_config("huge", "plastic-6mm")
    with pytest.raises(ValueError, match="preset must be one of"):
        mode_config("user", "sand")
