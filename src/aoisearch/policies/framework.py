"""The selector / navigate / exploit framework of the paper (§IV), as one reusable controller.

Each mission cycles: the region selector (``world.select_regions``, paper Eq. 5) picks a target
region; a navigation policy flies there until the drone stands in it or kappa_1 steps have passed;
an exploitation policy then searches the region (the target region, or the region the drone is in
after a kappa_1 timeout) until the kappa_2 rule or ``exploit_max_steps`` ends it; then the selector
runs again. The legs and their hand-over rules are :class:`aoisearch.sim.handover.LegTracker`'s,
shared with the environments.

The ``random`` baseline plugs a uniformly random action into both slots; the learned adaptive
method plugs in its two networks.
"""

from __future__ import annotations

from collections.abc import Callable

import numba as nb
import numpy as np

from aoisearch.errors import ConfigError
from aoisearch.policies.claims import drone_order, drones_of, held_regions
from aoisearch.sim import Action, HandoverConfig, SelectorConfig, World
from aoisearch.sim.handover import LegTracker, Phase
from aoisearch.sim.selector import best_regions
from aoisearch.types import BoolArray, IntArray

SubPolicyFn = Callable[[World, BoolArray], IntArray]
"""(world, missions mask (B,)) -> (B,) actions; only the entries under the mask are used."""

__all__ = ["STOP_CHECK_EVERY", "Phase", "RegionController", "SubPolicyFn"]


