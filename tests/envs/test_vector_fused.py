"""The native vector envs' one-call step (envs/single.py) equals the batched task bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from aoisearch.envs.exploit import ExploitVectorEnv
from aoisearch.envs.mission import MissionVectorEnv
from aoisearch.envs.navigate import NavigateVectorEnv
from aoisearch.sim.world import PARALLEL_MIN_MISSIONS

from .conftest import blob_maps
from .test_single import _configs, _same, same_tasks, zoned_maps

VECTOR = {"navigate": NavigateVectorEnv, "exploit": ExploitVectorEnv, "mission": MissionVectorEnv}


def _pair(name: str, num_envs: int, copy: bool, maps: list) -> tuple:
    cls = VECTOR[name.split("-")[0]]
    fast = cls(num_envs, _configs()[name], maps=maps, copy=copy)
    slow = cls(num_envs, _configs()[name], maps=maps, copy=copy)
    assert fast.task.fused_step is not None
    fast.task.fused_step.steps_left = 3  # a few batched steps first, then the fused call
    slow._batch = None  # the batched task's step, observe and info
    return fast, slow


def _roll(fast, slow, steps: int, seed: int) -> int:
    _same(fast.reset(seed=seed), slow.reset(seed=seed))
    ends = 0
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        actions = rng.integers(0, 5, fast.num_envs)
        out = fast.step(actions)
        _same(out, slow.step(actions))
        ends += int((out[2] | out[3]).sum())
    return ends


@pytest.mark.parametrize("name", sorted(_configs()))
@pytest.mark.parametrize("num_envs", [3, PARALLEL_MIN_MISSIONS + 2])
def test_vector_step_equals_the_batched_task(name: str, num_envs: int) -> None:
    copy = num_envs == 3  # fresh arrays at one size, the read-only buffers at the other
    fast, slow = _pair(name, num_envs, copy, blob_maps(2, size=40))
    ends = _roll(fast, slow, 300, seed=11)
    assert ends >= 2 * num_envs  # every env ended (and was reset on the next step) twice or more
    assert fast.task.fused_step.steps_left == 0 and fast.task.fused_step._fused is not None
    same_tasks(fast.task, slow.task)


@pytest.mark.parametrize("name", ["navigate", "exploit", "mission"])
def test_vector_step_in_no_fly_zones(name: str) -> None:
    fast, slow = _pair(name, 4, False, zoned_maps())
    assert _roll(fast, slow, 200, seed=3) > 0


@pytest.mark.parametrize("name", ["navigate", "exploit", "mission"])
def test_read_only_buffers_and_fresh_copies(name: str) -> None:
    shared, _ = _pair(name, 3, False, blob_maps(2, size=40))
    shared.reset(seed=0)
    for _ in range(5):
        obs, *_ = shared.step(np.zeros(3, dtype=np.int64))
    assert not obs["state"].flags.writeable and not obs["ego"].flags.writeable
    fresh, _ = _pair(name, 3, True, blob_maps(2, size=40))
    fresh.reset(seed=0)
    for _ in range(5):
        obs, reward, terminated, _, info = fresh.step(np.zeros(3, dtype=np.int64))
    w = fresh.task.world
    for key, value in obs.items():  # fresh: writeable, none of the world's own memory
        assert value.flags.writeable and value.flags.c_contiguous, key
        for own in (w._obs.state, w._obs.ego):
            assert not np.shares_memory(value, own), key
    kept = {key: value.copy() for key, value in obs.items()}
    kept.update(reward=reward.copy(), terminated=terminated.copy())
    obs = {**obs, "reward": reward, "terminated": terminated}
    kept_info = {key: np.copy(value) for key, value in info.items()}
    fresh.step(np.ones(3, dtype=np.int64))  # the next step leaves what was handed out alone
    for key, value in kept.items():
        np.testing.assert_array_equal(obs[key], value)
    for key, value in kept_info.items():
        np.testing.assert_array_equal(info[key], value)


def test_bad_actions_are_refused_on_the_fused_path() -> None:
    fast, _ = _pair("navigate", 3, True, blob_maps(2, size=40))
    fast.task.fused_step.steps_left = 0
    fast.reset(seed=0)
    from aoisearch.errors import ConfigError

    with pytest.raises(ConfigError, match="actions must"):
        fast.step(np.array([0, 7, 1]))
    with pytest.raises(ConfigError, match="shape"):
        fast.step(np.zeros(4, dtype=np.int64))
