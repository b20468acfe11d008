"""The native vector environments: Gymnasium's vector API, and equal to N single environments."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import data_equivalence
from gymnasium.vector import SyncVectorEnv

from .conftest import blob_maps, small_configs


def natives(env_id: str, n: int) -> gym.vector.VectorEnv:
    return gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        config=small_configs()[env_id],
        maps=blob_maps(),
    )


def copies(env_id: str, n: int) -> SyncVectorEnv:
    cfg, maps = small_configs()[env_id], blob_maps()
    return SyncVectorEnv(
        [lambda: gym.make(env_id, config=cfg, maps=maps).unwrapped for _ in range(n)],
        autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
    )


def test_vector_env_equals_n_single_envs(env_id: str) -> None:
    """Same seeds and actions: same observations, rewards, ends and infos, through autoresets."""
    n, steps = 5, 260  # short limits: many autoresets, and new missions when budgets run out
    native, sync = natives(env_id, n), copies(env_id, n)
    rng = np.random.default_rng(1)
    a, b = native.reset(seed=11), sync.reset(seed=11)
    assert data_equivalence(a, b, exact=True)
    ends = 0
    for _ in range(steps):
        actions = rng.integers(0, 5, size=n)
        a, b = native.step(actions), sync.step(actions)
        assert data_equivalence(a, b, exact=True)
        ends += int(np.sum(a[2] | a[3]))
    assert ends >= n


def test_autoreset_is_next_step(env_id: str) -> None:
    envs = natives(env_id, 3)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(400):
        _, _, terminated, truncated, _ = envs.step(rng.integers(0, 5, size=3))
        ended = terminated | truncated
        if ended.any():
            _, reward, terminated, truncated, info = envs.step(rng.integers(0, 5, size=3))
            assert np.all(reward[ended] == 0.0)
            assert not np.any(terminated[ended] | truncated[ended])
            if "episode_step" in info:
                assert np.all(info["episode_step"][ended] == 0)
            return
    raise AssertionError("no episode ended")


def test_vector_observations_are_fresh_and_in_space(env_id: str) -> None:
    envs = natives(env_id, 4)
    first, _ = envs.reset(seed=2)
    returned = [first]
    for _ in range(3):
        returned.append(envs.step(envs.action_space.sample())[0])
    for obs in returned:
        assert obs in envs.observation_space
    for i, one in enumerate(returned):
        for other in returned[i + 1 :]:
            for key in one:
                assert not np.shares_memory(one[key], other[key]), key


def test_reset_mask_resets_only_the_masked(env_id: str) -> None:
    envs = natives(env_id, 3)
    envs.reset(seed=0)
    for _ in range(5):
        envs.step(np.full(3, 1))
    before = envs.unwrapped.world.steps.copy()
    mask = np.array([False, True, False])
    obs, info = envs.reset(seed=7, options={"reset_mask": mask})
    steps = envs.unwrapped.world.steps
    assert steps[0] == before[0] and steps[2] == before[2] and steps[1] == 0
    assert np.array_equal(info["_step"], mask)
    single = gym.make(env_id, config=small_configs()[env_id], maps=blob_maps())
    expected, _ = single.reset(seed=8)  # sub-environment 1 of reset(seed=7) is seeded 7 + 1
    assert data_equivalence({k: v[1] for k, v in obs.items()}, expected, exact=True)
    envs.step(np.full(3, 4))
    assert np.array_equal(envs.unwrapped.world.steps, [before[0] + 1, 1, before[2] + 1])


def test_seeded_vector_resets_repeat(env_id: str) -> None:
    a, b = natives(env_id, 3), natives(env_id, 3)
    actions = np.random.default_rng(5).integers(0, 5, size=(100, 3))
    out = []
    for envs in (a, b):
        run = [envs.reset(seed=21)]
        run += [envs.step(row) for row in actions]
        out.append(run)
    assert data_equivalence(out[0], out[1], exact=True)


@pytest.mark.parametrize("n", [4, 70])
def test_copy_false_gives_the_same_data_in_the_envs_own_buffers(env_id: str, n: int) -> None:
    """copy=False (SyncVectorEnv's convention): the same observations, read-only, in buffers the
    next step overwrites; Mission's global view is the task's own, never copied. n = 70: a batch
    whose moving windows are written afresh where they are copied (observations._WRITE_FRESH_FROM)
    and into the world's own buffers where they are not."""
    fresh = natives(env_id, n)
    own = gym.make_vec(
        env_id,
        num_envs=n,
        vectorization_mode="vector_entry_point",
        config=small_configs()[env_id],
        maps=blob_maps(),
        copy=False,
    )
    rng = np.random.default_rng(3)
    a, b = fresh.reset(seed=5), own.reset(seed=5)
    assert data_equivalence(a, b, exact=True)
    kept = None
    for _ in range(120):
        actions = rng.integers(0, 5, size=n)
        a, b = fresh.step(actions), own.step(actions)
        assert data_equivalence(a, b, exact=True)
        obs = b[0]
        # the world's own buffers for every task: T_L's mark is written by the world or not
        assert not obs["state"].flags.writeable
        assert not obs["ego"].flags.writeable
        if kept is not None:  # the last step's arrays are this step's buffers
            assert np.shares_memory(kept[0], obs["state"])
            assert np.shares_memory(kept[1], obs["ego"])
        kept = (obs["state"], obs["ego"])
    if "global" in b[0]:
        assert not b[0]["global"].flags.writeable
        assert np.shares_memory(b[0]["global"], own.unwrapped.task.view)
    fresh.close()
    own.close()
