"""Claims of the drones of one mission: a planner never sends two drones to overlapping views.

On a :class:`~aoisearch.sim.fleet.FleetWorld` every drone row runs the single-drone planner on the
mission's shared map; a drone that plans skips every view whose footprint overlaps the view another
drone of its mission is flying to (its *claim*), and prefers the views nearer to it than to any
other drone of its mission (its share of a Voronoi split, taken from the drones' cells; a drone
whose share holds nothing left takes the best view anywhere). Drones plan in drone order
(sequential greedy assignment): drone j sees the views drones 0..j-1 chose in the same step.
On a single-drone :class:`~aoisearch.sim.World` there are no claims and the planners plan as they
always did.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from aoisearch.sim import World
from aoisearch.types import IntArray


@nb.njit(cache=True, nogil=True)
def is_claimed(claims, i, r, c, reach):  # pragma: no cover - jitted
    """Whether view (r, c) lies within ``reach`` (Chebyshev) of a claim of listed drone i.

    ``claims`` is (n, C, 4): the view (row, col) each other drone of drone i's mission flies to,
    then that drone's cell (row, col).
    """
    for q in range(claims.shape[1]):
        if abs(claims[i, q, 0] - r) <= reach and abs(claims[i, q, 1] - c) <= reach:
            return True
    return False


@nb.njit(cache=True, nogil=True)
def nearer_to_another(claims, i, r, c, own_r, own_c):  # pragma: no cover - jitted
    """Whether another drone of the mission is strictly nearer (Manhattan) to view (r, c).

    The views nearer to a drone than to the others are its share (a Voronoi split of the map
    between the drones); a planner takes a view outside its share only when its share is empty.
    """
    own = abs(r - own_r) + abs(c - own_c)
    for q in range(claims.shape[1]):
        if abs(r - claims[i, q, 2]) + abs(c - claims[i, q, 3]) < own:
            return True
    return False


def claim_reach(world: World) -> int:
    """2s: views closer than this (Chebyshev) to a claim have footprints overlapping it."""
    return 2 * world.config.camera_half_size


def drones_of(world: World) -> int:
    """K, the drones per mission of the world (1 for a single-drone world)."""
    return int(getattr(world, "drones", 1))


def drone_order(world: World, rows: IntArray) -> list[IntArray]:
    """The listed rows grouped by drone number, drone 0's first (one group without a fleet)."""
    rows = np.asarray(rows, dtype=np.int64)
    if drones_of(world) == 1:
        return [rows]
    number = world.drone_index[rows]  # type: ignore[attr-defined]
    return [rows[number == j] for j in range(drones_of(world)) if np.any(number == j)]


def partners_of(world: World, rows: IntArray) -> IntArray:
    """(len(rows), K-1) the rows of the other drones of each listed row's mission."""
    K = drones_of(world)
    others = np.array([[x for x in range(K) if x != j] for j in range(K)], dtype=np.int64)
    base = world.mission_of[rows] * K  # type: ignore[attr-defined]
    return np.asarray(base[:, None] + others[world.drone_index[rows]])  # type: ignore[attr-defined]


def claims_of(world: World, rows: IntArray, targets: IntArray) -> IntArray:
    """(len(rows), K-1, 4) the target and the cell of the other drones of each row's mission.

    Drones whose budget is spent claim nothing (their claim lies far off the map).
    """
    rows = np.asarray(rows, dtype=np.int64)
    if drones_of(world) == 1:
        return np.zeros((rows.size, 0, 4), dtype=np.int64)
    idx = partners_of(world, rows)
    claims = np.concatenate([targets[idx], world.pos[idx]], axis=2)
    claims[world.done[idx]] = -10 * (world.height + world.width)
    return np.ascontiguousarray(claims, dtype=np.int64)


def claimed_cells(claims: IntArray, cells: IntArray, reach: int) -> np.ndarray:
    """(n, ...) whether each of the cells (n, ..., 2) of listed drone i lies within ``reach``
    (Chebyshev) of a claim in ``claims[i]`` (:func:`is_claimed`, for many cells at once)."""
    view = claims[:, :, :2].reshape((claims.shape[0],) + (1,) * (cells.ndim - 2) + (-1, 2))
    gap = np.abs(cells[..., None, :] - view).max(axis=-1)  # (n, ..., C)
    return np.asarray((gap <= reach).any(axis=-1))


def held_regions(world: World, rows: IntArray, holding: np.ndarray) -> np.ndarray | None:
    """(len(rows), N) the target regions of the other drones of each row's mission.

    Only drones where ``holding`` (B,) is True hold their region (a drone that finished, or one
    choosing a new region in the same call, holds none). None without a fleet (K = 1).
    """
    rows = np.asarray(rows, dtype=np.int64)
    if drones_of(world) == 1:
        return None
    idx = partners_of(world, rows)
    held = np.zeros((rows.size, world.segmentation.num_regions), dtype=np.bool_)
    lines = np.broadcast_to(np.arange(rows.size)[:, None], idx.shape)
    held[lines[holding[idx]], world.target_region[idx][holding[idx]]] = True
    return held
