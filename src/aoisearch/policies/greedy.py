"""Greedy information-gain planning: fly to the view with the most expected new AoI per step.

Every allowed cell is a candidate view. Its value is the expected AoI mass of the unimaged cells in
its footprint, estimated from the detector values seen so far (a local mean, shrunk towards an
uninformed prior: the mean detector value seen so far, or :attr:`GreedyConfig.prior`), plus a
small bonus per unimaged cell; it is divided by the Manhattan travel + 1. The best view is chosen
over all candidates with summed-area tables (:func:`aoisearch.policies.kernels.best_views`,
searching outwards from the drone and stopping once no farther view can be better), the drone
flies there, and plans again on arrival or every :attr:`GreedyConfig.replan_every` steps.

It reads ``world.seen``, ``world.known`` and ``world.pos`` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.policies import kernels
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.moves import at_target, step_towards
from aoisearch.sim import World
from aoisearch.types import IntArray


@dataclass(frozen=True, kw_only=True)
class GreedyConfig:
    """Options of the greedy information-gain planner."""

    prior: float | None = None
    """Expected value of an unseen cell with nothing seen near it; None: the mean detector value
    the mission has seen so far."""
    smoothing_radius: int = 4
    """Half side of the neighbourhood whose seen detector values inform an unseen cell (0: the
    prior alone, i.e. plain coverage by new cells)."""
    prior_count: float = 4.0
    """Weight of the prior against the seen neighbours, in cells."""
    unseen_bonus: float = 1e-3
    """Value per unimaged cell on top of the expected AoI: breaks ties towards new ground."""
    replan_every: int = 10
    """Plan again after this many steps even before arriving."""
    start_window: int = 8
    """Half side of the first search window around the drone; it doubles until no view outside
    can beat the best inside (the result does not depend on it, only the cost does)."""

    def __post_init__(self) -> None:
        owner = "GreedyConfig"
        if self.prior is not None:
            check_range(owner, "prior", self.prior, 0.0, 1.0)
        check_int(owner, "smoothing_radius", self.smoothing_radius, 0, 1000)
        check_range(owner, "prior_count", self.prior_count, 0.0, None, low_open=True)
        check_range(owner, "unseen_bonus", self.unseen_bonus, 0.0, None, low_open=True)
        check_int(owner, "replan_every", self.replan_every, 1)
        check_int(owner, "start_window", self.start_window, 1)


class GreedyPolicy:
    """The greedy next-best-view planner, vectorised over the batch."""

    name = "greedy"
    uses_ground_truth = False

    def __init__(self, config: GreedyConfig | None = None) -> None:
        self.config = config if config is not None else GreedyConfig()

    def reset(self, world: World) -> None:
        """Allocate the per-mission plans and plan the first views."""
        B = world.num_missions
        self.targets = world.pos.copy()  # (B, 2) chosen view of each mission
        self.gains = np.zeros(B, dtype=np.float64)  # (B,) value of the chosen view
        self.since_plan = np.zeros(B, dtype=np.int64)  # (B,) steps since the last plan
        self._prior = np.full(B, self.config.prior or 0.0, dtype=np.float64)  # (B,)
        self._bound = np.ones(B, dtype=np.float64)  # (B,) upper bound of a cell's value
        self._no_values = np.zeros((1, 1, 1), dtype=np.float32)  # greedy never reads a grid
        self._value_index = np.zeros(B, dtype=np.int64)
        self._plan(world, np.arange(B))

    def _plan(self, world: World, missions: IntArray) -> None:
        c = self.config
        if c.prior is None:
            kernels.seen_means(missions, world.seen, world.known, self._prior)
        # no cell is worth more than a detector value of 1 (or the prior) plus the bonus
        self._bound[:] = max(1.0, c.prior or 0.0) + c.unseen_bonus
        kernels.best_views(
            missions, world.pos, world.seen, world.known, self._no_values, self._value_index,
            False, world.config.camera_half_size, c.smoothing_radius, self._prior,
            c.prior_count, c.unseen_bonus, self._bound, c.start_window, self.targets, self.gains,
        )  # fmt: skip
        self.since_plan[missions] = 0

    def act(self, world: World) -> IntArray:
        """Plan where a mission arrived or its plan is old, then step towards the views."""
        due = at_target(world.pos, self.targets) | (self.since_plan >= self.config.replan_every)
        # a mission whose best view gains nothing has imaged the whole map: it hovers for good
        due &= ~world.done & (self.gains > 0)
        if due.any():
            self._plan(world, np.flatnonzero(due))
        self.since_plan += 1
        return step_towards(world.pos, self.targets)


def make_greedy(**options: object) -> Policy:
    """The greedy information-gain planner; options: :class:`GreedyConfig` fields."""
    return GreedyPolicy(from_options(GreedyConfig, options))
