"""Frontier exploration (Yamauchi 1997) on the camera grid: go to the nearest frontier, repeat.

The frontier is the border of the imaged area. A *frontier view* is a flyable cell whose
footprint is mostly unimaged: at least ``min_unseen_fraction`` of its (2s+1)² cells were never
imaged (by default all of them), so consecutive views are spaced by the footprint, as the passes
of any coverage planner are. When no such view is left, the nearest view with any unimaged cell is
taken, so the map still gets imaged to its last strip. ``min_unseen_fraction = 0`` (registered as
``frontier-nearest``) is the classical rule, kept for the record: the nearest view with *any*
unimaged cell, which is always one row into unimaged ground, so passes re-image 4 of every 5 rows
(flown coverage ≈ 0.56 on the paper maps, like the paper's sweep).

Each mission flies to its view, found by BFS over the flyable cells
(:func:`aoisearch.policies.kernels.frontier_targets`), and plans again once its target no longer
extends the imaged area (usually on arrival, sooner if the target was imaged on the way). It reads
only ``world.seen``, ``world.pos`` and the world's flight rules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_range
from aoisearch.policies import kernels
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import claim_reach, claims_of, drone_order, drones_of
from aoisearch.sim import World
from aoisearch.types import IntArray


@dataclass(frozen=True, kw_only=True)
class FrontierConfig:
    """Options of frontier exploration."""

    min_unseen_fraction: float = 1.0
    """Share of a view's footprint that must be unimaged for it to count as a frontier view
    (1: the whole footprint, so views are a footprint apart; 0: any unimaged cell, the classical
    nearest frontier)."""

    def __post_init__(self) -> None:
        check_range("FrontierConfig", "min_unseen_fraction", self.min_unseen_fraction, 0.0, 1.0)


class FrontierPolicy:
    """Nearest-frontier exploration, planned per mission, moved as a batch."""

    uses_ground_truth = False

    def __init__(self, config: FrontierConfig | None = None, name: str = "frontier") -> None:
        self.config = config if config is not None else FrontierConfig()
        self.name = name

    def reset(self, world: World) -> None:
        """Plan every mission's first frontier."""
        footprint = world.config.footprint_side**2
        need = max(1, math.ceil(self.config.min_unseen_fraction * footprint - 1e-9))
        # (B,) unimaged cells a view needs; drops to 1 for good once no such view is left (the
        # imaged area only grows), so the last strips cost no whole-map searches
        self._need = np.full(world.num_missions, need, dtype=np.int64)
        self.targets = world.pos.copy()  # (B, 2) current frontier view of each mission
        self._live = np.zeros(world.num_missions, dtype=np.bool_)  # (B,) target still useful
        self._finished = np.zeros(world.num_missions, dtype=np.bool_)  # (B,) nothing left
        self._plan(world, np.arange(world.num_missions))

    def _plan(self, world: World, missions: IntArray, claimed: bool = True) -> None:
        s = world.config.camera_half_size
        for need in np.unique(self._need[missions]):
            group = missions[self._need[missions] == need]
            # a fleet's drones plan in drone order, each skipping the others' views (claims)
            for rows in drone_order(world, group) if claimed else [group]:
                no_claims = not claimed or drones_of(world) == 1
                claims = claims_of(world, rows, self.targets)[:, : 0 if no_claims else None]
                kernels.claimed_frontier_targets(
                    rows, world.pos, world.seen, s, world.flyable, world.map_index, self.targets,
                    int(need), claims, claim_reach(world), False,
                )  # fmt: skip
            if need > 1:
                r, c = self.targets[group, 0], self.targets[group, 1]
                offsets = np.arange(-s, s + 1)
                rows = r[:, None, None] + offsets[None, :, None]
                cols = c[:, None, None] + offsets[None, None, :]
                unseen = (~world.seen[group[:, None, None], rows, cols]).sum(axis=(1, 2))
                self._need[group[unseen < need]] = 1

    def act(self, world: World) -> IntArray:
        """Re-plan the missions whose target is used up, then step every drone towards its own."""
        kernels.footprints_unseen(
            world.seen, self.targets, world.config.camera_half_size, self._live
        )
        stale = np.flatnonzero(~self._live & ~world.done & ~self._finished)
        if stale.size:
            self._plan(world, stale)
            kernels.footprints_unseen(
                world.seen, self.targets, world.config.camera_half_size, self._live
            )
            left = stale[~self._live[stale]]
            if left.size and drones_of(world) > 1:  # all that is left is claimed: help there
                self._plan(world, left, claimed=False)
                kernels.footprints_unseen(
                    world.seen, self.targets, world.config.camera_half_size, self._live
                )
            # a BFS that found no frontier leaves the target on the drone: the map is imaged
            self._finished[stale] = ~self._live[stale]
        return world.step_towards(self.targets)


def make_frontier(**options: object) -> Policy:
    """Frontier exploration; options: :class:`FrontierConfig` fields."""
    return FrontierPolicy(from_options(FrontierConfig, options))


def make_frontier_nearest(**options: object) -> Policy:
    """The classical nearest frontier (any unimaged cell): ``frontier`` with fraction 0."""
    config = from_options(FrontierConfig, {"min_unseen_fraction": 0.0, **options})
    return FrontierPolicy(config, name="frontier-nearest")
