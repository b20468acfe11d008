"""The K-drone forms of the planners: claims keep drones off each other's views, strips split the
passes; with one drone per mission they plan as ever (tests/sim/test_fleet.py, bit for bit)."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.errors import ConfigError
from aoisearch.policies import make_policy
from aoisearch.policies.claims import claims_of
from aoisearch.sim import WorldConfig
from aoisearch.sim.fleet import FleetWorld
from aoisearch.testing import random_map


def _world(drones: int, budget: int = 400, size: tuple[int, int] = (40, 44)) -> FleetWorld:
    maps = [random_map(*size, seed=i) for i in range(2)]
    world = FleetWorld(maps, 2, WorldConfig(budget_steps=budget), drones=drones)
    world.reset([5, 6])
    return world


@pytest.mark.parametrize("drones", [2, 3])
def test_greedy_drones_never_fly_to_overlapping_views(drones: int) -> None:
    world = _world(drones)
    policy = make_policy("greedy")
    policy.reset(world)
    reach = 2 * world.config.camera_half_size
    checked = 0
    while not world.mission_done.all() and world.imaged_area.min() < 1.0:
        world.step(policy.act(world))
        for i in range(world.missions):
            rows = np.arange(i * drones, (i + 1) * drones)
            live = rows[policy.gains[rows] > 0]  # drones with a view left to fly to
            for a in live:
                for b in live[live > a]:
                    gap = np.abs(policy.targets[a] - policy.targets[b]).max()
                    assert gap > reach, (a, b, policy.targets[a], policy.targets[b])
                    checked += 1
    assert checked > 100
    assert (world.imaged_area > 0.95).all()


def test_claims_name_the_other_drones_of_the_mission() -> None:
    world = _world(3)
    targets = np.arange(12).reshape(6, 2)
    claims = claims_of(world, np.array([1, 3]), targets)
    assert claims.shape == (2, 2, 4)
    np.testing.assert_array_equal(claims[0, :, :2], targets[[0, 2]])
    np.testing.assert_array_equal(claims[1, :, :2], targets[[4, 5]])
    np.testing.assert_array_equal(claims[1, :, 2:], world.pos[[4, 5]])
    single = FleetWorld([random_map(20, 20, seed=0)], 2, drones=1)
    assert claims_of(single, np.array([0, 1]), targets[:2]).shape == (2, 0, 4)


@pytest.mark.parametrize("method", ["lawnmower", "sweep"])
def test_strips_split_the_passes_and_image_the_map_sooner(method: str) -> None:
    one, three = _world(1, 3000), _world(3, 3000)
    policies = make_policy(method), make_policy(method)
    steps = []
    for world, policy in zip((one, three), policies, strict=True):
        policy.reset(world)
        while world.imaged_area.min() < 1.0 and not world.mission_done.all():
            world.step(policy.act(world))
        assert (world.imaged_area == 1.0).all()
        steps.append(int(world.mission_steps.max()))
    for i in range(2):  # each mission's strips are disjoint and together are all the passes
        strips = [policies[1].strips[b] for b in range(3 * i, 3 * i + 3)]
        joined = np.sort(np.concatenate(strips))
        np.testing.assert_array_equal(joined, policies[1].rows)
    assert steps[1] < 0.6 * steps[0], steps


def test_more_drones_than_passes_is_refused() -> None:
    world = _world(12, size=(20, 44))  # 16 allowed rows: 4 passes of 5
    with pytest.raises(ConfigError, match="12 drones cannot split 4 passes"):
        make_policy("lawnmower").reset(world)


def test_random_drones_of_one_mission_draw_their_own_actions() -> None:
    world = _world(3, budget=50)
    policy = make_policy("random")
    policy.reset(world)
    moves = []
    while not world.done.all():
        moves.append(world.pos.copy())
        world.step(policy.act(world))
    paths = np.stack(moves)  # (T, 6, 2)
    deltas = np.diff(paths, axis=0)
    assert not np.array_equal(deltas[:, 0], deltas[:, 1])
    assert not np.array_equal(deltas[:, 1], deltas[:, 2])
