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
