"""Each mission's mean detector value over the cells it has imaged, kept up to date per map row.

Greedy and RDE shrink their estimate of unimaged cells towards this mean (their uninformed
prior). Summing ``known`` over ``seen`` for the whole map at every plan reads H x W cells; here
each row's sum and count are kept, and after a step only the rows of the drone's footprint are
recounted (:func:`aoisearch.policies.greedy_kernels.row_sums`), so a plan reads H row totals.
The sum is taken row by row, so it equals the whole-map sum up to rounding (tested to 1e-12).
"""

from __future__ import annotations

import numpy as np

from aoisearch.policies import greedy_kernels
from aoisearch.sim import World
from aoisearch.types import Float64Array, IntArray


class ImagedMean:
    """Per-row sums of the imaged cells' detector values of every mission of a world.

    Call :meth:`update` after world steps (once per step keeps it cheap; a mission that did not
    step exactly once since, or was restarted, is recounted in full) and :meth:`means` to read.
    """

    def __init__(self, world: World) -> None:
        B, H = world.num_missions, world.height
        self.sums = np.zeros((B, H), dtype=np.float64)  # (B, H) detector sum of imaged cells
        self.counts = np.zeros((B, H), dtype=np.int64)  # (B, H) imaged cells per row
        self._all = np.arange(B, dtype=np.int64)
        self._recount(world, self._all, np.tile([0, H], (B, 1)))
        self._remember(world)

    def _remember(self, world: World) -> None:
        self._steps = world.steps.copy()  # (B,) world step at the last update
        self._seeds = world.seeds.copy()  # (B,) mission seeds then
        self._imaged = world.imaged_count.copy()  # (B,) imaged cells then

    def _recount(self, world: World, missions: IntArray, rows: IntArray) -> None:
        greedy_kernels.row_sums(
            missions, missions, rows[:, 0], rows[:, 1], world.seen, world.known, self.sums,
            self.counts,
        )  # fmt: skip

    def update(self, world: World) -> None:
        """Recount the rows the missions imaged since the last update."""
        restarted = (world.steps < self._steps) | (world.seeds != self._seeds)
        changed = (world.imaged_count != self._imaged) | restarted
        if changed.any():
            once = changed & ~restarted & (world.steps == self._steps + 1)
            s = world.config.camera_half_size  # one step images the footprint's rows only
            footprint = world.pos[:, :1] + np.array([-s, s])
            rows = np.where(once[:, None], footprint, [0, world.height])
            idx = np.flatnonzero(changed)
            self._recount(world, idx, rows[idx])
        self._remember(world)

    def means(self, missions: IntArray) -> Float64Array:
        """(K,) the mean detector value over each listed mission's imaged cells (0 if none)."""
        idx = np.ascontiguousarray(missions, dtype=np.int64)
        out = np.zeros(self.sums.shape[0], dtype=np.float64)
        greedy_kernels.means_of_rows(idx, idx, self.sums, self.counts, out)
        return out[idx]
