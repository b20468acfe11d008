"""Stepping any environment at any batch size leaves torch's and Numba's thread counts alone."""

from __future__ import annotations

import gymnasium as gym
import numba
import numpy as np
import pytest

from .conftest import blob_maps, small_configs

torch = pytest.importorskip("torch")


@pytest.mark.parametrize("num_envs", [None, 3, 130])
def test_thread_counts_unchanged(env_id: str, num_envs: int | None) -> None:
    before = torch.get_num_threads(), numba.get_num_threads()
    kwargs = {"config": small_configs()[env_id], "maps": blob_maps(2, size=40)}
    if num_envs is None:
        env = gym.make(env_id, **kwargs)
        env.unwrapped.task.fused_step.steps_left = 0  # the one-call step (envs/single.py) at once
        env.reset(seed=0)
        for a in np.random.default_rng(0).integers(0, 5, 30):
            env.step(int(a))
    else:
        vec = gym.make_vec(env_id, num_envs, vectorization_mode="vector_entry_point", **kwargs)
        vec.reset(seed=0)
        for _ in range(30):
            vec.step(np.random.default_rng(0).integers(0, 5, num_envs))
    assert (torch.get_num_threads(), numba.get_num_threads()) == before
