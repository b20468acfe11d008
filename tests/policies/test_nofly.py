"""Every method over maps with random no-fly zones: never on a blocked cell, keeps imaging."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from aoisearch.policies import make_policy
from aoisearch.scenario import AoiMap, load_maps
from aoisearch.scenario.zones import random_zones
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.flight import imageable_cells
from aoisearch.sim.paths import UNREACHABLE
from aoisearch.testing import check_policy, random_map

PLANNERS = ("sweep", "lawnmower", "frontier", "greedy", "oracle", "rde")
LEARNED = ("curiosity", "adaptive")


def _zoned_map(size: int, seed: int, count: int) -> AoiMap:
    base = random_map(size, size, seed)
    nofly = random_zones(np.random.default_rng(seed), (size, size), count, (3.0, 8.0), 6)
    return AoiMap(base.truth, base.detector, nofly=nofly)


def _config(steps: int, size: int) -> WorldConfig:
    return WorldConfig(budget_steps=steps, start_low=2, start_high=5, region_rows=2, region_cols=2)


@pytest.mark.slow
@settings(max_examples=6, deadline=None)
@given(st.sampled_from(PLANNERS), st.integers(0, 10_000), st.integers(1, 5))
def test_planners_never_stand_in_a_zone_and_image_what_they_can(name, seed, count) -> None:
    size, steps = 30, 700
    maps = [_zoned_map(size, seed, count), _zoned_map(size, seed + 1, count)]
    config = _config(steps, size)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # starts cut off from AoI are legal here
        report = check_policy(make_policy(name), maps, num_missions=3, steps=steps, config=config)
        world = World(maps, 3, config)
    # check_policy asserted after every step that each drone stood on a flyable cell
    assert report.steps == steps
    world.reset(np.arange(3))
    policy = make_policy(name)
    policy.reset(world)
    start_imaged = world.imaged_area.copy()
    # what each drone can image from the cells it can reach (a start may be walled in by zones)
    reachable = world.distance_fields(world.pos.copy()) < UNREACHABLE
    s = world.config.camera_half_size
    reach = np.array([imageable_cells(cells, s).mean() for cells in reachable])
    for _ in range(steps):
        world.step(policy.act(world))
        assert world.is_flyable(world.pos).all()
    gained = world.imaged_area - start_imaged
    # each keeps imaging new ground until it has covered a fair share of what it can reach
    assert np.all((gained > 0.05) | (world.imaged_area > 0.5 * reach)), (name, gained)


@pytest.mark.slow
@pytest.mark.parametrize("name", LEARNED)
def test_learned_methods_never_pick_a_move_into_a_zone(name: str) -> None:
    maps = load_maps("nofly", count=2, seed=7)  # the shipped weights fly 180 x 180 maps
    world = World(maps, 4, WorldConfig(budget_steps=150))
    world.reset(np.arange(4))
    policy = make_policy(name)
    policy.reset(world)
    for _ in range(150):
        mask = world.action_mask()
        actions = policy.act(world)
        assert mask[np.arange(4), actions].all()
        world.step(actions)
