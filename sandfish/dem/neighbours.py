"""Neighbour lists of the DEM (numba): cell sort, half Verlet lists, their reverse, and the
contact history carried over when a list is rebuilt.

World frame, SI units: positions and radii in m, the tangential displacements in m. A half list
holds each pair once, j > i: the neighbours of grain i are ``index[start[i]:start[i + 1]]``, and
``shear[:, q]`` is the tangential spring's displacement (world frame) of list entry q. A pair is
listed when its surfaces are closer than the skin, so the list stays valid until some grain has
moved half a skin (:func:`sandfish.dem.integrate.run` checks that). Memory is linear in the
number of grains.
"""

from __future__ import annotations

from typing import NamedTuple

import numba as nb
import numpy as np

__all__ = ["NeighbourList", "build_neighbor_list", "reverse_list", "carry_shear",
           "rebuild_list"]


class NeighbourList(NamedTuple):
    """A half Verlet list and the contact history of its pairs.

    Attributes:
      start: (N + 1,) int64, the neighbours of grain i are ``index[start[i]:start[i + 1]]``.
      index: (entries,) int64, neighbour j (> i) of each entry.
      shear: (3, entries) float64, tangential displacement (m, world frame) of each entry.
    """

    start: np.ndarray
    index: np.ndarray
    shear: np.ndarray


@nb.njit(cache=True)
def _cell_coords(x, lo, inv_cs, ncell):
    c = int((x - lo) * inv_cs)
    if c < 0:
        return 0
    if c >= ncell:
        return ncell - 1
    return c


