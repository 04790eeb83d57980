"""LIGGGHTS cross-check of the contact law: the table S1 collision in both engines."""


import numpy as np
import pytest
from conftest import needs_liggghts

from sandfish.dem import Box, DemSystem
from sandfish.dem.liggghts import (
    contact_tables,
    loop_time,
    read_final_state,
    run_liggghts,
    write_deck,
)


@needs_liggghts
@pytest.mark.parametrize("preset", ["glass-3mm", "plastic-6mm"])
def test_liggghts_collision_matches_ours(tmp_path, preset):
    r = 1.6e-3 if preset == "glass-3mm" else 2.935e-3
    box = Box((-5 * r, -5 * r, -5 * r), (5 * r, 5 * r, 10 * r), walls=(False,) * 6)
    ours = DemSystem(preset, [[0, 0, 0], [0, 0, 2.05 * r]], [r, r], box, fixed=[True, False],
                     gravity=0.0)
    ours.vel[1] = [0.01, 0.0, -0.48]  # oblique: friction and rotation take part
    steps = int(3 * 0.00078 / ours.dt) + 5
    log = run_liggghts(write_deck(tmp_path, ours, 0, steps))
    assert loop_time(log)[-1][2] == steps
    pos, vel = read_final_state(tmp_path)
    ours.step(steps)
    # Same equations, same integrator (the tangential spring of both engines: with no
    # tangential damping our Coulomb cap and LIGGGHTS's coincide). Normal motion: the dump's 6
    # significant digits are the tolerance. Tangential: LIGGGHTS takes the lever arm of
    # friction as r - delta/2 where we take r, a difference of order delta/r (2-4 % peak
    # overlap here), and the spring carries it into the rebound: 6 % (measured: 1.8 % glass,
    # 3.6 % plastic).
    np.testing.assert_allclose(vel[1, 2], ours.vel[1, 2], rtol=1e-5)
    np.testing.assert_allclose(pos[1, 2], ours.pos[1, 2], rtol=1e-5)
    np.testing.assert_allclose(vel[1, 0], ours.vel[1, 0], rtol=6e-2)


def test_contact_table_conversion():
    r1, r2 = 1.5e-3, 1.7e-3
    box = Box((0, 0, 0), (0.1, 0.1, 0.1))
    s = DemSystem("glass-3mm", [[0.01, 0.01, 0.01], [0.02, 0.02, 0.02]], [r1, r2], box)
    tab = contact_tables(s)
    reff = r1 * r2 / (r1 + r2)
    assert tab["kn"][0, 1] * np.sqrt(reff) == pytest.approx(s.k)
    assert tab["kn"][1, 2] * np.sqrt(r2) == pytest.approx(s.k)  # grain-wall: R* = r
    assert tab["mu"][0, 3] == s.mu_bp and tab["mu"][0, 2] == s.mu_wall
