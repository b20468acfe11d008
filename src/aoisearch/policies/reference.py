"""Slow, obviously-correct NumPy versions of the planners' kernels, to cross-check them.

Nothing here is on a hot path: whole-map array expressions, written for clarity (STYLE.md: every
kernel has a plain version it is checked against).
"""

from __future__ import annotations

import numpy as np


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


def view_scores(cell_values: np.ndarray, pos: tuple[int, int], s: int) -> np.ndarray:
    """(H, W) score of every view: footprint value / (Manhattan travel + 1); -inf off the area.

    Views worth nothing score 0.
    """
    H, W = cell_values.shape
    gain = _box_sum(cell_values, s)
    rows, cols = np.indices((H, W))
    travel = np.abs(rows - pos[0]) + np.abs(cols - pos[1])
    score = np.where(gain > 1e-12, gain / (travel + 1.0), 0.0)
    allowed = (rows >= s) & (rows <= H - 1 - s) & (cols >= s) & (cols <= W - 1 - s)
    return np.where(allowed, score, -np.inf)


def frontier_distance(seen: np.ndarray, pos: tuple[int, int], s: int) -> int | None:
    """Manhattan distance to the nearest allowed cell whose footprint holds an unimaged cell."""
    H, W = seen.shape
    unseen_in_view = _box_sum(~seen, s) > 0
    rows, cols = np.indices((H, W))
    allowed = (rows >= s) & (rows <= H - 1 - s) & (cols >= s) & (cols <= W - 1 - s)
    frontier = unseen_in_view & allowed
    if not frontier.any():
        return None
    travel = np.abs(rows - pos[0]) + np.abs(cols - pos[1])
    return int(travel[frontier].min())
