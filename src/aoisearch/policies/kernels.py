"""Compiled grid searches of the planners: pure functions of arrays, one mission per lane.

The planners loop over missions (``prange``), never over cells in Python. Nothing here reads the
ground truth unless it is handed in as the ``values`` grid (the oracle does that).
"""

from __future__ import annotations

import numba as nb
import numpy as np

_JIT = {"cache": True, "nogil": True}

# BFS neighbour order: +row, +col, -row, -col (the order of the world's actions).
_NEIGHBOURS = np.array([[1, 0], [0, 1], [-1, 0], [0, -1]], dtype=np.int64)


@nb.njit(**_JIT)
def _footprint_unseen(seen_b, r, c, s):  # pragma: no cover - jitted
    """Whether the footprint centred on (r, c) holds a cell never imaged."""
    for rr in range(r - s, r + s + 1):
        for cc in range(c - s, c + s + 1):
            if not seen_b[rr, cc]:
                return True
    return False


@nb.njit(parallel=True, **_JIT)
def footprints_unseen(seen, cells, s, out):  # pragma: no cover - jitted
    """out[b]: the footprint centred on ``cells[b]`` still holds an unimaged cell."""
    for b in nb.prange(cells.shape[0]):
        out[b] = _footprint_unseen(seen[b], cells[b, 0], cells[b, 1], s)


