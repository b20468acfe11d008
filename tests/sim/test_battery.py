"""Home, battery and the return-to-home rule (aoisearch.sim.battery) over every method."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.errors import ConfigError, MapFormatError
from aoisearch.policies import make_policy
from aoisearch.scenario import AoiMap, load_maps
from aoisearch.scenario.zones import random_zones
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.battery import must_return
from aoisearch.sim.reference import distance_field
from aoisearch.testing import check_world_invariants, grid_map, random_map

SCRIPTED = ("sweep", "lawnmower", "random", "frontier", "greedy", "oracle", "rde", "viewplan")


def _zoned_map(size: int, seed: int, count: int) -> AoiMap:
    base = random_map(size, size, seed)
    nofly = random_zones(np.random.default_rng(seed), (size, size), count, (3.0, 8.0), 6)
    return AoiMap(base.truth, base.detector, nofly=nofly)


def _config(budget: int, reserve: int, **kw) -> WorldConfig:
    return WorldConfig(
        budget_steps=budget, return_home=True, reserve_steps=reserve, start_low=2, start_high=5,
        region_rows=2, region_cols=2, **kw,
    )  # fmt: skip


def _fly(world: World, policy) -> dict[str, np.ndarray]:
    """Fly to the end; per row the step the world first flew it home and the path then."""
    B = world.num_missions
    turned = np.full(B, -1)
    dist_at_turn = np.full(B, -1)
    while not world.done.all():
        actions = policy.act(world)
        flown = world.resolve_actions(actions)
        new = world.returning & (turned < 0)
        if new.any():
            rows = np.flatnonzero(new)
            turned[rows] = world.steps[rows]
            for b in rows:  # the NumPy wavefront: the path home is the BFS distance
                field = distance_field(world.flyable[world.map_index[b]], tuple(world.home[b]))
                dist_at_turn[b] = field[tuple(world.pos[b])]
            assert np.array_equal(dist_at_turn[rows], world.steps_home(rows))
        going = world.returning & ~world.done
        own = ~world.returning & ~world.done
        assert np.array_equal(flown[own], np.asarray(actions)[own])  # untouched until due
        before = world.steps_home()
        world.step(actions)
        check_world_invariants(world)  # never on a blocked cell
        # a drone flown home comes one step closer each step (or hovers there to land)
        assert np.all(world.steps_home()[going] == np.maximum(before[going] - 1, 0))
    return {"turned": turned, "dist": dist_at_turn}


def _check_landed(world: World, flight: dict[str, np.ndarray]) -> None:
    reserve = world.config.reserve_steps
    assert world.landed.all(), world.steps
    assert np.array_equal(world.pos, world.home)
    assert np.all(world.remaining >= reserve), world.remaining
    assert np.all(world.remaining <= reserve + 1), world.remaining  # not more than the rule asks
    # once turned, the drone flew the shortest path: as many steps as the BFS distance
    # (a drone due home while standing there hovers once, then lands)
    turned = flight["turned"] >= 0
    flown = world.steps - flight["turned"]
    assert np.array_equal(flown[turned], np.maximum(flight["dist"], 1)[turned])
    # a drone that was never turned hovered home on its own until the rule held there
    assert np.all(world.remaining[~turned] == reserve + 1)


@pytest.mark.slow
@settings(max_examples=12, deadline=None)
@given(
    st.sampled_from(SCRIPTED),
    st.integers(0, 10_000),
    st.integers(1, 5),
    st.integers(60, 400),
    st.integers(0, 30),
)
def test_every_scripted_method_lands_home_with_the_reserve(name, seed, count, budget, reserve):
    maps = [_zoned_map(30, seed, count), _zoned_map(30, seed + 1, count)]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # starts cut off from most AoI are legal here
        world = World(maps, 3, _config(budget, reserve))
        world.reset(np.arange(3) + seed)
    policy = make_policy(name)
    policy.reset(world)
    flight = _fly(world, policy)
    _check_landed(world, flight)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(0, 6), st.integers(20, 300), st.integers(0, 15))
def test_random_actions_land_home_by_the_shortest_path(seed, count, budget, reserve) -> None:
    maps = [_zoned_map(24, seed, count)]
    rng = np.random.default_rng(seed)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        world = World(maps, 4, _config(budget, reserve))
        world.reset(np.arange(4) + seed)

    class Random:
        def act(self, world: World) -> np.ndarray:
            return rng.integers(0, 5, world.num_missions)

    _check_landed(world, _fly(world, Random()))


def test_a_home_other_than_the_start_is_where_the_drone_lands() -> None:
    grid = random_map(20, 20, 0)
    world = World([grid], 2, _config(120, 5))
    world.reset([0, 1], starts=[[3, 3], [10, 4]], homes=[[15, 15], [3, 16]])
    assert np.array_equal(world.steps_home(), [24, 19])

    class Hover:
        def act(self, world: World) -> np.ndarray:
            return np.full(world.num_missions, 4)

    flight = _fly(world, Hover())
    _check_landed(world, flight)
    assert np.array_equal(world.pos, [[15, 15], [3, 16]])


def test_a_map_may_name_its_home() -> None:
    base = random_map(20, 20, 1)
    named = AoiMap(base.truth, base.detector, meta={"home": [12, 9]})
    world = World([named], 1, _config(100, 0))
    world.reset([0], starts=[[3, 3]])
    assert world.home.tolist() == [[12, 9]]
    blocked = np.zeros((20, 20), bool)
    blocked[12, 9] = True
    with pytest.raises(MapFormatError, match=r"home \[12, 9\] is not flyable"):
        World([AoiMap(base.truth, base.detector, meta={"home": [12, 9]}, nofly=blocked)], 1)
    with pytest.raises(MapFormatError, match="home must be a"):
        World([AoiMap(base.truth, base.detector, meta={"home": "centre"})], 1)


def test_landing_ends_the_mission_and_holds_the_metrics() -> None:
    world = World([random_map(20, 20, 2)], 1, _config(80, 3))
    world.reset([0], starts=[[4, 4]])
    actions = np.array([0])  # forward until the rule turns it
    while not world.done[0]:
        world.step(actions)
    t = int(world.steps[0])
    assert world.landed[0] and t < 80
    aoi = world.hist_aoi[0]
    assert np.all(aoi[t:] == aoi[t]) and aoi[t] == np.float32(world.aoi_coverage[0])
    world.step(actions)  # a landed mission ignores its actions
    assert int(world.steps[0]) == t


def test_must_return_is_the_budget_against_the_way_home() -> None:
    assert must_return(10, 5, 4)  # one step away would leave 9 < 6 + 4
    assert not must_return(11, 5, 4)
    assert must_return(np.array([3, 9]), np.array([2, 2]), 0).tolist() == [True, False]


def test_off_by_default_and_the_rule_does_not_touch_the_flight_before_it_fires() -> None:
    assert not WorldConfig().return_home
    maps = load_maps("nofly", count=2, seed=0)
    paths, worlds, turned = {}, {}, None
    for on in (False, True):
        config = WorldConfig(budget_steps=400, return_home=on, reserve_steps=10)
        world = World(maps, 4, config)
        world.reset(np.arange(4) + 3)
        policy = make_policy("greedy")
        policy.reset(world)
        path = []
        if on:
            turned = np.full(4, -1)
        while not world.done.all():
            actions = policy.act(world)
            if on:
                world.resolve_actions(actions)
                turned[world.returning & (turned < 0)] = len(path)
            world.step(actions)
            path.append(world.pos.copy())
        paths[on], worlds[on] = np.array(path), world
    assert not worlds[False].landed.any() and not worlds[False].returning.any()
    assert worlds[True].landed.all() and len(paths[False]) == 400
    assert turned is not None and np.all(turned > 100)
    for b in range(4):  # each drone flies as without the rule until the world turns it home
        t = turned[b]
        assert np.array_equal(paths[True][:t, b], paths[False][:t, b])
        assert not np.array_equal(paths[True][t, b], paths[False][t, b]) or t == 399


@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"reserve_steps": -1}, r"reserve_steps = -1 is out of range; allowed \[0, 99\]"),
        ({"reserve_steps": 100}, r"reserve_steps = 100 is out of range; allowed \[0, 99\]"),
    ],
)
def test_a_reserve_outside_the_budget_is_refused(kw, match) -> None:
    with pytest.raises(ConfigError, match=match):
        WorldConfig(budget_steps=100, return_home=True, **kw)


def test_bad_homes_are_refused_with_the_reason() -> None:
    truth = np.zeros((20, 20), np.float32)
    wall = np.zeros((20, 20), bool)
    wall[:, 10] = True  # cuts the map in two
    zoned = AoiMap(truth, truth.copy(), nofly=wall)
    world = World([zoned], 1, _config(200, 10))
    with pytest.raises(ConfigError, match=r"home cells must be flyable.*\[\[5, 10\]\]"):
        world.reset([0], starts=[[5, 5]], homes=[[5, 10]])
    with pytest.raises(ConfigError, match="home cells must be flyable"):
        world.reset([0], starts=[[5, 5]], homes=[[0, 0]])  # footprint off the map
    with pytest.raises(ConfigError, match=r"cannot be reached from the start \[5, 5\]"):
        world.reset([0], starts=[[5, 5]], homes=[[5, 14]])
    short = World([grid_map(truth)], 1, _config(30, 10))
    with pytest.raises(ConfigError, match="24 steps from the start"):
        short.reset([0], starts=[[3, 3]], homes=[[15, 15]])
    short.reset([0], starts=[[3, 3]], homes=[[10, 10]])  # 14 + 10 <= 30: fine


@pytest.mark.slow
def test_a_learned_method_lands_home_too() -> None:
    maps = load_maps("nofly", count=2, seed=7)  # the shipped weights fly 180 x 180 maps
    world = World(maps, 2, WorldConfig(budget_steps=300, return_home=True, reserve_steps=12))
    world.reset(np.arange(2))
    policy = make_policy("curiosity")
    policy.reset(world)
    flight = _fly(world, policy)
    _check_landed(world, flight)
