"""DEM engine physics: table S1 restitution, energy conservation, determinism, checkpoints."""

import numpy as np
import pytest

from sandfish.cli import main as cli_main
from sandfish.dem import Box, DemSystem, collide
from sandfish.dem.presets import PRESETS


@pytest.mark.parametrize("preset", ["glass-3mm", "plastic-6mm"])
def test_restitution_matches_table_s1(preset):
    # Table S1: e = 0.88 (simulation column) at 0.48 m/s, one grain glued to a plate. The
    # tolerance, 0.02, covers the law's size dependence (measured: e ranges 0.864-0.886 over the
    # presets' diameters in an exact ODE solution) plus the O(dt) error of reading the rebound
    # at the preset dt; it is below table S1's experimental spread for glass (0.92 +- 0.03).
    grains = PRESETS[preset].grains
    for d in grains.diameters:
        res = collide(preset, speed=0.48, diameter=d)
        assert abs(res.restitution - grains.restitution) < 0.02, (d, res)
        assert 0.0 < res.max_overlap_over_radius < 0.05


def test_collide_cli_json(capsys):
    import json

    assert cli_main(["dem", "collide", "--preset", "glass-3mm", "--speed", "0.48",
                     "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"restitution", "contact_time_s", "max_overlap_over_radius"} <= out.keys()
    assert abs(out["restitution"] - 0.88) < 0.02


def test_collide_bad_speed_is_exit_2(capsys):
    assert cli_main(["dem", "collide", "--speed", "-1"]) == 2
    assert "speed must lie in (0, 10] m/s" in capsys.readouterr().err


def _cluster(dt, **kw):
    rng = np.random.default_rng(1)
    r = 1.6e-3
    grid = np.stack(np.meshgrid(*[np.arange(3)] * 3, indexing="ij"), -1).reshape(-1, 3)
    pos = (grid * 2.3 * r + 2 * r) + rng.uniform(-0.1, 0.1, (27, 3)) * r
    box = Box((0.0, 0.0, 0.0), (0.02, 0.02, 0.04), walls=(True,) * 6)
    sys_ = DemSystem("glass-3mm", pos, np.full(27, r), box, dt=dt, **kw)
    sys_.vel[:] = rng.uniform(-0.2, 0.2, (27, 3))
    return sys_


def test_energy_conserved_without_damping_and_friction():
    # 27 grains bouncing in a closed box for 20 ms (many grain and wall collisions). With G_n
    # and mu off the Hertz contact is conservative; velocity Verlet keeps the energy to
    # O((dt/t_c)^2) with t_c ~ 0.2 ms: dt = 2e-7 s gives ~1e-6 x (elastic / total).
    sys_ = _cluster(2e-7, friction=False, damping=False)
    e0 = sys_.energy()["total"]
    worst = 0.0
    collisions = 0
    for _ in range(20):
        sys_.step(5000)
        e = sys_.energy()
        collisions += e["elastic"] > 0
        worst = max(worst, abs(e["total"] - e0) / e0)
    assert worst < 1e-6
    assert collisions > 0


def test_damping_dissipates():
    sys_ = _cluster(2e-5)
    e0 = sys_.energy()["total"]
    sys_.step(1000)
    assert sys_.energy()["total"] < e0


def test_deterministic_and_checkpoint_resume(tmp_path):
    a = _cluster(2e-5)
    b = _cluster(2e-5)
    a.step(300)
    b.step(150)
    b.save(tmp_path / "ck.npz", note="half")
    c, meta = DemSystem.load(tmp_path / "ck.npz")
    assert meta["note"] == "half"
    c.step(150)
    assert np.array_equal(a.pos, c.pos) and np.array_equal(a.vel, c.vel)
    b.step(150)
    assert np.array_equal(a.pos, b.pos)


def test_list_builds_counts_every_neighbour_list_build():
    # the cluster's grains move at up to 0.35 m/s: 300 steps of 2e-5 s carry them over several
    # half skins (0.15 mm for 3 mm glass), so the list is rebuilt within the run
    one_call = _cluster(2e-5)
    one_call.step(300)
    calls = _cluster(2e-5)
    seen = 0
    for _ in range(300):
        before = calls.list_ref.copy()
        calls.step(1, keep_list=True)
        seen += not np.array_equal(before, calls.list_ref)
    assert seen > 2
    assert calls.list_builds == seen
    # the one call also rebuilds on entry, after the build of the forces at the start
    assert one_call.list_builds == seen + 1


def test_bad_input_names_parameter():
    with pytest.raises(ValueError, match="positions must have shape"):
        DemSystem("glass-3mm", np.zeros((3, 2)), np.ones(3), Box((0, 0, 0), (1, 1, 1)))
    with pytest.raises(ValueError, match="preset must be one of"):
        DemSystem("sand", np.zeros((1, 3)), np.ones(1), Box((0, 0, 0), (1, 1, 1)))
    with pytest.raises(ValueError, match="dt must lie in"):
        DemSystem("glass-3mm", np.zeros((1, 3)), np.ones(1), Box((0, 0, 0), (1, 1, 1)), dt=1.0)


def test_same_numbers_for_one_and_two_threads():
    # One thread scatters each pair's force to both grains; two compute the pair forces, then
    # gather them per grain in the serial order: the thread count must not change a single bit
    # (tangential history on, walls and contacts in play).
    import os
    import subprocess
    import sys

    code = ("import hashlib, sys; sys.path.insert(0, 'tests'); import test_dem_engine as t; "
            "s = t._cluster(2e-5); s.step(400); "
            "print(hashlib.sha256(s.pos.tobytes() + s.vel.tobytes()).hexdigest())")
    digests = set()
    for threads in ("1", "2"):
        env = dict(os.environ, NUMBA_NUM_THREADS=threads)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True, cwd=os.path.dirname(os.path.dirname(
                                 os.path.abspath(__file__))))
        digests.add(out.stdout.strip())
    assert len(digests) == 1, digests


@pytest.mark.parametrize("shape", ["box", "cylinder"])
def test_intruder_faces_report_their_own_forces(shape):
    # One grain pressed onto each face of a resting rod (yawed 30 degrees): the push shows up on
    # that face only, along the face normal, equal and opposite to the force on the grain.
    from sandfish.dem import Intruder

    r = 1.5e-3
    half = (0.02, 0.008, 0.008)
    rod = Intruder(shape, half, (0.05, 0.05, 0.05), yaw=np.radians(30.0))
    rot = rod.rotation
    local = {0: [half[0] + 0.9 * r, 0, 0], 1: [-half[0] - 0.9 * r, 0, 0],
             2: [0, half[1] + 0.9 * r, 0], 3: [0, -half[1] - 0.9 * r, 0],
             4: [0, 0, half[2] + 0.9 * r], 5: [0, 0, -half[2] - 0.9 * r]}
    box = Box((0.0, 0.0, 0.0), (0.1, 0.1, 0.1), walls=(False,) * 6)
    for face, p in local.items():
        pos = np.asarray(rod.center) + rot @ np.asarray(p, float)
        s = DemSystem("glass-3mm", [pos], [r], box, fixed=[True], gravity=0.0)
        s.set_intruder(rod)
        faces = s.step(1)
        normal = rot @ (np.asarray(p) / np.linalg.norm(p))
        assert np.count_nonzero(np.linalg.norm(faces, axis=1)) == 1
        assert np.dot(faces[face], normal) < 0  # the grain pushes the face inwards
        np.testing.assert_allclose(faces[face], -s.frc[0], rtol=1e-12)
