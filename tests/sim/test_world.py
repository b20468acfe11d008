"""Properties and exact cases of the batched world."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.sim import Action, World, WorldConfig
from aoisearch.sim.reference import ReferenceMission
from aoisearch.testing import grid_map, random_map

SETTINGS = settings(max_examples=40, deadline=None)


def _world(height=14, width=16, s=2, budget=60, num_missions=1, seed=0, **kw) -> World:
    config = WorldConfig(
        camera_half_size=s, budget_steps=budget, region_rows=2, region_cols=2, **kw
    )
    return World([random_map(height, width, seed)], num_missions, config)


missions = st.tuples(
    st.integers(7, 20),  # height
    st.integers(7, 20),  # width
    st.integers(0, 2),  # camera half size
    st.integers(0, 10_000),  # seed
    st.lists(st.integers(0, 4), min_size=1, max_size=80),  # actions
)


@SETTINGS
@given(missions)
def test_incremental_metrics_equal_brute_force_from_path(case) -> None:
    height, width, s, seed, actions = case
    world = _world(height, width, s, budget=len(actions) + 5, seed=seed)
    world.reset([seed])
    ref = ReferenceMission(
        world.truth[0], world.detector[0], tuple(world.pos[0]), s, world.config.budget_steps
    )
    previous = world.aoi_coverage.copy()
    for a in actions:
        world.step(np.array([a]))
        ref.step(a)
        assert tuple(world.pos[0]) == ref.path[-1]
        # positions stay in the allowed area
        assert s <= world.pos[0, 0] <= height - 1 - s and s <= world.pos[0, 1] <= width - 1 - s
        # coverage never decreases and never exceeds 1
        assert world.aoi_coverage[0] >= previous[0] - 1e-12
        assert world.aoi_coverage[0] <= 1.0 + 1e-9
        previous = world.aoi_coverage.copy()
    expected = ref.metrics()
    assert world.aoi_coverage[0] == pytest.approx(expected["aoi_coverage"], abs=1e-9)
    assert world.flown_coverage[0] == pytest.approx(expected["flown_coverage"])
    assert world.imaged_area[0] == pytest.approx(expected["imaged_area"])
    np.testing.assert_array_equal(world.visits[0], ref.visit_counts())
    history = world.history(0)
    assert history["aoi_coverage"][-1] == pytest.approx(expected["aoi_coverage"], abs=1e-6)
    assert np.all(np.diff(history["aoi_coverage"]) >= 0)
    assert np.all(np.diff(history["imaged_area"]) >= 0)


@SETTINGS
@given(missions)
def test_hover_and_blocked_moves_keep_the_position(case) -> None:
    height, width, s, seed, actions = case
    world = _world(height, width, s, budget=len(actions) + 5, seed=seed)
    world.reset([seed])
    for a in actions:
        before = world.pos[0].copy()
        info = world.step(np.array([a]))
        target = before + np.array({0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1), 4: (0, 0)}[a])
        allowed = s <= target[0] <= height - 1 - s and s <= target[1] <= width - 1 - s
        if a == Action.HOVER or not allowed:
            np.testing.assert_array_equal(world.pos[0], before)
            assert not info.moved[0]
        else:
            np.testing.assert_array_equal(world.pos[0], target)
            assert info.moved[0]


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 1000), st.integers(1, 6), st.integers(5, 40))
def test_batched_missions_equal_missions_stepped_one_at_a_time(seed, num_missions, num_steps):
    maps = [random_map(18, 18, seed + k) for k in range(3)]
    config = WorldConfig(budget_steps=num_steps + 3, region_rows=3, region_cols=3)
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 5, size=(num_steps, num_missions))
    seeds = rng.integers(0, 2**31, size=num_missions)
    batch = World(maps, num_missions, config)
    batch.reset(seeds)
    states = []
    for t in range(num_steps):
        batch.step(actions[t])
        states.append(batch.observe().state.copy())
    for b in range(num_missions):
        single = World(maps, 1, config)
        single.reset(seeds[b : b + 1], [b % 3])
        for t in range(num_steps):
            single.step(actions[t, b : b + 1])
            np.testing.assert_array_equal(single.observe().state[0], states[t][b])
        np.testing.assert_array_equal(single.pos[0], batch.pos[b])
        np.testing.assert_array_equal(single.seen[0], batch.seen[b])
        np.testing.assert_array_equal(single.known[0], batch.known[b])
        np.testing.assert_array_equal(single.region_aoi_seen[0], batch.region_aoi_seen[b])
        assert single.aoi_mass[0] == batch.aoi_mass[b]


def test_same_seeds_give_the_same_missions_bit_for_bit() -> None:
    runs = []
    for _ in range(2):
        world = _world(num_missions=4, budget=30)
        world.reset([11, 12, 13, 14])
        rng = np.random.default_rng(5)
        for _ in range(30):
            world.step(rng.integers(0, 5, size=4))
        runs.append((world.pos.copy(), world.known.copy(), world.hist_aoi.copy()))
    for a, b in zip(runs[0], runs[1], strict=True):
        np.testing.assert_array_equal(a, b)


def test_start_cells_follow_the_seed_and_the_paper_range() -> None:
    world = World([random_map(180, 180, 0)], 64, WorldConfig())
    world.reset(np.arange(64))
    assert world.pos.min() >= 12 and world.pos.max() <= 47
    again = World([random_map(180, 180, 0)], 64, WorldConfig())
    again.reset(np.arange(64))
    np.testing.assert_array_equal(world.pos, again.pos)


def test_budget_ends_the_mission_and_later_actions_are_ignored() -> None:
    world = _world(budget=3)
    world.reset([0])
    for _ in range(3):
        world.step(np.array([Action.RIGHT]))
    assert world.done[0] and world.steps[0] == 3
    pos = world.pos.copy()
    info = world.step(np.array([Action.RIGHT]))
    assert not info.active[0]
    np.testing.assert_array_equal(world.pos, pos)
    assert world.steps[0] == 3


def test_metrics_on_a_hand_built_map() -> None:
    truth = np.zeros((9, 9), dtype=np.float32)
    truth[1, 1] = 1.0  # imaged from the start (2, 2)
    truth[2, 7] = 0.5  # imaged once the drone reaches column 5
    world = World([grid_map(truth)], 1, WorldConfig(budget_steps=10))
    world.reset([0], starts=[[2, 2]])
    assert world.aoi_coverage[0] == pytest.approx(1.0 / 1.5)
    assert world.imaged_area[0] == pytest.approx(25 / 81)
    for expected_cells in (5, 5, 5):
        info = world.step(np.array([Action.RIGHT]))
        assert info.new_cells[0] == expected_cells
    assert tuple(world.pos[0]) == (2, 5)
    assert world.aoi_coverage[0] == pytest.approx(1.0)
    assert world.flown_coverage[0] == pytest.approx(4 / 81)
    assert world.imaged_area[0] == pytest.approx(40 / 81)
    info = world.step(np.array([Action.LEFT]))
    assert info.prev_visits[0] == 1 and info.new_cells[0] == 0


@pytest.mark.parametrize(
    ("truth", "message"),
    [
        (np.full((4, 4), 0.5, dtype=np.float32), "smaller than the 5 x 5 camera"),
        (np.full((9, 9), np.nan, dtype=np.float32), "NaN"),
        (np.full((9, 9), 1.5, dtype=np.float32), "expected [0, 1]"),
    ],
)
def test_bad_maps_are_refused_with_a_clear_message(truth, message) -> None:
    with pytest.raises(MapFormatError, match=message.replace("[", r"\[").replace("]", r"\]")):
        World([grid_map(truth, np.clip(np.nan_to_num(truth), 0, 1))], 1)


def test_bad_actions_are_refused() -> None:
    world = _world(num_missions=2)
    world.reset([0, 1])
    with pytest.raises(ConfigError, match=r"shape \(2,\)"):
        world.step(np.array([0]))
    with pytest.raises(ConfigError, match=r"\[0, 5\)"):
        world.step(np.array([0, 7]))
    with pytest.raises(ConfigError, match="visit_encoding"):
        WorldConfig(visit_encoding="counts")
    with pytest.raises(ConfigError, match="budget_steps"):
        WorldConfig(budget_steps=0)


@settings(max_examples=15, deadline=None)
@given(
    st.integers(0, 1000), st.integers(1, 4), st.integers(1, 6), st.integers(1, 6),
    st.integers(0, 60),
)  # fmt: skip
def test_resegmenting_equals_flying_under_the_new_grid_from_the_start(
    seed, num_missions, rows, cols, num_steps
):
    maps = [random_map(18, 20, seed + k) for k in range(2)]
    rng = np.random.default_rng(seed)
    actions = rng.integers(0, 5, size=(num_steps, num_missions))
    seeds = rng.integers(0, 2**31, size=num_missions)
    worlds = []
    for grid in ((3, 3), (rows, cols)):
        config = WorldConfig(budget_steps=100, region_rows=grid[0], region_cols=grid[1])
        world = World(maps, num_missions, config)
        world.reset(seeds)
        for t in range(num_steps):
            world.step(actions[t])
        worlds.append(world)
    coarse, fine = worlds
    coarse.resegment(rows, cols)
    assert (coarse.config.region_rows, coarse.config.region_cols) == (rows, cols)
    np.testing.assert_array_equal(coarse.segmentation.region_id, fine.segmentation.region_id)
    np.testing.assert_array_equal(coarse.region_flown, fine.region_flown)
    np.testing.assert_array_equal(coarse.region_imaged, fine.region_imaged)
    np.testing.assert_array_equal(coarse.region_aoi_seen, fine.region_aoi_seen)
    if (rows, cols) != (3, 3):  # the same grid is left as it is
        np.testing.assert_array_equal(coarse.target_region, coarse.current_region)
    np.testing.assert_array_equal(coarse.select_regions(), fine.select_regions())
    for action in rng.integers(0, 5, size=(5, num_missions)):  # counting goes on on the new grid
        coarse.step(action)
        fine.step(action)
    np.testing.assert_array_equal(coarse.region_imaged, fine.region_imaged)


def test_resegmenting_refuses_a_grid_finer_than_the_map() -> None:
    world = _world(height=9, width=9)
    world.reset([0])
    with pytest.raises(ConfigError, match="does not fit"):
        world.resegment(10, 2)
