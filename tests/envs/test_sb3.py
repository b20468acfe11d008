"""Stable-Baselines3 over the environments: the native adapter equals make_vec_env of single
envs step for step, and a real agent trains (a learning smoke test, not a benchmark)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from aoisearch.envs.config import MissionEnvConfig
from aoisearch.sim import WorldConfig

from .conftest import blob_maps, small_configs

sb3 = pytest.importorskip("stable_baselines3")


@pytest.fixture
def one_thread():
    """Torch and Numba on one thread: single envs gain nothing from Numba's threads, and Numba
    restoring its thread count between kernels also resets the OpenMP thread count Torch reads,
    which on 2 busy cores made every tiny Torch op spin for milliseconds (40 s against 10 s)."""
    import numba
    import torch

    before = numba.get_num_threads(), torch.get_num_threads()
    numba.set_num_threads(1)
    torch.set_num_threads(1)
    yield
    numba.set_num_threads(before[0])
    torch.set_num_threads(before[1])


@pytest.mark.slow
@pytest.mark.usefixtures("one_thread")
def test_ppo_trains_on_mission_and_its_metrics_are_finite() -> None:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    cfg = MissionEnvConfig(world=WorldConfig(budget_steps=500), reward_scale=100.0)
    maps = blob_maps(4, size=40)
    envs = make_vec_env(
        "aoisearch/Mission-v1", n_envs=2, seed=0, env_kwargs={"config": cfg, "maps": maps}
    )
    model = PPO(
        "MultiInputPolicy", envs, n_steps=256, batch_size=128, n_epochs=2, seed=0, device="cpu"
    )
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    returns = [ep["r"] for ep in model.ep_info_buffer]
    assert len(returns) >= 2 and np.all(np.isfinite(returns))
    env = gym.make("aoisearch/Mission-v1", config=cfg, maps=maps)
    obs, _ = env.reset(seed=123)
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(int(action))
        assert np.isfinite(reward)
        done = terminated or truncated
    for key in ("aoi_coverage", "flown_coverage", "imaged_area"):
        assert np.isfinite(info[key]) and 0.0 <= info[key] <= 1.0
    assert info["step"] == 500


def _zoned_maps(count: int, size: int):
    from aoisearch.scenario import AoiMap

    maps = []
    for i, grid in enumerate(blob_maps(count, size=size)):
        nofly = np.zeros((size, size), dtype=np.bool_)
        nofly[8 + i : 20 + i, 10:18] = True  # a block off the start area
        maps.append(AoiMap(grid.truth, grid.detector, nofly=nofly))
    return maps


@pytest.mark.slow
@pytest.mark.usefixtures("one_thread")
def test_maskable_ppo_trains_on_the_action_mask_and_never_picks_a_blocked_move() -> None:
    sb3_contrib = pytest.importorskip("sb3_contrib")
    from stable_baselines3.common.env_util import make_vec_env

    cfg = MissionEnvConfig(world=WorldConfig(budget_steps=300), reward_scale=100.0)
    maps = _zoned_maps(3, size=40)
    envs = make_vec_env(
        "aoisearch/Mission-v1", n_envs=2, seed=0, env_kwargs={"config": cfg, "maps": maps}
    )
    model = sb3_contrib.MaskablePPO(
        "MultiInputPolicy", envs, n_steps=128, batch_size=64, n_epochs=1, seed=0, device="cpu"
    )
    model.learn(total_timesteps=512)
    assert model.num_timesteps >= 512
    env = gym.make("aoisearch/Mission-v1", config=cfg, maps=maps)
    obs, info = env.reset(seed=5, options={"map_index": 0, "start": (7, 12)})
    assert not info["action_mask"][0]  # +row would enter the zone below the start
    blocked_seen = 0
    for _ in range(300):
        mask = info["action_mask"]
        np.testing.assert_array_equal(mask, env.unwrapped.action_masks())
        blocked_seen += int((~mask).sum())
        action, _ = model.predict(obs, action_masks=mask, deterministic=False)
        assert mask[int(action)], (mask, action)
        obs, _, terminated, truncated, info = env.step(int(action))
        world = env.unwrapped.world
        assert world.flyable[world.map_index[0]][tuple(world.pos[0])]
        if terminated or truncated:
            break
    assert blocked_seen > 0  # the masks did forbid moves (edges and zones)


def test_native_adapter_equals_make_vec_env_of_single_envs(env_id: str) -> None:
    from stable_baselines3.common.env_util import make_vec_env

    from aoisearch.envs.sb3 import Sb3VecEnv

    config, maps, n = small_configs()[env_id], blob_maps(3, size=40), 3
    singles = make_vec_env(env_id, n_envs=n, seed=5, env_kwargs={"config": config, "maps": maps})
    native = Sb3VecEnv(gym.make_vec(
        env_id, num_envs=n, vectorization_mode="vector_entry_point", config=config, maps=maps
    ).unwrapped, seed=5)  # fmt: skip
    assert native.observation_space == singles.observation_space
    obs_s, obs_n = singles.reset(), native.reset()
    rng = np.random.default_rng(0)
    ended = 0
    for _ in range(450):  # past the first ends of every task (budget 400 / 120 steps)
        actions = rng.integers(0, 5, n)
        obs_s, rew_s, done_s, info_s = singles.step(actions)
        obs_n, rew_n, done_n, info_n = native.step(actions)
        np.testing.assert_array_equal(done_n, done_s)
        np.testing.assert_array_equal(rew_n, rew_s.astype(np.float32))
        for key in obs_s:
            np.testing.assert_array_equal(obs_n[key], obs_s[key])
        for i in np.flatnonzero(done_s):
            ended += 1
            for key, value in info_s[i]["terminal_observation"].items():
                np.testing.assert_array_equal(info_n[i]["terminal_observation"][key], value)
            assert info_n[i]["TimeLimit.truncated"] == info_s[i]["TimeLimit.truncated"]
            assert info_n[i]["aoi_coverage"] == pytest.approx(info_s[i]["aoi_coverage"])
    assert ended >= n


def test_native_adapter_refuses_other_vector_envs() -> None:
    from aoisearch.envs.sb3 import Sb3VecEnv
    from aoisearch.errors import ConfigError

    cfg = small_configs()["aoisearch/Navigate-v1"]
    sync = gym.make_vec("aoisearch/Navigate-v1", num_envs=2, vectorization_mode="sync", config=cfg)
    with pytest.raises(ConfigError, match="NavigateVectorEnv"):
        Sb3VecEnv(sync)


def test_native_adapter_refuses_shared_observation_buffers() -> None:
    """SB3 adds the last observation to its rollout buffer after the next step: buffers that
    the step overwrites (copy=False) would train on the wrong observations."""
    from aoisearch.envs import NavigateVectorEnv
    from aoisearch.envs.sb3 import Sb3VecEnv
    from aoisearch.errors import ConfigError

    cfg = small_configs()["aoisearch/Navigate-v1"]
    shared = NavigateVectorEnv(2, cfg, maps=blob_maps(2, size=40), copy=False)
    with pytest.raises(ConfigError, match="copy=True"):
        Sb3VecEnv(shared)
    Sb3VecEnv(NavigateVectorEnv(2, cfg, maps=blob_maps(2, size=40)))  # the default copies
