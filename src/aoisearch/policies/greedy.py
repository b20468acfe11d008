"""Greedy information-gain planning: fly to the view with the most expected new AoI per step.

Every allowed cell is a candidate view. Its value is the expected AoI mass of the unimaged cells in
its footprint, estimated from the detector values seen so far (a local mean, shrunk towards an
uninformed prior: the mean detector value seen so far, or :attr:`GreedyConfig.prior`), plus a
small bonus per unimaged cell; it is divided by the travel + 1 (the shortest flyable path:
Manhattan on maps without no-fly zones). The best view is chosen
over all candidates at once; the view values are cached and updated from summed-area tables only
where the drone images (:mod:`aoisearch.policies.greedy_kernels`), with the largest value terms of
every 16 x 16 block of views, so a plan searches only the blocks whose bound can beat the best
view found (the same view as a full scan: a test compares them; a fleet's drones, which skip each
other's claims, still scan in full). The drone flies there, and plans again on arrival or every
:attr:`GreedyConfig.replan_every` steps.

It reads ``world.seen``, ``world.known`` and ``world.pos`` only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.policies import greedy_kernels
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import claim_reach, claims_of, drone_order, drones_of
from aoisearch.policies.imaged_mean import ImagedMean
from aoisearch.policies.moves import at_target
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
    """The greedy next-best-view planner, vectorised over the batch.

    ``act`` must be called once per world step (the protocol): the cached view values are updated
    around the drone after every step, and recomputed in full when a mission moved on otherwise.
    """

    name = "greedy"
    uses_ground_truth = False

    def __init__(self, config: GreedyConfig | None = None) -> None:
        self.config = config if config is not None else GreedyConfig()

    def reset(self, world: World) -> None:
        """Compute every mission's view values and plan the first views."""
        B, H, W = world.num_missions, world.height, world.width
        K = drones_of(world)
        # the view values are the mission's: one slot per mission, shared by its K drones
        self._lead = np.arange(0, B, K)  # (S,) first drone row of each slot
        self._slot = np.arange(B) // K  # (B,) slot of each drone row
        S = self._lead.size
        self.targets = world.pos.copy()  # (B, 2) chosen view of each drone
        self.gains = np.zeros(B, dtype=np.float64)  # (B,) value of the chosen view
        self.since_plan = np.zeros(B, dtype=np.int64)  # (B,) steps since the last plan
        self.terms = np.zeros((S, 3, H, W), dtype=np.float64)  # (S, 3, H, W) A, C, U per view
        k = greedy_kernels.BLOCK
        blocks = (S, 3, -(-H // k), -(-W // k))
        self.maxima = np.zeros(blocks, dtype=np.float64)  # (S, 3, nbr, nbc) per block of views
        self._mean = ImagedMean(world) if self.config.prior is None else None
        self._prior = np.full(B, self.config.prior or 0.0, dtype=np.float64)  # (B,)
        self._steps = world.steps.copy()  # (B,) world step at the last update
        self._seeds = world.seeds.copy()  # (B,) mission seeds at the last update
        self._imaged = world.imaged_count[self._lead].copy()  # (S,) imaged cells then
        everywhere = np.full((S, 2), max(H, W))
        self._update(world, self._lead, 0 * everywhere, everywhere)
        self._plan(world, np.arange(B))

    def _update(self, world: World, rows: IntArray, lo: IntArray, hi: IntArray) -> None:
        """Recompute the view terms in the windows [lo, hi] of views of the listed drone rows."""
        c = self.config
        slots = self._slot[rows]
        greedy_kernels.update_terms(
            rows, slots, lo, hi, world.seen, world.known,
            world.config.camera_half_size, np.array(world.allowed_box, dtype=np.int64),
            c.smoothing_radius, c.prior_count, self.terms,
        )  # fmt: skip
        greedy_kernels.block_maxima(
            rows, slots, lo, hi, self.terms, world.flyable, world.map_index,
            greedy_kernels.BLOCK, self.maxima,
        )  # fmt: skip

    def _refresh(self, world: World) -> None:
        """Bring the view values up to date with what the drones imaged since the last call."""
        S, K = self._lead.size, drones_of(world)
        # a mission restarted since (World.reset of some missions) is recomputed in full, even
        # when its new start happens to image as many cells as it had imaged
        restarted = (world.steps < self._steps) | (world.seeds != self._seeds)
        restarted = np.any(restarted.reshape(S, K), axis=1)
        changed = (world.imaged_count[self._lead] != self._imaged) | restarted
        if changed.any():
            stepped = np.all((world.steps == self._steps + 1).reshape(S, K), axis=1)
            once = changed & ~restarted & stepped
            # one step images only the current footprints: views within 2s + radius change
            reach = 2 * world.config.camera_half_size + self.config.smoothing_radius
            pos = world.pos.reshape(S, K, 2)
            near = np.flatnonzero(once)
            far = np.flatnonzero(changed & ~once)
            rows = np.concatenate([np.repeat(self._lead[near], K), self._lead[far]])
            lo = np.concatenate([(pos[near] - reach).reshape(-1, 2), np.zeros((far.size, 2))])
            hi = np.concatenate(
                [
                    (pos[near] + reach).reshape(-1, 2),
                    np.full((far.size, 2), max(world.height, world.width)),
                ]
            )
            self._update(world, rows, lo.astype(np.int64), hi.astype(np.int64))
        self._steps[:] = world.steps
        self._seeds[:] = world.seeds
        self._imaged[:] = world.imaged_count[self._lead]
        if self._mean is not None:
            self._mean.update(world)

    def _plan(self, world: World, missions: IntArray) -> None:
        c = self.config
        if c.prior is None:
            assert self._mean is not None
            self._prior[missions] = self._mean.means(missions)
        for group in drone_order(world, missions):  # drone 0's first: later ones see its claim
            slot, fields = world.travel_fields(group)
            claims = claims_of(world, group, self.targets)
            if claims.shape[1] == 0:  # one drone per mission: the bounded search
                greedy_kernels.plan_views_bounded(
                    group, self._slot[group], world.pos, self.terms, self._prior,
                    c.unseen_bonus, world.flyable, world.map_index, slot, fields, self.maxima,
                    greedy_kernels.BLOCK, self.targets, self.gains,
                )  # fmt: skip
                continue
            greedy_kernels.plan_views(
                group, self._slot[group], world.pos, self.terms, self._prior, c.unseen_bonus,
                world.flyable, world.map_index, slot, fields, claims, claim_reach(world),
                self.targets, self.gains,
            )  # fmt: skip
        self.since_plan[missions] = 0

    def act(self, world: World) -> IntArray:
        """Plan where a mission arrived or its plan is old, then step towards the views."""
        self._refresh(world)
        due = at_target(world.pos, self.targets) | (self.since_plan >= self.config.replan_every)
        # a mission whose best view gains nothing has imaged the whole map: it hovers for good
        due &= ~world.done & (self.gains > 0)
        if due.any():
            self._plan(world, np.flatnonzero(due))
        self.since_plan += 1
        return world.step_towards(self.targets)


def make_greedy(**options: object) -> Policy:
    """The greedy information-gain planner; options: :class:`GreedyConfig` fields."""
    return GreedyPolicy(from_options(GreedyConfig, options))
