"""Compiled grid searches of the frontier planner and the oracle: pure functions of arrays.

The planners never loop over cells in Python. The kernels are serial: a planner calls them for the
few missions that re-plan at a step, where a parallel launch costs more than it saves (and the
evaluation harness already runs one process per core). Greedy's kernels are in
:mod:`aoisearch.policies.greedy_kernels`.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.policies.claims import is_claimed, nearer_to_another

# BFS neighbour order: +row, +col, -row, -col (the order of the world's actions).
_NEIGHBOURS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)


@nb.njit(cache=True, nogil=True)
def _footprint_unseen(seen_b, r, c, s):  # pragma: no cover - jitted
    """Whether the footprint centred on (r, c) holds a cell never imaged."""
    for rr in range(r - s, r + s + 1):
        for cc in range(c - s, c + s + 1):
            if not seen_b[rr, cc]:
                return True
    return False


@nb.njit(cache=True, nogil=True)
def footprints_unseen(seen, cells, s, out):  # pragma: no cover - jitted
    """out[b]: the footprint centred on ``cells[b]`` still holds an unimaged cell."""
    for b in range(cells.shape[0]):
        out[b] = _footprint_unseen(seen[b], cells[b, 0], cells[b, 1], s)


@nb.njit(cache=True, nogil=True)
def _footprint_unseen_count(seen_b, r, c, s):  # pragma: no cover - jitted
    """How many cells of the footprint centred on (r, c) were never imaged."""
    count = 0
    for rr in range(r - s, r + s + 1):
        for cc in range(c - s, c + s + 1):
            if not seen_b[rr, cc]:
                count += 1
    return count


@nb.njit(cache=True, nogil=True)
def frontier_targets(
    missions, pos, seen, s, flyable, map_index, targets, min_unseen=1
):  # pragma: no cover - jitted
    """Give each listed mission a new target: the nearest frontier view, by BFS.

    A frontier view is a flyable cell whose footprint holds at least ``min_unseen`` unimaged
    cells (``min_unseen = 1``: Yamauchi's frontier, in the drone's frame: standing there extends
    the imaged area). The BFS runs over the flyable cells from the drone's cell and stops at the
    first frontier view; when none holds ``min_unseen`` the nearest view with any unimaged cell is
    taken, and a mission with none left gets its own cell (it hovers).

    :func:`claimed_frontier_targets` with no claims (the arguments are the same).
    """
    no_claims = np.zeros((missions.shape[0], 0, 4), dtype=np.int64)
    claimed_frontier_targets(
        missions, pos, seen, s, flyable, map_index, targets, min_unseen, no_claims, 0, False
    )


@nb.njit(cache=True, nogil=True)
def claimed_frontier_targets(
    missions, pos, seen, s, flyable, map_index, targets, min_unseen, claims, reach, share
):  # pragma: no cover - jitted
    """:func:`frontier_targets` for drones that skip the views other drones of a mission claim.

    A view within ``reach`` (Chebyshev) of a claim (:func:`aoisearch.policies.claims.is_claimed`)
    is no candidate; with ``share``, a frontier view nearer to another drone of the mission
    (:func:`aoisearch.policies.claims.nearer_to_another`) is taken only when the drone's own
    share holds none (the BFS then searches on). With no claims (C = 0) this is the BFS of
    :func:`frontier_targets`, step for step.

    Args:
        missions: (K,) indices of the missions to plan.
        pos: (B, 2) drone cells.
        seen: (B, H, W) imaged cells.
        s: camera half size.
        flyable: (M, H, W) the world's flyable cells.
        map_index: (B,) map of each mission.
        targets: (B, 2) written for the listed missions.
        min_unseen: unimaged cells a view's footprint needs to count as a frontier view.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        r0 = pos[b, 0]
        c0 = pos[b, 1]
        targets[b, 0] = r0
        targets[b, 1] = c0
        fly = flyable[map_index[b]]
        fallback = False  # a view with some unimaged cell was found (the target holds it)
        fleet = claims.shape[1] > 0
        found = False  # a frontier view outside the drone's share was found (in other_*)
        other_r = r0
        other_c = c0
        visited = np.zeros((height, width), dtype=np.bool_)
        queue = np.empty((height * width, 2), dtype=np.int64)
        head = 0
        tail = 1
        queue[0, 0] = r0
        queue[0, 1] = c0
        visited[r0, c0] = True
        while head < tail:
            r = queue[head, 0]
            c = queue[head, 1]
            head += 1
            unseen = 0
            if not (fleet and is_claimed(claims, i, r, c, reach)):
                unseen = _footprint_unseen_count(seen[b], r, c, s)
            if unseen >= min_unseen:
                if not (share and fleet and nearer_to_another(claims, i, r, c, r0, c0)):
                    targets[b, 0] = r
                    targets[b, 1] = c
                    found = False
                    break
                if not found:
                    found = True
                    other_r = r
                    other_c = c
            if unseen > 0 and not fallback:
                fallback = True
                targets[b, 0] = r
                targets[b, 1] = c
            for j in range(4):
                nr = r + _NEIGHBOURS[j, 0]
                nc = c + _NEIGHBOURS[j, 1]
                inside = 0 <= nr < height and 0 <= nc < width
                if inside and fly[nr, nc] and not visited[nr, nc]:
                    visited[nr, nc] = True
                    queue[tail, 0] = nr
                    queue[tail, 1] = nc
                    tail += 1
        if found:  # the share held no frontier view: the nearest one outside it
            targets[b, 0] = other_r
            targets[b, 1] = other_c