class RegionController:
    """Selector -> navigate -> exploit -> ..., tracked per mission over the whole batch.

    Args:
        navigate_fn: the target-directed navigation policy pi_n.
        exploit_fn: the AoI exploitation policy pi_r.
        handover: kappa_1, kappa_2, ``exploit_max_steps`` and the gain threshold.
        selector: the weights of the region selector.
        name: the method name shown in tables.
        uses_ground_truth: whether either sub-policy reads the truth (never for real methods).
        regions: (rows, cols) of the controller's own region grid, applied to the world at
            :meth:`reset` (:meth:`World.resegment`); None keeps the world's grid.
        stop_window: end a mission early (hover to the end of the budget) once the AoI cells it
            detected in the last ``stop_window`` steps number fewer than ``stop_min_gain`` times
            all it has detected: the search has stalled and flying on only spends ground. None
            never stops. Tested every :data:`STOP_CHECK_EVERY` steps; reads only the detections.
        stop_min_gain: the relative gain below which a stalled mission stops.

    Attributes (after :meth:`reset`):
        legs: the :class:`~aoisearch.sim.handover.LegTracker` of the missions' legs.
        phase: (B,) :class:`Phase` of every mission (``legs.phase``); ``legs.steps`` counts the
            steps flown in each leg and ``legs.count`` the legs begun.
    """

    def __init__(
        self,
        navigate_fn: SubPolicyFn,
        exploit_fn: SubPolicyFn,
        *,
        handover: HandoverConfig | None = None,
        selector: SelectorConfig | None = None,
        name: str = "region_controller",
        uses_ground_truth: bool = False,
        regions: tuple[int, int] | None = None,
        stop_window: int | None = None,
        stop_min_gain: float = 0.002,
    ) -> None:
        every = STOP_CHECK_EVERY
        if stop_window is not None and (stop_window < every or stop_window % every):
            raise ConfigError(
                f"RegionController.stop_window = {stop_window} must be a positive multiple of "
                f"{STOP_CHECK_EVERY} steps (or None: never stop)"
            )
        if not 0.0 <= stop_min_gain <= 1.0:
            raise ConfigError(f"RegionController.stop_min_gain = {stop_min_gain} not in [0, 1]")
        self.navigate_fn = navigate_fn
        self.exploit_fn = exploit_fn
        self.handover = handover if handover is not None else HandoverConfig()
        self.selector = selector if selector is not None else SelectorConfig()
        self.name = name
        self.uses_ground_truth = uses_ground_truth
        self.regions = regions
        self.stop_window = stop_window
        self.stop_min_gain = stop_min_gain

    def reset(self, world: World) -> None:
        """Select a first target region for every mission and start navigating to it."""
        if self.regions is not None:
            world.resegment(*self.regions)
        B = world.num_missions
        self.legs = LegTracker(B, self.handover, self.selector)
        self.stopped = np.zeros(B, dtype=np.bool_)  # (B,) missions ended by the stall rule
        slots = 1 if self.stop_window is None else self.stop_window // STOP_CHECK_EVERY
        self._detected = np.zeros((B, slots), dtype=np.int64)  # ring of AoI detections per check
        self._navigate(world, np.arange(B))

    @property
    def phase(self) -> IntArray:
        """(B,) :class:`Phase` of every mission's leg."""
        return self.legs.phase

    def _navigate(self, world: World, missions: IntArray) -> None:
        if missions.size == 0:
            return
        # a fleet's drones choose in drone order, skipping the regions the others hold
        holding = ~world.done & ~self.stopped
        holding[missions] = False
        for group in drone_order(world, missions):
            held = held_regions(world, group, holding)
            best = best_regions(world, group, self.selector, exclude_current=False, held=held)
            self.legs.begin(world, group, best, Phase.NAVIGATE)
            holding[group] = True

    def _exploit(self, world: World, missions: IntArray, regions: IntArray) -> None:
        self.legs.begin(world, missions, regions, Phase.EXPLOIT)

    def _hand_over(self, world: World, active: BoolArray) -> None:
        """Apply the hand-over rules to the ``active`` (B,) missions' legs (a stopped mission
        hovers: nothing to hand over)."""
        legs = self.legs
        terminated, truncated = legs.update(world, active)
        ended = terminated | truncated
        if not ended.any():
            return  # most steps: no leg ends, nothing to hand over
        was_navigating = legs.phase == int(Phase.NAVIGATE)
        restart = np.flatnonzero(ended & ~was_navigating)
        # navigation starts before arrivals are tested, so a mission whose new target is the
        # region it stands in goes straight back to exploiting
        self._navigate(world, restart)
        nav_ended, arrived = ended & was_navigating, terminated & was_navigating
        if restart.size:
            fresh = np.zeros_like(active)
            fresh[restart] = True
            back, _ = legs.update(world, fresh)  # a leg of 0 steps can only arrive
            nav_ended |= back
            arrived |= back
        start = np.flatnonzero(nav_ended)
        if drones_of(world) > 1:
            self._exploit_claimed(world, start, arrived[start], active)
            return
        # after a kappa_1 timeout the drone exploits where it is
        here = np.where(arrived[start], world.target_region[start], world.current_region[start])
        self._exploit(world, start, here)

    def _exploit_claimed(
        self, world: World, start: IntArray, arrived: BoolArray, active: BoolArray
    ) -> None:
        """A fleet's drones whose navigation ended: those that arrived exploit their target;
        after a kappa_1 timeout a drone exploits where it is unless another drone of its mission
        holds that region, and then navigates anew (the selector skipping the held regions).
        Timed-out drones decide in drone order, each seeing the choices of those before it."""
        self._exploit(world, start[arrived], world.target_region[start[arrived]])
        holding = active.copy()
        for group in drone_order(world, start[~arrived]):
            held = held_regions(world, group, holding)
            assert held is not None  # a fleet: K > 1
            here = world.current_region[group]
            taken = held[np.arange(group.size), here]
            self._exploit(world, group[~taken], here[~taken])
            self._navigate(world, group[taken])

    def _stop_stalled(self, world: World) -> None:
        """Mark missions whose AoI detections stalled over the last ``stop_window`` steps."""
        if self.stop_window is None:
            return
        steps = world.steps
        idx = _due_checks(steps, world.done, self.stopped, STOP_CHECK_EVERY)
        if idx.size == 0:
            return
        slots = self._detected.shape[1]
        slot = (steps[idx] // STOP_CHECK_EVERY) % slots
        now = world.region_aoi_seen[idx].sum(axis=1)
        before = self._detected[idx, slot]  # the count stop_window steps ago
        full = steps[idx] >= self.stop_window
        stall = full & (now - before < self.stop_min_gain * now)
        self.stopped[idx[stall]] = True
        self._detected[idx, slot] = now

    def act(self, world: World) -> IntArray:
        """Hand over where a rule says so, then ask each sub-policy for its missions' actions."""
        self._stop_stalled(world)
        active = ~world.done & ~self.stopped
        self._hand_over(world, active)
        actions = np.full(world.num_missions, int(Action.HOVER), dtype=np.int64)
        navigating = self.phase == int(Phase.NAVIGATE)
        for fn, mask in (
            (self.navigate_fn, active & navigating), (self.exploit_fn, active & ~navigating)
        ):  # fmt: skip  # (a leg is navigating or exploiting: Phase has two members)
            if mask.any():
                np.copyto(actions, np.asarray(fn(world, mask), dtype=np.int64), where=mask)
        self.legs.advance(active)
        return actions


STOP_CHECK_EVERY = 100
"""Steps between two tests of the stall rule (``RegionController.stop_window``)."""


@nb.njit(cache=True, nogil=True)
def _due_checks(steps, done, stopped, every):  # pragma: no cover - jitted
    """The missions, neither done nor stopped, whose step count is a positive multiple of
    ``every`` (the stall rule's check is due)."""
    due = 0
    for b in range(steps.shape[0]):
        due += not done[b] and not stopped[b] and steps[b] > 0 and steps[b] % every == 0
    out = np.empty(due, dtype=np.int64)
    due = 0
    for b in range(steps.shape[0]):
        if not done[b] and not stopped[b] and steps[b] > 0 and steps[b] % every == 0:
            out[due] = b
            due += 1
    return out
