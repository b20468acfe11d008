"""The training-only shaping terms of LegReward, computed inside the leg environments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from aoisearch.envs.exploit import ExploitVectorEnv
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.envs.rewards import NewlyImaged, Shaping, footprint_travel
from aoisearch.errors import ConfigError
from aoisearch.sim import World, WorldConfig
from aoisearch.sim.reference import distance_field
from aoisearch.training.wrappers.random_targets import RandomTargetVectorEnv

from .conftest import blob_maps


@dataclass(frozen=True)
class ZonedMap:
    truth: np.ndarray
    detector: np.ndarray
    nofly: np.ndarray


def test_newly_imaged_equals_the_world_step() -> None:
    world = World(blob_maps(2, 30), 5)
    world.reset(np.arange(5))
    rng = np.random.default_rng(0)
    probe = NewlyImaged()
    for _ in range(60):
        probe.before(world)
        info = world.step(rng.integers(0, 5, 5))
        mass, cells, inside = probe.after(world, np.ones(5, dtype=bool))
        np.testing.assert_allclose(mass, info.new_detector, atol=1e-5)
        np.testing.assert_array_equal(cells, info.new_cells)
        assert (inside <= cells).all()


@pytest.mark.parametrize("zoned", [False, True])
def test_footprint_travel_is_the_bfs_distance_to_the_footprint_of_the_target(zoned: bool) -> None:
    s, size = 1, 24
    rng = np.random.default_rng(4)
    base = blob_maps(1, size)[0]
    nofly = rng.random((size, size)) < (0.25 if zoned else 0.0)
    world = World([ZonedMap(base.truth, base.detector, nofly)], 6, WorldConfig(camera_half_size=s))
    world.reset(np.arange(6))
    targets = rng.integers(s, size - s, (6, 2))
    got = footprint_travel(world, targets)
    for b in range(6):
        field = distance_field(world.flyable[0], tuple(int(v) for v in world.pos[b]))
        box = field[
            targets[b, 0] - s : targets[b, 0] + s + 1, targets[b, 1] - s : targets[b, 1] + s + 1
        ]
        reach = box[box >= 0]
        want = reach.min() if reach.size else None
        if want is None:
            assert got[b] == np.iinfo(np.int32).max
        else:
            assert got[b] == want
        if not zoned:  # the obstacle-free rectangle: the Manhattan distance to the box
            manhattan = np.maximum(np.abs(targets[b] - world.pos[b]) - s, 0).sum()
            assert got[b] == manhattan


def test_progress_shaping_pays_each_cell_of_travel_towards_the_target() -> None:
    maps = blob_maps(2, 30)
    shaped = NavigateVectorEnv(6, maps=maps, shaping=Shaping(progress=10.0))
    plain = NavigateVectorEnv(6, maps=maps)
    shaped.reset(seed=3)
    plain.reset(seed=3)
    rng = np.random.default_rng(1)
    paid = 0
    for _ in range(40):
        world = shaped.world
        target = world.local_target.copy()
        before = footprint_travel(world, target)
        pending = shaped._autoreset.copy()
        actions = rng.integers(0, 5, 6)
        _, r_shaped, *_ = shaped.step(actions)
        _, r_plain, *_ = plain.step(actions)
        progress = np.where(pending, 0, before - footprint_travel(world, target))
        np.testing.assert_array_equal(r_shaped, r_plain + 10.0 * progress)
        paid += int(np.abs(progress).sum())
    assert paid > 0


def test_imaged_shaping_pays_the_new_detector_mass_and_region_cells() -> None:
    maps = blob_maps(2, 30)
    shaping = Shaping(imaged=200.0, imaged_cell=10.0)
    shaped, plain = ExploitVectorEnv(4, maps=maps, shaping=shaping), ExploitVectorEnv(4, maps=maps)
    shaped.reset(seed=5)
    plain.reset(seed=5)
    rng = np.random.default_rng(2)
    probe = NewlyImaged()
    for _ in range(40):
        pending = shaped._autoreset.copy()
        actions = rng.integers(0, 5, 4)
        probe.before(shaped.world)
        world_before = shaped.world.seen.copy()
        _, r_shaped, *_ = shaped.step(actions)
        _, r_plain, *_ = plain.step(actions)
        if pending.any():  # the probe ran before the autoreset: skip the restarted lanes
            continue
        mass, _, inside = probe.after(shaped.world, ~pending)
        np.testing.assert_allclose(r_shaped, r_plain + (200.0 * mass + 10.0 * inside))
        assert shaped.world.seen.sum() >= world_before.sum()


def test_random_targets_keep_the_shaping() -> None:
    maps = blob_maps(2, 30)
    base = NavigateVectorEnv(6, maps=maps, shaping=Shaping(progress=10.0))
    env = RandomTargetVectorEnv(base, 1.0)
    env.reset(seed=3)
    before = base.world.pos.copy()
    plain = NavigateVectorEnv(6, maps=maps)
    plain.reset(seed=3)
    _, shaped, *_ = env.step(np.full(6, 4))  # hover: no progress, the hover penalty only
    _, reward, *_ = plain.step(np.full(6, 4))
    np.testing.assert_array_equal(shaped, reward)
    assert np.array_equal(base.world.pos, before)


def test_negative_weights_are_refused() -> None:
    with pytest.raises(ConfigError, match="progress"):
        Shaping(progress=-1.0)
