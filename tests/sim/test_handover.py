"""The leg tracker: the kappa_1 / kappa_2 rules against a per-mission reference from their text."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.sim import HandoverConfig, SelectorConfig, World, WorldConfig
from aoisearch.sim.handover import LegTracker, Phase
from aoisearch.testing import random_map


class ReferenceLeg:
    """One mission's leg, the rules applied by reading the world cell by cell (no arrays)."""

    def __init__(self, handover: HandoverConfig, selector: SelectorConfig) -> None:
        self.h, self.selector = handover, selector

    def begin(self, world: World, b: int, phase: Phase) -> None:
        self.phase, self.steps, self.gain = phase, 0, 0.0
        region = int(world.target_region[b])
        self.at_check = int(world.region_aoi_seen[b, region])

    def update(self, world: World, b: int) -> tuple[bool, bool]:
        h, t = self.h, self.steps
        row, col = (int(v) for v in world.pos[b])
        here = int(world.segmentation.region_id[row, col])
        target = int(world.target_region[b])
        if self.phase == Phase.NAVIGATE:
            arrived = here == target
            return arrived, (not arrived) and t >= h.navigate_max_steps
        stop = False
        if t > 0 and t % h.check_every == 0:
            now = int(world.region_aoi_seen[b, target])
            cells = max(int(world.segmentation.num_cells[target]), 1)
            self.gain = (now - self.at_check) / cells
            best = int(np.argmax(world.selector_scores(self.selector)[b]))  # ties: lowest index
            stop = self.gain < h.min_gain and best != target
            self.at_check = now
        return stop, (not stop) and t >= h.exploit_max_steps


cases = st.tuples(
    st.integers(0, 10_000),  # map and mission seed
    st.integers(1, 9),  # kappa_1
    st.integers(1, 6),  # kappa_2
    st.integers(1, 14),  # exploit_max_steps
    st.sampled_from([0.0, 0.01, 0.2, 1.0]),  # min_gain
    st.lists(st.integers(0, 4), min_size=1, max_size=60),  # actions of mission 0
)


@settings(max_examples=40, deadline=None)
@given(cases)
def test_the_tracker_ends_legs_as_the_rules_say(case) -> None:
    seed, k1, k2, max_steps, min_gain, actions = case
    handover = HandoverConfig(
        navigate_max_steps=k1, check_every=k2, exploit_max_steps=max_steps, min_gain=min_gain
    )
    selector = SelectorConfig()
    config = WorldConfig(camera_half_size=1, budget_steps=40, region_rows=2, region_cols=3)
    world = World([random_map(12, 15, seed)], 3, config)
    world.reset([seed, seed + 1, seed + 2])
    legs = LegTracker(3, handover, selector)
    refs = [ReferenceLeg(handover, selector) for _ in range(3)]
    rng = np.random.default_rng(seed)
    for b, phase in enumerate((Phase.NAVIGATE, Phase.EXPLOIT, Phase.EXPLOIT)):
        region = rng.integers(world.segmentation.num_regions)
        legs.begin(world, np.array([b]), np.array([region]), phase)
        refs[b].begin(world, b, phase)
    for step, a in enumerate(actions):
        moves = np.array([a, (a + step) % 5, 4 if step % 3 else a])
        flew = ~world.done
        world.step(moves)
        for b in np.flatnonzero(flew):
            refs[b].steps += 1
        if step % 3 == 2:  # as the environments: advance, the rules, the budget, in one call
            mask = flew
            terminated, truncated = legs.update(world, mask, advance=True, spent=world.done)
        else:  # as the controller: advance after acting, the rules before the next action
            legs.advance(flew)
            mask = np.array([True, step % 2 == 0, True])
            terminated, truncated = legs.update(world, mask)
        for b in range(3):
            want = refs[b].update(world, b) if mask[b] else (False, False)
            if step % 3 == 2 and mask[b] and world.done[b] and not want[0]:
                want = (False, True)  # the budget ends the leg
            assert (bool(terminated[b]), bool(truncated[b])) == want, (b, step)
            if mask[b] and legs.phase[b] == Phase.EXPLOIT:
                assert legs.gain[b] == refs[b].gain
            if want[0] or want[1]:  # the next leg: the other phase over the current region
                phase = Phase.EXPLOIT if refs[b].phase == Phase.NAVIGATE else Phase.NAVIGATE
                region = np.array([world.current_region[b]])
                legs.begin(world, np.array([b]), region, phase)
                refs[b].begin(world, b, phase)
        np.testing.assert_array_equal(legs.steps, [r.steps for r in refs])
        np.testing.assert_array_equal(legs.phase, [int(r.phase) for r in refs])


