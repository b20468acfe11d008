"""A real Stable-Baselines3 agent trains on Mission-v0 (a learning smoke test, not a benchmark)."""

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
        "aoisearch/Mission-v0", n_envs=2, seed=0, env_kwargs={"config": cfg, "maps": maps}
    )
    model = PPO(
        "MultiInputPolicy", envs, n_steps=256, batch_size=128, n_epochs=2, seed=0, device="cpu"
    )
    model.learn(total_timesteps=2048)
    assert model.num_timesteps >= 2048
    returns = [ep["r"] for ep in model.ep_info_buffer]
    assert len(returns) >= 2 and np.all(np.isfinite(returns))
    env = gym.make("aoisearch/Mission-v0", config=cfg, maps=maps)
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
