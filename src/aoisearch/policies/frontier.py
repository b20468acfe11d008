"""Frontier exploration (Yamauchi 1997) on the camera grid: go to the nearest frontier, repeat.

The frontier is the border of the imaged area; a *frontier view* is an allowed cell whose
footprint holds an unimaged cell. Each mission flies to the nearest frontier view found by BFS over
the allowed area (:func:`aoisearch.policies.kernels.frontier_targets`) and plans again once its
target no longer extends the imaged area (usually on arrival, sooner if the target was imaged on
the way). It reads only ``world.seen`` and ``world.pos``.
"""

from __future__ import annotations

import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.policies import kernels
from aoisearch.policies.base import Policy
from aoisearch.sim import World
from aoisearch.types import IntArray


class FrontierPolicy:
    """Nearest-frontier exploration, planned per mission, moved as a batch."""

    name = "frontier"
    uses_ground_truth = False

    def reset(self, world: World) -> None:
        """Plan every mission's first frontier."""
        self.targets = world.pos.copy()  # (B, 2) current frontier view of each mission
        self._live = np.zeros(world.num_missions, dtype=np.bool_)  # (B,) target still useful
        self._finished = np.zeros(world.num_missions, dtype=np.bool_)  # (B,) nothing left
        self._plan(world, np.arange(world.num_missions))

    def _plan(self, world: World, missions: IntArray) -> None:
        kernels.frontier_targets(
            missions, world.pos, world.seen, world.config.camera_half_size, world.flyable,
            world.map_index, self.targets,
        )  # fmt: skip

    def act(self, world: World) -> IntArray:
        """Re-plan the missions whose target is used up, then step every drone towards its own."""
        kernels.footprints_unseen(
            world.seen, self.targets, world.config.camera_half_size, self._live
        )
        stale = np.flatnonzero(~self._live & ~world.done & ~self._finished)
        if stale.size:
            self._plan(world, stale)
            # a BFS that found no frontier leaves the target on the drone: the map is imaged
            kernels.footprints_unseen(
                world.seen, self.targets, world.config.camera_half_size, self._live
            )
            self._finished[stale] = ~self._live[stale]
        return world.step_towards(self.targets)


def make_frontier(**options: object) -> Policy:
    """Frontier exploration (no options)."""
    if options:
        raise ConfigError(f"frontier takes no options; got {', '.join(sorted(options))}")
    return FrontierPolicy()
