"""The hand-over rules between target-directed navigation (pi_n) and AoI exploitation (pi_r).

A *leg* is one stretch of a mission flown by one sub-policy: a navigation leg towards a target
region, or an exploitation leg over one region. :class:`LegTracker` holds every mission's leg
(its :class:`Phase`, the steps flown in it, the kappa_2 check's AoI count) and applies the
kappa_1 / kappa_2 rules of :class:`HandoverConfig`; the Navigate-v1 and Exploit-v1 environments,
the :class:`~aoisearch.policies.framework.RegionController` of every selector / navigate /
exploit method and, through it, the fine-tuner all use it, so the rules live in one place
(BRIEF §3).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import numba as nb
import numpy as np

from aoisearch.config import check_int, check_range
from aoisearch.sim.config import SelectorConfig
from aoisearch.sim.constants import EgoMode
from aoisearch.sim.selector import best_regions
from aoisearch.sim.world import World
from aoisearch.types import BoolArray, Float64Array, IntArray


class Phase(IntEnum):
    """The sub-policy flying a mission's leg.

    Its values are those of the :class:`~aoisearch.sim.EgoMode` the leg's egocentric map uses
    (a navigation leg re-centres m_t on reaching T_L, an exploitation leg on leaving the window);
    the FOLLOW mode belongs to no leg.
    """

    NAVIGATE = int(EgoMode.NAVIGATE)
    EXPLOIT = int(EgoMode.EXPLOIT)


@dataclass(frozen=True, kw_only=True)
class HandoverConfig:
    """When each sub-policy hands over; defaults from the authors' code (BRIEF §3)."""

    navigate_max_steps: int = 300
    """kappa_1: the most steps pi_n flies towards one target region."""
    check_every: int = 100
    """kappa_2: steps between two evaluations of the selector during exploitation."""
    exploit_max_steps: int = 500
    """The most steps pi_r exploits one region."""
    min_gain: float = 0.005
    """Exploitation ends at a check when the AoI gain since the last check is below this and the
    selector's best region is no longer the current one."""

    def __post_init__(self) -> None:
        owner = "HandoverConfig"
        check_int(owner, "navigate_max_steps", self.navigate_max_steps, 1)
        check_int(owner, "check_every", self.check_every, 1)
        check_int(owner, "exploit_max_steps", self.exploit_max_steps, 1)
        check_range(owner, "min_gain", self.min_gain, 0.0, 1.0)


def exploit_gain(
    aoi_seen_now: IntArray, aoi_seen_before: IntArray, region_cells: IntArray
) -> Float64Array:
    """AoI gain of exploitation over one check interval, from what the drone knows.

    The drone cannot know the ground-truth coverage, so the gain is the number of AoI cells
    (detector value above the world's ``aoi_threshold``) newly imaged in the region being
    exploited, as a fraction of that region's cells.

    Args:
        aoi_seen_now: (B,) imaged AoI cells of the exploited region now.
        aoi_seen_before: (B,) the same count at the previous check.
        region_cells: (B,) cells of the exploited region.
    """
    return (aoi_seen_now - aoi_seen_before) / np.maximum(region_cells, 1).astype(np.float64)


def exploit_should_end(
    gain: Float64Array,
    best_region: IntArray,
    current_region: IntArray,
    config: HandoverConfig,
) -> BoolArray:
    """(B,) the kappa_2 rule: the gain fell below ``min_gain`` and the best region moved on."""
    return (gain < config.min_gain) & (best_region != current_region)


