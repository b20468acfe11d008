"""Greedy information-gain planning: fly to the view with the most expected new AoI per step.

Every allowed cell is a candidate view. Its value is the expected AoI mass of the unimaged cells in
its footprint, estimated from the detector values seen so far (a local mean, shrunk towards an
uninformed prior: the mean detector value seen so far, or :attr:`GreedyConfig.prior`), plus a
small bonus per unimaged cell; it is divided by the Manhattan travel + 1. The best view is chosen
for all candidates at once with summed-area tables (:mod:`aoisearch.policies.kernels`), the drone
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

    def __post_init__(self) -> None:
        owner = "GreedyConfig"
        if self.prior is not None:
            check_range(owner, "prior", self.prior, 0.0, 1.0)
        check_int(owner, "smoothing_radius", self.smoothing_radius, 0, 1000)
        check_range(owner, "prior_count", self.prior_count, 0.0, None, low_open=True)
        check_range(owner, "unseen_bonus", self.unseen_bonus, 0.0, None, low_open=True)
        check_int(owner, "replan_every", self.replan_every, 1)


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
        self._values = np.zeros((B, world.height, world.width), dtype=np.float32)
        self._plan(world, np.arange(B))

    def _prior(self, world: World, missions: IntArray) -> np.ndarray:
        prior = np.zeros(world.num_missions, dtype=np.float64)
        if self.config.prior is not None:
            prior[:] = self.config.prior
            return prior
        # the detector mean over what each mission has imaged (known holds a sentinel elsewhere)
        seen = world.seen[missions]
        total = np.where(seen, world.known[missions], 0.0).sum(axis=(1, 2), dtype=np.float64)
        prior[missions] = total / np.maximum(seen.sum(axis=(1, 2)), 1)
        return prior

    def _plan(self, world: World, missions: IntArray) -> None:
        c = self.config
        kernels.expected_values(
            missions, world.seen, world.known, c.smoothing_radius,
            self._prior(world, missions), c.prior_count, self._values,
        )  # fmt: skip
        kernels.best_views(
            missions, world.pos, world.seen, self._values,
            np.arange(world.num_missions, dtype=np.int64), world.config.camera_half_size,
            c.unseen_bonus, self.targets, self.gains,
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
