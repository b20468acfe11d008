"""Compiled shortest paths on the flyable grid: distance fields and the next step along them.

Moves are the four of :data:`~aoisearch.sim.constants.ACTION_DELTAS`, so the length of a shortest
flyable path is the breadth-first distance over the flyable cells. Where the flyable area is the
obstacle-free rectangle of the allowed area, that distance is the Manhattan distance (the planners
use it there, without a search). Every kernel is checked against the plain NumPy wavefront of
:func:`aoisearch.sim.reference.distance_field` in the tests.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim.constants import ACTION_DELTAS, Action

UNREACHABLE = np.int32(np.iinfo(np.int32).max)
"""Distance of a cell with no flyable path to the source (or not flyable itself)."""

_HOVER = int(Action.HOVER)
_JIT = {"cache": True, "nogil": True}


@nb.njit(**_JIT)
def manhattan(r0, c0, r1, c1):  # pragma: no cover - jitted
    """Shortest flyable path length between two cells of an obstacle-free rectangle."""
    return abs(r1 - r0) + abs(c1 - c0)


@nb.njit(**_JIT)
def action_masks(flyable, maps, pos, out):  # pragma: no cover - jitted
    """Fill ``out`` (B, 5) bool: whether each action moves drone b onto a flyable cell of its map
    ``flyable[maps[b]]``; hover is always allowed. Serial: the mask of one drone is 5 lookups."""
    _, height, width = flyable.shape
    for b in range(pos.shape[0]):
        for a in range(ACTION_DELTAS.shape[0]):
            if a == _HOVER:
                out[b, a] = True
                continue
            r = pos[b, 0] + ACTION_DELTAS[a, 0]
            c = pos[b, 1] + ACTION_DELTAS[a, 1]
            out[b, a] = 0 <= r < height and 0 <= c < width and flyable[maps[b], r, c]


@nb.njit(**_JIT)
def bfs_field(flyable, r0, c0, out, queue, stop_r=-1, stop_c=-1):  # pragma: no cover - jitted
    """Fill ``out`` (H, W) int32 with the flyable-path distance of every cell to (r0, c0).

    ``queue`` is scratch of at least H * W rows of 2. A source that is not flyable reaches nothing.
    With a stop cell, the search ends when it takes that cell from the queue: every cell at
    most as far as the stop cell then holds its exact distance (all a walk from the stop cell
    to the source reads), the cells beyond hold :data:`UNREACHABLE`.
    """
    height, width = flyable.shape
    out[:, :] = UNREACHABLE
    if not (0 <= r0 < height and 0 <= c0 < width) or not flyable[r0, c0]:
        return
    out[r0, c0] = 0
    queue[0, 0] = r0
    queue[0, 1] = c0
    head = 0
    tail = 1
    while head < tail:
        r = queue[head, 0]
        c = queue[head, 1]
        head += 1
        if r == stop_r and c == stop_c:
            return
        d = out[r, c] + 1
        for a in range(4):
            nr = r + ACTION_DELTAS[a, 0]
            nc = c + ACTION_DELTAS[a, 1]
            if 0 <= nr < height and 0 <= nc < width and flyable[nr, nc] and out[nr, nc] > d:
                out[nr, nc] = d
                queue[tail, 0] = nr
                queue[tail, 1] = nc
                tail += 1


@nb.njit(parallel=True, **_JIT)
def distance_fields(flyable, map_index, sources, out):  # pragma: no cover - jitted
    """out[k] = :func:`bfs_field` of map ``map_index[k]`` from ``sources[k]`` (prange over k).

    Args:
        flyable: (M, H, W) bool flyable cells of each map.
        map_index: (K,) map of each field.
        sources: (K, 2) source cell of each field.
        out: (K, H, W) int32, written.
    """
    height = flyable.shape[1]
    width = flyable.shape[2]
    for k in nb.prange(sources.shape[0]):
        queue = np.empty((height * width, 2), dtype=np.int64)
        bfs_field(flyable[map_index[k]], sources[k, 0], sources[k, 1], out[k], queue)


@nb.njit(**_JIT)
def path_fields(flyable, map_index, targets, starts, out):  # pragma: no cover - jitted
    """out[k]: the field of ``targets[k]`` searched until it reaches ``starts[k]`` (serial).

    What :func:`step_along` needs to walk from the start to the target, for a fraction of a
    whole-map search when the two are close (planners' targets usually are).
    """
    height = flyable.shape[1]
    width = flyable.shape[2]
    queue = np.empty((height * width, 2), dtype=np.int64)
    for k in range(targets.shape[0]):
        bfs_field(
            flyable[map_index[k]], targets[k, 0], targets[k, 1], out[k], queue,
            starts[k, 0], starts[k, 1],
        )  # fmt: skip


@nb.njit(**_JIT)
def _preferred(d_row, d_col, rows_first, order):  # pragma: no cover - jitted
    """Fill ``order`` (4,) with the moves to try: towards the target first (rows or columns)."""
    row_act = 0 if d_row > 0 else 2  # FORWARD (+row) or BACK
    col_act = 1 if d_col > 0 else 3  # RIGHT (+col) or LEFT
    first, second = (row_act, col_act) if rows_first else (col_act, row_act)
    order[0] = first
    order[1] = second
    order[2] = (first + 2) % 4
    order[3] = (second + 2) % 4


@nb.njit(**_JIT)
def step_along(field, r, c, tr, tc, rows_first):  # pragma: no cover - jitted
    """The action of one step from (r, c) along a shortest flyable path to the field's source.

    ``field`` is the distance field of the target (tr, tc). Of the moves that shorten the
    distance, the one towards the target by rows (or columns) comes first, so on an obstacle-free
    rectangle the path is the monotone staircase. At the target, or with no path, the drone hovers.
    """
    height, width = field.shape
    d = field[r, c]
    if d == 0 or d == UNREACHABLE:
        return _HOVER
    order = np.empty(4, dtype=np.int64)
    _preferred(tr - r, tc - c, rows_first, order)
    for i in range(4):
        a = order[i]
        nr = r + ACTION_DELTAS[a, 0]
        nc = c + ACTION_DELTAS[a, 1]
        if 0 <= nr < height and 0 <= nc < width and field[nr, nc] == d - 1:
            return a
    return _HOVER


@nb.njit(**_JIT)
def steps_along(missions, fields, pos, targets, rows_first, out):  # pragma: no cover - jitted
    """out[b] = :func:`step_along` of ``fields[b]`` (B, H, W) for each listed mission b."""
    for k in range(missions.shape[0]):
        b = missions[k]
        out[b] = step_along(
            fields[b], pos[b, 0], pos[b, 1], targets[b, 0], targets[b, 1], rows_first
        )


@nb.njit(**_JIT)
def travel_at(fields, slot, pr, pc, r, c):  # pragma: no cover - jitted
    """Steps from (pr, pc) to (r, c): ``fields[slot]`` if ``slot >= 0``, else Manhattan.

    ``slot`` and ``fields`` come from :meth:`aoisearch.sim.World.travel_fields`.
    """
    if slot >= 0:
        return fields[slot, r, c]
    return manhattan(pr, pc, r, c)


def staircase(pos: np.ndarray, target: np.ndarray, rows_first: bool) -> np.ndarray:
    """(B,) :func:`step_along` on an obstacle-free rectangle, without a field: the staircase."""
    d_row = target[:, 0] - pos[:, 0]
    d_col = target[:, 1] - pos[:, 1]
    row_act = np.where(d_row > 0, int(Action.FORWARD), int(Action.BACK))
    col_act = np.where(d_col > 0, int(Action.RIGHT), int(Action.LEFT))
    if rows_first:
        act = np.where(d_row != 0, row_act, np.where(d_col != 0, col_act, _HOVER))
    else:
        act = np.where(d_col != 0, col_act, np.where(d_row != 0, row_act, _HOVER))
    return act.astype(np.int64)
