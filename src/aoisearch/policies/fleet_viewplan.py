"""The view planner for K drones per mission: one belief and one set of view values per mission.

On a :class:`~aoisearch.sim.fleet.FleetWorld` the mission's knowledge (imaged mask, M) is the same
in its K drone rows, so the belief, the local statistics and the view values G are kept once per
mission (a *slot*), read from the mission's first row (strided views of the world's arrays, no
copy): the belief network runs once per mission and refresh, not once per drone, and every drone
plans on the values that fold in all the drones' footprints at once. The drones plan in drone
order on those values (:mod:`aoisearch.policies.claims`: no drone takes a view overlapping
another's target, each prefers its Voronoi share), each with its own target and budget, and
re-choose among their best views by the planner's look-ahead
(:func:`aoisearch.policies.viewplan_lookahead.plan_lookahead`) within the same claims.

:class:`aoisearch.policies.viewplan.ViewPlanPolicy` hands a fleet of K > 1 drones to
:class:`MissionViewPlan`; a single-drone world never comes here.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from aoisearch.policies import greedy_kernels, viewplan_kernels, viewplan_lookahead
from aoisearch.policies.claims import claim_reach, claims_of, drone_order, drones_of
from aoisearch.policies.moves import at_target
from aoisearch.sim import World
from aoisearch.types import BoolArray, IntArray

if TYPE_CHECKING:
    from aoisearch.policies.viewplan import BeliefModel, ViewPlanConfig


@dataclass(frozen=True)
class MissionKnowledge:
    """What the drones of each mission know, one row per mission (views of the lead rows)."""

    seen: BoolArray  # (S, H, W) imaged cells of each mission
    known: np.ndarray  # (S, H, W) the allocentric map M of each mission
    height: int
    width: int

    @classmethod
    def of(cls, world: World) -> MissionKnowledge:
        """The lead-row views of a fleet world (every K-th row: no copy)."""
        K = drones_of(world)
        return cls(world.seen[::K], world.known[::K], world.height, world.width)


class MissionViewPlan:
    """The view planner on one belief per mission, flown by the mission's K drones.

    Args:
        config: the view planner's options (:class:`~aoisearch.policies.viewplan.ViewPlanConfig`).
        model: the learned belief (None: the local-mean belief).

    A mission's belief is refreshed every ``belief_every`` steps or once the mission (all its
    drones) imaged ``belief_new_cells`` new cells: the network runs as often per mission as it
    does for one drone per imaged area.
    """

    def __init__(self, config: ViewPlanConfig, model: BeliefModel | None) -> None:
        self.config = config
        self.model = model

    def reset(self, world: World) -> None:
        """Compute every mission's belief and plan the drones' first views."""
        B, H, W, K = world.num_missions, world.height, world.width, drones_of(world)
        S = B // K
        self.K = K
        self.belief = np.zeros((S, H, W), dtype=np.float32)  # (S, H, W) P(AoI) per cell
        self.logits = np.zeros((S, H, W), dtype=np.float32)  # (S, H, W) network's last logits
        self.l0 = np.zeros((S, H, W), dtype=np.float32)  # (S, H, W) local logit at that time
        self.n_near = np.zeros((S, H, W), dtype=np.float32)  # (S, H, W) imaged cells near u
        self.m_near = np.zeros((S, H, W), dtype=np.float32)  # (S, H, W) their detector sum
        self.mine = np.zeros((S, H, W), dtype=np.bool_)  # (S, H, W) imaged cells counted
        self.prior = np.zeros(S, dtype=np.float64)  # (S,) mean imaged detector value
        self.values = np.zeros((S, H, W), dtype=np.float64)  # (S, H, W) every view's worth G
        self.row_max = np.zeros((S, H), dtype=np.float64)  # (S, H) largest G of each row
        self.belief_step = world.steps[::K].copy()  # (S,) world step of the last refresh
        self.belief_imaged = world.imaged_count[::K].copy()  # (S,) imaged cells then
        self._imaged_last = world.imaged_count[::K].copy()  # (S,) imaged cells at the last step
        self.known_then = world.known[::K].copy()  # (S, H, W) M at the last refresh
        self.targets = world.pos.copy()  # (B, 2) chosen view of each drone
        self.gains = np.zeros(B, dtype=np.float64)  # (B,) worth of the chosen view
        self.since_plan = np.zeros(B, dtype=np.int64)  # (B,) steps since the last plan
        self._refresh(world, np.arange(S), skip_unchanged=False)
        self._plan(world, np.arange(B))

    def _refresh(self, world: World, slots: IntArray, *, skip_unchanged: bool = True) -> None:
        c, K = self.config, self.K
        know = MissionKnowledge.of(world)
        if skip_unchanged:  # their belief and values would come back bit for bit: keep them
            self.belief_step[slots] = world.steps[::K][slots]
            changed = viewplan_kernels.knowledge_changed(
                slots, know.known, self.known_then, world.imaged_count[::K], self.belief_imaged
            )
            slots = slots[changed]
            if not slots.size:
                return
        greedy_kernels.seen_means(slots, know.seen, know.known, self.prior)
        np.maximum(self.prior, c.min_prior, out=self.prior)
        if self.model is not None:
            self.model.logits(know, slots, self.logits)  # type: ignore[arg-type]
        viewplan_kernels.refresh_local(
            slots, know.seen, know.known, c.smoothing_radius, c.prior_count, self.prior,
            self.logits, self.model is not None, self.mine, self.n_near, self.m_near, self.l0,
            self.belief,
        )  # fmt: skip
        self.belief_step[slots] = world.steps[::K][slots]
        self.belief_imaged[slots] = world.imaged_count[::K][slots]
        self.known_then[slots] = know.known[slots]
        viewplan_kernels.view_values(
            slots, self.belief, know.seen, world.config.camera_half_size, c.unseen_bonus,
            world.flyable, world.map_index[::K], self.values, self.row_max,
        )  # fmt: skip

    def _observe(self, world: World) -> None:
        """Fold every drone's new footprint cells into its mission's belief and view values."""
        c, K = self.config, self.K
        imaged = world.imaged_count[::K]
        slots = np.flatnonzero(imaged != self._imaged_last)
        self._imaged_last[:] = imaged
        if slots.size == 0:
            return
        know, s = MissionKnowledge.of(world), world.config.camera_half_size
        for q in range(K):
            pos = world.pos[q::K]  # (S, 2): drone q of every mission
            viewplan_kernels.observe_new(
                slots, pos, s, know.seen, know.known, c.smoothing_radius, c.prior_count,
                self.prior, self.logits, c.local_weight, self.model is not None, self.mine,
                self.n_near, self.m_near, self.l0, self.belief,
            )  # fmt: skip
        for q in range(K):  # after all footprints: the values see the whole step's cells
            viewplan_kernels.update_view_values(
                slots, world.pos[q::K], 2 * s + c.smoothing_radius, self.belief, know.seen, s,
                c.unseen_bonus, world.flyable, world.map_index[::K], self.values, self.row_max,
            )  # fmt: skip

    def _plan(self, world: World, rows: IntArray) -> None:
        c, K = self.config, self.K
        remaining = world.config.budget_steps - world.steps
        reach = claim_reach(world)
        seen = MissionKnowledge.of(world).seen
        for group in drone_order(world, rows):  # drone 0's first: later ones see its claim
            q = int(world.drone_index[group[0]])  # type: ignore[attr-defined]
            slot, fields = world.travel_fields(group)
            claims = claims_of(world, group, self.targets)
            pos, left = world.pos[q::K], remaining[q::K]
            targets, gains = self.targets[q::K], self.gains[q::K]
            viewplan_kernels.plan_on_values(
                group // K, pos, self.values, self.row_max, left, c.travel_exponent, slot,
                fields, claims, reach, targets, gains,
            )  # fmt: skip
            if c.lookahead_candidates:
                viewplan_lookahead.plan_lookahead(
                    group // K, pos, self.values, self.row_max, self.belief, seen,
                    world.config.camera_half_size, c.unseen_bonus, left, c.travel_exponent,
                    slot, fields, c.lookahead_candidates, c.lookahead_ratio,
                    c.lookahead_radius, c.lookahead_discount, claims, reach, c.lookahead_views,
                    targets, gains,
                )  # fmt: skip
        self.since_plan[rows] = 0

    def act(self, world: World) -> IntArray:
        """Fold in the new cells, refresh stale beliefs, plan where due, step to the views."""
        c, K = self.config, self.K
        live = ~world.done
        live_slot = np.any(live.reshape(-1, K), axis=1)
        age = world.steps[::K] - self.belief_step
        new = world.imaged_count[::K] - self.belief_imaged
        stale = viewplan_kernels.belief_stale(
            live_slot, age, new, c.belief_every, c.belief_new_cells
        )
        self._observe(world)
        if stale.any():
            self._refresh(world, np.flatnonzero(stale))
        stale_row = np.repeat(stale, K)
        due = at_target(world.pos, self.targets) | (self.since_plan >= c.replan_every) | stale_row
        # a drone whose best view gains nothing has imaged all it can reach: it hovers
        due &= live & ((self.gains > 0) | stale_row)
        if due.any():
            self._plan(world, np.flatnonzero(due))
        self.since_plan += 1
        return world.step_towards(self.targets)
