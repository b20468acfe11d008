"""The ground-truth oracle: an upper reference that beats the lawnmower to 90 % AoI."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from aoisearch.experiments.metrics import steps_to_level
from aoisearch.policies import make_policy
from aoisearch.scenario import generate_maps, get_preset
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, grid_map


def _curves(name: str, maps, seeds, steps: int) -> np.ndarray:
    config = WorldConfig(budget_steps=steps, start_low=2, start_high=20)
    world = World(maps, len(seeds), config)
    world.reset(seeds, np.arange(len(seeds)) % len(maps))
    policy = make_policy(name)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    return world.hist_aoi


@pytest.fixture(scope="module")
def clustered_maps():
    config = dataclasses.replace(get_preset("clustered"), height=60, width=60)
    return generate_maps(config, 3, seed=11)


def test_oracle_reaches_90_percent_no_later_than_the_lawnmower(clustered_maps) -> None:
    seeds = np.arange(6)
    oracle, _ = steps_to_level(_curves("oracle", clustered_maps, seeds, 900), 0.9)
    lawnmower, reached = steps_to_level(_curves("lawnmower", clustered_maps, seeds, 900), 0.9)
    assert reached.all()  # 60 x 60 is imaged in under 900 steps
    assert np.all(oracle <= lawnmower), (oracle, lawnmower)
    assert oracle.mean() < 0.7 * lawnmower.mean()  # and by a wide margin on clustered AoI


def test_oracle_images_all_aoi_and_then_hovers() -> None:
    truth = np.zeros((30, 30), dtype=np.float32)
    truth[4:9, 5:12] = 1.0  # two blobs far apart
    truth[22:27, 20:26] = 0.6
    config = WorldConfig(budget_steps=150, region_rows=1, region_cols=1)
    world = World([grid_map(truth)], 1, config)
    world.reset([0], starts=[(15, 15)])
    policy = make_policy("oracle")
    policy.reset(world)
    path = []
    while not world.done.all():
        world.step(policy.act(world))
        path.append(tuple(world.pos[0]))
    assert world.aoi_coverage[0] == 1.0
    done_at = int(np.argmax(world.hist_aoi[0] >= 1.0))
    assert done_at < 60
    assert len(set(path[done_at:])) == 1  # nothing left to image: it stays put


def test_oracle_obeys_the_world_rules_and_is_declared(clustered_maps) -> None:
    policy = make_policy("oracle")
    assert policy.uses_ground_truth is True
    config = WorldConfig(budget_steps=300, start_low=2, start_high=50)
    check_policy(policy, clustered_maps[:2], num_missions=3, steps=300, config=config)


def test_oracle_with_a_threshold_leaves_faint_aoi_to_its_greedy_tail() -> None:
    truth = np.zeros((30, 30), dtype=np.float32)
    truth[5:8, 5:8] = 1.0
    truth[20:23, 20:23] = 0.2  # below aoi_min: not a cluster, found by the greedy tail
    world = World([grid_map(truth)], 1, WorldConfig(budget_steps=120, region_rows=1, region_cols=1))
    world.reset([0], starts=[(15, 5)])
    policy = make_policy("oracle", aoi_min=0.5)
    policy.reset(world)
    while not world.done.all():
        world.step(policy.act(world))
    assert world.aoi_coverage[0] == 1.0
