"""A slow, obviously-correct model of one mission, to cross-check the compiled kernels.

Nothing here is on a hot path: it loops over cells in plain Python on purpose, so the tests can
compare it with :class:`aoisearch.sim.World` step for step (STYLE.md: every kernel has a plain
version it is checked against).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from aoisearch.sim.constants import ACTION_DELTAS


@dataclass
class ReferenceMission:
    """One mission over one map, stepped in plain Python."""

    truth: np.ndarray
    detector: np.ndarray
    start: tuple[int, int]
    camera_half_size: int = 2
    budget_steps: int = 18_000
    nofly: np.ndarray | None = None
    path: list[tuple[int, int]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.path = [(self.start[0], self.start[1])]

    def flyable(self, r: int, c: int) -> bool:
        """The footprint around (r, c) lies on the map and (r, c) is not a no-fly cell."""
        s = self.camera_half_size
        inside = s <= r < self.height - s and s <= c < self.width - s
        return inside and (self.nofly is None or not bool(self.nofly[r, c]))

    @property
    def height(self) -> int:
        """Map rows."""
        return int(self.truth.shape[0])

    @property
    def width(self) -> int:
        """Map columns."""
        return int(self.truth.shape[1])

    def step(self, action: int) -> None:
        """Apply one action (a move off the allowed area is a hover)."""
        if len(self.path) - 1 >= self.budget_steps:
            return
        r, c = self.path[-1]
        nr, nc = r + int(ACTION_DELTAS[action, 0]), c + int(ACTION_DELTAS[action, 1])
        if not self.flyable(nr, nc):
            nr, nc = r, c
        self.path.append((nr, nc))

    def metrics(self) -> dict[str, float]:
        """AoI coverage, flown coverage and imaged area recomputed from the whole path."""
        s = self.camera_half_size
        seen = np.zeros(self.truth.shape, dtype=bool)
        flown = np.zeros(self.truth.shape, dtype=bool)
        for r, c in self.path:
            flown[r, c] = True
            for rr in range(r - s, r + s + 1):
                for cc in range(c - s, c + s + 1):
                    seen[rr, cc] = True
        total = float(self.truth.sum(dtype=np.float64))
        cells = float(self.truth.size)
        return {
            "aoi_coverage": float(self.truth[seen].sum(dtype=np.float64)) / total if total else 0.0,
            "flown_coverage": flown.sum() / cells,
            "imaged_area": seen.sum() / cells,
        }

    def visit_counts(self) -> np.ndarray:
        """Times each cell was stood on."""
        counts = np.zeros(self.truth.shape, dtype=np.int64)
        for r, c in self.path:
            counts[r, c] += 1
        return counts


def distance_field(flyable: np.ndarray, source: tuple[int, int]) -> np.ndarray:
    """(H, W) int64 shortest 4-move path length over ``flyable`` cells to ``source``; -1: none.

    A wavefront grown one ring at a time with whole-array shifts, not a queue: a different
    algorithm from the compiled breadth-first search it checks.
    """
    flyable = np.asarray(flyable, dtype=bool)
    dist = np.full(flyable.shape, -1, dtype=np.int64)
    if not flyable[source]:
        return dist
    front = np.zeros(flyable.shape, dtype=bool)
    front[source] = True
    d = 0
    while front.any():
        dist[front] = d
        grown = np.zeros_like(front)
        grown[1:, :] |= front[:-1, :]
        grown[:-1, :] |= front[1:, :]
        grown[:, 1:] |= front[:, :-1]
        grown[:, :-1] |= front[:, 1:]
        front = grown & flyable & (dist < 0)
        d += 1
    return dist
