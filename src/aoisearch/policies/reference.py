"""Slow, obviously-correct NumPy versions of the planners' kernels, to cross-check them.

Nothing here is on a hot path: whole-map array expressions, written for clarity (STYLE.md: every
kernel has a plain version it is checked against).
"""

from __future__ import annotations

import numpy as np

from aoisearch.sim.reference import distance_field


def _box_sum(grid: np.ndarray, half: int) -> np.ndarray:
    """Sum over the (2 half + 1)^2 window around every cell, clipped at the map's edges."""
    padded = np.pad(grid.astype(np.float64), half)
    out = np.zeros(grid.shape, dtype=np.float64)
    H, W = grid.shape
    for dr in range(2 * half + 1):
        for dc in range(2 * half + 1):
            out += padded[dr : dr + H, dc : dc + W]
    return out


def greedy_cell_values(
    seen: np.ndarray, known: np.ndarray, radius: int, prior: float, prior_count: float, bonus: float
) -> np.ndarray:
    """Greedy's value of imaging each cell: the shrunk local detector mean (0 where imaged)."""
    count = _box_sum(seen, radius)
    mass = _box_sum(np.where(seen, known, 0.0), radius)
    estimate = (mass + prior_count * prior) / (count + prior_count) + bonus
    return np.where(seen, 0.0, estimate)


def view_gains(cell_values: np.ndarray, s: int, flyable: np.ndarray) -> np.ndarray:
    """(H, W) value of every view's footprint; -inf where the drone may not stand."""
    return np.where(flyable, _box_sum(cell_values, s), -np.inf)


def view_scores(
    cell_values: np.ndarray, pos: tuple[int, int], s: int, flyable: np.ndarray
) -> np.ndarray:
    """(H, W) score of every view: footprint value / (flyable travel + 1); -inf where unreachable.

    Views worth nothing score 0.
    """
    gain = view_gains(cell_values, s, flyable)
    travel = distance_field(flyable, pos)
    score = np.where(gain > 1e-12, gain / (travel + 1.0), 0.0)
    return np.where(travel >= 0, score, -np.inf)


def frontier_distance(
    seen: np.ndarray, pos: tuple[int, int], s: int, flyable: np.ndarray
) -> int | None:
    """Flyable travel to the nearest reachable view whose footprint holds an unimaged cell."""
    unseen_in_view = _box_sum(~seen, s) > 0
    travel = distance_field(flyable, pos)
    frontier = unseen_in_view & (travel >= 0)
    if not frontier.any():
        return None
    return int(travel[frontier].min())