@nb.njit(parallel=True, **_JIT)
def frontier_targets(missions, pos, seen, s, targets):  # pragma: no cover - jitted
    """Give each listed mission a new target: the nearest frontier view, by BFS.

    A frontier view is an allowed cell whose footprint holds an unimaged cell (Yamauchi's
    frontier, in the drone's frame: standing there extends the imaged area). The BFS runs over the
    allowed area from the drone's cell and stops at the first frontier view; a mission with none
    left gets its own cell (it hovers).

    Args:
        missions: (K,) indices of the missions to plan.
        pos: (B, 2) drone cells.
        seen: (B, H, W) imaged cells.
        s: camera half size.
        targets: (B, 2) written for the listed missions.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in nb.prange(missions.shape[0]):
        b = missions[i]
        r0 = pos[b, 0]
        c0 = pos[b, 1]
        targets[b, 0] = r0
        targets[b, 1] = c0
        visited = np.zeros((height, width), dtype=np.bool_)
        queue = np.empty(((height - 2 * s) * (width - 2 * s), 2), dtype=np.int64)
        head = 0
        tail = 1
        queue[0, 0] = r0
        queue[0, 1] = c0
        visited[r0, c0] = True
        while head < tail:
            r = queue[head, 0]
            c = queue[head, 1]
            head += 1
            if _footprint_unseen(seen[b], r, c, s):
                targets[b, 0] = r
                targets[b, 1] = c
                break
            for j in range(4):
                nr = r + _NEIGHBOURS[j, 0]
                nc = c + _NEIGHBOURS[j, 1]
                if s <= nr <= height - 1 - s and s <= nc <= width - 1 - s and not visited[nr, nc]:
                    visited[nr, nc] = True
                    queue[tail, 0] = nr
                    queue[tail, 1] = nc
                    tail += 1


@nb.njit(**_JIT)
def _integral(grid):  # pragma: no cover - jitted
    """Summed-area table with a zero first row and column: box sums in O(1)."""
    height, width = grid.shape
    out = np.zeros((height + 1, width + 1), dtype=np.float64)
    for r in range(height):
        acc = 0.0
        for c in range(width):
            acc += grid[r, c]
            out[r + 1, c + 1] = out[r, c + 1] + acc
    return out


@nb.njit(**_JIT)
def _box(table, r0, r1, c0, c1):  # pragma: no cover - jitted
    """Sum over rows r0..r1-1 and columns c0..c1-1 of the grid behind ``table``."""
    return table[r1, c1] - table[r0, c1] - table[r1, c0] + table[r0, c0]


@nb.njit(parallel=True, **_JIT)
def expected_values(missions, seen, known, radius, prior, prior_count, out):  # pragma: no cover
    """Expected AoI value of every unimaged cell, from what the drone has seen (greedy's model).

    An unimaged cell's value is the mean of the detector values seen within ``radius`` of it,
    shrunk towards ``prior[b]`` with ``prior_count`` pseudo-observations: AoI comes in patches, so
    the edge of a seen patch is worth more than open unknown ground. Imaged cells get 0 (imaging
    them again adds nothing).

    Args:
        missions: (K,) missions to fill.
        seen: (B, H, W) imaged cells.
        known: (B, H, W) latest detector values (the allocentric map M).
        radius: half side of the neighbourhood (0: the prior alone).
        prior: (B,) the uninformed prior of each mission.
        prior_count: weight of the prior, in cells.
        out: (B, H, W) written for the listed missions.
    """
    height = seen.shape[1]
    width = seen.shape[2]
    for i in nb.prange(missions.shape[0]):
        b = missions[i]
        count = np.zeros((height, width), dtype=np.float64)
        mass = np.zeros((height, width), dtype=np.float64)
        for r in range(height):
            for c in range(width):
                if seen[b, r, c]:
                    count[r, c] = 1.0
                    mass[r, c] = known[b, r, c]
        n_tab = _integral(count)
        m_tab = _integral(mass)
        for r in range(height):
            r0 = max(r - radius, 0)
            r1 = min(r + radius + 1, height)
            for c in range(width):
                if seen[b, r, c]:
                    out[b, r, c] = 0.0
                    continue
                c0 = max(c - radius, 0)
                c1 = min(c + radius + 1, width)
                n = _box(n_tab, r0, r1, c0, c1)
                m = _box(m_tab, r0, r1, c0, c1)
                out[b, r, c] = (m + prior_count * prior[b]) / (n + prior_count)


@nb.njit(parallel=True, **_JIT)
def best_views(
    missions, pos, seen, values, value_index, s, bonus, targets, gains
):  # pragma: no cover
    """The view maximising (new value in its footprint) / (travel + 1) for each listed mission.

    A view is an allowed cell; its value is the sum over the unimaged cells of its footprint of
    ``values[value_index[b]] + bonus`` (the bonus makes any view that images something new beat
    one that images nothing, so the planner cannot stall while unimaged cells remain); travel is
    the Manhattan distance, the shortest path in the obstacle-free allowed area. Ties go to the
    first view in row-major order. A mission with nothing left to gain gets its own cell.

    Args:
        missions: (K,) missions to plan.
        pos: (B, 2) drone cells.
        seen: (B, H, W) imaged cells.
        values: (V, H, W) value of imaging each cell (expected AoI, or the truth for the oracle).
        value_index: (B,) which grid of ``values`` each mission uses.
        s: camera half size.
        bonus: value added per unimaged cell.
        targets: (B, 2) written for the listed missions.
        gains: (B,) written: the chosen view's value (0: nothing left).
    """
    height = seen.shape[1]
    width = seen.shape[2]
    side = 2 * s + 1
    for i in nb.prange(missions.shape[0]):
        b = missions[i]
        grid = np.zeros((height, width), dtype=np.float64)
        v = value_index[b]
        for r in range(height):
            for c in range(width):
                if not seen[b, r, c]:
                    grid[r, c] = values[v, r, c] + bonus
        table = _integral(grid)
        pr = pos[b, 0]
        pc = pos[b, 1]
        best = 0.0
        best_gain = 0.0
        br = pr
        bc = pc
        for r in range(s, height - s):
            for c in range(s, width - s):
                gain = _box(table, r - s, r - s + side, c - s, c - s + side)
                if gain <= 1e-12:
                    continue
                score = gain / (abs(r - pr) + abs(c - pc) + 1.0)
                if score > best:
                    best = score
                    best_gain = gain
                    br = r
                    bc = c
        targets[b, 0] = br
        targets[b, 1] = bc
        gains[b] = best_gain


@nb.njit(**_JIT)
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
