"""Compiled helpers of the environments: the coarse global view and the T_L mark.

The coarse global view of Mission-v1 holds, per block of ``k x k`` cells, three fractions: the
known AoI mass (sum of the allocentric map's values over imaged cells / block cells), the imaged
cells and the flown cells. Recomputing it every step would read every block near the drone, so it
is kept up to date incrementally: before a step :func:`snapshot_edges` records whether the cells
just outside the footprint, on the side each drone is about to move to, were already imaged;
after the step
:func:`update_view` adds the cells the move brought into the footprint that were not. Only the
world decides where the drone went (the move is read from its positions); :func:`full_view`
rebuilds the view of freshly reset missions and is the reference the tests compare with.

These kernels do a few cells of work per mission, so they run on one thread: at any batch size a
parallel region would cost more than it saves (and far more on shared cores).
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.constants import ACTION_DELTAS

KNOWN, IMAGED, FLOWN = 0, 1, 2
NUM_VIEW_CHANNELS = 3


@nb.njit(cache=True, nogil=True)
def full_view(missions, block, seen, visits, known, inv_cells, view):  # pragma: no cover - jitted
    """Rebuild the view of the listed missions from the world's arrays."""
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        view[b] = 0.0
        for r in range(height):
            br = r // block
            for c in range(width):
                bc = c // block
                w = inv_cells[br, bc]
                if seen[b, r, c]:
                    view[b, KNOWN, br, bc] += known[b, r, c] * w
                    view[b, IMAGED, br, bc] += w
                if visits[b, r, c] > 0:
                    view[b, FLOWN, br, bc] += w


@nb.njit(cache=True, nogil=True)
def snapshot_edges(s, pos, actions, seen, out):  # pragma: no cover - jitted
    """out[b, j]: cell j of the line the move ``actions[b]`` would bring into the footprint was
    already imaged (hovers and unknown actions: untouched; cells off the map count as imaged)."""
    height = seen.shape[1]
    width = seen.shape[2]
    for b in range(pos.shape[0]):
        a = actions[b]
        if a < 0 or a >= 4:
            continue
        dr = ACTION_DELTAS[a, 0]
        dc = ACTION_DELTAS[a, 1]
        for j in range(2 * s + 1):
            rr = pos[b, 0] + dr * (s + 1) + (j - s) * (dr == 0)
            cc = pos[b, 1] + dc * (s + 1) + (j - s) * (dc == 0)
            out[b, j] = rr < 0 or rr >= height or cc < 0 or cc >= width or seen[b, rr, cc]


@nb.njit(cache=True, nogil=True)
def update_view(
    s, block, pos_before, pos, active, prev_visits, known, edges, inv_cells, view
):  # pragma: no cover - jitted
    """Add what one step newly imaged and flew to the view (``edges`` from before the step)."""
    for b in range(pos.shape[0]):
        if not active[b]:
            continue
        r = pos[b, 0]
        c = pos[b, 1]
        if prev_visits[b] == 0:
            view[b, FLOWN, r // block, c // block] += inv_cells[r // block, c // block]
        dr = r - pos_before[b, 0]
        dc = c - pos_before[b, 1]
        if dr == 0 and dc == 0:
            continue  # a hover or a blocked move images nothing new
        for j in range(2 * s + 1):
            if edges[b, j]:
                continue
            rr = r + dr * s + (j - s) * (dr == 0)
            cc = c + dc * s + (j - s) * (dc == 0)
            br = rr // block
            bc = cc // block
            w = inv_cells[br, bc]
            view[b, KNOWN, br, bc] += known[b, rr, cc] * w
            view[b, IMAGED, br, bc] += w


def block_inverse_cells(height: int, width: int, block: int) -> np.ndarray:
    """(ceil(H/k), ceil(W/k)) float32: 1 / cells of each block (edge blocks may be smaller)."""
    rows = np.minimum(block, height - np.arange(0, height, block))
    cols = np.minimum(block, width - np.arange(0, width, block))
    return (1.0 / np.outer(rows, cols)).astype(np.float32)


@nb.njit(cache=True, nogil=True)
def mission_ends(done, active, out):  # pragma: no cover - jitted
    """out[b]: Mission-v1's episode b ends on this step (it acted and its budget is spent, or
    it landed home)."""
    for b in range(out.shape[0]):
        out[b] = done[b] and active[b]


@nb.njit(cache=True, nogil=True)
def copy_rows(src, out):  # pragma: no cover - jitted
    """out[...] = src (the drones' cells before a step, inside a compiled call)."""
    out[...] = src