class LegTracker:
    """Every mission's current leg and the rules that end it (kappa_1, kappa_2, the step limit).

    Call :meth:`begin` when missions start a leg, :meth:`advance` for the missions that flew a
    step of their leg, and :meth:`update` to apply the rules to the legs as they stand:

    - a navigation leg ends *terminated* when the drone stands in its target region, *truncated*
      after ``navigate_max_steps`` (kappa_1) steps;
    - an exploitation leg is checked every ``check_every`` (kappa_2) steps: it ends *terminated*
      when the AoI gain since the last check (:func:`exploit_gain`) is below ``min_gain`` and
      the selector's best region is another one (:func:`exploit_should_end`); it ends
      *truncated* after ``exploit_max_steps`` steps (a check that ends the leg on that step wins).

    The environments advance and update after each world step; the controller updates before
    it acts and advances after: both read the same world between two steps with the same step
    count. A spent budget ends a leg too (truncated) where the caller passes ``spent`` (the
    environments do; the controller's missions simply stop flying).

    Args:
        num_missions: B.
        handover: kappa_1, kappa_2, the step limit and the gain threshold.
        selector: the selector weights of the kappa_2 check (paper Eq. 5).

    Attributes:
        phase: (B,) int64 :class:`Phase` of every mission's leg.
        steps: (B,) int64 steps flown in the leg.
        count: (B,) int64 legs begun so far.
        aoi_at_check: (B,) int64 imaged AoI cells of the exploited region at the last check.
        gain: (B,) float64 the gain measured at the last check (0 at a leg's start).
    """

    def __init__(
        self, num_missions: int, handover: HandoverConfig, selector: SelectorConfig
    ) -> None:
        self.handover, self.selector = handover, selector
        B = num_missions
        self.phase = np.full(B, int(Phase.NAVIGATE), dtype=np.int64)
        self.steps = np.zeros(B, dtype=np.int64)
        self.count = np.zeros(B, dtype=np.int64)
        self.aoi_at_check = np.zeros(B, dtype=np.int64)
        self.gain = np.zeros(B, dtype=np.float64)
        self._check: BoolArray | None = None  # (B,) scratch: the kappa_2 checks due

    def begin(self, world: World, missions: IntArray, regions: IntArray, phase: Phase) -> None:
        """Start a ``phase`` leg over ``regions`` for the listed missions (retargets the world).

        Args:
            world: the batched world.
            missions: (M,) int64 indices of the missions.
            regions: (M,) int64 target region of each (for exploitation: the region exploited).
            phase: the sub-policy that flies the legs.
        """
        if missions.size == 0:
            return
        world.set_targets(regions, EgoMode(int(phase)), missions=missions)
        self.phase[missions] = int(phase)
        self.steps[missions] = 0
        self.count[missions] += 1
        if phase == Phase.EXPLOIT:
            self.aoi_at_check[missions] = world.region_aoi_seen[missions, regions]
        self.gain[missions] = 0.0

    def advance(self, flew: BoolArray) -> None:
        """One more step in the leg of every mission where ``flew`` (B,) is True."""
        self.steps += flew

    def update(
        self,
        world: World,
        missions: BoolArray,
        *,
        advance: bool = False,
        spent: BoolArray | None = None,
    ) -> tuple[BoolArray, BoolArray]:
        """(B,) terminated, truncated: the legs of the ``missions`` (B,) mask that end now.

        Each kappa_2 check that runs moves ``aoi_at_check`` and ``gain`` to this step.

        Args:
            world: the batched world.
            missions: (B,) the missions whose legs the rules are applied to.
            advance: first count one more step in those legs (:meth:`advance`), as the
                environments do after a world step.
            spent: (B,) missions whose budget is spent: their leg ends too (truncated unless a
                rule terminates it).
        """
        B = missions.shape[0]
        terminated, truncated = np.zeros(B, np.bool_), np.zeros(B, np.bool_)
        check = self._check
        if check is None or check.shape[0] != B:
            check = self._check = np.zeros(B, np.bool_)
        args = self.rule_arguments(world, missions, advance, spent, terminated, truncated, check)
        if leg_rules(*args):
            self.run_checks(world, check, terminated, truncated)
        return terminated, truncated

    def rule_arguments(
        self,
        world: World,
        missions: BoolArray,
        advance: bool,
        spent: BoolArray | None,
        terminated: BoolArray,
        truncated: BoolArray,
        check: BoolArray,
    ) -> tuple[object, ...]:
        """The arguments of the compiled rules (:func:`leg_rules`) that :meth:`update` applies,
        writing into ``terminated``, ``truncated`` (all False before) and ``check`` (the kappa_2
        checks due, for :meth:`run_checks`). A caller that runs the rules inside its own compiled
        call (the single environment) keeps them: they are the arrays themselves."""
        h = self.handover
        return (
            missions, bool(advance), _NO_SPENT if spent is None else spent, self.phase,
            self.steps, world.segmentation.region_id, world.pos, world.target_region,
            h.navigate_max_steps, h.check_every, h.exploit_max_steps, terminated, truncated, check,
        )  # fmt: skip

    def run_checks(
        self, world: World, check: BoolArray, terminated: BoolArray, truncated: BoolArray
    ) -> None:
        """Run the kappa_2 checks the rules marked in ``check`` (B,): a check that ends a leg
        terminates it (and wins over the step limit); each check moves ``aoi_at_check`` and
        ``gain`` to this step."""
        h = self.handover
        idx = np.flatnonzero(check)
        region = world.target_region[idx]
        now = world.region_aoi_seen[idx, region]
        cells = world.segmentation.num_cells[region]
        gain = exploit_gain(now, self.aoi_at_check[idx], cells)
        best = best_regions(world, idx, self.selector, exclude_current=False)
        stop = exploit_should_end(gain, best, region, h)
        terminated[idx] = stop
        truncated[idx] &= ~stop  # a check that ends the leg wins over the step limit
        self.aoi_at_check[idx] = now  # the next gain is measured from this check
        self.gain[idx] = gain


_NO_SPENT = np.zeros(0, np.bool_)


@nb.njit(cache=True, nogil=True)
def leg_rules(
    missions, advance, spent, phase, steps, region_id, pos, target_region, navigate_max_steps,
    check_every, exploit_max_steps, terminated, truncated, check,
):  # fmt: skip  # pragma: no cover - jitted
    """Every rule of :meth:`LegTracker.update` but the kappa_2 checks, which it marks in
    ``check``; returns how many are due (one pass, no temporaries: the B = 1 environments pay
    for each NumPy call)."""
    due = 0
    for b in range(missions.shape[0]):
        check[b] = False
        if not missions[b]:
            continue
        if advance:
            steps[b] += 1
        t = steps[b]
        if phase[b] == 0:  # Phase.NAVIGATE
            if region_id[pos[b, 0], pos[b, 1]] == target_region[b]:
                terminated[b] = True
            elif t >= navigate_max_steps:
                truncated[b] = True
        else:
            if t > 0 and t % check_every == 0:
                check[b] = True
                due += 1
            if t >= exploit_max_steps:
                truncated[b] = True
        if spent.shape[0] and spent[b] and not terminated[b]:
            truncated[b] = True
    return due
