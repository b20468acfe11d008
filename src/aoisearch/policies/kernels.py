"""Compiled grid searches of the planners: pure functions of arrays, looping over missions.

The planners never loop over cells in Python. The kernels are serial: a planner calls them for the
few missions that re-plan at a step, where a parallel launch costs more than it saves (and the
evaluation harness already runs one process per core). Nothing here reads the ground truth unless
it is handed in as the ``values`` grid (the oracle does that).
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


@nb.njit(**_JIT)
def footprints_unseen(seen, cells, s, out):  # pragma: no cover - jitted
    """out[b]: the footprint centred on ``cells[b]`` still holds an unimaged cell."""
    for b in range(cells.shape[0]):
        out[b] = _footprint_unseen(seen[b], cells[b, 0], cells[b, 1], s)


@nb.njit(**_JIT)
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
    for i in range(missions.shape[0]):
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


@nb.njit(**_JIT)
def seen_means(missions, seen, known, out):  # pragma: no cover - jitted
    """out[b]: the mean detector value over the cells mission b has imaged (0 if none)."""
    height = seen.shape[1]
    width = seen.shape[2]
    for i in range(missions.shape[0]):
        b = missions[i]
        total = 0.0
        count = 0
        for r in range(height):
            for c in range(width):
                if seen[b, r, c]:
                    total += known[b, r, c]
                    count += 1
        out[b] = total / count if count > 0 else 0.0


@nb.njit(**_JIT)
def _cell_values(
    seen_b, known_b, values_v, use_values, r0, r1, c0, c1, radius, prior, prior_count, bonus
):  # pragma: no cover - jitted
    """Value of imaging each cell of rows r0..r1-1, cols c0..c1-1 (0 where already imaged).

    With ``use_values`` the value is ``values_v`` (the oracle's truth); otherwise greedy's estimate:
    the mean detector value seen within ``radius`` of the cell, shrunk towards ``prior`` with
    ``prior_count`` pseudo-cells (AoI comes in patches, so the edge of a seen patch is worth more
    than open unknown ground). ``bonus`` is added per unimaged cell.
    """
    height, width = seen_b.shape
    out = np.zeros((r1 - r0, c1 - c0), dtype=np.float64)
    if use_values:
        for r in range(r0, r1):
            for c in range(c0, c1):
                if not seen_b[r, c]:
                    out[r - r0, c - c0] = values_v[r, c] + bonus
        return out
    # seen-count and seen-mass tables over the window grown by the radius
    g0, g1 = max(r0 - radius, 0), min(r1 + radius, height)
    h0, h1 = max(c0 - radius, 0), min(c1 + radius, width)
    count = np.zeros((g1 - g0, h1 - h0), dtype=np.float64)
    mass = np.zeros((g1 - g0, h1 - h0), dtype=np.float64)
    for r in range(g0, g1):
        for c in range(h0, h1):
            if seen_b[r, c]:
                count[r - g0, c - h0] = 1.0
                mass[r - g0, c - h0] = known_b[r, c]
    n_tab = _integral(count)
    m_tab = _integral(mass)
    for r in range(r0, r1):
        a0, a1 = max(r - radius, g0) - g0, min(r + radius + 1, g1) - g0
        for c in range(c0, c1):
            if seen_b[r, c]:
                continue
            b0, b1 = max(c - radius, h0) - h0, min(c + radius + 1, h1) - h0
            n = _box(n_tab, a0, a1, b0, b1)
            m = _box(m_tab, a0, a1, b0, b1)
            out[r - r0, c - c0] = (m + prior_count * prior) / (n + prior_count) + bonus
    return out


@nb.njit(**_JIT)
def best_views(
    missions,
    pos,
    seen,
    known,
    values,
    value_index,
    use_values,
    s,
    radius,
    prior,
    prior_count,
    bonus,
    value_bound,
    start_half,
    targets,
    gains,
):  # pragma: no cover - jitted
    """The view maximising (value imaged anew) / (Manhattan travel + 1), per listed mission.

    A view is an allowed cell; its value is the sum of :func:`_cell_values` over its footprint.
    Travel is the Manhattan distance, the shortest path in the obstacle-free allowed area. The
    search starts in a window of half side ``start_half`` around the drone and doubles it until
    no view outside can beat the best inside: a view outside is at least ``half + 1`` steps away
    and worth at most ``(2s+1)^2 * value_bound[b]``. So the answer equals a scan of every allowed
    cell (up to ties, which go to the first view in row-major order of the last window), at a
    fraction of the cost. A mission with nothing left to gain gets its own cell and gain 0.

    Args:
        missions: (K,) missions to plan.
        pos: (B, 2) drone cells.
        seen: (B, H, W) imaged cells.
        known: (B, H, W) latest detector values (the allocentric map M).
        values: (V, H, W) value grids, used with ``use_values`` (the oracle's truth).
        value_index: (B,) which grid of ``values`` each mission uses.
        use_values: take cell values from ``values`` instead of greedy's estimate.
        s: camera half size.
        radius: neighbourhood half side of greedy's estimate.
        prior: (B,) greedy's uninformed prior of each mission.
        prior_count: weight of the prior, in cells.
        bonus: value added per unimaged cell (> 0 stops a planner stalling on zero estimates).
        value_bound: (B,) an upper bound of any cell's value (estimate or grid) plus ``bonus``.
        start_half: half side of the first window.
        targets: (B, 2) written for the listed missions.
        gains: (B,) written: the chosen view's value (0: nothing left to image).
    """
    height = seen.shape[1]
    width = seen.shape[2]
    side = 2 * s + 1
    for i in range(missions.shape[0]):
        b = missions[i]
        pr = pos[b, 0]
        pc = pos[b, 1]
        half = max(start_half, 1)
        while True:
            r0, r1 = max(pr - half, s), min(pr + half, height - 1 - s)
            c0, c1 = max(pc - half, s), min(pc + half, width - 1 - s)
            full = r0 == s and c0 == s and r1 == height - 1 - s and c1 == width - 1 - s
            cells = _cell_values(
                seen[b],
                known[b],
                values[value_index[b]],
                use_values,
                r0 - s,
                r1 + s + 1,
                c0 - s,
                c1 + s + 1,
                radius,
                prior[b],
                prior_count,
                bonus,
            )
            table = _integral(cells)
            best = 0.0
            best_gain = 0.0
            br = pr
            bc = pc
            for r in range(r0, r1 + 1):
                for c in range(c0, c1 + 1):
                    gain = _box(table, r - r0, r - r0 + side, c - c0, c - c0 + side)
                    if gain <= 1e-12:
                        continue
                    score = gain / (abs(r - pr) + abs(c - pc) + 1.0)
                    if score > best:
                        best = score
                        best_gain = gain
                        br = r
                        bc = c
            if full or best >= side * side * value_bound[b] / (half + 2.0):
                break
            half *= 2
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