@nb.njit(cache=True, nogil=True)
def label_components(mask):  # pragma: no cover - jitted
    """8-connected components of a boolean grid: (labels (H, W) int32 with -1 outside, count)."""
    height, width = mask.shape
    labels = np.full((height, width), -1, dtype=np.int32)
    queue = np.empty((height * width, 2), dtype=np.int64)
    count = 0
    for r0 in range(height):
        for c0 in range(width):
            if not mask[r0, c0] or labels[r0, c0] >= 0:
                continue
            labels[r0, c0] = count
            head = 0
            tail = 1
            queue[0, 0] = r0
            queue[0, 1] = c0
            while head < tail:
                r = queue[head, 0]
                c = queue[head, 1]
                head += 1
                for dr in range(-1, 2):
                    for dc in range(-1, 2):
                        nr = r + dr
                        nc = c + dc
                        inside = 0 <= nr < height and 0 <= nc < width
                        if inside and mask[nr, nc] and labels[nr, nc] < 0:
                            labels[nr, nc] = count
                            queue[tail, 0] = nr
                            queue[tail, 1] = nc
                            tail += 1
            count += 1
    return labels, count


@nb.njit(cache=True, nogil=True)
def _cumulate(grid, out):  # pragma: no cover - jitted
    """out[1:, 1:] = the cumulative sums of ``grid`` down its rows, then along its columns, in
    the order ``np.cumsum(np.cumsum(grid, axis=0), axis=1)`` adds them (so the same bits);
    out's first row and column 0."""
    h, w = grid.shape
    out[0, :] = 0.0
    out[:, 0] = 0.0
    for x in range(w):
        acc = grid[0, x]
        out[1, x + 1] = acc
        for y in range(1, h):
            acc = acc + grid[y, x]
            out[y + 1, x + 1] = acc
    for y in range(h):
        acc = out[y + 1, 1]
        for x in range(1, w):
            acc = acc + out[y + 1, x + 1]
            out[y + 1, x + 1] = acc


@nb.njit(cache=True, nogil=True)
def _box(t, r0, r1, c0, c1):  # pragma: no cover - jitted
    return t[r1, c1] - t[r0, c1] - t[r1, c0] + t[r0, c0]


@nb.njit(cache=True, nogil=True)
def rde_window_tables(
    seen, known, missions, corner, side_r, side_c, prior, radius, prior_count, out
):  # pragma: no cover - jitted
    """out[i]: the summed-area table of RDE's belief over mission ``missions[i]``'s window.

    The window is the (side_r, side_c) block of its grids at ``corner[i]``; the belief is
    :func:`aoisearch.policies.rde.new_aoi_belief` (prior ``prior[i]``), its table
    :func:`aoisearch.policies.rde.summed_area`: the same additions in the same order, so the same
    bits, without the NumPy temporaries of a few small windows per step.
    """
    count = np.empty((side_r, side_c), dtype=np.float64)
    mass = np.empty((side_r, side_c), dtype=np.float64)
    count_t = np.empty((side_r + 1, side_c + 1), dtype=np.float64)
    mass_t = np.empty((side_r + 1, side_c + 1), dtype=np.float64)
    belief = np.empty((side_r, side_c), dtype=np.float64)
    for i in range(missions.shape[0]):
        b = missions[i]
        r_at = corner[i, 0]
        c_at = corner[i, 1]
        for y in range(side_r):
            for x in range(side_c):
                if seen[b, r_at + y, c_at + x]:
                    count[y, x] = 1.0
                    mass[y, x] = np.float64(known[b, r_at + y, c_at + x])
                else:
                    count[y, x] = 0.0
                    mass[y, x] = 0.0
        _cumulate(count, count_t)
        _cumulate(mass, mass_t)
        k_p0 = prior_count * prior[i]
        for y in range(side_r):
            r0 = min(max(y - radius, 0), side_r)
            r1 = min(max(y + radius + 1, 0), side_r)
            for x in range(side_c):
                if count[y, x] != 0.0:
                    belief[y, x] = 0.0
                    continue
                c0 = min(max(x - radius, 0), side_c)
                c1 = min(max(x + radius + 1, 0), side_c)
                belief[y, x] = (_box(mass_t, r0, r1, c0, c1) + k_p0) / (
                    _box(count_t, r0, r1, c0, c1) + prior_count
                )
        _cumulate(belief, out[i])
