"""Gymnasium API conformance of every registered environment id."""

from __future__ import annotations

import gc
import pickle
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

from aoisearch.envs.navigate import NavigateEnv
from aoisearch.envs.registration import ENV_IDS as REGISTERED
from aoisearch.errors import ConfigError

from .conftest import ENV_IDS, blob_maps, small_configs


def make(env_id: str, **kw) -> gym.Env:
    return gym.make(env_id, config=small_configs()[env_id], maps=blob_maps(), **kw)


def rollout(env: gym.Env, seed: int, steps: int) -> list:
    """(obs, reward, terminated, truncated, info) of a seeded rollout with seeded random actions."""
    env.action_space.seed(seed)
    out = [env.reset(seed=seed)]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        out.append((obs, reward, terminated, truncated, info))
        if terminated or truncated:
            out.append(env.reset())
    return out


def test_every_registered_id_is_tested() -> None:
    assert set(REGISTERED) == set(ENV_IDS)


def test_check_env_passes(env_id: str) -> None:
    env = make(env_id)
    gc.collect()  # objects left by earlier tests in this worker warn when collected, not here
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    assert not [str(w.message) for w in caught]
    env.close()


def test_render_rgb_array(env_id: str) -> None:
    env = make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    env.step(1)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert frame.shape[0] == 3 * 40 and frame.std() > 0


def test_same_seed_same_rollout(env_id: str) -> None:
    a, b = make(env_id), make(env_id)
    assert data_equivalence(rollout(a, 3, 150), rollout(b, 3, 150), exact=True)
    assert not data_equivalence(rollout(a, 3, 30), rollout(b, 4, 30))


def test_pickled_env_continues_identically(env_id: str) -> None:
    env = make(env_id)
    env.reset(seed=5)
    for _ in range(7):
        env.step(1)
    clone = pickle.loads(pickle.dumps(env))
    env.action_space.seed(9)
    actions = [env.action_space.sample() for _ in range(50)]
    steps_a = [env.step(a) for a in actions]
    steps_b = [clone.step(a) for a in actions]
    assert data_equivalence(steps_a, steps_b, exact=True)


def test_info_has_the_metrics(env_id: str) -> None:
    env = make(env_id)
    _, info = env.reset(seed=0)
    for key in ("aoi_coverage", "flown_coverage", "imaged_area", "step"):
        assert key in info
    _, _, _, _, info = env.step(0)
    assert info["step"] == 1
    assert 0.0 <= info["aoi_coverage"] <= 1.0 and 0.0 < info["imaged_area"] <= 1.0


def test_make_vec_uses_the_native_vector_env(env_id: str) -> None:
    envs = gym.make_vec(
        env_id,
        num_envs=4,
        vectorization_mode="vector_entry_point",
        config=small_configs()[env_id],
        maps=blob_maps(),
    )
    assert type(envs).__name__.endswith("VectorEnv") and envs.num_envs == 4
    assert envs.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = envs.reset(seed=0)
    assert obs in envs.observation_space


def test_bad_inputs_are_refused() -> None:
    env = make("aoisearch/Navigate-v1")
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(options={"bogus": 1})
    with pytest.raises(ConfigError, match="map_index"):
        env.reset(options={"map_index": 99})
    env.reset(seed=0)
    with pytest.raises(ConfigError, match="action"):
        env.unwrapped.step(7)
    with pytest.raises(ConfigError, match="NavigateEnvConfig"):
        gym.make("aoisearch/Navigate-v1", config="nope", maps=blob_maps())
    with pytest.raises(ConfigError, match="render_mode"):
        NavigateEnv(maps=blob_maps(), render_mode="video")