@nb.njit(cache=True)
def _sort_into_cells(pos, lo, hi, cell_size):
    """Counting sort of particles into a uniform grid. Returns (dims, cell_start, order)."""
    n = pos.shape[0]
    dims = np.empty(3, np.int64)
    inv = np.empty(3)
    for a in range(3):
        dims[a] = max(1, int((hi[a] - lo[a]) / cell_size))
        inv[a] = dims[a] / (hi[a] - lo[a])
    ncells = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(n, np.int64)
    count = np.zeros(ncells + 1, np.int64)
    for i in range(n):
        cx = _cell_coords(pos[i, 0], lo[0], inv[0], dims[0])
        cy = _cell_coords(pos[i, 1], lo[1], inv[1], dims[1])
        cz = _cell_coords(pos[i, 2], lo[2], inv[2], dims[2])
        c = (cz * dims[1] + cy) * dims[0] + cx
        cell_of[i] = c
        count[c + 1] += 1
    for c in range(ncells):
        count[c + 1] += count[c]
    fill = count[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return dims, count, order, cell_of
# Half-list entries a grain is first given room for in one build (the tiny 6 mm robot bed has
# 3.8 per grain on average and 11 at most, measured): a grain with more makes the build scan
# once more with room for the largest count found.
LIST_ROOM = 16


@nb.njit(cache=True, parallel=True)
def _scan_cells(pos, rad, skin, dims, cstart, order, cell_of, room, rows, counts):
    """The neighbours j > i of every grain i, in the cell scan's order, into ``rows[i, :room]``
    and their number into ``counts[i + 1]`` (beyond ``room``: counted, not stored). Grains are
    visited in cell order (their neighbours' data then sit close in memory); the three cells
    along x of one row are one contiguous run of ``order``."""
    n = pos.shape[0]
    for p in nb.prange(n):
        i = order[p]
        c = cell_of[i]
        cx = c % dims[0]
        cy = (c // dims[0]) % dims[1]
        cz = c // (dims[0] * dims[1])
        x_lo = max(cx - 1, 0)
        x_hi = min(cx + 2, dims[0])
        m = 0
        xi, yi, zi, ri = pos[i, 0], pos[i, 1], pos[i, 2], rad[i]
        for z in range(max(cz - 1, 0), min(cz + 2, dims[2])):
            for y in range(max(cy - 1, 0), min(cy + 2, dims[1])):
                row = (z * dims[1] + y) * dims[0]
                for q in range(cstart[row + x_lo], cstart[row + x_hi]):
                    j = order[q]
                    if j <= i:
                        continue
                    ddx = xi - pos[j, 0]
                    ddy = yi - pos[j, 1]
                    ddz = zi - pos[j, 2]
                    cut = ri + rad[j] + skin
                    if ddx * ddx + ddy * ddy + ddz * ddz < cut * cut:
                        if m < room:
                            rows[i, m] = j
                        m += 1
        counts[i + 1] = m


@nb.njit(cache=True, parallel=True)
def build_neighbor_list(pos, rad, lo, hi, skin):
    """Half Verlet list: j (> i) is a neighbour of i if |x_i - x_j| < r_i + r_j + skin.

    Returns (start, index): the neighbours of i are index[start[i]:start[i+1]], in the order of
    the cell sort (deterministic). One scan of the cells fills :data:`LIST_ROOM` entries per
    grain (a second scan only if some grain has more), then the rows are packed: the list of
    a count-then-fill build, in well under half its time (6.8 against 18.0 ms on the
    20,760-grain tiny robot bed, one thread, best of 3 interleaved). Memory is linear in the
    number of particles.
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, rad[i])
    cell_size = 2.0 * rmax + skin
    dims, cstart, order, cell_of = _sort_into_cells(pos, lo, hi, cell_size)
    counts = np.zeros(n + 1, np.int64)
    room = LIST_ROOM
    rows = np.empty((n, room), np.int32)
    _scan_cells(pos, rad, skin, dims, cstart, order, cell_of, room, rows, counts)
    most = 0
    for i in range(n):
        most = max(most, counts[i + 1])
    if most > room:
        room = most
        rows = np.empty((n, room), np.int32)
        _scan_cells(pos, rad, skin, dims, cstart, order, cell_of, room, rows, counts)
    for i in range(n):
        counts[i + 1] += counts[i]
    index = np.empty(counts[n], np.int64)
    for i in nb.prange(n):
        a = counts[i]
        for k in range(counts[i + 1] - a):
            index[a + k] = rows[i, k]
    return counts, index


@nb.njit(cache=True)
def reverse_list(n, nstart, nidx):
    """For every grain j, the list entries q with nidx[q] == j, in increasing q (= increasing i):
    (rstart, rq), rq[rstart[j]:rstart[j+1]]. The order is that of the serial scatter."""
    m = nidx.shape[0]
    rstart = np.zeros(n + 1, np.int64)
    for q in range(m):
        rstart[nidx[q] + 1] += 1
    for j in range(n):
        rstart[j + 1] += rstart[j]
    fill = rstart[:-1].copy()
    rq = np.empty(m, np.int64)
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nidx[q]
            rq[fill[j]] = q
            fill[j] += 1
    return rstart, rq


@nb.njit(cache=True, parallel=True)
def carry_shear(old_start, old_idx, old_shear, new_start, new_idx):
    """Tangential displacements (3 x entries) of a rebuilt list, taken from the old one for the
    pairs present in both (a touching pair always is); zero for new pairs."""
    n = new_start.shape[0] - 1
    out = np.zeros((3, new_idx.shape[0]))
    if old_idx.shape[0] == 0 or old_start.shape[0] != n + 1:
        return out
    for i in nb.prange(n):
        a = old_start[i]
        b = old_start[i + 1]
        for q in range(new_start[i], new_start[i + 1]):
            j = new_idx[q]
            for p in range(a, b):
                if old_idx[p] == j:
                    out[0, q] = old_shear[0, p]
                    out[1, q] = old_shear[1, p]
                    out[2, q] = old_shear[2, p]
                    break
    return out


@nb.njit(cache=True)
def rebuild_list(pos, rad, box_lo, box_hi, skin, old, history):
    """The half list of the current positions (m) in the box [box_lo, box_hi] (m), with the
    tangential displacements of ``old`` (a :class:`NeighbourList`) carried over if
    ``history`` (zero otherwise), and its reverse list for the multi-thread force gather.

    Returns (NeighbourList, rstart, rq); see :func:`reverse_list`.
    """
    new_start, new_idx = build_neighbor_list(pos, rad, box_lo, box_hi, skin)
    if history:
        new_shear = carry_shear(old.start, old.index, old.shear, new_start, new_idx)
    else:
        new_shear = np.zeros((3, new_idx.shape[0]))
    rstart, rq = reverse_list(pos.shape[0], new_start, new_idx)
    return NeighbourList(new_start, new_idx, new_shear), rstart, rq
