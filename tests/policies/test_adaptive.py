"""The adaptive method with the shipped weights: world rules, truth-blind, batched = single."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.policies import make_policy
from aoisearch.scenario import load_maps
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


@pytest.fixture(scope="module")
def maps():
    import torch

    torch.set_num_threads(1)  # tiny batches: threads only cost on shared cores
    return load_maps("paper", count=2, seed=7)


@pytest.mark.parametrize("name", ["adaptive", "adaptive-paper"])
def test_adaptive_obeys_the_world_and_never_reads_truth(maps, name) -> None:
    report = check_policy(make_policy(name), maps, num_missions=2, steps=300)
    assert report.steps == 300
    assert np.all(report.imaged_area > 0.01)  # it flies: 300 steps image new ground


def test_batched_adaptive_missions_equal_single_ones(maps) -> None:
    config = WorldConfig(budget_steps=400)
    seeds = np.array([3, 4, 5])
    batch = World(maps, 3, config)
    batch.reset(seeds, [0, 1, 0])
    policy = make_policy("adaptive")
    policy.reset(batch)
    paths = []
    for _ in range(400):
        batch.step(policy.act(batch))
        paths.append(batch.pos.copy())
    for b in range(3):
        single = World(maps, 1, config)
        single.reset(seeds[b : b + 1], [[0, 1, 0][b]])
        one = make_policy("adaptive")
        one.reset(single)
        for t in range(400):
            single.step(one.act(single))
            np.testing.assert_array_equal(
                single.pos[0], paths[t][b], err_msg=f"mission {b} step {t}"
            )


@pytest.mark.parametrize(
    ("name", "options", "regions"),
    [
        ("adaptive", {}, 25),  # our 5 x 5 grid over the world's 3 x 3
        ("adaptive", {"region_rows": 4, "region_cols": 2}, 8),
        ("adaptive-paper", {}, 9),  # the authors' grid: the world's
    ],
)
def test_adaptive_flies_its_own_region_grid(maps, name, options, regions) -> None:
    world = World(maps, 2, WorldConfig(budget_steps=50))
    world.reset([0, 1])
    policy = make_policy(name, **options)
    policy.reset(world)
    assert world.segmentation.num_regions == regions
    assert world.region_imaged.shape == (2, regions)
    for _ in range(50):
        world.step(policy.act(world))
    assert np.all(world.target_region < regions)
    np.testing.assert_array_equal(world.region_imaged.sum(axis=1), world.imaged_count)


def test_adaptive_refuses_half_a_region_grid() -> None:
    from aoisearch.errors import ConfigError

    with pytest.raises(ConfigError, match="region_rows and region_cols"):
        make_policy("adaptive", region_rows=None)  # columns stay 5


@pytest.mark.parametrize(
    ("name", "switch"),
    [
        ("adaptive-no-V", "no_visits"),
        ("adaptive-binary-V", "binary_visits"),
        ("adaptive-no-m", "no_ego_map"),
        ("adaptive-no-LSTM", None),
    ],
)
def test_each_shipped_ablation_flies_with_its_own_switch(maps, name, switch) -> None:
    policy = make_policy(name)
    for sub in (policy.navigate_fn, policy.exploit_fn):
        flags = {k: getattr(sub.ablation, k) for k in ("no_visits", "binary_visits", "no_ego_map")}
        assert flags == {k: k == switch for k in flags}, f"{name}: {sub.name}"
        assert sub.network_config.recurrent is (name != "adaptive-no-LSTM")
    report = check_policy(policy, maps, num_missions=2, steps=200)
    assert np.all(report.imaged_area > 0.01)
