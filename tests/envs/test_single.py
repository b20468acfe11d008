"""The single environment's one-call step (envs/single.py) equals the batched task bit for bit."""

from __future__ import annotations

from copy import deepcopy
from dataclasses import dataclass, replace

import gymnasium as gym
import numpy as np
import pytest

from aoisearch.envs import single
from aoisearch.envs.config import (
    AblationConfig,
    ExploitEnvConfig,
    MissionEnvConfig,
    NavigateEnvConfig,
    StartConfig,
)
from aoisearch.envs.rewards import Shaping
from aoisearch.sim import HandoverConfig

from .conftest import SMALL_WORLD, blob_maps

HANDOVER = HandoverConfig(navigate_max_steps=40, check_every=5, exploit_max_steps=60)


@dataclass(frozen=True)
class ZonedGrid:
    truth: np.ndarray
    detector: np.ndarray
    nofly: np.ndarray


def zoned_maps() -> list[ZonedGrid]:
    maps = []
    for m in blob_maps(2, size=40, seed=3):
        nofly = np.zeros(m.truth.shape, dtype=np.bool_)
        nofly[25:30, 5:35] = m.truth[25:30, 5:35] == 0  # below the start box; AoI stays flyable
        maps.append(ZonedGrid(m.truth, m.detector, nofly))
    return maps


def _configs() -> dict[str, object]:
    binary = replace(SMALL_WORLD, visit_encoding="binary", mark_drone=True)
    return {
        "navigate": NavigateEnvConfig(world=SMALL_WORLD, handover=HANDOVER),
        "navigate-new-missions": NavigateEnvConfig(
            world=binary, handover=HANDOVER, start=StartConfig(carry_knowledge=False)
        ),
        "exploit": ExploitEnvConfig(world=SMALL_WORLD, handover=HANDOVER),
        "exploit-binary-carried": ExploitEnvConfig(
            world=binary, handover=HANDOVER, start=StartConfig(carry_knowledge=True)
        ),
        "mission": MissionEnvConfig(world=replace(SMALL_WORLD, budget_steps=120)),
        "mission-binary-blocks-of-7": MissionEnvConfig(
            world=replace(binary, budget_steps=120), global_block=7
        ),
    }


ENV_ID = {
    "navigate": "aoisearch/Navigate-v1",
    "exploit": "aoisearch/Exploit-v1",
    "mission": "aoisearch/Mission-v1",
}


def _pair(name: str, maps: list, steps_left: int = 0) -> tuple[gym.Env, gym.Env]:
    config = _configs()[name]
    env_id = ENV_ID[name.split("-")[0]]
    fast = gym.make(env_id, config=config, maps=maps).unwrapped
    slow = gym.make(env_id, config=config, maps=maps).unwrapped
    assert fast.task.fused_step is not None
    fast.task.fused_step.steps_left = steps_left
    slow._single = None  # the batched task's step, observe and info
    return fast, slow


def _same(a: object, b: object) -> None:
    """Equal bit for bit, with the same type (NumPy scalars and arrays: the same dtype)."""
    assert type(a) is type(b)
    if isinstance(a, tuple):
        assert len(a) == len(b)  # type: ignore[arg-type]
        for x, y in zip(a, b, strict=True):  # type: ignore[call-overload]
            _same(x, y)
    elif isinstance(a, dict):
        assert list(a) == list(b)  # type: ignore[arg-type]
        for key in a:
            _same(a[key], b[key])  # type: ignore[index]
    elif isinstance(a, np.ndarray | np.generic):
        assert a.dtype == b.dtype and np.shape(a) == np.shape(b)  # type: ignore[union-attr]
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    else:
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), (a, b)


def same_tasks(fast: object, slow: object) -> None:
    """The two tasks' worlds, and their legs or global views, equal bit for bit."""
    w, v = fast.world, slow.world  # type: ignore[attr-defined]
    for key in ("pos", "steps", "done", "seen", "visits", "known", "region_aoi_seen"):
        _same(getattr(w, key), getattr(v, key))
    if hasattr(fast, "view"):  # the mission task
        _same(fast.view, slow.view)  # type: ignore[attr-defined]
        return
    for key in ("phase", "steps", "count", "aoi_at_check", "gain"):
        _same(getattr(fast.legs, key), getattr(slow.legs, key))  # type: ignore[attr-defined]


def _roll(fast: gym.Env, slow: gym.Env, steps: int, seed: int) -> int:
    _same(fast.reset(seed=seed), slow.reset(seed=seed))
    ends = 0
    for action in np.random.default_rng(seed).integers(0, 5, steps):
        out = fast.step(int(action))
        _same(out, slow.step(int(action)))
        if out[2] or out[3]:
            ends += 1
            _same(fast.reset(), slow.reset())
    return ends


@pytest.mark.parametrize("name", sorted(_configs()))
@pytest.mark.parametrize("zoned", [False, True])
def test_single_step_equals_the_batched_task(name: str, zoned: bool) -> None:
    fast, slow = _pair(name, zoned_maps() if zoned else blob_maps(2, size=40))
    ends = _roll(fast, slow, 1_500, seed=7)
    assert ends >= 10  # the rollout went through many episode ends (and kappa_2 checks)
    same_tasks(fast.task, slow.task)


def test_the_single_path_takes_over_after_its_batched_steps() -> None:
    fast, slow = _pair("exploit", blob_maps(2, size=40), steps_left=250)
    _roll(fast, slow, 600, seed=4)  # 250 batched steps, then the fused call, mid-episode
    assert fast.task.fused_step.steps_left == 0 and fast.task.fused_step._fused is not None
    assert single.FUSE_AFTER_STEPS > 0  # gym.make's env starts on the batched path
    env = gym.make("aoisearch/Exploit-v1", maps=blob_maps(2, size=40)).unwrapped
    assert env.task.fused_step.steps_left == single.FUSE_AFTER_STEPS


def test_exploit_checks_end_legs_on_the_single_path() -> None:
    fast, slow = _pair("exploit", blob_maps(2, size=40))
    _roll(fast, slow, 600, seed=1)
    assert fast.task.legs.gain.any() or fast.task.legs.aoi_at_check.any()


def test_copied_single_env_goes_on_identically() -> None:
    fast, slow = _pair("navigate", blob_maps(2, size=40))
    _roll(fast, slow, 300, seed=2)
    copy = deepcopy(fast)  # the struct and the compiled call are gathered again
    _roll(copy, slow, 300, seed=5)


@pytest.mark.parametrize(
    "change",
    [
        {"shaping": Shaping(progress=1.0)},
        {"config": NavigateEnvConfig(world=SMALL_WORLD, ablation=AblationConfig(no_visits=True))},
        {"config": NavigateEnvConfig(world=replace(SMALL_WORLD, return_home=True))},
        {"config": NavigateEnvConfig(world=SMALL_WORLD, reward_source="truth")},
    ],
)
def test_the_batched_step_runs_where_the_single_path_does_not_apply(change: dict) -> None:
    kwargs = {"config": NavigateEnvConfig(world=SMALL_WORLD), **change}
    env = gym.make("aoisearch/Navigate-v1", maps=blob_maps(2, size=40), **kwargs).unwrapped
    assert env.task.fused_step is None
    env.reset(seed=0)
    env.step(0)
    config = MissionEnvConfig(world=replace(SMALL_WORLD, return_home=True))
    mission = gym.make("aoisearch/Mission-v1", config=config, maps=blob_maps(2, size=40))
    assert mission.unwrapped.task.fused_step is None
