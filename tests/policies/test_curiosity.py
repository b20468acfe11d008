"""The curiosity policy: Mission-v1's observation rebuilt at act time, the shipped weights fly."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.envs import MissionEnvConfig, MissionVectorEnv
from aoisearch.errors import CheckpointError
from aoisearch.policies import make_policy
from aoisearch.policies.curiosity import (
    CuriosityConfig,
    CuriosityPolicy,
    MissionObserver,
    default_weights,
)
from aoisearch.sim import World, WorldConfig
from aoisearch.testing import check_policy, random_map


@pytest.fixture(scope="module")
def paper_maps() -> list:
    from aoisearch.scenario import load_maps

    return load_maps("paper", count=2, seed=0)


def test_observer_builds_the_environment_observation() -> None:
    maps = [random_map(33, 27, seed=i) for i in range(2)]  # edge blocks smaller than 10 x 10
    env = MissionVectorEnv(3, MissionEnvConfig(world=WorldConfig(budget_steps=60)), maps=maps)
    obs, _ = env.reset(seed=4)
    observer = MissionObserver(block=10)
    observer.reset(env.world)
    rng = np.random.default_rng(0)
    for t in range(150):  # past the end of the first missions: autoreset starts new ones
        mine = observer.observe(env.world)
        for key in obs:
            np.testing.assert_allclose(mine[key], obs[key], atol=1e-6, err_msg=f"{key} at {t}")
        actions = rng.integers(5, size=3)
        if t % 7:  # announced moves are updated incrementally; the others are rebuilt
            observer.before_step(env.world, actions)
        obs, *_ = env.step(actions)


def test_the_weights_folder_moves_with_the_environment_variable(tmp_path, monkeypatch) -> None:
    shipped = default_weights()
    monkeypatch.setenv("AOISEARCH_WEIGHTS", str(tmp_path))
    assert default_weights() == tmp_path / "curiosity"
    with pytest.raises(CheckpointError):
        make_policy("curiosity")  # an empty folder: nothing to load
    for suffix in (".json", ".safetensors"):
        (tmp_path / f"curiosity{suffix}").write_bytes(shipped.with_suffix(suffix).read_bytes())
    assert make_policy("curiosity").meta == CuriosityPolicy().meta


def test_shipped_weights_obey_the_world_rules(paper_maps) -> None:
    assert default_weights().with_suffix(".safetensors").is_file()
    policy = make_policy("curiosity")
    assert policy.name == "curiosity" and not policy.uses_ground_truth
    check_policy(policy, paper_maps, num_missions=3, steps=300)


def test_sampled_policy_never_stops_moving(paper_maps) -> None:
    """The sampled policy never locks up (its argmax can hover for ever, hence sampling).

    It does re-fly imaged ground for long stretches (the weakness the paper reports), so the
    stall bound of ``check_policy`` is not asserted for it; it keeps moving and imaging.
    """
    world = World(paper_maps, 4, WorldConfig(budget_steps=2000))
    world.reset(np.arange(4))
    policy = CuriosityPolicy()
    policy.reset(world)
    cells: list[set] = [set() for _ in range(4)]
    hovers = 0
    while not world.done.all():
        actions = policy.act(world)
        hovers += int((actions == 4).sum())
        world.step(actions)
        for b in range(4):
            cells[b].add(tuple(world.pos[b]))
        if world.steps[0] % 500 == 0:
            assert all(len(c) >= 20 for c in cells), [len(c) for c in cells]
            cells = [set() for _ in range(4)]
    assert hovers < 0.25 * 4 * 2000
    assert np.all(world.imaged_area > 0.03)


def test_a_mission_acts_the_same_alone_or_in_a_batch(paper_maps) -> None:
    trails = []
    for num in (1, 3):
        world = World(paper_maps, num, WorldConfig(budget_steps=200))
        world.reset(np.arange(5, 5 + num))
        policy = CuriosityPolicy(CuriosityConfig(seed=3))
        policy.reset(world)
        trail = []
        while not world.done.all():
            trail.append(policy.act(world)[0])
            world.step(np.array([trail[-1]] + [4] * (num - 1)))
        trails.append(trail)
    assert trails[0] == trails[1]


def test_weights_refuse_a_world_they_were_not_trained_for() -> None:
    policy = CuriosityPolicy()
    with pytest.raises(CheckpointError, match="180 x 180"):
        policy.reset(World([random_map(40, 40, seed=0)], 1))


def test_missing_weights_are_refused(tmp_path) -> None:
    with pytest.raises(CheckpointError, match="does not exist"):
        CuriosityPolicy(CuriosityConfig(weights=str(tmp_path / "none")))
