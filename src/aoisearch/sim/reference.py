"""A slow, obviously-correct model of one mission, to cross-check the compiled kernels.

Nothing here is on a hot path: it loops over cells in plain Python on purpose, so the tests can
compare it with :class:`aoisearch.sim.World` step for step (STYLE.md: every kernel has a plain
version it is checked against).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from aoisearch.sim.constants import (
    ACTION_DELTAS,
    BLOCKED_NEIGHBOUR_V,
    DRONE_VALUE,
    NEIGHBOUR_DELTAS,
    NOFLY_VALUE,
    OFF_MAP_VALUE,
    TARGET_VALUE,
)

if TYPE_CHECKING:
    from aoisearch.sim.world import World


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


def observation(world: World, row: int, show_target: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Row ``row``'s state vector and egocentric map m_t, built afresh from the world's arrays.

    The state: o_t (the detector over the footprint, row-major), V of the left, right, top and
    bottom neighbours (``BLOCKED_NEIGHBOUR_V`` where the drone may not go), the offset to T_L.
    m_t: the window of M around ``ego_center``, padded with ``OFF_MAP_VALUE``, no-fly cells as
    ``NOFLY_VALUE`` (maps with zones), T_L marked (``show_target``), then the drone
    (``mark_drone``). Whole-array slicing, not the kernels' per-row loops.
    """
    c = world.config
    s, half = c.camera_half_size, c.ego_half_size
    m = int(world.map_index[row])
    r, col = (int(v) for v in world.pos[row])
    o_t = world.detector[m, r - s : r + s + 1, col - s : col + s + 1].ravel()
    v = []
    for dr, dc in NEIGHBOUR_DELTAS:
        nr, nc = r + int(dr), col + int(dc)
        inside = 0 <= nr < world.height and 0 <= nc < world.width
        if not (inside and world.flyable[m, nr, nc]):
            v.append(BLOCKED_NEIGHBOUR_V)
            continue
        n = float(world.visits[row, nr, nc])
        v.append((1.0 if n > 0 else 0.0) if c.visit_encoding == "binary" else n / (n + 1.0))
    target = world.local_target[row]
    offset = [float(target[0] - r), float(target[1] - col)]
    state = np.concatenate([o_t, np.array(v + offset)]).astype(np.float32)
    grid = world.known[row].astype(np.float32)
    if world.zoned[m]:
        grid = np.where(world.nofly[m], np.float32(NOFLY_VALUE), grid)
    padded = np.pad(grid, half, constant_values=np.float32(OFF_MAP_VALUE))
    cr, cc = (int(x) for x in world.ego_center[row])  # padded[cr, cc] is M's (cr - half, ...)
    ego = padded[cr : cr + 2 * half + 1, cc : cc + 2 * half + 1].copy()
    for (mr, mc), value, on in (
        (target, TARGET_VALUE, show_target),
        ((r, col), DRONE_VALUE, c.mark_drone),
    ):
        i, j = int(mr) - cr + half, int(mc) - cc + half
        if on and 0 <= i <= 2 * half and 0 <= j <= 2 * half:
            ego[i, j] = value
    return state, ego
