"""The DEM's half Verlet list (sandfish/dem/neighbours.py) against every pair checked directly."""

import numpy as np
import pytest

from sandfish.dem.neighbours import LIST_ROOM, build_neighbor_list


def _pairs_by_brute_force(pos, rad, skin):
    d = np.linalg.norm(pos[:, None, :] - pos[None, :, :], axis=2)
    cut = rad[:, None] + rad[None, :] + skin
    i, j = np.nonzero((d < cut) & (np.arange(len(pos))[None, :] > np.arange(len(pos))[:, None]))
    return set(zip(i.tolist(), j.tolist(), strict=True))


@pytest.mark.parametrize("skin_over_radius", [0.2, 3.0])
def test_the_half_list_holds_every_close_pair_once(skin_over_radius):
    # 0.2: a bed's skin (LIST_ROOM is enough); 3.0: a skin so wide that grains have more
    # neighbours than LIST_ROOM, which makes the build scan the cells a second time
    rng = np.random.default_rng(7)
    n = 600
    pos = rng.uniform(0.0, 0.03, (n, 3))
    rad = rng.uniform(0.0009, 0.0011, n)
    skin = skin_over_radius * 1e-3
    start, index = build_neighbor_list(pos, rad, np.zeros(3), np.full(3, 0.03), skin)
    listed = [(i, int(j)) for i in range(n) for j in index[start[i]:start[i + 1]]]
    assert len(listed) == len(set(listed))
    assert set(listed) == _pairs_by_brute_force(pos, rad, skin)
    most = np.diff(start).max()
    assert (most > LIST_ROOM) == (skin_over_radius > 1.0), most
