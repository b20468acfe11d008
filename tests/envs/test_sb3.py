"""A real Stable-Baselines3 agent trains on Mission-v1 (a learning smoke test, not a benchmark)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from aoisearch.envs.config import MissionEnvConfig
from aoisearch.sim import WorldConfig

from .conftest import blob_maps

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
