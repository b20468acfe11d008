"""View planning on a belief: fly to the view with the most expected new AoI per step of travel.

The planner keeps a belief b (B, H, W): the probability that each cell holds AoI, given what the
drone has imaged. A view (an allowed drone cell) is worth the belief mass of the unimaged cells in
its footprint (:func:`aoisearch.policies.viewplan_kernels.plan_views`); the drone flies to the
view with the largest worth per step of travel (the world's shortest flyable paths:
:meth:`~aoisearch.sim.World.travel_fields`, flown with :meth:`~aoisearch.sim.World.step_towards`,
each step the one of the two shortest steps over more unimaged belief:
:attr:`ViewPlanConfig.gainful_paths`) among those it can still reach within the remaining budget
T - t (the method knows T), and plans again on arrival or every
:attr:`ViewPlanConfig.replan_every` steps. The best few views by that worth are then re-scored by
a two-view look-ahead (:mod:`aoisearch.policies.viewplan_lookahead`): the worth per step of the
best tour from the drone to the view and on to one more view near it, so a view inside a
detected cluster wins over one of the same worth at its edge.

Two beliefs, one planner:

- ``viewplan`` — the learned belief (:mod:`aoisearch.agents.belief`, run at act time by
  :mod:`aoisearch.policies.belief_cnn`): a small U-Net from what the drone knows (allocentric
  detector map, imaged mask, distance to the edge) to P(AoI) per cell, re-run every
  :attr:`ViewPlanConfig.belief_every` steps (or sooner once :attr:`ViewPlanConfig.belief_new_cells`
  new cells were imaged) so inference stays cheap;
- ``viewplan-local`` — the ablation "belief off": greedy's shrunk local mean of the imaged
  detector values (:func:`~aoisearch.policies.viewplan_kernels.local_mean_belief`).

It reads ``world.seen``, ``world.known``, ``world.pos`` and ``world.steps`` only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from aoisearch.config import check_choice, check_int, check_range
from aoisearch.errors import ConfigError
from aoisearch.policies import greedy_kernels, viewplan_kernels, viewplan_lookahead
from aoisearch.policies.base import Policy, from_options
from aoisearch.policies.claims import drones_of
from aoisearch.policies.fleet_viewplan import MissionViewPlan
from aoisearch.policies.moves import at_target
from aoisearch.sim import World
from aoisearch.types import IntArray

BELIEFS = ("cnn", "local")
PLANNER_REFRESH: dict[str, object] = {"belief_every": 400, "belief_new_cells": 400}
"""The refresh schedule of ``viewplan`` and ``viewplan-local`` (round 2 session 4), chosen on the
validation missions (T = 6,000; AoI @1k / AUC / steps to 90 %): 100 `paper` missions of seed 500,
200 / 800 0.551 / 0.802 / 2,416 -> 400 / 400 0.564 / 0.800 / 2,374; 160 mining validation
missions 0.479 / 0.778 / 2,595 -> 0.495 / 0.782 / 2,561 (150 / 600 and 100 / 400 no better). It
refreshes more often while new ground is imaged: 100 x 18,000 paper missions took 37.2 s of CPU
against 31.2 s for 200 / 800 (alternated in one process, loaded machine; target 60 s)."""

PLANNER_PATHS: dict[str, object] = {"gainful_paths": True}
"""``viewplan`` and ``viewplan-local`` fly the shortest path that images the more promising cells
on the way (round 2 session 7; :attr:`ViewPlanConfig.gainful_paths`), chosen on the validation
missions (`viewplan`, T = 6,000, two seed sets each: seeds 0 and 1,000; AoI @3k / AUC over 6,000 /
steps to 90 % / imaged at 6,000, means of the two sets): 160 mining validation missions 0.917 ->
0.919 / 0.779 -> 0.779 / 2,579 -> 2,578 / 0.722 -> 0.740; 100 `paper` missions of seed 500
0.925 -> 0.932 / 0.806 -> 0.806 / 2,425 -> 2,405 / 0.725 -> 0.741. The same AoI, the map imaged
faster; AoI @3k up in all four comparisons (+0.000 to +0.008)."""


EDGE_OFFSETS: tuple[tuple[int, int, float], ...] = ((0, 3, -0.5), (3, 6, -0.25))
"""A correction of the learned belief near the map's edge, tried in round 2 session 6 and not
flown by default (``make_policy("viewplan", edge_offsets=EDGE_OFFSETS)`` flies it). The belief
overestimates P(AoI) there -- on the validation missions' states (`viewplan`, T = 3,000,
unimaged cells at steps 300 / 1,000 / 2,000), cells within 3 of the edge: mean belief 0.150 vs
an AoI rate of 0.090 on the 20 mining validation windows, 0.041 vs 0.004 on 20 `paper` maps of
seed 500 (0.10-0.12 vs 0.07-0.08 and 0.06-0.07 vs 0.05-0.08 further in). These offsets were
chosen on the validation missions against none and -1 / -0.5 (T = 3,000, AoI @1k / @2k / @3k;
T = 18,000, AUC and steps to 90 %): `paper` (100 missions) 0.572 / 0.833 / 0.926 -> 0.576 / 0.847
/ 0.935 (-1 / -0.5: 0.576 / 0.845 / 0.933), AUC 0.9343 -> 0.9352, 2,434 -> 2,436 steps; mining
(160 missions) 0.484 / 0.767 / 0.915 -> 0.507 / 0.780 / 0.912 (0.500 / 0.776 / 0.919), AUC
0.9257 -> 0.9272, 2,605 -> 2,560 steps. On the test missions (run once after that choice;
AoI @1k / @2k / @3k, AUC over 18,000, steps to 90 %) it did not hold on both families: `paper`
0.515 / 0.816 / 0.921, 0.930, 2,429 -> 0.512 / 0.827 / 0.927, 0.930, 2,374; mining 0.525 /
0.759 / 0.892, 0.927, 2,442 -> 0.506 / 0.754 / 0.887, 0.924, 2,567. The validation gains were
small against their noise, so the shipped planner stays without it (the next step would be a
belief trained to be calibrated near the edge, not an offset)."""


@dataclass(frozen=True, kw_only=True)
class ViewPlanConfig:
    """Options of the view planner."""

    belief: str = "cnn"
    """'cnn' (the learned belief) or 'local' (greedy's local-mean estimate)."""
    weights: str | None = None
    """Stem of the belief network's weights (None: the shipped ``weights/belief``)."""
    belief_every: int = 200
    """Re-run the belief at least every this many steps. Until round 2 session 3 this was 300
    with every mission refreshed at half way whenever any mission of the batch was due, which
    made a mission's flight depend on the others in its batch; judged per mission alone,
    200 / 800 was level with or better than that on the validation missions of both families
    (150 / 600 a little better still on mining, but 100 missions x 18,000 steps took 61 s
    against the 60 s target; 200 / 800: 51 s; README). ``viewplan`` / ``viewplan-local`` fly
    :data:`PLANNER_REFRESH` since session 4; this default stays the one ``viewpolicy`` was
    trained with. A due refresh of a mission whose knowledge did not change is skipped (it
    would give back the same belief bit for bit)."""
    belief_new_cells: int = 800
    """... or as soon as a mission imaged this many new cells since its last belief."""
    replan_every: int = 10
    """Plan again after this many steps even before arriving."""
    unseen_bonus: float = 1e-3
    """Value per unimaged cell on top of the belief: breaks ties towards new ground."""
    travel_exponent: float = 1.0
    """A view's worth is divided by (travel + 1) ** this (above 1 favours near views)."""
    smoothing_radius: int = 4
    """Local belief: half side of the neighbourhood of imaged values that informs a cell."""
    prior_count: float = 4.0
    """Local belief: weight of the prior (the mean imaged value) against the neighbours (cells)."""
    min_prior: float = 0.0
    """Local belief: floor of the prior."""
    local_weight: float = 1.0
    """Learned belief: how much the local mean's change of odds since the last network run
    moves the belief's odds (0: the network's output alone until its next run)."""
    detection_floor: float = 0.0
    """Learned belief: a cell's belief is at least this times the share of detections among the
    imaged cells near it (:func:`~aoisearch.policies.viewplan_kernels.detection_floor`; 0: off)."""
    lookahead_candidates: int = 8
    """Two-view look-ahead (:mod:`aoisearch.policies.viewplan_lookahead`): the number of best
    myopic views re-scored by the worth per step of a tour to them and one view beyond (0: off,
    the myopic plan). Chosen on the validation missions (T = 6,000; AUC / steps to 90 %): off
    0.788 / 2,568 on 100 `paper` missions and 0.708 / 3,509 on 80 mining ones; 8: 0.799 / 2,459
    and 0.732 / 3,281; 16 and 32 no better. A fleet's drones look ahead too, within their claims
    (validation, 100 `paper` missions of seed 500, AoI @500 / AUC / steps to 90 %: K = 4, T =
    2,000, off 0.772 / 0.816 / 689, on 0.792 / 0.824 / 661; K = 2, T = 3,000, off 0.473 / 0.774 /
    1,294, on 0.527 / 0.787 / 1,277)."""
    lookahead_ratio: float = 0.5
    """Look-ahead: a candidate's myopic worth per step is at least this share of the best's."""
    lookahead_radius: int = 10
    """Look-ahead: the second view lies within this Chebyshev distance of the first."""
    lookahead_discount: float = 1.0
    """Look-ahead: the second view's worth counts this much."""
    lookahead_views: int = 2
    """Look-ahead: views per tour, 2 or 3 (3: the best pair extended by a third view; validation,
    T = 6,000, AoI @1k / AUC / steps to 90 %: `paper` 0.551 / 0.802 / 2,416 -> 0.571 / 0.802 /
    2,461, mining 0.479 / 0.778 / 2,595 -> 0.457 / 0.772 / 2,602: not better, off)."""
    gainful_paths: bool = False
    """Of the shortest paths to the chosen view, fly the one that images the more promising
    cells on the way: at each step, of the world's two shortest steps (rows first or columns
    first, :meth:`~aoisearch.sim.World.step_towards`), the one whose move newly covers more
    unimaged belief mass (:func:`~aoisearch.policies.viewplan_kernels.gainful_steps`). The
    travel is the same; False: always rows first (the staircase)."""
    edge_offsets: tuple[tuple[int, int, float], ...] = ()
    """Learned belief: (lo, hi, offset) bands added to the network's logits of the cells whose
    distance to the map's edge d satisfies lo <= d < hi (:class:`EdgeCalibrated`; empty: none,
    what ``viewplan`` and ``viewpolicy`` fly; :data:`EDGE_OFFSETS` was tried and is not)."""

    def __post_init__(self) -> None:
        owner = "ViewPlanConfig"
        check_choice(owner, "belief", self.belief, BELIEFS)
        check_int(owner, "belief_every", self.belief_every, 1)
        check_int(owner, "belief_new_cells", self.belief_new_cells, 1)
        check_int(owner, "replan_every", self.replan_every, 1)
        check_range(owner, "unseen_bonus", self.unseen_bonus, 0.0, None, low_open=True)
        check_range(owner, "travel_exponent", self.travel_exponent, 0.0, 4.0)
        check_int(owner, "smoothing_radius", self.smoothing_radius, 0, 1000)
        check_range(owner, "prior_count", self.prior_count, 0.0, None, low_open=True)
        check_range(owner, "min_prior", self.min_prior, 0.0, 1.0)
        check_range(owner, "local_weight", self.local_weight, 0.0, 10.0)
        check_range(owner, "detection_floor", self.detection_floor, 0.0, 1.0)
        check_int(owner, "lookahead_candidates", self.lookahead_candidates, 0, 256)
        check_range(owner, "lookahead_ratio", self.lookahead_ratio, 0.0, 1.0)
        check_int(owner, "lookahead_radius", self.lookahead_radius, 1, 1000)
        check_range(owner, "lookahead_discount", self.lookahead_discount, 0.0, 10.0)
        check_int(owner, "lookahead_views", self.lookahead_views, 2, 3)
        bands = []
        for band in self.edge_offsets:
            if not isinstance(band, tuple | list) or len(band) != 3:
                raise ConfigError(
                    f"{owner}.edge_offsets must hold (lo, hi, offset) triples; got {band!r}"
                )
            lo, hi, offset = band
            check_int(owner, "edge_offsets lo", lo, 0)
            check_int(owner, "edge_offsets hi", hi, lo + 1)
            check_range(owner, "edge_offsets offset", offset, -10.0, 10.0)
            bands.append((int(lo), int(hi), float(offset)))
        object.__setattr__(self, "edge_offsets", tuple(bands))


class BeliefModel(Protocol):
    """A learned per-cell AoI belief computed from what the drones know (never the truth)."""

    def logits(self, world: World, missions: IntArray, out: np.ndarray) -> None:
        """Write the (H, W) logits of P(AoI) of each listed mission into ``out[missions]``."""
        ...


class EdgeCalibrated:
    """A belief model whose logits are moved by fixed offsets in bands of distance to the map's
    edge (:attr:`ViewPlanConfig.edge_offsets`).

    Args:
        model: the belief model whose logits are corrected.
        bands: (lo, hi, offset) triples: ``offset`` is added where lo <= d < hi, d the cell's
            distance (in cells) to the nearest edge of the map.
    """

    def __init__(self, model: BeliefModel, bands: tuple[tuple[int, int, float], ...]) -> None:
        self.model, self.bands = model, bands
        self._offsets: dict[tuple[int, int], np.ndarray] = {}

    def offsets(self, height: int, width: int) -> np.ndarray:
        """(H, W) float32 the offset of every cell (made once per map size)."""
        key = (height, width)
        if key not in self._offsets:
            from aoisearch.agents.belief import edge_cells  # torch: a learned model is loaded

            distance = edge_cells(height, width)
            out = np.zeros((height, width), np.float32)
            for lo, hi, offset in self.bands:
                out[(distance >= lo) & (distance < hi)] = offset
            self._offsets[key] = out
        return self._offsets[key]

    def logits(self, world: World, missions: IntArray, out: np.ndarray) -> None:
        """The model's logits of the listed missions, each plus the offsets."""
        self.model.logits(world, missions, out)
        idx = np.asarray(missions).ravel()
        out[idx] += self.offsets(*out.shape[1:])


def load_belief_model(weights: str | None) -> BeliefModel:
    """The learned belief (torch is imported only here)."""
    from aoisearch.policies.belief_cnn import CnnBelief

    return CnnBelief.load(weights)


class ViewPlanPolicy:
    """The view planner on a belief, vectorised over the batch.

    The belief of a cell is greedy's shrunk local mean of the imaged detector values within
    ``smoothing_radius`` (belief off), or the learned belief whose odds are moved, between two
    runs of the network, by as much as the local mean's odds moved since the last run (so a
    detection at the edge of the imaged area counts at once, and the network runs rarely). The
    local statistics are updated around the drone at every step (``act`` must be called once per
    world step, the protocol) and recounted in full at every belief refresh.
    """

    uses_ground_truth = False

    def __init__(
        self, config: ViewPlanConfig | None = None, model: BeliefModel | None = None
    ) -> None:
        self.config = config if config is not None else ViewPlanConfig()
        learned = self.config.belief == "cnn"
        self.name = "viewplan" if learned else "viewplan-local"
        self.model = (
            model if model is not None or not learned else load_belief_model(self.config.weights)
        )
        if self.model is not None and self.config.edge_offsets:
            self.model = EdgeCalibrated(self.model, self.config.edge_offsets)

    def reset(self, world: World) -> None:
        """Compute every mission's belief and plan the first views."""
        self.fleet: MissionViewPlan | None = None  # K > 1 drones: one belief per mission
        if drones_of(world) > 1:
            self.fleet = MissionViewPlan(self.config, self.model)
            self.fleet.reset(world)
            return
        B, H, W = world.num_missions, world.height, world.width
        self.belief = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) P(AoI) per cell
        self.logits = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) network's last logits
        self.l0 = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) local logit at that time
        self.n_near = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) imaged cells near u
        self.m_near = np.zeros((B, H, W), dtype=np.float32)  # (B, H, W) their detector sum
        self.mine = np.zeros((B, H, W), dtype=np.bool_)  # (B, H, W) imaged cells counted
        self.prior = np.zeros(B, dtype=np.float64)  # (B,) mean imaged detector value
        self.targets = world.pos.copy()  # (B, 2) chosen view of each mission
        self.gains = np.zeros(B, dtype=np.float64)  # (B,) worth of the chosen view
        self.since_plan = np.zeros(B, dtype=np.int64)  # (B,) steps since the last plan
        self.belief_step = world.steps.copy()  # (B,) world step of the last refresh
        self.belief_imaged = world.imaged_count.copy()  # (B,) imaged cells at the last refresh
        self._imaged_last = world.imaged_count.copy()  # (B,) imaged cells at the last step
        self.known_then = world.known.copy()  # (B, H, W) M at the last refresh
        self.values = np.zeros((B, H, W), dtype=np.float64)  # (B, H, W) every view's worth G
        self.row_max = np.zeros((B, H), dtype=np.float64)  # (B, H) largest G of each row
        all_missions = np.arange(B)
        self._refresh(world, all_missions, skip_unchanged=False)
        self._plan(world, all_missions)

    def _refresh(self, world: World, missions: IntArray, *, skip_unchanged: bool = True) -> None:
        c = self.config
        if skip_unchanged:  # their belief and values would come back bit for bit: keep them
            self.belief_step[missions] = world.steps[missions]
            changed = viewplan_kernels.knowledge_changed(
                missions, world.known, self.known_then, world.imaged_count, self.belief_imaged
            )
            missions = missions[changed]
            if not missions.size:
                return
        greedy_kernels.seen_means(missions, world.seen, world.known, self.prior)
        np.maximum(self.prior, c.min_prior, out=self.prior)
        if self.model is not None:
            self.model.logits(world, missions, self.logits)
        viewplan_kernels.refresh_local(
            missions, world.seen, world.known, c.smoothing_radius, c.prior_count, self.prior,
            self.logits, self.model is not None, self.mine, self.n_near, self.m_near, self.l0,
            self.belief,
        )  # fmt: skip
        if c.detection_floor > 0.0:
            viewplan_kernels.detection_floor(
                missions, world.pos, -1, self.n_near, self.m_near, c.prior_count,
                c.detection_floor, self.belief,
            )  # fmt: skip
        self.belief_step[missions] = world.steps[missions]
        self.belief_imaged[missions] = world.imaged_count[missions]
        self.known_then[missions] = world.known[missions]
        viewplan_kernels.view_values(
            missions, self.belief, world.seen, world.config.camera_half_size, c.unseen_bonus,
            world.flyable, world.map_index, self.values, self.row_max,
        )  # fmt: skip

    def _observe(self, world: World) -> None:
        c = self.config
        missions = np.flatnonzero(world.imaged_count != self._imaged_last)
        self._imaged_last[:] = world.imaged_count
        if not missions.size:
            return
        pos = world.pos  # one drone a mission (fleets are MissionViewPlan's)
        viewplan_kernels.observe_new(
            missions, pos, world.config.camera_half_size, world.seen, world.known,
            c.smoothing_radius, c.prior_count, self.prior, self.logits, c.local_weight,
            self.model is not None, self.mine, self.n_near, self.m_near, self.l0, self.belief,
        )  # fmt: skip
        if c.detection_floor > 0.0:
            viewplan_kernels.detection_floor(
                missions, pos, world.config.camera_half_size + c.smoothing_radius,
                self.n_near, self.m_near, c.prior_count, c.detection_floor, self.belief,
            )  # fmt: skip
        # the belief moved within s + radius of the drone, the imaged cells within s: the
        # views whose footprint holds such a cell lie within 2 s + radius
        s = world.config.camera_half_size
        viewplan_kernels.update_view_values(
            missions, pos, 2 * s + c.smoothing_radius, self.belief, world.seen, s,
            c.unseen_bonus, world.flyable, world.map_index, self.values, self.row_max,
        )  # fmt: skip

    def _plan(self, world: World, missions: IntArray) -> None:
        c = self.config
        remaining = world.config.budget_steps - world.steps
        slot, fields = world.travel_fields(missions)
        claims, reach = np.zeros((missions.size, 0, 4), dtype=np.int64), 0  # one drone: none
        viewplan_kernels.plan_on_values(
            missions, world.pos, self.values, self.row_max, remaining, c.travel_exponent, slot,
            fields, claims, reach, self.targets, self.gains,
        )  # fmt: skip
        if c.lookahead_candidates:
            viewplan_lookahead.plan_lookahead(
                missions, world.pos, self.values, self.row_max, self.belief, world.seen,
                world.config.camera_half_size, c.unseen_bonus, remaining, c.travel_exponent,
                slot, fields, c.lookahead_candidates, c.lookahead_ratio, c.lookahead_radius,
                c.lookahead_discount, claims, reach, c.lookahead_views, self.targets, self.gains,
            )  # fmt: skip
        self.since_plan[missions] = 0

    def act(self, world: World) -> IntArray:
        """Fold in the new cells, refresh stale beliefs, plan where due, step to the views."""
        if self.fleet is not None:
            return self.fleet.act(world)
        c = self.config
        live = ~world.done
        age = world.steps - self.belief_step
        new = world.imaged_count - self.belief_imaged
        stale = viewplan_kernels.belief_stale(live, age, new, c.belief_every, c.belief_new_cells)
        self._observe(world)
        if stale.any():
            self._refresh(world, np.flatnonzero(stale))
        due = at_target(world.pos, self.targets) | (self.since_plan >= c.replan_every) | stale
        # a mission whose best view gains nothing has imaged all it can reach: it hovers
        due &= live & ((self.gains > 0) | stale)
        if due.any():
            self._plan(world, np.flatnonzero(due))
        self.since_plan += 1
        actions = world.step_towards(self.targets)
        if not c.gainful_paths:
            return actions
        # the other shortest step (columns first): where it differs, the more promising one
        other = world.step_towards(self.targets, rows_first=False)
        differ = np.flatnonzero(live & (actions != other))
        if differ.size:
            viewplan_kernels.gainful_steps(differ, world.pos, actions, other, self.values)
        return actions


def make_viewplan(**options: object) -> Policy:
    """The view planner on the learned belief; options: :class:`ViewPlanConfig` fields."""
    return ViewPlanPolicy(
        from_options(
            ViewPlanConfig,
            {"belief": "cnn", **PLANNER_REFRESH, **PLANNER_PATHS, **options},
        )
    )


def make_viewplan_local(**options: object) -> Policy:
    """The view planner on greedy's local-mean estimate (the 'belief off' ablation)."""
    return ViewPlanPolicy(
        from_options(
            ViewPlanConfig, {"belief": "local", **PLANNER_REFRESH, **PLANNER_PATHS, **options}
        )
    )
