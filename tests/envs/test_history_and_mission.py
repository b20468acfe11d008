"""The history wrappers, Mission-v1's global view and the configuration's validation."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from aoisearch.envs import kernels
from aoisearch.envs.config import (
    MapSourceConfig,
    MissionEnvConfig,
    NavigateEnvConfig,
    StartConfig,
)
from aoisearch.envs.history import HistoryStack, HistoryStackVector
from aoisearch.envs.mission import MissionEnv
from aoisearch.envs.navigate import NavigateEnv
from aoisearch.envs.rewards import NavigateRewardConfig
from aoisearch.errors import ConfigError
from aoisearch.sim import HandoverConfig, WorldConfig

from .conftest import blob_maps, small_configs


def test_history_stack_shapes_padding_and_shift() -> None:
    env = HistoryStack(NavigateEnv(small_configs()["aoisearch/Navigate-v1"], maps=blob_maps()))
    assert env.observation_space["state"].shape == (5, 31)
    assert env.observation_space["ego"].shape == (5, 625)
    obs, _ = env.reset(seed=0)
    raw = env.unwrapped.task.observe()
    assert np.all(obs["state"][:4] == 0) and np.array_equal(obs["state"][4], raw["state"][0])
    assert np.array_equal(obs["ego"][4], raw["ego"][0].reshape(-1))
    nxt, *_ = env.step(1)
    assert np.array_equal(nxt["state"][3], obs["state"][4]) and np.all(nxt["state"][:3] == 0)
    assert nxt in env.observation_space
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "wrapped env" and "no spec" notes
        check_env(env)


def test_history_stack_vector_equals_single_stacks(env_id: str) -> None:
    cfg, maps, n = small_configs()[env_id], blob_maps(), 3
    vec = HistoryStackVector(
        gym.make_vec(
            env_id, num_envs=n, vectorization_mode="vector_entry_point", config=cfg, maps=maps
        )
    )
    sync = gym.vector.SyncVectorEnv(
        [lambda: HistoryStack(gym.make(env_id, config=cfg, maps=maps).unwrapped)] * n
    )
    assert vec.single_observation_space == sync.single_observation_space
    rng = np.random.default_rng(0)
    assert data_equivalence(vec.reset(seed=4)[0], sync.reset(seed=4)[0], exact=True)
    ended = 0
    for _ in range(150):
        actions = rng.integers(0, 5, size=n)
        a, b = vec.step(actions), sync.step(actions)
        assert data_equivalence(a[:4], b[:4], exact=True)
        ended += int(np.sum(a[2] | a[3]))
    assert ended > 0


def test_mission_global_view_matches_a_full_recount() -> None:
    env = MissionEnv(MissionEnvConfig(world=WorldConfig(budget_steps=3000)), maps=blob_maps(1))
    env.reset(seed=1)
    rng = np.random.default_rng(1)
    for _ in range(600):
        obs, *_ = env.step(int(rng.integers(0, 5)))
    task, w = env.task, env.task.world
    again = np.zeros_like(task.view)
    kernels.full_view(np.array([0]), 10, w.seen, w.visits, w.known, task.inv_cells, again)
    np.testing.assert_allclose(obs["global"], again[0], atol=1e-5)
    assert obs["global"][1].mean() == pytest.approx(w.imaged_area[0], abs=1e-5)
    assert obs["global"][2].mean() == pytest.approx(w.flown_coverage[0], abs=1e-5)
    assert obs["budget"][0] == pytest.approx(1 - 600 / 3000)
    assert obs["global"].shape == (3, 4, 4)


def test_mission_returns_add_up_to_the_coverage() -> None:
    env = MissionEnv(MissionEnvConfig(world=WorldConfig(budget_steps=300)), maps=blob_maps(1))
    _, info = env.reset(seed=2)
    start, total, terminated = info["aoi_coverage"], 0.0, False
    rng = np.random.default_rng(2)
    while not terminated:
        _, reward, terminated, truncated, info = env.step(int(rng.integers(0, 5)))
        total += reward
        assert not truncated
    assert info["step"] == 300
    assert total == pytest.approx(info["aoi_coverage"] - start)


def test_mission_ends_on_landing_with_return_home() -> None:
    world = WorldConfig(budget_steps=400, return_home=True, reserve_steps=6)
    env = MissionEnv(MissionEnvConfig(world=world), maps=blob_maps(1))
    env.reset(seed=4)
    check_env(env, skip_render_check=True)
    env.reset(seed=4)
    rng = np.random.default_rng(4)
    terminated, steps = False, 0
    while not terminated:
        obs, _, terminated, truncated, info = env.step(int(rng.integers(0, 5)))
        steps += 1
        assert not truncated
    w, task = env.task.world, env.task
    assert w.landed[0] and np.array_equal(w.pos[0], w.home[0])
    assert steps == info["step"] < 400 and w.remaining[0] >= 6
    again = np.zeros_like(task.view)  # the global view followed the moves the world flew
    kernels.full_view(np.array([0]), 10, w.seen, w.visits, w.known, task.inv_cells, again)
    np.testing.assert_allclose(obs["global"], again[0], atol=1e-5)


def test_navigation_warm_up_starts_from_a_partly_explored_map() -> None:
    start = StartConfig(warmup_max_steps=200)
    cfg = NavigateEnvConfig(world=WorldConfig(budget_steps=1000), start=start)
    env = NavigateEnv(cfg, maps=blob_maps(1))
    steps = [env.reset(seed=s)[1]["step"] for s in range(6)]
    assert max(steps) > 0 and all(0 <= s <= 200 for s in steps)


@pytest.mark.parametrize(
    ("build", "field"),
    [
        (lambda: WorldConfig(budget_steps=0), "budget_steps"),
        (lambda: NavigateRewardConfig(revisit_penalty=-1.0), "revisit_penalty"),
        (lambda: NavigateRewardConfig(revisit_scaling="x"), "revisit_scaling"),
        (lambda: NavigateEnvConfig(reward_source="oracle"), "reward_source"),
        (lambda: NavigateEnvConfig(world=WorldConfig(region_rows=1, region_cols=1)), "regions"),
        (lambda: NavigateEnvConfig(handover={"navigate_max_steps": 3}), "handover"),
        (lambda: StartConfig(warmup_persistence=1.5), "warmup_persistence"),
        (
            lambda: NavigateEnvConfig(
                world=WorldConfig(budget_steps=10), start=StartConfig(warmup_max_steps=10)
            ),
            "warmup_max_steps",
        ),
        (lambda: MissionEnvConfig(global_block=0), "global_block"),
        (lambda: MapSourceConfig(count=0), "count"),
        (lambda: HandoverConfig(check_every=0), "check_every"),
    ],
)
def test_bad_configuration_is_refused_by_name(build, field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        build()


def test_config_from_a_mapping() -> None:
    env = NavigateEnv(
        {"world": {"budget_steps": 50}, "handover": {"navigate_max_steps": 7}}, maps=blob_maps(1)
    )
    assert env.task.config.handover.navigate_max_steps == 7
    assert env.task.world.config.budget_steps == 50


def test_maps_from_a_preset_and_from_a_folder(tmp_path) -> None:
    scenario = pytest.importorskip("aoisearch.scenario")
    cfg = MissionEnvConfig(maps=MapSourceConfig(source="paper", count=2, seed=3))
    env = MissionEnv(cfg)
    assert env.task.world.num_maps == 2 and env.task.world.height == 180
    for i, m in enumerate(scenario.load_maps("paper", count=2, seed=3)):
        scenario.save_map(tmp_path / f"map_{i}.npz", m)
    from_folder = MissionEnv(cfg, maps=tmp_path)
    np.testing.assert_array_equal(from_folder.task.world.truth, env.task.world.truth)
    obs, _ = from_folder.reset(seed=0)
    assert obs["global"].shape == (3, 18, 18)
