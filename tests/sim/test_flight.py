"""The flight rules: flyable cells, the action mask, shortest flyable paths (against BFS)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.sim import Action, World, WorldConfig
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.sim.reference import ReferenceMission, distance_field
from aoisearch.testing import random_map

SETTINGS = settings(max_examples=40, deadline=None)


@dataclass(frozen=True)
class ZonedMap:
    """A map with a no-fly layer (what the scenario layer hands the world)."""

    truth: np.ndarray
    detector: np.ndarray
    nofly: np.ndarray


def _zoned(height: int, width: int, seed: int, density: float) -> ZonedMap:
    base = random_map(height, width, seed)
    rng = np.random.default_rng(seed + 1)
    nofly = rng.random((height, width)) < density
    nofly[height // 2, width // 2] = False  # the world refuses maps with no flyable cell
    return ZonedMap(base.truth, base.detector, nofly)


def _world(zmap, s=1, budget=200, num_missions=1) -> World:
    config = WorldConfig(camera_half_size=s, budget_steps=budget, region_rows=2, region_cols=2)
    return World([zmap], num_missions, config)


def _flyable_start(world: World, seed: int) -> tuple[int, int] | None:
    cells = np.argwhere(world.flyable[0])
    if cells.size == 0:
        return None
    r, c = cells[np.random.default_rng(seed).integers(len(cells))]
    return int(r), int(c)


zoned_cases = st.tuples(
    st.integers(5, 16),  # height
    st.integers(5, 16),  # width (maps need not be square)
    st.integers(0, 2),  # camera half size
    st.integers(0, 10_000),  # seed
    st.floats(0.0, 0.5),  # no-fly density
)


def test_without_zones_the_flyable_area_is_the_allowed_rectangle() -> None:
    world = World([random_map(9, 12, 0)], 1, WorldConfig(camera_half_size=2))
    expected = np.zeros((9, 12), dtype=bool)
    expected[2:7, 2:10] = True
    np.testing.assert_array_equal(world.flyable[0], expected)
    assert not world.zoned.any()
    assert world.allowed_box == (2, 6, 2, 9)


@SETTINGS
@given(zoned_cases)
def test_distance_fields_equal_the_numpy_wavefront(case) -> None:
    height, width, s, seed, density = case
    world = _world(_zoned(height, width, seed, density), s)
    start = _flyable_start(world, seed)
    if start is None:
        return
    got = world.distance_fields(np.array([start]), [0])[0]
    want = distance_field(world.flyable[0], start)
    np.testing.assert_array_equal(np.where(got == UNREACHABLE, -1, got), want)


@SETTINGS
@given(zoned_cases, st.lists(st.integers(0, 4), min_size=1, max_size=60))
def test_blocked_moves_hover_and_the_mask_says_which(case, actions) -> None:
    height, width, s, seed, density = case
    zmap = _zoned(height, width, seed, density)
    world = _world(zmap, s, budget=len(actions) + 1)
    start = _flyable_start(world, seed)
    if start is None:
        return
    world.reset([seed], starts=[start])
    ref = ReferenceMission(zmap.truth, zmap.detector, start, s, len(actions) + 1, nofly=zmap.nofly)
    for a in actions:
        mask = world.action_mask()[0]
        before = tuple(world.pos[0])
        info = world.step(np.array([a]))
        ref.step(a)
        assert tuple(world.pos[0]) == ref.path[-1]
        assert world.flyable[0][tuple(world.pos[0])]
        assert bool(info.moved[0]) == (bool(mask[a]) and a != int(Action.HOVER))
        assert mask[int(Action.HOVER)]
        assert (tuple(world.pos[0]) != before) == (mask[a] and a != int(Action.HOVER))


@SETTINGS
@given(zoned_cases, st.booleans())
def test_step_towards_follows_a_shortest_flyable_path(case, rows_first) -> None:
    height, width, s, seed, density = case
    world = _world(_zoned(height, width, seed, density), s, budget=height * width + 5)
    start = _flyable_start(world, seed)
    target = _flyable_start(world, seed + 7)
    if start is None:
        return
    world.reset([seed], starts=[start])
    want = distance_field(world.flyable[0], target)
    d = int(want[start])
    travel = int(world.travel(np.array([[target]]))[0, 0])
    assert travel == (UNREACHABLE if d < 0 else d)
    goal = np.array([target])
    for _ in range(max(d, 0)):
        world.step(world.step_towards(goal, rows_first=rows_first))
    if d >= 0:
        assert tuple(world.pos[0]) == target
    else:
        assert tuple(world.pos[0]) == start
    assert world.step_towards(goal)[0] == int(Action.HOVER)


def test_on_an_open_map_the_path_is_the_rows_first_staircase() -> None:
    world = World([random_map(20, 20, 0)], 2, WorldConfig(camera_half_size=2))
    world.reset([0, 1], starts=[[5, 5], [5, 5]])
    targets = np.array([[8, 3], [5, 9]])
    first = world.step_towards(targets)
    np.testing.assert_array_equal(first, [int(Action.FORWARD), int(Action.RIGHT)])
    cols_first = world.step_towards(targets, rows_first=False)
    np.testing.assert_array_equal(cols_first, [int(Action.LEFT), int(Action.RIGHT)])
    np.testing.assert_array_equal(world.travel(targets[:, None, :])[:, 0], [5, 4])


def test_a_path_around_a_wall_goes_through_its_gap() -> None:
    base = random_map(9, 9, 0)
    nofly = np.zeros((9, 9), dtype=bool)
    nofly[4, :6] = True  # a wall across the top-left, gap at columns 6..7
    world = _world(ZonedMap(base.truth, base.detector, nofly), s=1, budget=100)
    world.reset([0], starts=[[2, 2]])
    target = np.array([[6, 2]])
    assert world.zoned[0]
    assert int(world.travel(target[:, None, :])[0, 0]) == 4 + 2 * 4
    path = []
    while tuple(world.pos[0]) != (6, 2):
        world.step(world.step_towards(target))
        path.append(tuple(world.pos[0]))
        assert not nofly[path[-1]]
    assert len(path) == 12


def test_zones_over_the_whole_area_are_refused() -> None:
    base = random_map(9, 9, 0)
    with pytest.raises(MapFormatError, match="no flyable cell"):
        _world(ZonedMap(base.truth, base.detector, np.ones((9, 9), dtype=bool)))


def test_a_drawn_start_in_a_zone_moves_to_the_nearest_flyable_cell() -> None:
    base = random_map(12, 12, 0)
    nofly = np.zeros((12, 12), dtype=bool)
    nofly[1:11, 1:6] = True
    config = WorldConfig(camera_half_size=1, start_low=2, start_high=4, budget_steps=10)
    world = World([ZonedMap(base.truth, base.detector, nofly)], 3, config)
    world.reset([0, 1, 2])
    assert world.is_flyable(world.pos).all()
    assert (world.pos[:, 1] == 6).all()  # the nearest flyable column


def test_a_start_cut_off_from_the_aoi_warns() -> None:
    truth = np.zeros((12, 12), dtype=np.float32)
    truth[8:11, 8:11] = 1.0
    nofly = np.zeros((12, 12), dtype=bool)
    nofly[5, :] = True  # a wall across the map: the AoI lies beyond it
    world = _world(ZonedMap(truth, truth, nofly), s=1)
    with pytest.warns(UserWarning, match="image only"):
        world.reset([0], starts=[[2, 2]])


def test_a_start_in_a_zone_is_refused() -> None:
    base = random_map(9, 9, 0)
    nofly = np.zeros((9, 9), dtype=bool)
    nofly[3, 3] = True
    world = _world(ZonedMap(base.truth, base.detector, nofly), s=1)
    with pytest.raises(ConfigError, match="flyable"):
        world.reset([0], starts=[[3, 3]])


@SETTINGS
@given(st.integers(1, 9), st.integers(1, 9), st.integers(1, 3), st.integers(0, 2**31 - 1))
def test_the_compiled_action_mask_is_the_cell_rule_of_the_five_next_cells(h, w, m, seed) -> None:
    from aoisearch.sim.constants import ACTION_DELTAS
    from aoisearch.sim.flight import action_mask, cells_flyable

    rng = np.random.default_rng(seed)
    flyable = rng.random((m, h, w)) < 0.6
    pos = np.stack([rng.integers(0, h, 20), rng.integers(0, w, 20)], axis=1)
    maps = rng.integers(0, m, 20)
    expected = cells_flyable(flyable, maps[:, None], pos[:, None, :] + ACTION_DELTAS[None])
    expected[:, int(Action.HOVER)] = True
    np.testing.assert_array_equal(action_mask(flyable, maps, pos), expected)