def test_begin_sets_the_targets_and_counts_the_legs() -> None:
    world = World([random_map(12, 15, 3)], 2, WorldConfig(region_rows=2, region_cols=2))
    world.reset([1, 2])
    legs = LegTracker(2, HandoverConfig(), SelectorConfig())
    legs.begin(world, np.array([1]), np.array([3]), Phase.EXPLOIT)
    assert world.target_region[1] == 3 and world.ego_mode[1] == int(Phase.EXPLOIT)
    assert legs.count.tolist() == [0, 1] and legs.phase[1] == Phase.EXPLOIT
    assert legs.aoi_at_check[1] == world.region_aoi_seen[1, 3]
    legs.advance(np.array([True, True]))
    legs.begin(world, np.array([1]), np.array([0]), Phase.NAVIGATE)
    assert legs.steps.tolist() == [1, 0] and legs.count.tolist() == [0, 2]


def test_selector_scores_of_listed_missions_equal_the_whole_batch_rows() -> None:
    """World.selector_scores(missions=...) gives those rows of the batch's scores bit for bit."""
    from aoisearch.scenario import load_maps
    from aoisearch.sim import SelectorConfig, World, WorldConfig

    world = World(load_maps("paper", count=3), 7, WorldConfig(budget_steps=60))
    world.reset(np.arange(7))
    rng = np.random.default_rng(4)
    for _ in range(40):
        world.step(rng.integers(0, 5, 7))
    for config in (SelectorConfig(), SelectorConfig(coverage_measure="imaged"),
                   SelectorConfig(coverage_measure="imaged", aoi_measure="remaining")):  # fmt: skip
        whole = world.selector_scores(config)
        for rows in (np.array([3]), np.array([6, 0, 2]), np.arange(7)):
            np.testing.assert_array_equal(world.selector_scores(config, rows), whole[rows])


def test_compiled_selector_equals_the_numpy_scores_for_every_measure() -> None:
    """best_regions (one compiled pass) == argmax of World.selector_scores for all four measure
    pairs, with and without the current region, with held regions."""
    from aoisearch.scenario import load_maps
    from aoisearch.sim import SelectorConfig, World, WorldConfig
    from aoisearch.sim.selector import best_regions

    B = 12
    world = World(load_maps("paper", count=4), B, WorldConfig(region_rows=4, region_cols=3))
    world.reset(np.arange(B))
    rng = np.random.default_rng(2)
    configs = [
        SelectorConfig(coverage_measure=cov, aoi_measure=aoi, coverage_weight=w)
        for cov in ("flown", "imaged") for aoi in ("per_flown", "remaining")
        for w in (-1500.0, -10.0)
    ]  # fmt: skip
    rows = np.arange(B)
    checked = 0
    for t in range(400):
        world.step(rng.integers(0, 5, size=B))
        if t % 40:
            continue
        held = rng.random((B, world.segmentation.num_regions)) < 0.3
        for cfg in configs:
            scores = world.selector_scores(cfg)
            assert np.array_equal(best_regions(world, rows, cfg, False), scores.argmax(1))
            scores[rows, world.current_region] = -np.inf
            assert np.array_equal(best_regions(world, rows, cfg, True), scores.argmax(1))
            scores[held] = -np.inf
            assert np.array_equal(best_regions(world, rows, cfg, True, held), scores.argmax(1))
            checked += 1
    assert checked == 80
